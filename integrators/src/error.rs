//! Failures are values: each says what went wrong and when.

use std::fmt;

/// Why a solve stopped before the end of the span.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FailureKind {
    /// The step size fell below what floating point can resolve at `t`.
    StepSizeTooSmall { h: f64 },
    /// The Newton iteration failed to converge repeatedly, even with a fresh Jacobian.
    NewtonFailure,
    /// The state or its derivative became NaN or infinite.
    NonFinite,
    /// More steps than `Options::max_steps`.
    TooManySteps { max_steps: usize },
    /// The Newton matrix was singular and could not be factorized.
    SingularMatrix,
    /// The inputs were invalid (negative tolerance, empty span, non-finite y0).
    InvalidInput(&'static str),
}

impl fmt::Display for FailureKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FailureKind::StepSizeTooSmall { h } => write!(f, "step size {h:e} too small"),
            FailureKind::NewtonFailure => write!(f, "repeated Newton iteration failure"),
            FailureKind::NonFinite => write!(f, "the state became non-finite (NaN or infinity)"),
            FailureKind::TooManySteps { max_steps } => {
                write!(f, "more than {max_steps} steps")
            }
            FailureKind::SingularMatrix => write!(f, "singular Newton matrix"),
            FailureKind::InvalidInput(what) => write!(f, "invalid input: {what}"),
        }
    }
}

/// So that `Radau5::new(...)?` works in a function returning
/// `Box<dyn Error>`.
impl std::error::Error for FailureKind {}

/// A failed solve: what went wrong, at what time, and everything computed up to then.
#[derive(Debug, Clone)]
pub struct SolveError<S> {
    pub kind: FailureKind,
    /// The time the integration reached (the last accepted step).
    pub t: f64,
    /// The solution up to `t`.
    pub partial: S,
}

impl<S> fmt::Display for SolveError<S> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "integration failed at t = {}: {}", self.t, self.kind)
    }
}

impl<S: fmt::Debug> std::error::Error for SolveError<S> {}
