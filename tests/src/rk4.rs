//! A plain fixed-step classical Runge-Kutta method (RK4) for y' = f(t, y)
//! over fixed-size nalgebra vectors: the test-side integrator for the
//! energy-conservation properties (independent of the `integrators` crate).

use nalgebra::SVector;

/// One classical RK4 step of size h from (t, y).
pub fn rk4_step<const D: usize, F>(
    f: &mut F,
    t: f64,
    y: &SVector<f64, D>,
    h: f64,
) -> SVector<f64, D>
where
    F: FnMut(f64, &SVector<f64, D>) -> SVector<f64, D>,
{
    let k1 = f(t, y);
    let k2 = f(t + 0.5 * h, &(y + 0.5 * h * k1));
    let k3 = f(t + 0.5 * h, &(y + 0.5 * h * k2));
    let k4 = f(t + h, &(y + h * k3));
    y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
}

/// Integrates from (t0, y0) with `steps` equal steps of size h, calling
/// `observe(t, y)` at the start and after every step; returns the final state.
pub fn rk4_integrate<const D: usize, F, O>(
    mut f: F,
    t0: f64,
    y0: SVector<f64, D>,
    h: f64,
    steps: usize,
    mut observe: O,
) -> SVector<f64, D>
where
    F: FnMut(f64, &SVector<f64, D>) -> SVector<f64, D>,
    O: FnMut(f64, &SVector<f64, D>),
{
    let mut y = y0;
    observe(t0, &y);
    for k in 0..steps {
        let t = t0 + k as f64 * h;
        y = rk4_step(&mut f, t, &y, h);
        observe(t + h, &y);
    }
    y
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    /// Exponential decay y' = -y: RK4's one-step factor is the degree-4 Taylor
    /// polynomial of exp(-h).
    #[test]
    fn one_step_matches_the_taylor_polynomial() {
        let h = 0.1;
        let y = rk4_step(
            &mut |_, y: &SVector<f64, 1>| -y,
            0.0,
            &SVector::from([1.0]),
            h,
        );
        let taylor = 1.0 - h + h * h / 2.0 - h.powi(3) / 6.0 + h.powi(4) / 24.0;
        assert!((y[0] - taylor).abs() < 1e-15, "{} vs {taylor}", y[0]);
    }

    /// Harmonic oscillator over one period: global error shrinks by 2^4 when
    /// the step is halved (fourth order).
    #[test]
    fn fourth_order_convergence_on_the_harmonic_oscillator() {
        let f = |_t: f64, y: &Vector2<f64>| Vector2::new(y[1], -y[0]);
        let err = |n: usize| {
            let h = std::f64::consts::TAU / n as f64;
            let y = rk4_integrate(f, 0.0, Vector2::new(1.0, 0.0), h, n, |_, _| {});
            (y - Vector2::new(1.0, 0.0)).norm()
        };
        let ratio = err(50) / err(100);
        assert!((ratio - 16.0).abs() < 0.5, "ratio {ratio}");
    }

    /// Time-dependent right-hand side: y' = 3 t^2 is integrated exactly (RK4
    /// is exact for cubics in t), and the observer sees every step.
    #[test]
    fn exact_for_a_cubic_and_observes_every_step() {
        let mut seen = 0;
        let y = rk4_integrate(
            |t, _y: &SVector<f64, 1>| SVector::from([3.0 * t * t]),
            1.0,
            SVector::from([0.0]),
            0.25,
            8,
            |_, _| seen += 1,
        );
        assert!((y[0] - (27.0 - 1.0)).abs() < 1e-13, "{}", y[0]);
        assert_eq!(seen, 9);
    }
}
