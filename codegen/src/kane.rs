//! Kane's method: generalized active forces F_r and generalized inertia forces
//! F_r*, giving the equations F_r + F_r* = 0 in the form
//!
//! ```text
//!     M(q) u' + c(q, u) + g(q) = B tau
//! ```
//!
//! with u = q' (Kane & Levinson, Dynamics: Theory and Applications, 1985, ch. 4-6):
//! - F_r* = -sum_k [ m_k v_r^k . a^k + I_k w_r^k alpha^k ], with the mass-centre
//!   acceleration a^k = sum_s v_s^k u_s' + (velocity-product terms), so
//!   M_rs = sum_k m_k v_r^k . v_s^k + I_k w_r^k w_s^k and
//!   c_r = sum_k m_k v_r^k . (velocity-product part of a^k). In the plane
//!   alpha^k = sum_s w_s^k u_s' exactly (the partial angular velocities of a
//!   revolute chain are constants), so bodies add no velocity-product torque.
//! - F_r = sum_k m_k v_r^k . g_vec + sum_actuators T (w_r^child - w_r^parent) dir,
//!   so g_r = -sum_k m_k v_r^k . g_vec and B holds the actuators' partial
//!   angular velocities.

use model_dsl::{Model, Positive};

use crate::expr::{ExprPool, Id, Sym};
use crate::kinematics::{Kinematics, PVec, lower_expr};

/// Symbolic outputs of one body, for drawing and energy checks.
#[derive(Debug, Clone)]
pub struct BodyOutputs {
    pub com: [Id; 2],
    pub com_velocity: [Id; 2],
    pub angle: Id,
    pub angular_velocity: Id,
}

/// Everything the code generator emits, as expressions in one pool.
#[derive(Debug, Clone)]
pub struct Equations {
    /// Number of generalized coordinates.
    pub n: usize,
    /// M(q), n x n, symmetric (entry (r, s) and (s, r) are the same id).
    pub mass_matrix: Vec<Vec<Id>>,
    /// c(q, u): Coriolis and centripetal terms.
    pub coriolis: Vec<Id>,
    /// g(q): minus the generalized gravity force.
    pub gravity: Vec<Id>,
    /// B, n x n_actuators, constant for net joint torques.
    pub actuator_map: Vec<Vec<f64>>,
    pub total_mass: Id,
    pub com: [Id; 2],
    pub com_velocity: [Id; 2],
    /// d com / d q, 2 x n.
    pub com_jacobian: [Vec<Id>; 2],
    /// The velocity-product part (dJ/dt) u of the mass-centre acceleration.
    pub com_jdot_u: [Id; 2],
    pub points: Vec<[Id; 2]>,
    pub bodies: Vec<BodyOutputs>,
}

/// An error in a model that parsed but cannot be derived (for example an
/// actuator whose generalized force is not constant).
#[derive(Debug, Clone, PartialEq)]
pub struct DeriveError(pub String);

impl std::fmt::Display for DeriveError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for DeriveError {}

/// Generalized inertia forces: the mass matrix M and velocity-product vector c.
#[allow(clippy::needless_range_loop)] // (r, s) index M symmetrically, as the formula reads
pub fn form_frstar(
    pool: &mut ExprPool,
    kin: &mut Kinematics,
    masses: &[Id],
    inertias: &[Id],
) -> (Vec<Vec<Id>>, Vec<Id>) {
    let n = kin.n;
    let zero = pool.zero();
    let mut mass_matrix = vec![vec![zero; n]; n];
    for r in 0..n {
        for s in r..n {
            let mut terms = Vec::new();
            for (k, (&m, &inertia)) in masses.iter().zip(inertias).enumerate() {
                let vr = kin.bodies[k].partial_velocities[r].clone();
                let vs = kin.bodies[k].partial_velocities[s].clone();
                let vv = kin.dot(pool, &vr, &vs);
                terms.push(pool.mul(m, vv));
                let wr = kin.bodies[k].partial_angular_velocities[r];
                let ws = kin.bodies[k].partial_angular_velocities[s];
                terms.push(pool.product(&[inertia, wr, ws]));
            }
            let entry = pool.sum(&terms);
            mass_matrix[r][s] = entry;
            mass_matrix[s][r] = entry;
        }
    }
    let coriolis = (0..n)
        .map(|r| {
            let mut terms = Vec::new();
            for (k, &m) in masses.iter().enumerate() {
                let vr = kin.bodies[k].partial_velocities[r].clone();
                let avp = kin.bodies[k].com_accel_vp.clone();
                let d = kin.dot(pool, &vr, &avp);
                terms.push(pool.mul(m, d));
            }
            pool.sum(&terms)
        })
        .collect();
    (mass_matrix, coriolis)
}

/// Generalized active forces of gravity, as g(q) = -F_r(gravity).
pub fn form_fr_gravity(
    pool: &mut ExprPool,
    kin: &mut Kinematics,
    masses: &[Id],
    gravity: [Id; 2],
) -> Vec<Id> {
    (0..kin.n)
        .map(|r| {
            let mut terms = Vec::new();
            for (k, &m) in masses.iter().enumerate() {
                let vr = kin.bodies[k].partial_velocities[r].clone();
                let d = kin.dot_ground(pool, &vr, gravity);
                terms.push(pool.mul(m, d));
            }
            let fr = pool.sum(&terms);
            pool.neg(fr)
        })
        .collect()
}

/// Generalized active forces of the actuators: column a of B is the torque's
/// rotation sense times (w_r^child - w_r^parent).
pub fn form_fr_actuators(
    pool: &mut ExprPool,
    kin: &Kinematics,
    model: &Model,
) -> Result<Vec<Vec<f64>>, DeriveError> {
    let n = kin.n;
    let mut b = vec![vec![0.0; model.actuators.len()]; n];
    for (a, act) in model.actuators.iter().enumerate() {
        let j = model
            .joints
            .iter()
            .position(|j| j.name == act.joint)
            .ok_or_else(|| DeriveError(format!("actuator {}: unknown joint", act.name)))?;
        let joint = &model.joints[j];
        let parent = model.body_index(&joint.parent);
        // Torque on the child is dir * T about +z; flexion drives q_j positive.
        let dir = match act.positive {
            Positive::Flexion => joint.sign,
            Positive::Extension => -joint.sign,
        };
        for (r, row) in b.iter_mut().enumerate() {
            let wc = kin.bodies[j].partial_angular_velocities[r];
            let rel = match parent {
                Some(p) => pool.sub(wc, kin.bodies[p].partial_angular_velocities[r]),
                None => wc,
            };
            let value = pool.as_const(rel).ok_or_else(|| {
                DeriveError(format!(
                    "actuator {}: its generalized force on q{} is not constant",
                    act.name,
                    r + 1
                ))
            })?;
            row[a] = dir * value;
        }
    }
    Ok(b)
}

/// Derives all outputs of a validated model.
pub fn derive(pool: &mut ExprPool, model: &Model) -> Result<Equations, DeriveError> {
    let mut kin = Kinematics::new(pool, model);
    let n = kin.n;
    let masses: Vec<Id> = model
        .bodies
        .iter()
        .map(|b| lower_expr(pool, model, &b.mass))
        .collect();
    let inertias: Vec<Id> = model
        .bodies
        .iter()
        .map(|b| lower_expr(pool, model, &b.inertia))
        .collect();
    let gravity = [
        lower_expr(pool, model, &model.gravity[0]),
        lower_expr(pool, model, &model.gravity[1]),
    ];

    let (mass_matrix, coriolis) = form_frstar(pool, &mut kin, &masses, &inertias);
    let gravity_forces = form_fr_gravity(pool, &mut kin, &masses, gravity);
    let actuator_map = form_fr_actuators(pool, &kin, model)?;

    // Whole-body mass centre: sum m_k p_k / m_total, and likewise its rates.
    let total_mass = pool.sum(&masses);
    let inv_total = pool.pow(total_mass, -1);
    let weighted = |pool: &mut ExprPool, f: &dyn Fn(usize) -> PVec| {
        let mut acc = PVec::zero();
        for (k, &m) in masses.iter().enumerate() {
            let w = pool.mul(m, inv_total);
            let term = f(k).scale(pool, w);
            acc = acc.add(pool, &term);
        }
        acc
    };
    let com_p = weighted(pool, &|k| kin.bodies[k].com.clone());
    let com_v = weighted(pool, &|k| kin.bodies[k].com_velocity.clone());
    let com_a = weighted(pool, &|k| kin.bodies[k].com_accel_vp.clone());
    let com = kin.components(pool, &com_p);
    let com_velocity = kin.components(pool, &com_v);
    let com_jdot_u = kin.components(pool, &com_a);
    let mut jx = Vec::with_capacity(n);
    let mut jy = Vec::with_capacity(n);
    for r in 0..n {
        let col = weighted(pool, &|k| kin.bodies[k].partial_velocities[r].clone());
        let [x, y] = kin.components(pool, &col);
        jx.push(x);
        jy.push(y);
    }

    let mut points = Vec::with_capacity(model.points.len());
    for p in &model.points {
        let loc = [
            lower_expr(pool, model, &p.location[0]),
            lower_expr(pool, model, &p.location[1]),
        ];
        // A ground point's coordinates are already ground-frame components.
        points.push(match model.body_index(&p.body) {
            Some(b) => {
                let pos = kin.point_position(pool, b, loc);
                kin.components(pool, &pos)
            }
            None => loc,
        });
    }

    let mut bodies = Vec::with_capacity(model.bodies.len());
    for k in 0..model.bodies.len() {
        let com = kin.bodies[k].com.clone();
        let vel = kin.bodies[k].com_velocity.clone();
        bodies.push(BodyOutputs {
            com: kin.components(pool, &com),
            com_velocity: kin.components(pool, &vel),
            angle: kin.bodies[k].angle,
            angular_velocity: kin.bodies[k].angular_velocity,
        });
    }

    // Sanity: the derivation must not leave generalized speeds in M or g.
    debug_assert!(
        mass_matrix
            .iter()
            .flatten()
            .all(|&e| !depends_on_u(pool, e, n))
    );

    Ok(Equations {
        n,
        mass_matrix,
        coriolis,
        gravity: gravity_forces,
        actuator_map,
        total_mass,
        com,
        com_velocity,
        com_jacobian: [jx, jy],
        com_jdot_u,
        points,
        bodies,
    })
}

fn depends_on_u(pool: &ExprPool, e: Id, n: usize) -> bool {
    (0..n).any(|i| {
        let v0 = pool.eval(e, &|s| leaf_value(s, i, 0.0));
        let v1 = pool.eval(e, &|s| leaf_value(s, i, 1.0));
        (v0 - v1).abs() > 1e-12 * (1.0 + v0.abs())
    })
}

fn leaf_value(s: Sym, i: usize, ui: f64) -> f64 {
    match s {
        Sym::Param(j) => 1.0 + 0.1 * j as f64,
        Sym::Q(j) => 0.2 * j as f64,
        Sym::U(j) if j == i => ui,
        Sym::U(_) => 0.5,
        _ => 0.0,
    }
}
