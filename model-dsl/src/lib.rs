//! model-dsl: a declarative text description of rigid multibody models.
//!
//! [`parse`] turns a model file's text into a validated [`Model`]; every
//! problem is a [`ModelError`] that prints as `file:line:col: error: ...`
//! with the offending line and a caret.
//!
//! Defaults in joint blocks: `type = revolute`, `at = (0, 0)`, `offset = 0`,
//! and `speed` derived from the coordinate: `q<digits>` gives `u<digits>`
//! (q1 -> u1), any other coordinate `c` gives `u_c`. Required: `parent`,
//! `child`, `coordinate`, `sign`. The dimension keyword may be left out
//! (planar).
pub mod ast;
pub mod error;
mod lexer;
mod parser;
mod validate;

pub use ast::*;
pub use error::{Diagnostic, ModelError};
pub use parser::default_speed;

use std::path::Path;

/// Parses and validates a model. `file_name` is used in messages and stored
/// as [`Model::source`].
pub fn parse(source_text: &str, file_name: &str) -> Result<Model, ModelError> {
    let fail = |d| ModelError::from_diags(file_name, source_text, d);
    let parsed = parser::parse(source_text).map_err(fail)?;
    validate::validate(parsed, file_name).map_err(fail)
}

/// Reads and parses a model file; messages name the file as given.
pub fn parse_file(path: &Path) -> Result<Model, ModelError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| ModelError::whole_file(&name, format!("cannot read model file: {e}")))?;
    parse(&text, &name)
}
