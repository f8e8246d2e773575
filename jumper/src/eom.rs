//! The jumper's equations of motion, generated at build time by `codegen` from
//! `models/jumper.model` (see `build.rs`): M(q) q'' + c(q, q') + g(q) = B T with
//! B = -I, i.e. M q'' + c + g = -T for torques positive in extension.
//!
//! To read the generated code: `cargo run -p codegen -- jumper/models/jumper.model -o jumper_eom.rs`.

#![allow(clippy::all, clippy::pedantic)]

include!(concat!(env!("OUT_DIR"), "/jumper_eom.rs"));
