//! Tolerances and solver options shared by every method.

/// Absolute tolerance: one value for all components, or one per component.
#[derive(Debug, Clone, PartialEq)]
pub enum Atol {
    Scalar(f64),
    Vector(Vec<f64>),
}

impl Atol {
    /// The absolute tolerance of component `i`.
    #[inline]
    pub fn get(&self, i: usize) -> f64 {
        match self {
            Atol::Scalar(a) => *a,
            Atol::Vector(v) => v[i],
        }
    }
}

/// Options common to all integrators. Method-specific tuning constants live
/// with each method (see `radau`, `bdf`, `dopri`).
///
/// Each step's error estimate is held below `atol_i + rtol |y_i|` per
/// component (a weighted root-mean-square norm). So `atol_i` must sit well
/// below the size of component `i` wherever it matters: with the default
/// 1e-6, a concentration of 1e-5 (Robertson's y2) is controlled only to
/// 10 %, and one of 1e-22 (E5) not at all. The tolerances bound the local
/// error of each step, not the global error at the end, which accumulates
/// and can be amplified by the problem: at rtol 1e-9 Radau5 gives 7.9
/// correct digits on HIRES (`testset`), not 9. Every method refuses
/// `rtol <= 1e-15` ([`crate::ivp::MIN_RTOL`]) and non-positive `atol`.
#[derive(Debug, Clone)]
pub struct Options {
    /// Relative tolerance (scalar; per-component relative tolerances are rarely
    /// useful and the reference codes take a scalar too).
    pub rtol: f64,
    /// Absolute tolerance, scalar or per component.
    pub atol: Atol,
    /// Initial step; `None` picks one automatically (Hairer & Wanner, II.4).
    pub h0: Option<f64>,
    /// Largest step allowed; `None` means the whole span.
    pub h_max: Option<f64>,
    /// Give up after this many steps (accepted plus rejected).
    pub max_steps: usize,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            rtol: 1e-6,
            atol: Atol::Scalar(1e-6),
            h0: None,
            h_max: None,
            max_steps: 100_000,
        }
    }
}

impl Options {
    /// Options with the given scalar tolerances and defaults otherwise.
    pub fn with_tol(rtol: f64, atol: f64) -> Self {
        Options {
            rtol,
            atol: Atol::Scalar(atol),
            ..Default::default()
        }
    }
}
