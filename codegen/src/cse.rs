//! Common subexpressions and hoisting.
//!
//! The DAG is hash-consed, so a subexpression shared by several outputs is
//! already one node; what remains is to decide which nodes get a `let`
//! temporary (those used more than once) and which parameter-only
//! subexpressions move out of the per-call functions into constants computed
//! once when the parameters are set (Autolev's "constants").

use std::collections::HashMap;

use crate::expr::{ExprPool, Id, Node, Stage, Sym};

/// Where a node is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Context {
    /// Inside the constants function: parameters are leaves.
    Params,
    /// Inside a per-call function: parameter-only nodes are hoisted constants.
    State,
}

/// Whether a node is a leaf in the given context (not descended into).
/// Trig leaves are not: they stand for their angle or their expansion.
pub fn is_leaf(pool: &ExprPool, id: Id, ctx: Context) -> bool {
    match pool.node(id) {
        Node::Sym(Sym::CosAngle(_) | Sym::SinAngle(_)) => false,
        Node::Const(_) | Node::Sym(_) => true,
        _ => ctx == Context::State && pool.stage(id) != Stage::State,
    }
}

/// Children of a node as the emitter sees them: a trig leaf depends on its
/// expansion, or on its angle if it is basic.
pub fn children(pool: &ExprPool, id: Id) -> Vec<Id> {
    match pool.node(id) {
        Node::Sym(Sym::CosAngle(k)) | Node::Sym(Sym::SinAngle(k)) => {
            let def = pool.trig_def(*k);
            match def.expansion {
                Some((c, s)) => {
                    vec![if matches!(pool.node(id), Node::Sym(Sym::CosAngle(_))) {
                        c
                    } else {
                        s
                    }]
                }
                None => vec![def.angle],
            }
        }
        Node::Const(_) | Node::Sym(_) => Vec::new(),
        Node::Add(xs) | Node::Mul(xs) => xs.clone(),
        Node::Pow(x, _) | Node::Sin(x) | Node::Cos(x) | Node::Sqrt(x) => vec![*x],
    }
}

/// How many times each interior node is referenced from the roots' sub-DAG
/// (each root counts as one use). Nodes used more than once become temporaries.
/// A product with a negative numeric coefficient counts as a use of its
/// positive counterpart (`-k x` and `k x` share one temporary).
pub fn count_uses(pool: &mut ExprPool, roots: &[Id], ctx: Context) -> HashMap<Id, usize> {
    let mut uses: HashMap<Id, usize> = HashMap::new();
    let mut stack: Vec<Id> = Vec::new();
    for &r in roots {
        let r = positive_part(pool, r).0;
        *uses.entry(r).or_insert(0) += 1;
        stack.push(r);
    }
    let mut visited = std::collections::HashSet::new();
    while let Some(id) = stack.pop() {
        if !visited.insert(id) || is_leaf(pool, id, ctx) {
            continue;
        }
        for c in children(pool, id) {
            let c = positive_part(pool, c).0;
            *uses.entry(c).or_insert(0) += 1;
            stack.push(c);
        }
    }
    uses
}

/// Splits a product with a negative numeric coefficient into (its negation,
/// true); anything else is (itself, false).
pub fn positive_part(pool: &mut ExprPool, id: Id) -> (Id, bool) {
    let negative = match pool.node(id) {
        Node::Mul(fs) => pool.as_const(fs[0]).is_some_and(|c| c < 0.0),
        _ => false,
    };
    if negative {
        (pool.neg(id), true)
    } else {
        (id, false)
    }
}

/// One term of an expanded expression: a parameter-only coefficient times a
/// state-dependent monomial (`one` for the constant term).
type Term = (Id, Id);

/// Collects an expression as sum over state monomials of (sum of parameter
/// coefficients) * monomial, so that terms contributed by different bodies
/// with the same q- and u-dependence share one hoisted coefficient:
/// m_1 l_1 d cos(a) + m_2 l_2 d cos(a) becomes k_i cos(a).
///
/// Products are distributed over sums that carry parameters; sums whose
/// coefficients are all numbers (angular rates such as u1 - u2 + u3) stay
/// whole, so that squares of angular velocities are not multiplied out.
pub fn collect(pool: &mut ExprPool, id: Id) -> Id {
    let mut memo = HashMap::new();
    let terms = expand(pool, id, &mut memo);
    rebuild(pool, &terms)
}

fn rebuild(pool: &mut ExprPool, terms: &[Term]) -> Id {
    let parts: Vec<Id> = terms.iter().map(|&(c, m)| pool.mul(c, m)).collect();
    pool.sum(&parts)
}

/// Merges terms with equal monomials, summing their coefficients.
fn merge(pool: &mut ExprPool, terms: Vec<Term>) -> Vec<Term> {
    let mut order: Vec<Id> = Vec::new();
    let mut coefs: HashMap<Id, Vec<Id>> = HashMap::new();
    for (c, m) in terms {
        coefs
            .entry(m)
            .or_insert_with(|| {
                order.push(m);
                Vec::new()
            })
            .push(c);
    }
    let mut out = Vec::with_capacity(order.len());
    for m in order {
        let c = pool.sum(&coefs[&m]);
        if pool.as_const(c) != Some(0.0) {
            out.push((c, m));
        }
    }
    out
}

fn expand(pool: &mut ExprPool, id: Id, memo: &mut HashMap<Id, Vec<Term>>) -> Vec<Term> {
    if let Some(t) = memo.get(&id) {
        return t.clone();
    }
    let one = pool.one();
    let terms = if pool.stage(id) != Stage::State {
        vec![(id, one)]
    } else {
        match pool.node(id).clone() {
            Node::Add(xs) => {
                let mut all = Vec::new();
                for x in xs {
                    all.extend(expand(pool, x, memo));
                }
                let merged = merge(pool, all);
                if merged.iter().all(|&(c, _)| pool.as_const(c).is_some()) {
                    vec![(one, id)]
                } else {
                    merged
                }
            }
            Node::Mul(xs) => {
                let mut acc: Vec<Term> = vec![(one, one)];
                for x in xs {
                    let ex = expand(pool, x, memo);
                    let mut next = Vec::with_capacity(acc.len() * ex.len());
                    for &(ca, ma) in &acc {
                        for &(cb, mb) in &ex {
                            next.push((pool.mul(ca, cb), pool.mul(ma, mb)));
                        }
                    }
                    acc = merge(pool, next);
                }
                acc
            }
            Node::Pow(b, k) if k > 0 => {
                let eb = expand(pool, b, memo);
                match eb[..] {
                    [(c, m)] => vec![(pool.pow(c, k), pool.pow(m, k))],
                    _ => vec![(one, id)],
                }
            }
            _ => vec![(one, id)],
        }
    };
    memo.insert(id, terms.clone());
    terms
}

/// The hoisted parameter-only expressions, in slot order.
#[derive(Debug, Default, Clone)]
pub struct Slots {
    pub exprs: Vec<Id>,
    index: HashMap<Id, usize>,
}

impl Slots {
    /// The slot holding `id`, allocating one if needed.
    pub fn slot(&mut self, id: Id) -> usize {
        if let Some(&i) = self.index.get(&id) {
            return i;
        }
        let i = self.exprs.len();
        self.exprs.push(id);
        self.index.insert(id, i);
        i
    }

    pub fn len(&self) -> usize {
        self.exprs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.exprs.is_empty()
    }
}

/// Arithmetic operations in emitted code, the figure of merit of generated
/// equations of motion.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct OpCounts {
    pub add: usize,
    pub mul: usize,
    pub div: usize,
    /// sin and cos evaluations (a `sin_cos` counts as two).
    pub trig: usize,
    pub sqrt: usize,
}

impl OpCounts {
    pub fn total(&self) -> usize {
        self.add + self.mul + self.div + self.trig + self.sqrt
    }
}

impl std::ops::AddAssign for OpCounts {
    fn add_assign(&mut self, o: OpCounts) {
        self.add += o.add;
        self.mul += o.mul;
        self.div += o.div;
        self.trig += o.trig;
        self.sqrt += o.sqrt;
    }
}

impl std::fmt::Display for OpCounts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} ops ({} add/sub, {} mul, {} div, {} sin/cos, {} sqrt)",
            self.total(),
            self.add,
            self.mul,
            self.div,
            self.trig,
            self.sqrt
        )
    }
}
