//! A small CMA-ES (Hansen 2016, "The CMA Evolution Strategy: A Tutorial",
//! arXiv:1604.00772, the default parameters of its Table 1) with a seeded
//! generator, so that a run with an evaluation budget is reproducible.

use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// xoshiro256** seeded by SplitMix64 (Blackman & Vigna), with Box-Muller
/// normal deviates: enough for sampling, no dependency.
#[derive(Debug, Clone)]
pub struct Rng {
    s: [u64; 4],
    spare: Option<f64>,
}

impl Rng {
    pub fn new(seed: u64) -> Self {
        let mut x = seed;
        let mut next = || {
            x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = x;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        };
        Rng {
            s: [next(), next(), next(), next()],
            spare: None,
        }
    }

    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// Uniform in (0, 1).
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// Standard normal.
    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let r = (-2.0 * self.uniform().ln()).sqrt();
        let a = std::f64::consts::TAU * self.uniform();
        self.spare = Some(r * a.sin());
        r * a.cos()
    }
}

/// The state of one CMA-ES run (minimization; the caller ranks).
#[derive(Debug, Clone)]
pub struct Cmaes {
    n: usize,
    pub lambda: usize,
    mu: usize,
    weights: Vec<f64>,
    mueff: f64,
    cc: f64,
    cs: f64,
    c1: f64,
    cmu: f64,
    damps: f64,
    chi_n: f64,
    pub mean: DVector<f64>,
    pub sigma: f64,
    pc: DVector<f64>,
    ps: DVector<f64>,
    c: DMatrix<f64>,
    b: DMatrix<f64>,
    d: DVector<f64>,
    pub generation: usize,
    rng: Rng,
}

impl Cmaes {
    /// A run from `mean` with step size `sigma`; `lambda = 0` picks the
    /// default population `4 + floor(3 ln n)`.
    pub fn new(mean: DVector<f64>, sigma: f64, lambda: usize, seed: u64) -> Self {
        let n = mean.len().max(1);
        let nf = n as f64;
        let lambda = if lambda >= 2 {
            lambda
        } else {
            4 + (3.0 * nf.ln()).floor() as usize
        };
        let mu = lambda / 2;
        let raw: Vec<f64> = (0..mu)
            .map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - ((i + 1) as f64).ln())
            .collect();
        let sum: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / sum).collect();
        let mueff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let cc = (4.0 + mueff / nf) / (nf + 4.0 + 2.0 * mueff / nf);
        let cs = (mueff + 2.0) / (nf + mueff + 5.0);
        let c1 = 2.0 / ((nf + 1.3).powi(2) + mueff);
        let cmu = (1.0 - c1).min(2.0 * (mueff - 2.0 + 1.0 / mueff) / ((nf + 2.0).powi(2) + mueff));
        let damps = 1.0 + 2.0 * (((mueff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + cs;
        let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
        let dim = mean.len();
        Cmaes {
            n: dim,
            lambda,
            mu,
            weights,
            mueff,
            cc,
            cs,
            c1,
            cmu,
            damps,
            chi_n,
            mean,
            sigma,
            pc: DVector::zeros(dim),
            ps: DVector::zeros(dim),
            c: DMatrix::identity(dim, dim),
            b: DMatrix::identity(dim, dim),
            d: DVector::from_element(dim, 1.0),
            generation: 0,
            rng: Rng::new(seed),
        }
    }

    /// A new population of `lambda` candidates.
    pub fn ask(&mut self) -> Vec<DVector<f64>> {
        (0..self.lambda)
            .map(|_| {
                let z = DVector::from_fn(self.n, |_, _| self.rng.normal());
                let y = &self.b * z.component_mul(&self.d);
                &self.mean + self.sigma * y
            })
            .collect()
    }

    /// Updates the distribution from the population `xs` (as asked) and
    /// `order`, the indices of `xs` from best to worst.
    pub fn tell(&mut self, xs: &[DVector<f64>], order: &[usize]) {
        let n = self.n;
        if n == 0 || order.len() < self.mu {
            return;
        }
        let old = self.mean.clone();
        let mut mean = DVector::zeros(n);
        for (w, &i) in self.weights.iter().zip(order) {
            mean += *w * &xs[i];
        }
        self.mean = mean;
        let yw = (&self.mean - &old) / self.sigma;
        // C^-1/2 y_w = B D^-1 B^T y_w
        let inv_sqrt = &self.b * (self.b.transpose() * &yw).component_div(&self.d);
        self.ps =
            (1.0 - self.cs) * &self.ps + (self.cs * (2.0 - self.cs) * self.mueff).sqrt() * inv_sqrt;
        let g = (self.generation + 1) as f64;
        let ps_norm = self.ps.norm();
        let hsig = ps_norm / (1.0 - (1.0 - self.cs).powf(2.0 * g)).sqrt() / self.chi_n
            < 1.4 + 2.0 / (n as f64 + 1.0);
        let h = if hsig { 1.0 } else { 0.0 };
        self.pc =
            (1.0 - self.cc) * &self.pc + h * (self.cc * (2.0 - self.cc) * self.mueff).sqrt() * &yw;
        let mut rank_mu = DMatrix::zeros(n, n);
        for (w, &i) in self.weights.iter().zip(order) {
            let y = (&xs[i] - &old) / self.sigma;
            rank_mu += *w * &y * y.transpose();
        }
        let delta = (1.0 - h) * self.cc * (2.0 - self.cc);
        self.c = (1.0 - self.c1 - self.cmu) * &self.c
            + self.c1 * (&self.pc * self.pc.transpose() + delta * &self.c)
            + self.cmu * rank_mu;
        self.sigma *= ((self.cs / self.damps) * (ps_norm / self.chi_n - 1.0))
            .min(1.0)
            .exp();
        self.generation += 1;
        self.decompose();
    }

    fn decompose(&mut self) {
        // Symmetrize against round-off, then B D^2 B^T = C.
        let c = (&self.c + self.c.transpose()) * 0.5;
        if !c.iter().all(|x| x.is_finite()) {
            return;
        }
        let eig = SymmetricEigen::new(c.clone());
        self.c = c;
        let floor = 1e-300;
        self.d = eig.eigenvalues.map(|l| l.max(floor).sqrt());
        self.b = eig.eigenvectors;
    }

    /// The largest standard deviation of the sampling distribution along a
    /// coordinate, `sigma max_i sqrt(C_ii)`.
    pub fn max_std(&self) -> f64 {
        let m = (0..self.n).map(|i| self.c[(i, i)]).fold(0.0_f64, f64::max);
        self.sigma * m.sqrt()
    }

    /// The condition number of C (ratio of its extreme eigenvalues).
    pub fn condition(&self) -> f64 {
        let max = self.d.max();
        let min = self.d.min();
        if min > 0.0 {
            (max / min).powi(2)
        } else {
            f64::INFINITY
        }
    }
}
