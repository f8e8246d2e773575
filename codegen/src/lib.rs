//! codegen: a small Kane's-method engine, in the style of Autolev, that turns
//! a model file into generated Rust equations of motion.
//!
//! The stages read like the derivation, each a function over plain data:
//! [`model_dsl`] (the model) -> [`kinematics`] (frames, points, velocities,
//! partial velocities) -> [`kane`] (F_r, F_r*) -> [`cse`] (shared
//! subexpressions, hoisted parameter-only terms) -> [`emit`] (Rust source).
//! Expressions live in an interned DAG ([`expr`]).

pub mod cse;
pub mod emit;
pub mod expr;
pub mod kane;
pub mod kinematics;
pub mod requirements;

use std::path::Path;
use std::time::{Duration, Instant};

pub use cse::OpCounts;
pub use emit::Report;
pub use requirements::Requirements;

/// The generated source of one model, with its operation counts and the time
/// the derivation took.
#[derive(Debug, Clone)]
pub struct Generated {
    pub source: String,
    pub report: Report,
    /// Time of the symbolic derivation (kinematics and Kane's method).
    pub derivation_time: Duration,
    /// Time of emission and formatting.
    pub emission_time: Duration,
}

/// Derives the symbolic equations of a validated model.
pub fn derive(
    model: &model_dsl::Model,
) -> Result<(expr::ExprPool, kane::Equations), kane::DeriveError> {
    let mut pool = expr::ExprPool::new();
    let eqs = kane::derive(&mut pool, model)?;
    Ok((pool, eqs))
}

/// Derives and emits a validated model.
pub fn generate(model: &model_dsl::Model) -> Result<Generated, String> {
    let t0 = Instant::now();
    let (mut pool, eqs) = derive(model).map_err(|e| format!("{}: {e}", model.source))?;
    let derivation_time = t0.elapsed();
    let t1 = Instant::now();
    let (source, report) = emit::generate_source(&mut pool, model, &eqs)
        .map_err(|e| format!("{}: {e}", model.source))?;
    Ok(Generated {
        source,
        report,
        derivation_time,
        emission_time: t1.elapsed(),
    })
}

/// Reads, derives and emits a model file. Errors are the parser's
/// `file:line:col` messages or the derivation's.
pub fn generate_file(model_path: &Path) -> Result<Generated, String> {
    let model = model_dsl::parse_file(model_path).map_err(|e| e.to_string())?;
    generate(&model)
}

/// For build scripts: generates `model_path` into `$OUT_DIR/out_name` and asks
/// Cargo to rerun when the model file changes. On a bad model file the build
/// stops with the parser's message.
pub fn build_script(model_path: &str, out_name: &str) {
    build(model_path, out_name, None);
}

/// [`build_script`] for a program written for one structure of its model:
/// a model file that does not meet `requirements` stops the build with
/// one message at its line, not as type errors in the program.
pub fn build_script_for(model_path: &str, out_name: &str, requirements: &Requirements) {
    build(model_path, out_name, Some(requirements));
}

fn build(model_path: &str, out_name: &str, requirements: Option<&Requirements>) {
    println!("cargo::rerun-if-changed={model_path}");
    let out_dir = std::env::var("OUT_DIR").expect("OUT_DIR is set by Cargo for build scripts");
    let generated = model_dsl::parse_file(Path::new(model_path))
        .map_err(|e| e.to_string())
        .and_then(|model| {
            if let Some(r) = requirements {
                requirements::check(&model, r)?;
            }
            generate(&model)
        });
    match generated {
        Ok(g) => {
            let out = Path::new(&out_dir).join(out_name);
            if std::fs::read_to_string(&out).ok().as_deref() != Some(g.source.as_str()) {
                std::fs::write(&out, g.source).expect("OUT_DIR is writable");
            }
        }
        Err(e) => {
            // The path as the user finds it from anywhere: build scripts
            // run in the package's folder, so `models/x.model` alone reads
            // wrong from the workspace root.
            // Only where a line starts with it (`path:line:col: ...`).
            let e = match std::env::var("CARGO_MANIFEST_DIR") {
                Ok(dir) => {
                    let full = Path::new(&dir).join(model_path).display().to_string();
                    e.lines()
                        .map(|line| match line.strip_prefix(model_path) {
                            Some(rest) => format!("{full}{rest}"),
                            None => line.to_string(),
                        })
                        .collect::<Vec<_>>()
                        .join("\n")
                }
                Err(_) => e,
            };
            eprintln!("{e}");
            // Cargo prefixes its own "error:".
            let first = e.lines().next().unwrap_or("model error");
            println!("cargo::error={}", first.replacen(": error: ", ": ", 1));
            std::process::exit(1);
        }
    }
}
