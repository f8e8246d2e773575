//! model-dsl
