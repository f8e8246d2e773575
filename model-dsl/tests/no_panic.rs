//! `parse` returns (Ok or Err) on any input: random strings, random edits of
//! the jumper model, and pathological nesting.

use model_dsl::parse;
use proptest::prelude::*;

const JUMPER: &str = include_str!("../../jumper/models/jumper.model");

/// One edit of a text, applied at `pos` (taken modulo the length).
#[derive(Debug, Clone)]
enum Edit {
    Delete(usize, usize),
    Insert(usize, String),
    Replace(usize, char),
    /// Copies a run of characters to another place.
    Duplicate(usize, usize, usize),
    DeleteLine(usize),
    SwapLines(usize, usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    let piece = prop_oneof![
        Just("(".to_string()),
        Just(")".to_string()),
        Just("{".to_string()),
        Just("}".to_string()),
        Just("=".to_string()),
        Just(",".to_string()),
        Just("-".to_string()),
        Just("^".to_string()),
        Just("\"".to_string()),
        Just("[".to_string()),
        Just("#".to_string()),
        Just("\n".to_string()),
        Just(" ground ".to_string()),
        Just(" q1 ".to_string()),
        Just("1e999".to_string()),
        Just("ünï".to_string()),
        "[a-z0-9_ .]{1,6}",
    ];
    prop_oneof![
        (any::<usize>(), 1..20usize).prop_map(|(p, n)| Edit::Delete(p, n)),
        (any::<usize>(), piece).prop_map(|(p, s)| Edit::Insert(p, s)),
        (any::<usize>(), any::<char>()).prop_map(|(p, c)| Edit::Replace(p, c)),
        (any::<usize>(), 1..80usize, any::<usize>()).prop_map(|(a, n, b)| Edit::Duplicate(a, n, b)),
        any::<usize>().prop_map(Edit::DeleteLine),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Edit::SwapLines(a, b)),
    ]
}

fn apply(text: &str, e: &Edit) -> String {
    let mut chars: Vec<char> = text.chars().collect();
    let len = chars.len().max(1);
    match e {
        Edit::Delete(p, n) => {
            let p = p % len;
            let end = (p + n).min(chars.len());
            chars.drain(p.min(end)..end);
        }
        Edit::Insert(p, s) => {
            let p = p % (chars.len() + 1);
            chars.splice(p..p, s.chars());
        }
        Edit::Replace(p, c) => {
            if !chars.is_empty() {
                chars[p % len] = *c;
            }
        }
        Edit::Duplicate(a, n, b) => {
            let a = a % len;
            let run: Vec<char> = chars.iter().skip(a).take(*n).copied().collect();
            let b = b % (chars.len() + 1);
            chars.splice(b..b, run);
        }
        Edit::DeleteLine(i) | Edit::SwapLines(i, _) => {
            let mut lines: Vec<&str> = text.lines().collect();
            if lines.is_empty() {
                return text.to_string();
            }
            let n = lines.len();
            match e {
                Edit::SwapLines(_, j) => lines.swap(i % n, j % n),
                _ => {
                    lines.remove(i % n);
                }
            }
            return lines.join("\n");
        }
    }
    chars.into_iter().collect()
}

/// Parses and, on error, formats the message (Display must not panic either).
fn check(src: &str) {
    match parse(src, "fuzz.model") {
        Ok(m) => {
            assert_eq!(m.bodies.len(), m.joints.len());
            for (b, j) in m.bodies.iter().zip(&m.joints) {
                assert_eq!(j.child, b.name);
            }
        }
        Err(e) => {
            let shown = e.to_string();
            assert!(shown.contains("error: "), "{shown}");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    #[test]
    fn random_strings(s in any::<String>()) {
        check(&s);
    }

    #[test]
    fn random_model_like_strings(s in "(model m\n)?[a-z_0-9 =(){},+*/^\\-\\[\\]\"#.\n\t]{0,300}") {
        check(&s);
    }

    #[test]
    fn mutated_jumper(edits in prop::collection::vec(edit(), 1..8)) {
        let mut text = JUMPER.to_string();
        for e in &edits {
            text = apply(&text, e);
        }
        check(&text);
    }
}

#[test]
fn jumper_itself_parses() {
    parse(JUMPER, "jumper.model").unwrap();
}

#[test]
fn deep_nesting_is_an_error_not_a_stack_overflow() {
    for open in ["(", "-", "sin(", "+-", "((-"] {
        let src = format!("model m\ngravity = ({}", open.repeat(100_000));
        let e = parse(&src, "t.model").unwrap_err();
        assert_eq!(e.span().map(|s| s.line), Some(2), "{}", e.headline());
    }
}

#[test]
fn long_chains_are_fast_enough() {
    // 2000 bodies in one chain, written child-first.
    let n = 2000;
    let mut src = String::from("model chain\ngravity = (0, -1)\n");
    for i in (0..n).rev() {
        src.push_str(&format!(
            "body b{i} {{ mass = 1 inertia = 1 com = (0, 0) }}\n"
        ));
        let parent = if i == 0 {
            "ground".to_string()
        } else {
            format!("b{}", i - 1)
        };
        src.push_str(&format!(
            "joint j{i} {{ parent = {parent} child = b{i} coordinate = q{i} sign = 1 }}\n"
        ));
    }
    let m = parse(&src, "chain.model").unwrap();
    assert_eq!(m.bodies[0].name, "b0");
    assert_eq!(m.bodies[n - 1].name, format!("b{}", n - 1));
}
