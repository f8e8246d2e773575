//! Hand-written ODE integrators for stiff and non-stiff problems.
//!
//! * [`radau`]: Radau IIA of order 5 on the design of Hairer's RADAU5.
//! * [`bdf`]: variable-order, variable-step BDF (orders 1-5).
//! * [`dopri`]: explicit Dormand-Prince 5(4) with dense output.
//!
//! All share one vocabulary: an [`OdeProblem`], [`Options`], a [`Solution`]
//! with dense output and [`Stats`], [`Event`]s located on the dense output,
//! and failures as values ([`SolveError`]). The driver [`ivp::solve`] runs any
//! [`Stepper`]; sizes are nalgebra dimensions, `Const<N>` for the allocation-free
//! fixed-size path and `Dyn` for run-time sizes.

pub mod bdf;
pub mod common;
pub mod dopri;
pub mod error;
pub mod ivp;
pub mod options;
pub mod problem;
pub mod radau;
pub mod solution;
pub mod stats;
pub mod stepper;
pub mod testset;

pub use bdf::{Bdf, BdfConfig};
pub use dopri::{DoPri5, DoPriConfig};
pub use error::{FailureKind, SolveError};
pub use ivp::{Method, solve, solve_ivp};
pub use options::{Atol, Options};
pub use problem::OdeProblem;
pub use radau::{Radau5, RadauConfig, RecordedStep};
pub use solution::{DenseSegment, Direction, Event, EventHit, Output, Solution, Status};
pub use stats::Stats;
pub use stepper::Stepper;
