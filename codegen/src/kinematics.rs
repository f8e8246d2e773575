//! Planar kinematics: frames, points, velocities and partial velocities.
//!
//! A planar vector is kept as a sum of terms `c * e(a)`, where e(a) = (cos a, sin a)
//! and each angle `a` is a quarter-turn multiple plus an integer combination of
//! the bodies' absolute angles theta_k. This is the planar simplification:
//! the dot product of two unit vectors is cos of their angle difference,
//! e(a) . e(b) = cos(a - b), and the difference of two body angles is again such
//! a combination, so no rotation matrices are ever multiplied out and no
//! trigonometric simplification is needed afterwards. Trig values of a
//! combination are products of the bodies' cos/sin leaves (see [`Kinematics::trig`]).

use std::collections::HashMap;

use model_dsl::{Expr as AstExpr, Func, GROUND, Model, Vec2 as AstVec2};

use crate::expr::{ExprPool, Id, Sym};

/// `quarter * pi/2 + sum_k turns[k] * theta_k`.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Angle {
    pub quarter: u8,
    pub turns: Vec<i32>,
}

impl Angle {
    fn zero(nb: usize) -> Self {
        Angle {
            quarter: 0,
            turns: vec![0; nb],
        }
    }

    fn body(nb: usize, k: usize) -> Self {
        let mut a = Angle::zero(nb);
        a.turns[k] = 1;
        a
    }

    /// The angle plus a quarter turn (the direction of d e(a) / da).
    fn perp(&self) -> Self {
        Angle {
            quarter: (self.quarter + 1) % 4,
            turns: self.turns.clone(),
        }
    }

    fn minus(&self, other: &Angle) -> Self {
        Angle {
            quarter: (self.quarter + 4 - other.quarter) % 4,
            turns: self
                .turns
                .iter()
                .zip(&other.turns)
                .map(|(a, b)| a - b)
                .collect(),
        }
    }
}

/// A planar vector in the ground frame: sum of `coef * e(angle)`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PVec {
    pub terms: Vec<(Id, Angle)>,
}

impl PVec {
    pub fn zero() -> Self {
        PVec { terms: Vec::new() }
    }

    /// Adds `coef * e(angle)`, merging with a term of the same angle.
    fn push(&mut self, pool: &mut ExprPool, coef: Id, angle: Angle) {
        if pool.as_const(coef) == Some(0.0) {
            return;
        }
        match self.terms.iter_mut().find(|(_, a)| *a == angle) {
            Some((c, _)) => *c = pool.add(*c, coef),
            None => self.terms.push((coef, angle)),
        }
    }

    pub fn add(&self, pool: &mut ExprPool, other: &PVec) -> PVec {
        let mut out = self.clone();
        for (c, a) in &other.terms {
            out.push(pool, *c, a.clone());
        }
        out.terms.retain(|(c, _)| pool.as_const(*c) != Some(0.0));
        out
    }

    pub fn scale(&self, pool: &mut ExprPool, s: Id) -> PVec {
        let mut out = PVec::zero();
        for (c, a) in &self.terms {
            let cs = pool.mul(*c, s);
            out.push(pool, cs, a.clone());
        }
        out
    }
}

/// Everything about one body's motion, symbolically.
#[derive(Debug, Clone)]
pub struct BodyKinematics {
    /// Absolute angle theta_k (from +x of the ground frame).
    pub angle: Id,
    /// Angular velocity omega_k = theta_k'.
    pub angular_velocity: Id,
    /// Partial angular velocities d omega_k / d u_r (constants for revolute chains).
    pub partial_angular_velocities: Vec<Id>,
    /// Position of the body frame origin (its joint).
    pub origin: PVec,
    /// Mass-centre position, velocity, partial velocities d v / d u_r, and the
    /// velocity-product part of its acceleration (the acceleration with u' = 0).
    pub com: PVec,
    pub com_velocity: PVec,
    pub partial_velocities: Vec<PVec>,
    pub com_accel_vp: PVec,
}

/// The kinematics of a whole model.
#[derive(Debug)]
pub struct Kinematics {
    pub n: usize,
    nb: usize,
    pub bodies: Vec<BodyKinematics>,
    /// Trig-table index of each body's absolute angle.
    body_trig: Vec<usize>,
    /// Trig-table index of each combination of body angles met so far.
    combos: HashMap<Vec<i32>, usize>,
}

/// Converts a model-file expression to the pool. Names are parameters or `pi`
/// (the model has been validated, so unknown names do not occur).
pub fn lower_expr(pool: &mut ExprPool, model: &Model, e: &AstExpr) -> Id {
    match e {
        AstExpr::Number(x) => pool.constant(*x),
        AstExpr::Name(n, _) if n == "pi" => pool.constant(std::f64::consts::PI),
        AstExpr::Name(n, _) => {
            let i = model
                .parameters
                .iter()
                .position(|p| &p.name == n)
                .expect("validated model refers only to known parameters");
            pool.sym(Sym::Param(i))
        }
        AstExpr::Neg(a) => {
            let a = lower_expr(pool, model, a);
            pool.neg(a)
        }
        AstExpr::Add(a, b) | AstExpr::Sub(a, b) | AstExpr::Mul(a, b) | AstExpr::Div(a, b) => {
            let x = lower_expr(pool, model, a);
            let y = lower_expr(pool, model, b);
            match e {
                AstExpr::Add(..) => pool.add(x, y),
                AstExpr::Sub(..) => pool.sub(x, y),
                AstExpr::Mul(..) => pool.mul(x, y),
                _ => pool.div(x, y),
            }
        }
        AstExpr::Pow(a, k) => {
            let a = lower_expr(pool, model, a);
            pool.pow(a, *k)
        }
        AstExpr::Call(f, a) => {
            let a = lower_expr(pool, model, a);
            match f {
                Func::Sin => pool.sin(a),
                Func::Cos => pool.cos(a),
                Func::Sqrt => pool.sqrt(a),
            }
        }
    }
}

fn lower_vec(pool: &mut ExprPool, model: &Model, v: &AstVec2) -> [Id; 2] {
    [
        lower_expr(pool, model, &v[0]),
        lower_expr(pool, model, &v[1]),
    ]
}

impl Kinematics {
    /// Forward kinematics of a validated model: angles, positions, velocities,
    /// partial velocities and velocity-product accelerations, in that order.
    pub fn new(pool: &mut ExprPool, model: &Model) -> Self {
        let n = model.joints.len();
        let nb = model.bodies.len();
        let mut k = Kinematics {
            n,
            nb,
            bodies: Vec::with_capacity(nb),
            body_trig: Vec::with_capacity(nb),
            combos: HashMap::new(),
        };
        for (b, (body, joint)) in model.bodies.iter().zip(&model.joints).enumerate() {
            let parent = model.body_index(&joint.parent);
            debug_assert!(joint.parent == GROUND || parent.is_some());
            // theta_child = theta_parent + offset + sign * q_j
            let q = pool.sym(Sym::Q(b));
            let sign = pool.constant(joint.sign);
            let sq = pool.mul(sign, q);
            let offset = lower_expr(pool, model, &joint.offset);
            let parent_angle = match parent {
                Some(p) => k.bodies[p].angle,
                None => pool.zero(),
            };
            let angle = pool.sum(&[parent_angle, offset, sq]);
            let t = pool.define_trig(angle, None);
            k.body_trig.push(t);
            let partial_angular_velocities: Vec<Id> =
                (0..n).map(|r| pool.diff(angle, Sym::Q(r))).collect();
            let rates: Vec<Id> = (0..n)
                .map(|r| {
                    let u = pool.sym(Sym::U(r));
                    pool.mul(partial_angular_velocities[r], u)
                })
                .collect();
            let angular_velocity = pool.sum(&rates);

            // Origin = parent origin + R(theta_parent) * location.
            let location = lower_vec(pool, model, &joint.location);
            let origin = match parent {
                Some(p) => {
                    let off = k.body_fixed(pool, p, location);
                    k.bodies[p].origin.add(pool, &off)
                }
                None => {
                    let mut v = PVec::zero();
                    let ground = Angle::zero(nb);
                    v.push(pool, location[0], ground.clone());
                    v.push(pool, location[1], ground.perp());
                    v
                }
            };
            k.bodies.push(BodyKinematics {
                angle,
                angular_velocity,
                partial_angular_velocities,
                origin,
                com: PVec::zero(),
                com_velocity: PVec::zero(),
                partial_velocities: Vec::new(),
                com_accel_vp: PVec::zero(),
            });
            let r_com = lower_vec(pool, model, &body.com);
            let com = k.point_position(pool, b, r_com);
            let com_velocity = k.velocity(pool, &com);
            let partial_velocities = (0..n).map(|r| k.partial(pool, &com, r)).collect();
            let com_accel_vp = k.velocity_product_rate(pool, &com_velocity);
            let bk = &mut k.bodies[b];
            bk.com = com;
            bk.com_velocity = com_velocity;
            bk.partial_velocities = partial_velocities;
            bk.com_accel_vp = com_accel_vp;
        }
        k
    }

    /// A vector with body-frame components `r` of body `b`, in ground terms:
    /// r_x e(theta_b) + r_y e(theta_b + pi/2).
    fn body_fixed(&self, pool: &mut ExprPool, b: usize, r: [Id; 2]) -> PVec {
        let a = Angle::body(self.nb, b);
        let mut v = PVec::zero();
        v.push(pool, r[0], a.clone());
        v.push(pool, r[1], a.perp());
        v
    }

    /// Position of the point with body-frame coordinates `r` on body `b`.
    pub fn point_position(&self, pool: &mut ExprPool, b: usize, r: [Id; 2]) -> PVec {
        let off = self.body_fixed(pool, b, r);
        self.bodies[b].origin.add(pool, &off)
    }

    /// Angular rate of an angle combination: sum_k turns_k omega_k.
    fn angle_rate(&self, pool: &mut ExprPool, a: &Angle) -> Id {
        let parts: Vec<Id> = a
            .turns
            .iter()
            .enumerate()
            .filter(|(_, t)| **t != 0)
            .map(|(k, &t)| {
                let tc = pool.constant(t as f64);
                pool.mul(tc, self.bodies[k].angular_velocity)
            })
            .collect();
        pool.sum(&parts)
    }

    /// d/dq_r of the angle combination (a constant for revolute chains).
    fn angle_partial(&self, pool: &mut ExprPool, a: &Angle, r: usize) -> Id {
        let parts: Vec<Id> = a
            .turns
            .iter()
            .enumerate()
            .filter(|(_, t)| **t != 0)
            .map(|(k, &t)| {
                let tc = pool.constant(t as f64);
                pool.mul(tc, self.bodies[k].partial_angular_velocities[r])
            })
            .collect();
        pool.sum(&parts)
    }

    /// Time derivative with u' held at zero: d/dt (c e(a)) = c' e(a) + c a' e(a + pi/2),
    /// with c' = sum_r dc/dq_r u_r. For a position this is the velocity; for a
    /// velocity it is the velocity-product part of the acceleration (the part
    /// through u' is sum_r (partial velocity)_r u_r', handled by Kane's method).
    pub fn velocity(&self, pool: &mut ExprPool, p: &PVec) -> PVec {
        let mut v = PVec::zero();
        for (c, a) in &p.terms {
            let mut dc = Vec::with_capacity(self.n);
            for r in 0..self.n {
                let d = pool.diff(*c, Sym::Q(r));
                let u = pool.sym(Sym::U(r));
                dc.push(pool.mul(d, u));
            }
            let cdot = pool.sum(&dc);
            v.push(pool, cdot, a.clone());
            let rate = self.angle_rate(pool, a);
            let cr = pool.mul(*c, rate);
            v.push(pool, cr, a.perp());
        }
        v
    }

    /// Partial derivative d p / d q_r (for u = q' this is the partial velocity).
    pub fn partial(&self, pool: &mut ExprPool, p: &PVec, r: usize) -> PVec {
        let mut v = PVec::zero();
        for (c, a) in &p.terms {
            let dc = pool.diff(*c, Sym::Q(r));
            v.push(pool, dc, a.clone());
            let da = self.angle_partial(pool, a, r);
            let cd = pool.mul(*c, da);
            v.push(pool, cd, a.perp());
        }
        v
    }

    /// The acceleration of a point whose velocity is `v`, with u' = 0: the
    /// velocity-product (centripetal and Coriolis) terms. Differentiating with
    /// u held fixed is the same operation as [`Kinematics::velocity`].
    pub fn velocity_product_rate(&self, pool: &mut ExprPool, v: &PVec) -> PVec {
        self.velocity(pool, v)
    }

    /// (cos a, sin a) of an angle combination, as leaves of the trig table.
    ///
    /// cos(-x) = cos x and sin(-x) = -sin x halve the combinations; quarter turns
    /// swap and negate; a new combination is defined by the addition theorems,
    /// e^{ia} = prod_k (cos theta_k + i sin theta_k)^{turns_k}.
    pub fn trig(&mut self, pool: &mut ExprPool, a: &Angle) -> (Id, Id) {
        let flip = a.turns.iter().find(|&&t| t != 0).is_some_and(|&t| t < 0);
        let turns: Vec<i32> = if flip {
            a.turns.iter().map(|t| -t).collect()
        } else {
            a.turns.clone()
        };
        let (mut re, mut im) = if turns.iter().all(|&t| t == 0) {
            (pool.one(), pool.zero())
        } else {
            let i = self.combo(pool, &turns);
            (pool.sym(Sym::CosAngle(i)), pool.sym(Sym::SinAngle(i)))
        };
        if flip {
            im = pool.neg(im);
        }
        for _ in 0..a.quarter {
            // multiply by i: (re, im) -> (-im, re)
            let nre = pool.neg(im);
            im = re;
            re = nre;
        }
        (re, im)
    }

    /// The trig-table index of a combination of body angles (first nonzero turn positive).
    fn combo(&mut self, pool: &mut ExprPool, turns: &[i32]) -> usize {
        let nonzero: Vec<(usize, i32)> = turns
            .iter()
            .copied()
            .enumerate()
            .filter(|(_, t)| *t != 0)
            .collect();
        if let [(k, 1)] = nonzero[..] {
            return self.body_trig[k];
        }
        if let Some(&i) = self.combos.get(turns) {
            return i;
        }
        let mut re = pool.one();
        let mut im = pool.zero();
        let mut angle_terms = Vec::new();
        for &(k, t) in &nonzero {
            let tc = pool.constant(t as f64);
            angle_terms.push(pool.mul(tc, self.bodies[k].angle));
            let ck = pool.sym(Sym::CosAngle(self.body_trig[k]));
            let sk = pool.sym(Sym::SinAngle(self.body_trig[k]));
            let sk = if t < 0 { pool.neg(sk) } else { sk };
            for _ in 0..t.unsigned_abs() {
                // (re + i im)(ck + i sk)
                let a1 = pool.mul(re, ck);
                let a2 = pool.mul(im, sk);
                let b1 = pool.mul(re, sk);
                let b2 = pool.mul(im, ck);
                let nre = pool.sub(a1, a2);
                let nim = pool.add(b1, b2);
                re = nre;
                im = nim;
            }
        }
        let angle = pool.sum(&angle_terms);
        let i = pool.define_trig(angle, Some((re, im)));
        self.combos.insert(turns.to_vec(), i);
        i
    }

    /// Ground-frame components (x, y) of a planar vector.
    pub fn components(&mut self, pool: &mut ExprPool, v: &PVec) -> [Id; 2] {
        let mut xs = Vec::with_capacity(v.terms.len());
        let mut ys = Vec::with_capacity(v.terms.len());
        for (c, a) in &v.terms {
            let (ca, sa) = self.trig(pool, a);
            xs.push(pool.mul(*c, ca));
            ys.push(pool.mul(*c, sa));
        }
        [pool.sum(&xs), pool.sum(&ys)]
    }

    /// Dot product: sum over term pairs of c_i c_j cos(a_i - a_j).
    pub fn dot(&mut self, pool: &mut ExprPool, a: &PVec, b: &PVec) -> Id {
        let mut terms = Vec::with_capacity(a.terms.len() * b.terms.len());
        for (ca, aa) in &a.terms {
            for (cb, ab) in &b.terms {
                let (cos_d, _) = self.trig(pool, &aa.minus(ab));
                terms.push(pool.product(&[*ca, *cb, cos_d]));
            }
        }
        pool.sum(&terms)
    }

    /// The dot product with a constant ground-frame vector (gx, gy).
    pub fn dot_ground(&mut self, pool: &mut ExprPool, a: &PVec, g: [Id; 2]) -> Id {
        let [x, y] = self.components(pool, a);
        let gx = pool.mul(x, g[0]);
        let gy = pool.mul(y, g[1]);
        pool.add(gx, gy)
    }

    /// Number of bodies (the length of every angle combination).
    pub fn body_count(&self) -> usize {
        self.nb
    }
}
