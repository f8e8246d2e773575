//! model-dsl: a declarative text description of rigid multibody models.
pub mod ast;
pub use ast::*;
