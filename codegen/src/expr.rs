//! Symbolic expressions as an interned (hash-consed) DAG.
//!
//! Every node lives once in an [`ExprPool`]; building the same expression twice
//! gives the same [`Id`], so shared subexpressions are shared by construction
//! and common-subexpression elimination is a matter of counting uses.
//! Constructors keep a canonical form: sums and products are flattened, their
//! operands sorted, constants folded, like terms and like factors combined.

use std::collections::HashMap;

/// Handle of an interned node. Ids are dense indices into the pool, assigned in
/// creation order, so children always have smaller ids than their parents.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Id(pub u32);

/// Leaves of the expression graph.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Sym {
    /// A model parameter (index into the model's parameter list).
    Param(usize),
    /// Generalized coordinate q_i.
    Q(usize),
    /// Generalized speed u_i = q_i'.
    U(usize),
    /// cos of trig angle i of the pool's trig table (a body's absolute angle,
    /// or an integer combination of them; see `kinematics`): a leaf, so that
    /// dot products of rotating unit vectors stay single named values.
    CosAngle(usize),
    /// sin of trig angle i.
    SinAngle(usize),
}

/// One node of the DAG.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Node {
    /// A constant, stored by its bit pattern (with -0 normalized to 0).
    Const(u64),
    Sym(Sym),
    /// Sum of at least two terms, sorted by id, at most one constant (first).
    Add(Vec<Id>),
    /// Product of at least two factors, sorted by id, at most one constant (first).
    Mul(Vec<Id>),
    /// Integer power, exponent not 0 or 1; the base is not a product or constant.
    Pow(Id, i32),
    Sin(Id),
    Cos(Id),
    Sqrt(Id),
}

/// How the value of a node varies: used to hoist parameter-only work out of
/// the per-call functions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Stage {
    /// A number.
    Const,
    /// Depends on parameters only.
    Param,
    /// Depends on the state (q, u).
    State,
}

/// Owner of all nodes, with the interning table.
#[derive(Debug, Default, Clone)]
pub struct ExprPool {
    nodes: Vec<Node>,
    stage: Vec<Stage>,
    table: HashMap<Node, Id>,
    /// The angles that `CosAngle(i)` / `SinAngle(i)` stand for.
    trig: Vec<TrigDef>,
}

/// An angle with named cos/sin leaves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TrigDef {
    /// The angle expression.
    pub angle: Id,
    /// For a combination of other angles, (cos, sin) in terms of their leaves
    /// (by the addition theorems); `None` for a basic angle, evaluated by `sin_cos`.
    pub expansion: Option<(Id, Id)>,
}

fn bits(x: f64) -> u64 {
    if x == 0.0 {
        0.0f64.to_bits()
    } else {
        x.to_bits()
    }
}

impl ExprPool {
    pub fn new() -> Self {
        Self::default()
    }

    /// The node behind an id.
    pub fn node(&self, id: Id) -> &Node {
        &self.nodes[id.0 as usize]
    }

    /// The stage of a node.
    pub fn stage(&self, id: Id) -> Stage {
        self.stage[id.0 as usize]
    }

    /// Number of interned nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    fn intern(&mut self, node: Node) -> Id {
        if let Some(&id) = self.table.get(&node) {
            return id;
        }
        let stage = match &node {
            Node::Const(_) => Stage::Const,
            Node::Sym(Sym::Param(_)) => Stage::Param,
            Node::Sym(_) => Stage::State,
            Node::Add(xs) | Node::Mul(xs) => xs
                .iter()
                .map(|&x| self.stage(x))
                .max()
                .unwrap_or(Stage::Const),
            Node::Pow(x, _) | Node::Sin(x) | Node::Cos(x) | Node::Sqrt(x) => self.stage(*x),
        };
        let id = Id(self.nodes.len() as u32);
        self.nodes.push(node.clone());
        self.stage.push(stage);
        self.table.insert(node, id);
        id
    }

    /// The constant value of a node, if it is a constant.
    pub fn as_const(&self, id: Id) -> Option<f64> {
        match self.node(id) {
            Node::Const(b) => Some(f64::from_bits(*b)),
            _ => None,
        }
    }

    pub fn constant(&mut self, x: f64) -> Id {
        self.intern(Node::Const(bits(x)))
    }

    pub fn zero(&mut self) -> Id {
        self.constant(0.0)
    }

    pub fn one(&mut self) -> Id {
        self.constant(1.0)
    }

    pub fn sym(&mut self, s: Sym) -> Id {
        self.intern(Node::Sym(s))
    }

    /// Adds an angle to the trig table and returns its index.
    pub fn define_trig(&mut self, angle: Id, expansion: Option<(Id, Id)>) -> usize {
        self.trig.push(TrigDef { angle, expansion });
        self.trig.len() - 1
    }

    /// Entry i of the trig table.
    pub fn trig_def(&self, i: usize) -> TrigDef {
        self.trig[i]
    }

    /// Splits a term into its constant coefficient and the rest: 3*x*y -> (3, x*y).
    fn split_coefficient(&mut self, id: Id) -> (f64, Option<Id>) {
        match self.node(id).clone() {
            Node::Const(b) => (f64::from_bits(b), None),
            Node::Mul(fs) => match self.as_const(fs[0]) {
                Some(c) => {
                    let rest = if fs.len() == 2 {
                        fs[1]
                    } else {
                        self.intern(Node::Mul(fs[1..].to_vec()))
                    };
                    (c, Some(rest))
                }
                None => (1.0, Some(id)),
            },
            _ => (1.0, Some(id)),
        }
    }

    /// Sum of any number of terms, in canonical form.
    pub fn sum(&mut self, terms: &[Id]) -> Id {
        // Flatten nested sums, then collect coefficient per distinct rest.
        let mut flat = Vec::with_capacity(terms.len());
        for &t in terms {
            match self.node(t) {
                Node::Add(xs) => flat.extend_from_slice(xs),
                _ => flat.push(t),
            }
        }
        let mut constant = 0.0;
        let mut coeffs: Vec<(Id, f64)> = Vec::with_capacity(flat.len());
        for t in flat {
            match self.split_coefficient(t) {
                (c, None) => constant += c,
                (c, Some(rest)) => match coeffs.iter_mut().find(|(r, _)| *r == rest) {
                    Some(entry) => entry.1 += c,
                    None => coeffs.push((rest, c)),
                },
            }
        }
        let mut out: Vec<Id> = Vec::with_capacity(coeffs.len() + 1);
        for (rest, c) in coeffs {
            if c != 0.0 {
                out.push(self.scale(c, rest));
            }
        }
        out.sort_unstable();
        if constant != 0.0 {
            out.insert(0, self.constant(constant));
        }
        match out.len() {
            0 => self.zero(),
            1 => out[0],
            _ => self.intern(Node::Add(out)),
        }
    }

    /// c * x for a constant c, without re-canonicalizing x.
    fn scale(&mut self, c: f64, x: Id) -> Id {
        if c == 1.0 {
            return x;
        }
        let cid = self.constant(c);
        let mut fs = match self.node(x) {
            Node::Mul(fs) => fs.clone(),
            _ => vec![x],
        };
        fs.insert(0, cid);
        self.intern(Node::Mul(fs))
    }

    /// Splits a factor into base and integer exponent: x^3 -> (x, 3).
    fn split_power(&self, id: Id) -> (Id, i32) {
        match self.node(id) {
            Node::Pow(b, k) => (*b, *k),
            _ => (id, 1),
        }
    }

    /// Product of any number of factors, in canonical form.
    pub fn product(&mut self, factors: &[Id]) -> Id {
        let mut flat = Vec::with_capacity(factors.len());
        for &f in factors {
            match self.node(f) {
                Node::Mul(xs) => flat.extend_from_slice(xs),
                _ => flat.push(f),
            }
        }
        let mut constant = 1.0;
        let mut powers: Vec<(Id, i32)> = Vec::with_capacity(flat.len());
        for f in flat {
            if let Some(c) = self.as_const(f) {
                constant *= c;
                continue;
            }
            let (base, k) = self.split_power(f);
            match powers.iter_mut().find(|(b, _)| *b == base) {
                Some(entry) => entry.1 += k,
                None => powers.push((base, k)),
            }
        }
        if constant == 0.0 {
            return self.zero();
        }
        let mut out: Vec<Id> = Vec::with_capacity(powers.len() + 1);
        for (base, k) in powers {
            match k {
                0 => {}
                1 => out.push(base),
                _ => out.push(self.intern(Node::Pow(base, k))),
            }
        }
        out.sort_unstable();
        if constant != 1.0 {
            out.insert(0, self.constant(constant));
        }
        match out.len() {
            0 => self.one(),
            1 => out[0],
            _ => self.intern(Node::Mul(out)),
        }
    }

    pub fn add(&mut self, a: Id, b: Id) -> Id {
        self.sum(&[a, b])
    }

    pub fn sub(&mut self, a: Id, b: Id) -> Id {
        let nb = self.neg(b);
        self.sum(&[a, nb])
    }

    pub fn mul(&mut self, a: Id, b: Id) -> Id {
        self.product(&[a, b])
    }

    pub fn neg(&mut self, a: Id) -> Id {
        let m1 = self.constant(-1.0);
        self.product(&[m1, a])
    }

    /// x^k for an integer k; constants are folded, products distributed.
    pub fn pow(&mut self, x: Id, k: i32) -> Id {
        if k == 0 {
            return self.one();
        }
        if k == 1 {
            return x;
        }
        if let Some(c) = self.as_const(x) {
            return self.constant(c.powi(k));
        }
        match self.node(x).clone() {
            Node::Mul(fs) => {
                let parts: Vec<Id> = fs.iter().map(|&f| self.pow(f, k)).collect();
                self.product(&parts)
            }
            Node::Pow(b, j) => self.pow(b, j * k),
            _ => self.intern(Node::Pow(x, k)),
        }
    }

    pub fn div(&mut self, a: Id, b: Id) -> Id {
        let inv = self.pow(b, -1);
        self.mul(a, inv)
    }

    pub fn sin(&mut self, x: Id) -> Id {
        match self.as_const(x) {
            Some(c) => self.constant(c.sin()),
            None => self.intern(Node::Sin(x)),
        }
    }

    pub fn cos(&mut self, x: Id) -> Id {
        match self.as_const(x) {
            Some(c) => self.constant(c.cos()),
            None => self.intern(Node::Cos(x)),
        }
    }

    pub fn sqrt(&mut self, x: Id) -> Id {
        match self.as_const(x) {
            Some(c) => self.constant(c.sqrt()),
            None => self.intern(Node::Sqrt(x)),
        }
    }

    /// Symbolic partial derivative d(expr)/d(wrt), memoized per call.
    pub fn diff(&mut self, expr: Id, wrt: Sym) -> Id {
        let mut memo = HashMap::new();
        self.diff_memo(expr, wrt, &mut memo)
    }

    fn diff_memo(&mut self, e: Id, wrt: Sym, memo: &mut HashMap<Id, Id>) -> Id {
        if let Some(&d) = memo.get(&e) {
            return d;
        }
        let d = match self.node(e).clone() {
            Node::Const(_) => self.zero(),
            Node::Sym(s) if s == wrt => self.one(),
            Node::Sym(Sym::CosAngle(k)) => {
                // d cos(a)/dx = -sin(a) da/dx
                let da = self.diff_memo(self.trig[k].angle, wrt, memo);
                let s = self.sym(Sym::SinAngle(k));
                let ms = self.neg(s);
                self.mul(ms, da)
            }
            Node::Sym(Sym::SinAngle(k)) => {
                let da = self.diff_memo(self.trig[k].angle, wrt, memo);
                let c = self.sym(Sym::CosAngle(k));
                self.mul(c, da)
            }
            Node::Sym(_) => self.zero(),
            Node::Add(xs) => {
                let ds: Vec<Id> = xs.iter().map(|&x| self.diff_memo(x, wrt, memo)).collect();
                self.sum(&ds)
            }
            Node::Mul(xs) => {
                // Product rule: sum_i (d x_i) * prod_{j != i} x_j
                let mut terms = Vec::new();
                for i in 0..xs.len() {
                    let di = self.diff_memo(xs[i], wrt, memo);
                    if self.as_const(di) == Some(0.0) {
                        continue;
                    }
                    let mut fs: Vec<Id> = xs.clone();
                    fs[i] = di;
                    terms.push(self.product(&fs));
                }
                self.sum(&terms)
            }
            Node::Pow(b, k) => {
                let db = self.diff_memo(b, wrt, memo);
                let kc = self.constant(k as f64);
                let p = self.pow(b, k - 1);
                self.product(&[kc, p, db])
            }
            Node::Sin(x) => {
                let dx = self.diff_memo(x, wrt, memo);
                let c = self.cos(x);
                self.mul(c, dx)
            }
            Node::Cos(x) => {
                let dx = self.diff_memo(x, wrt, memo);
                let s = self.sin(x);
                let ms = self.neg(s);
                self.mul(ms, dx)
            }
            Node::Sqrt(x) => {
                // d sqrt(x) = dx / (2 sqrt(x))
                let dx = self.diff_memo(x, wrt, memo);
                let half = self.constant(0.5);
                let inv = self.pow(e, -1);
                self.product(&[half, dx, inv])
            }
        };
        memo.insert(e, d);
        d
    }

    /// Numeric value with `leaf` giving each symbol's value (trig leaves are
    /// evaluated from their angle definitions).
    pub fn eval(&self, e: Id, leaf: &dyn Fn(Sym) -> f64) -> f64 {
        let mut memo = HashMap::new();
        self.eval_memo(e, leaf, &mut memo)
    }

    fn eval_memo(&self, e: Id, leaf: &dyn Fn(Sym) -> f64, memo: &mut HashMap<Id, f64>) -> f64 {
        if let Some(&v) = memo.get(&e) {
            return v;
        }
        let v = match self.node(e) {
            Node::Const(b) => f64::from_bits(*b),
            Node::Sym(Sym::CosAngle(k)) => self.eval_memo(self.trig[*k].angle, leaf, memo).cos(),
            Node::Sym(Sym::SinAngle(k)) => self.eval_memo(self.trig[*k].angle, leaf, memo).sin(),
            Node::Sym(s) => leaf(*s),
            Node::Add(xs) => xs.iter().map(|&x| self.eval_memo(x, leaf, memo)).sum(),
            Node::Mul(xs) => xs.iter().map(|&x| self.eval_memo(x, leaf, memo)).product(),
            Node::Pow(b, k) => self.eval_memo(*b, leaf, memo).powi(*k),
            Node::Sin(x) => self.eval_memo(*x, leaf, memo).sin(),
            Node::Cos(x) => self.eval_memo(*x, leaf, memo).cos(),
            Node::Sqrt(x) => self.eval_memo(*x, leaf, memo).sqrt(),
        };
        memo.insert(e, v);
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn leaf(s: Sym) -> f64 {
        match s {
            Sym::Param(i) => 0.5 + i as f64,
            Sym::Q(i) => 0.3 - 0.7 * i as f64,
            Sym::U(i) => 1.1 + 0.2 * i as f64,
            _ => f64::NAN,
        }
    }

    #[test]
    fn interning_shares_equal_expressions() {
        let mut p = ExprPool::new();
        let x = p.sym(Sym::Q(0));
        let y = p.sym(Sym::Q(1));
        let a = p.mul(x, y);
        let b = p.mul(y, x);
        assert_eq!(a, b);
        let s1 = p.sum(&[x, y, a]);
        let s2 = p.sum(&[a, y, x]);
        assert_eq!(s1, s2);
    }

    #[test]
    fn like_terms_and_factors_combine() {
        let mut p = ExprPool::new();
        let x = p.sym(Sym::Q(0));
        let two = p.constant(2.0);
        let tx = p.mul(two, x);
        let s = p.sum(&[x, tx, x]);
        // x + 2x + x = 4x
        let four = p.constant(4.0);
        assert_eq!(s, p.mul(four, x));
        let xx = p.mul(x, x);
        assert_eq!(xx, p.pow(x, 2));
        let d = p.sub(s, s);
        assert_eq!(p.as_const(d), Some(0.0));
        let q = p.div(xx, x);
        assert_eq!(q, x);
    }

    #[test]
    fn derivative_matches_finite_difference() {
        let mut p = ExprPool::new();
        let x = p.sym(Sym::Q(0));
        let y = p.sym(Sym::Q(1));
        let a = p.sym(Sym::Param(0));
        // f = a * sin(x*y) / (1 + x^2) + cos(y)^3
        let xy = p.mul(x, y);
        let sxy = p.sin(xy);
        let x2 = p.pow(x, 2);
        let one = p.one();
        let den = p.add(one, x2);
        let num = p.mul(a, sxy);
        let f1 = p.div(num, den);
        let cy = p.cos(y);
        let cy3 = p.pow(cy, 3);
        let f = p.add(f1, cy3);
        for wrt in [Sym::Q(0), Sym::Q(1)] {
            let df = p.diff(f, wrt);
            let h = 1e-6;
            let shifted = |d: f64| {
                move |s: Sym| {
                    if s == wrt { leaf(s) + d } else { leaf(s) }
                }
            };
            let fd = (p.eval(f, &shifted(h)) - p.eval(f, &shifted(-h))) / (2.0 * h);
            let exact = p.eval(df, &leaf);
            assert!(
                (fd - exact).abs() < 1e-8 * exact.abs().max(1.0),
                "{fd} vs {exact}"
            );
        }
    }

    #[test]
    fn stages_propagate() {
        let mut p = ExprPool::new();
        let a = p.sym(Sym::Param(0));
        let two = p.constant(2.0);
        let q = p.sym(Sym::Q(0));
        let pa = p.mul(two, a);
        assert_eq!(p.stage(pa), Stage::Param);
        let s = p.add(pa, q);
        assert_eq!(p.stage(s), Stage::State);
        assert_eq!(p.stage(two), Stage::Const);
    }
}
