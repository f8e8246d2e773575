//! Spans, initial values, suggested tolerances, reference end values and the
//! accuracy scores, read from the vendored `ivp-test-set.json`.

use serde_json::Value;

/// The test set's reference file, vendored in the integrators crate.
const TEST_SET: &str = include_str!("../../tests/data/ivp-test-set.json");

/// How a problem's end point is scored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Metric {
    /// scd = -log10(max_i |y_i - ref_i| / |ref_i|), components with ref_i = 0 skipped.
    Scd,
    /// mescd = -log10(max_i |y_i - ref_i| / (atol/rtol + |ref_i|)).
    Mescd,
}

/// One ODE problem of the test set.
#[derive(Debug, Clone, PartialEq)]
pub struct Spec {
    pub id: String,
    pub t0: f64,
    pub t_end: f64,
    pub y0: Vec<f64>,
    /// Suggested tolerances (the benchmark's atol at rtol = 1e-6).
    pub rtol: f64,
    pub atol: f64,
    pub reference: Vec<f64>,
    pub metric: Metric,
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .map(|a| a.iter().filter_map(Value::as_f64).collect())
        .unwrap_or_default()
}

impl Spec {
    /// The problem `id` of the test-set file. Robertson (both spans) and E5 are
    /// scored with mescd (components far below atol), the others with scd.
    pub fn load(id: &str) -> Spec {
        let root: Value = serde_json::from_str(TEST_SET).expect("ivp-test-set.json parses");
        let p = root["problems"]
            .as_array()
            .and_then(|a| a.iter().find(|p| p["id"] == id))
            .unwrap_or_else(|| panic!("problem {id} not in ivp-test-set.json"));
        let metric = match id {
            "rober" | "rober1e5" | "e5" => Metric::Mescd,
            _ => Metric::Scd,
        };
        Spec {
            id: id.to_string(),
            t0: p["t0"].as_f64().expect("t0"),
            t_end: p["t_end"].as_f64().expect("t_end"),
            y0: floats(&p["y0"]),
            rtol: p["suggested_tolerances"]["rtol"].as_f64().expect("rtol"),
            atol: p["suggested_tolerances"]["atol"].as_f64().expect("atol"),
            reference: floats(&p["reference"]["y"]),
            metric,
        }
    }

    /// The score of an end value `y` run at tolerances `rtol`, `atol`.
    pub fn digits(&self, y: &[f64], rtol: f64, atol: f64) -> f64 {
        match self.metric {
            Metric::Scd => scd(y, &self.reference),
            Metric::Mescd => mescd(y, &self.reference, atol, rtol),
        }
    }
}

/// Significant correct digits.
pub fn scd(y: &[f64], reference: &[f64]) -> f64 {
    let mut worst: f64 = 0.0;
    for (yi, ri) in y.iter().zip(reference) {
        if *ri != 0.0 {
            worst = worst.max(((yi - ri) / ri).abs());
        }
    }
    if worst.is_nan() {
        return f64::NEG_INFINITY;
    }
    -worst.log10()
}

/// Mixed significant correct digits, with atol / rtol as the mixing scale.
pub fn mescd(y: &[f64], reference: &[f64], atol: f64, rtol: f64) -> f64 {
    let mix = atol / rtol;
    let mut worst: f64 = 0.0;
    for (yi, ri) in y.iter().zip(reference) {
        worst = worst.max((yi - ri).abs() / (mix + ri.abs()));
    }
    if worst.is_nan() {
        return f64::NEG_INFINITY;
    }
    -worst.log10()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loads_every_benchmarked_problem() {
        for id in [
            "rober", "rober1e5", "vdpolm", "vdpol", "hires", "orego", "e5",
        ] {
            let s = Spec::load(id);
            assert_eq!(s.y0.len(), s.reference.len(), "{id}");
            assert!(s.t_end > s.t0);
        }
        let r = Spec::load("rober");
        assert_eq!((r.t_end, r.atol, r.metric), (1e11, 1e-10, Metric::Mescd));
        assert_eq!(Spec::load("hires").atol, 1e-10);
        assert_eq!(Spec::load("e5").atol, 1.7e-24);
    }

    #[test]
    fn scores() {
        let s = Spec::load("vdpol");
        let mut y = s.reference.clone();
        y[0] *= 1.0 + 1e-6;
        assert!((s.digits(&y, 1e-6, 1e-6) - 6.0).abs() < 1e-6);
        assert!((mescd(&[1e-4 + 1e-9], &[1e-4], 1e-10, 1e-6) - 5.30).abs() < 0.01);
    }
}
