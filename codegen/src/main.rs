//! `codegen MODEL [-o OUT.rs]`: derives a model file's equations of motion,
//! writes the generated Rust source for reading, and prints its operation
//! counts and the derivation time.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

const USAGE: &str = "usage: codegen MODEL_FILE [-o OUTPUT.rs]\n\n\
Derives the equations of motion of MODEL_FILE with Kane's method, writes the\n\
generated Rust source to OUTPUT.rs (default: the model's name + .rs in the\n\
current directory) and prints operation counts and the derivation time.";

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let mut model: Option<PathBuf> = None;
    let mut out: Option<PathBuf> = None;
    while let Some(a) = args.next() {
        match a.as_str() {
            "-h" | "--help" => {
                println!("{USAGE}");
                return ExitCode::SUCCESS;
            }
            "-o" | "--output" => match args.next() {
                Some(p) => out = Some(p.into()),
                None => {
                    eprintln!("error: -o needs a file name\n\n{USAGE}");
                    return ExitCode::from(2);
                }
            },
            _ if model.is_none() && !a.starts_with('-') => model = Some(a.into()),
            _ => {
                eprintln!("error: unexpected argument `{a}`\n\n{USAGE}");
                return ExitCode::from(2);
            }
        }
    }
    let Some(model_path) = model else {
        eprintln!("error: no model file given\n\n{USAGE}");
        return ExitCode::from(2);
    };
    let model = match model_dsl::parse_file(&model_path) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::FAILURE;
        }
    };
    let generated = match codegen::generate(&model) {
        Ok(g) => g,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    let out = out.unwrap_or_else(|| PathBuf::from(format!("{}.rs", model.name)));
    if let Err(e) = std::fs::write(&out, &generated.source) {
        eprintln!("error: cannot write {}: {e}", out.display());
        return ExitCode::FAILURE;
    }
    let r = &generated.report;
    let mut report = format!(
        "model {} ({})\nwrote {}\nderivation {:.3} ms, emission and formatting {:.3} ms\n\
         M, c and g together (eom): {}\nconstants computed once per parameter set: {} slots, {}\n",
        model.name,
        model_path.display(),
        out.display(),
        generated.derivation_time.as_secs_f64() * 1e3,
        generated.emission_time.as_secs_f64() * 1e3,
        r.eom,
        r.constant_slots,
        r.constants
    );
    for (name, ops) in &r.functions {
        report.push_str(&format!("  {name:<14} {ops}\n"));
    }
    // `codegen ... | head` closes the pipe early: not an error of ours
    // (`println!` would panic on it).
    match std::io::stdout().write_all(report.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            eprintln!("error: cannot print the report: {e}");
            return ExitCode::FAILURE;
        }
        _ => {}
    }
    ExitCode::SUCCESS
}
