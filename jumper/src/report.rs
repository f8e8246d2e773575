//! Printable reports of the model's terms (the `jumper eom` command).

use nalgebra::SVector;
use serde::Serialize;

use crate::eom::{self, NQ};

/// The equations of motion at one state, in SI units and radians:
/// M(q) q'' + c(q, q') + g(q) = -T.
#[derive(Debug, Clone, Serialize)]
pub struct EomReport {
    pub q: Vec<f64>,
    pub u: Vec<f64>,
    pub mass_matrix: Vec<Vec<f64>>,
    pub coriolis: Vec<f64>,
    pub gravity: Vec<f64>,
    pub com: [f64; 2],
    pub com_jacobian: Vec<Vec<f64>>,
}

impl EomReport {
    /// Which computed terms hold a non-finite number (speeds near f64's
    /// limit overflow the velocity-squared terms): `["coriolis"]`.
    pub fn non_finite_terms(&self) -> Vec<&'static str> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        [
            ("mass_matrix", self.mass_matrix.iter().all(|r| finite(r))),
            ("coriolis", finite(&self.coriolis)),
            ("gravity", finite(&self.gravity)),
            ("com", finite(&self.com)),
            ("com_jacobian", self.com_jacobian.iter().all(|r| finite(r))),
        ]
        .into_iter()
        .filter(|(_, ok)| !ok)
        .map(|(name, _)| name)
        .collect()
    }

    pub fn at(model: &eom::Model, q: &SVector<f64, NQ>, u: &SVector<f64, NQ>) -> Self {
        let e = model.eom(q, u);
        let com = model.com(q);
        let j = model.com_jacobian(q);
        EomReport {
            q: q.iter().copied().collect(),
            u: u.iter().copied().collect(),
            mass_matrix: (0..NQ)
                .map(|r| (0..NQ).map(|c| e.mass_matrix[(r, c)]).collect())
                .collect(),
            coriolis: e.coriolis.iter().copied().collect(),
            gravity: e.gravity.iter().copied().collect(),
            com: [com.x, com.y],
            com_jacobian: (0..2)
                .map(|r| (0..NQ).map(|c| j[(r, c)]).collect())
                .collect(),
        }
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("plain numbers serialize")
    }

    pub fn to_text(&self) -> String {
        use std::fmt::Write;
        let row = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x:>14.8}"))
                .collect::<Vec<_>>()
                .join(" ")
        };
        let mut s = String::new();
        let _ = writeln!(
            s,
            "M(q) q'' + c(q, q') + g(q) = -T   (T: the net joint torques, passive ones included; SI units, radians)"
        );
        let _ = writeln!(s, "q = {:?}", self.q);
        let _ = writeln!(s, "u = {:?}", self.u);
        let _ = writeln!(s, "mass matrix M (kg m^2):");
        for r in &self.mass_matrix {
            let _ = writeln!(s, "  {}", row(r));
        }
        let _ = writeln!(
            s,
            "Coriolis/centripetal c (N m):\n  {}",
            row(&self.coriolis)
        );
        let _ = writeln!(s, "gravity g (N m):\n  {}", row(&self.gravity));
        let _ = writeln!(s, "mass centre (m):\n  {}", row(&self.com));
        let _ = writeln!(s, "mass-centre Jacobian (m/rad):");
        for r in &self.com_jacobian {
            let _ = writeln!(s, "  {}", row(r));
        }
        s
    }
}
