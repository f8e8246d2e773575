//! The registry peers, each driven through its own API on the same [`Model`]
//! (same right-hand side, same analytic Jacobian), from problem definition to
//! the end state, as a user's call would cost.

use crate::bench::{Case, Counts, RunOut};
use crate::models::Model;

/// Steps allowed to every peer (their defaults, 5000 to 100000, are too few for
/// long spans at tight tolerances).
const MAX_STEPS: usize = 1_000_000;

/// diffsol 0.19 BDF (variable order, scipy/CVODE-like) on nalgebra dense
/// matrices with its nalgebra LU. The analytic Jacobian is given as the
/// Jacobian-vector product diffsol's closure API takes; diffsol assembles the
/// dense Jacobian from n of them.
pub fn diffsol_bdf<const N: usize, M: Model<N>>(case: &Case<N, M>) -> Result<RunOut, String> {
    use diffsol::{NalgebraLU, NalgebraMat, OdeBuilder, OdeEquations, OdeSolverMethod};
    use diffsol::{OdeSolverStopReason, Op, Vector};

    let m = case.model;
    let y0 = case.y0;
    let mut problem = OdeBuilder::<NalgebraMat<f64>>::new()
        .t0(case.t0)
        .rtol(case.rtol)
        .atol(vec![case.atol; N])
        .rhs_implicit(
            move |x: &[f64], _p: &[f64], t: f64, y: &mut [f64]| m.rhs(t, x, y),
            move |x: &[f64], _p: &[f64], t: f64, v: &[f64], y: &mut [f64]| {
                y.fill(0.0);
                m.jac(t, x, &mut |i, j, a| y[i] += a * v[j]);
            },
        )
        .init(
            move |_p: &[f64], _t: f64, y: &mut [f64]| y.copy_from_slice(&y0),
            N,
        )
        .build()
        .map_err(|e| format!("diffsol build: {e}"))?;
    problem.ode_options.max_number_timesteps = MAX_STEPS;

    let (y, stats) = {
        let mut solver = problem
            .bdf::<NalgebraLU<f64>>()
            .map_err(|e| format!("diffsol bdf: {e}"))?;
        solver
            .set_stop_time(case.t_end)
            .map_err(|e| format!("diffsol set_stop_time: {e}"))?;
        loop {
            match solver.step() {
                Ok(OdeSolverStopReason::TstopReached) => break,
                Ok(_) => {}
                Err(e) => return Err(format!("diffsol: {e}")),
            }
        }
        (
            solver.state().y.clone_as_vec(),
            solver.get_statistics().clone(),
        )
    };
    let ops = problem.eqn.rhs().statistics();
    Ok(RunOut {
        y,
        counts: Counts {
            accepted: stats.number_of_steps,
            rejected: stats.number_of_error_test_failures + stats.number_of_nonlinear_solver_fails,
            f: ops.number_of_calls,
            jac: ops.number_of_matrix_evals,
            lu: stats.number_of_linear_solver_setups,
        },
    })
}

/// russell_ode 5 Radau5 (a line-by-line port of Hairer's RADAU5), serial
/// (`concurrent = false`), with the Jacobian's true sparsity pattern, russell's
/// default pure-Rust linear algebra and sparse solver. Initial step 1e-6, which
/// is what RADAU5 takes when given none.
pub fn russell_radau5<const N: usize, M: Model<N>>(case: &Case<N, M>) -> Result<RunOut, String> {
    use russell_lab::Vector;
    use russell_ode::{Method, NoArgs, OdeSolver, Params, System};
    use russell_sparse::{CooMatrix, Sym};

    let m = case.model;
    let mut system = System::new(
        N,
        move |f: &mut Vector, x: f64, y: &Vector, _: &mut NoArgs| {
            m.rhs(x, y.as_data(), f.as_mut_data());
            Ok(())
        },
    );
    system
        .set_jacobian(
            Some(m.nnz()),
            Sym::No,
            move |jj: &mut CooMatrix, alpha: f64, x: f64, y: &Vector, _: &mut NoArgs| {
                jj.reset();
                let mut res = Ok(());
                m.jac(x, y.as_data(), &mut |i, j, v| {
                    if res.is_ok() {
                        res = jj.put(i, j, alpha * v);
                    }
                });
                res
            },
        )
        .map_err(|e| format!("russell set_jacobian: {e}"))?;
    let mut params = Params::new(Method::Radau5);
    params.radau5.concurrent = false;
    params.step.h_ini = 1e-6;
    params.step.n_step_max = MAX_STEPS;
    params
        .set_tolerances(case.atol, case.rtol, None)
        .map_err(|e| format!("russell tolerances: {e}"))?;
    let mut solver = OdeSolver::new(params, system).map_err(|e| format!("russell: {e}"))?;
    let mut y = Vector::from(&case.y0);
    let mut args: NoArgs = 0;
    solver
        .solve(&mut y, case.t0, case.t_end, None, &mut args, None)
        .map_err(|e| format!("russell: {e}"))?;
    let s = solver.stats();
    Ok(RunOut {
        y: y.as_data().clone(),
        counts: Counts {
            accepted: s.n_accepted,
            rejected: s.n_rejected,
            f: s.n_function,
            jac: s.n_jacobian,
            lu: s.n_factor,
        },
    })
}

/// A [`Model`] as a differential-equations `ODE` on `[f64; N]` states.
struct DeOde<M, const N: usize>(M);

impl<const N: usize, M: Model<N>> differential_equations::prelude::ODE<f64, [f64; N]>
    for DeOde<M, N>
{
    #[inline]
    fn diff(&self, t: f64, y: &[f64; N], dydt: &mut [f64; N]) {
        self.0.rhs(t, y, dydt);
    }
    #[inline]
    fn jacobian(&self, t: f64, y: &[f64; N], j: &mut differential_equations::prelude::Matrix<f64>) {
        j.fill(0.0);
        self.0.jac(t, y, &mut |r, c, v| j[(r, c)] = v);
    }
}

fn de_result<const N: usize>(
    sol: Result<
        differential_equations::prelude::Solution<f64, [f64; N]>,
        differential_equations::prelude::Error<f64, [f64; N]>,
    >,
) -> Result<RunOut, String> {
    let sol = sol.map_err(|e| format!("{e:?}"))?;
    let y = sol
        .y
        .last()
        .ok_or_else(|| "no output".to_string())?
        .to_vec();
    Ok(RunOut {
        y,
        counts: Counts {
            accepted: sol.steps.accepted,
            rejected: sol.steps.rejected,
            f: sol.evals.function,
            jac: sol.evals.jacobian,
            lu: sol.evals.decompositions,
        },
    })
}

/// differential-equations 0.7 Radau5, default settings (automatic h0).
///
/// The tolerances are passed as per-component arrays: its `initialize` applies
/// RADAU5's transformation rtol' = 0.1 rtol^(2/3) once per component, and a
/// scalar tolerance indexes to the same value, so a scalar rtol would be
/// transformed n times (towards 1e-3 whatever was asked: on HIRES, n = 8, the
/// digits stay at ~4.3 from rtol = 1e-3 to 1e-10). `DE_SCALAR_TOL=1` in the
/// environment passes scalars instead, to show that.
pub fn de_radau5<const N: usize, M: Model<N>>(case: &Case<N, M>) -> Result<RunOut, String> {
    use differential_equations::prelude::{IVP, ImplicitRungeKutta};
    let ode = DeOde::<M, N>(case.model);
    let scalar = std::env::var_os("DE_SCALAR_TOL").is_some();
    let method = ImplicitRungeKutta::radau5();
    let method = if scalar {
        method.rtol(case.rtol).atol(case.atol)
    } else {
        method.rtol([case.rtol; N]).atol([case.atol; N])
    };
    let method = method.max_steps(MAX_STEPS);
    de_result(
        IVP::ode(&ode, case.t0, case.t_end, case.y0)
            .method(method)
            .solve(),
    )
}

/// differential-equations 0.7 BDF (orders 1-5). Its automatic initial step
/// fails at t0 ("step size became too small") on Van der Pol eps = 1e-6 and E5
/// at every tolerance, and on the other problems at rtol <= 1e-8 or 1e-9, so it
/// is given h0 = 1e-6 on every problem (the value RADAU5 takes by default).
/// Its counters report no LU decompositions and no rejected steps.
pub fn de_bdf<const N: usize, M: Model<N>>(case: &Case<N, M>) -> Result<RunOut, String> {
    use differential_equations::prelude::{BackwardDifferentiationFormula, IVP};
    let ode = DeOde::<M, N>(case.model);
    let method = BackwardDifferentiationFormula::adaptive()
        .rtol(case.rtol)
        .atol(case.atol)
        .h0(1e-6)
        .max_steps(MAX_STEPS);
    de_result(
        IVP::ode(&ode, case.t0, case.t_end, case.y0)
            .method(method)
            .solve(),
    )
}
