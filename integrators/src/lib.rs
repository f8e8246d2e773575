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
//!
//! Which method: [`Method::Radau5`] for stiff problems at tight tolerances
//! (the jumper's default; order 5, L-stable), [`Method::Bdf`] for stiff
//! problems at moderate tolerances or large systems (cheaper steps, more of
//! them), [`Method::DoPri5`] for non-stiff ones. A problem is stiff when
//! its fastest decaying modes are far faster than the solution changes (a
//! stiff spring, chemical kinetics): DoPri5 then takes steps limited by
//! stability, not accuracy, and its step count grows with the stiffness
//! (Oregonator: 100000 steps before t = 29 of 360), while the implicit
//! methods take a few hundred. [`Stats`] counts the work: steps accepted
//! and rejected, right-hand sides, Jacobians, LU decompositions and Newton
//! iterations.
//!
//! ```
//! use integrators::{Method, OdeProblem, Options, Output, solve_ivp};
//! use nalgebra::{Const, Matrix2, Vector2};
//!
//! /// y1' = -1000 (y1 - cos t), y2' = y1: stiff, y1 follows cos t.
//! struct Follow;
//! impl OdeProblem<Const<2>> for Follow {
//!     fn dim(&self) -> Const<2> {
//!         Const
//!     }
//!     fn rhs(&mut self, t: f64, y: &Vector2<f64>, dy: &mut Vector2<f64>) {
//!         dy[0] = -1000.0 * (y[0] - t.cos());
//!         dy[1] = y[0];
//!     }
//!     fn jacobian(&mut self, _t: f64, _y: &Vector2<f64>, jac: &mut Matrix2<f64>) -> bool {
//!         *jac = Matrix2::new(-1000.0, 0.0, 1.0, 0.0);
//!         true
//!     }
//! }
//!
//! let options = Options::with_tol(1e-8, 1e-10);
//! let y0 = Vector2::new(1.0, 0.0);
//! let sol = solve_ivp(Method::Radau5, &mut Follow, 0.0, y0, 2.0, &options, Output::Dense, &mut [])
//!     .map_err(|e| format!("stopped at t = {}: {}", e.t, e.kind))?;
//! // y2 = integral of y1, close to sin t once the fast mode has died out.
//! let y2 = sol.sample(1.5).ok_or("outside the span")?[1];
//! assert!((y2 - 1.5f64.sin()).abs() < 2e-3);
//! assert!(sol.stats.accepted_steps < 200, "{:?}", sol.stats);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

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
