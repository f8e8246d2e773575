//! Work counters, as RADAU5 and CVODE report them, so runs can be compared.

/// Counters of the work a solve did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps.
    pub accepted_steps: usize,
    /// Rejected steps (error test or Newton failure).
    pub rejected_steps: usize,
    /// Right-hand-side evaluations, including those used for finite-difference Jacobians.
    pub rhs_evals: usize,
    /// Jacobian evaluations (analytic or finite-difference).
    pub jacobian_evals: usize,
    /// LU decompositions (for Radau, one real plus one complex counts as one, as in RADAU5).
    pub lu_decompositions: usize,
    /// Newton iterations, summed over all steps.
    pub newton_iterations: usize,
}

impl Stats {
    /// Accepted plus rejected steps.
    pub fn steps(&self) -> usize {
        self.accepted_steps + self.rejected_steps
    }
}
