//! model-dsl: a declarative text description of rigid multibody models.
//!
//! [`parse`] turns a model file's text into a validated [`Model`]; every
//! problem is a [`ModelError`] that prints as `file:line:col: error: ...`
//! with the offending line and a caret under the column. Syntax errors stop
//! at the first one; other problems (unknown names, duplicates, tree shape,
//! values) are all collected, in file order.
//!
//! # Syntax
//!
//! `#` starts a comment. Newlines are ordinary whitespace. Items:
//!
//! ```text
//! model NAME                                  # first, once
//! planar                                      # optional; `spatial` is not supported yet
//! parameter NAME = [+-]NUMBER [unit] "description"   # unit and description optional
//! gravity = (EXPR, EXPR)                      # required
//! body NAME { mass = EXPR  inertia = EXPR  com = (EXPR, EXPR) }
//! joint NAME { type = revolute  parent = BODY|ground  child = BODY
//!              at = (EXPR, EXPR)  offset = EXPR  coordinate = NAME  speed = NAME
//!              sign = +1|-1 }
//! actuator NAME { joint = JOINT  positive = extension|flexion }
//! point NAME { body = BODY|ground  at = (EXPR, EXPR) }
//! output com, com_velocity, com_jacobian, com_jdot_u, points, body_states
//! ```
//!
//! Block entries may share a line. Joint defaults: `type = revolute`,
//! `at = (0, 0)`, `offset = 0`, and `speed` derived from the coordinate:
//! `q<digits>` gives `u<digits>` (q1 -> u1), any other coordinate `c` gives
//! `u_c` (see [`default_speed`]). Required in joints: `parent`, `child`,
//! `coordinate`, `sign`; every body and point key and both actuator keys are
//! required. Names are per kind (a point may share a joint's name).
//!
//! Expressions are constant: numbers (`1`, `0.5`, `1e-3`), parameter names,
//! `pi`, `+ - * /`, unary minus, `^` with an integer exponent (binding tighter
//! than unary minus: `-x^2` is `-(x^2)`), parentheses, `sin`, `cos`, `sqrt`.
pub mod ast;
pub mod error;
mod lexer;
mod parser;
pub mod units;
mod validate;

pub use ast::*;
pub use error::{Diagnostic, ModelError};
pub use parser::default_speed;
pub use units::Quantity;
pub use validate::closest;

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
