//! Semantic checks on a parsed model (names, tree structure, values) and the
//! topological ordering of bodies and joints. All problems are collected.

use crate::ast::*;
use crate::error::Diag;
use crate::parser::{Item, Parsed};
use crate::units::{MAX_ANGLE_RAD, Quantity};
use std::collections::{HashMap, HashSet};

/// Checks `p` and builds the model, or returns every problem found.
pub(crate) fn validate(p: Parsed, source: &str) -> Result<Model, Vec<Diag>> {
    let mut errs = Vec::new();
    check_duplicates(&p, &mut errs);
    check_reserved(&p, &mut errs);
    check_required_items(&p, &mut errs);
    check_expressions(&p, &mut errs);
    check_references(&p, &mut errs);
    check_tree(&p, &mut errs);
    check_variables(&p, &mut errs);
    check_physical(&p, &mut errs);
    if !errs.is_empty() {
        return Err(errs);
    }
    let (bodies, joints) = tree_order(&p.bodies, &p.joints);
    Ok(Model {
        name: p.name,
        source: source.to_string(),
        dimension: p.dimension,
        parameters: p.parameters,
        // A missing gravity was reported above.
        gravity_span: p
            .gravity
            .as_ref()
            .map_or(Span { line: 1, col: 1 }, |(_, at)| *at),
        gravity: p.gravity.map(|(g, _)| g).unwrap_or_else(|| {
            // Unreachable: a missing gravity was reported above.
            [Expr::Number(0.0), Expr::Number(0.0)]
        }),
        bodies,
        joints,
        actuators: p.actuators.into_iter().map(|a| a.value).collect(),
        points: p.points.into_iter().map(|a| a.value).collect(),
        outputs: p.outputs,
        output_span: p.output_span,
    })
}

fn at(s: Span) -> String {
    format!("{}:{}", s.line, s.col)
}

/// Reports a second definition of any name within one kind.
fn duplicates<'a>(kind: &str, items: impl Iterator<Item = (&'a str, Span)>, errs: &mut Vec<Diag>) {
    let mut seen: HashMap<&str, Span> = HashMap::new();
    for (name, span) in items {
        match seen.get(name) {
            Some(first) => errs.push(Diag::new(
                span,
                format!(
                    "duplicate {kind} `{name}` (first defined at {})",
                    at(*first)
                ),
            )),
            None => {
                seen.insert(name, span);
            }
        }
    }
}

fn check_duplicates(p: &Parsed, errs: &mut Vec<Diag>) {
    let params = p.parameters.iter().map(|x| (x.name.as_str(), x.span));
    duplicates("parameter", params, errs);
    let bodies = p
        .bodies
        .iter()
        .map(|x| (x.value.name.as_str(), x.value.span));
    duplicates("body", bodies, errs);
    let joints = p
        .joints
        .iter()
        .map(|x| (x.value.name.as_str(), x.value.span));
    duplicates("joint", joints, errs);
    let acts = p
        .actuators
        .iter()
        .map(|x| (x.value.name.as_str(), x.value.span));
    duplicates("actuator", acts, errs);
    let points = p
        .points
        .iter()
        .map(|x| (x.value.name.as_str(), x.value.span));
    duplicates("point", points, errs);
}

/// `pi` is a built-in constant and `ground` the fixed frame.
fn check_reserved(p: &Parsed, errs: &mut Vec<Diag>) {
    for x in p.parameters.iter().filter(|x| is_builtin(&x.name)) {
        errs.push(Diag::new(
            x.span,
            format!(
                "parameter name `{}` is reserved (a built-in constant or function)",
                x.name
            ),
        ));
    }
    for b in p.bodies.iter().filter(|b| b.value.name == GROUND) {
        errs.push(Diag::new(
            b.value.span,
            "body name `ground` is reserved (the fixed frame)",
        ));
    }
}

fn is_builtin(name: &str) -> bool {
    matches!(name, "pi" | "sin" | "cos" | "sqrt")
}

fn check_required_items(p: &Parsed, errs: &mut Vec<Diag>) {
    if p.gravity.is_none() {
        errs.push(Diag::new(
            p.name_span,
            format!(
                "model `{}` has no gravity: expected `gravity = (gx, gy)`",
                p.name
            ),
        ));
    }
    if p.bodies.is_empty() {
        errs.push(Diag::new(
            p.name_span,
            format!(
                "model `{}` has no bodies: expected at least one `body NAME {{ ... }}`",
                p.name
            ),
        ));
    }
}

/// Every expression with a phrase naming it in messages and where its value
/// was written.
fn expressions(p: &Parsed) -> Vec<(String, &Expr, Span)> {
    let mut out = Vec::new();
    if let Some((g, span)) = &p.gravity {
        out.extend(g.iter().map(|e| ("gravity".to_string(), e, *span)));
    }
    for item in &p.bodies {
        let (b, s) = (&item.value, item.value.span);
        out.push((
            format!("the mass of body `{}`", b.name),
            &b.mass,
            item.at("mass", s),
        ));
        let inertia = format!("the inertia of body `{}`", b.name);
        out.push((inertia, &b.inertia, item.at("inertia", s)));
        for e in &b.com {
            out.push((
                format!("the com of body `{}`", b.name),
                e,
                item.at("com", s),
            ));
        }
    }
    for item in &p.joints {
        let (j, s) = (&item.value, item.value.span);
        for e in &j.location {
            out.push((format!("`at` of joint `{}`", j.name), e, item.at("at", s)));
        }
        let offset = format!("the offset of joint `{}`", j.name);
        out.push((offset, &j.offset, item.at("offset", s)));
    }
    for item in &p.points {
        let (q, s) = (&item.value, item.value.span);
        for e in &q.location {
            out.push((format!("`at` of point `{}`", q.name), e, item.at("at", s)));
        }
    }
    out
}

/// Names in expressions must be parameters (or `pi`); coordinates and speeds
/// get their own message because expressions are constant.
fn check_expressions(p: &Parsed, errs: &mut Vec<Diag>) {
    let params: HashSet<&str> = p.parameters.iter().map(|x| x.name.as_str()).collect();
    for (what, e, _) in expressions(p) {
        let mut names = Vec::new();
        e.names(&mut names);
        for (name, span) in names {
            if params.contains(name.as_str()) {
                continue;
            }
            let msg = match variable_owner(p, &name) {
                Some((role, joint)) => format!(
                    "`{name}` in {what} is the {role} of joint `{joint}`: expressions are constant and may use only parameters"
                ),
                None => {
                    let names = p.parameters.iter().map(|x| x.name.as_str());
                    let hint = suggestion(&name, names.chain(["pi"]));
                    format!("unknown parameter `{name}` in {what}{hint}")
                }
            };
            errs.push(Diag::new(span, msg));
        }
    }
}

/// If `name` is some joint's coordinate or speed: ("coordinate"|"speed", joint).
fn variable_owner<'a>(p: &'a Parsed, name: &str) -> Option<(&'static str, &'a str)> {
    p.joints.iter().map(|j| &j.value).find_map(|j| {
        if j.coordinate == name {
            Some(("coordinate", j.name.as_str()))
        } else if j.speed == name {
            Some(("speed", j.name.as_str()))
        } else {
            None
        }
    })
}

fn check_references(p: &Parsed, errs: &mut Vec<Diag>) {
    let bodies: Vec<&str> = p.bodies.iter().map(|b| b.value.name.as_str()).collect();
    let joints: Vec<&str> = p.joints.iter().map(|j| j.value.name.as_str()).collect();
    let body_or_ground = |name: &str| name == GROUND || bodies.contains(&name);
    for j in &p.joints {
        let v = &j.value;
        if !body_or_ground(&v.parent) {
            let hint = suggestion(&v.parent, bodies.iter().copied().chain([GROUND]));
            errs.push(Diag::new(
                j.at("parent", v.span),
                format!(
                    "unknown body `{}` as parent of joint `{}`{hint}",
                    v.parent, v.name
                ),
            ));
        }
        if v.child == GROUND {
            errs.push(Diag::new(
                j.at("child", v.span),
                format!(
                    "joint `{}` has ground as its child: the child must be a body",
                    v.name
                ),
            ));
        } else if !bodies.contains(&v.child.as_str()) {
            let hint = suggestion(&v.child, bodies.iter().copied());
            errs.push(Diag::new(
                j.at("child", v.span),
                format!(
                    "unknown body `{}` as child of joint `{}`{hint}",
                    v.child, v.name
                ),
            ));
        }
    }
    for a in &p.actuators {
        let v = &a.value;
        if !joints.contains(&v.joint.as_str()) {
            let hint = suggestion(&v.joint, joints.iter().copied());
            errs.push(Diag::new(
                a.at("joint", v.span),
                format!("unknown joint `{}` in actuator `{}`{hint}", v.joint, v.name),
            ));
        }
    }
    for q in &p.points {
        let v = &q.value;
        if !body_or_ground(&v.body) {
            let hint = suggestion(&v.body, bodies.iter().copied().chain([GROUND]));
            errs.push(Diag::new(
                q.at("body", v.span),
                format!("unknown body `{}` in point `{}`{hint}", v.body, v.name),
            ));
        }
    }
}

/// Every body needs exactly one parent joint, and following parents from any
/// body must reach ground.
fn check_tree(p: &Parsed, errs: &mut Vec<Diag>) {
    let mut parent_joint: HashMap<&str, &Item<Joint>> = HashMap::new();
    for j in &p.joints {
        let v = &j.value;
        if v.parent == v.child && v.child != GROUND {
            errs.push(Diag::new(
                j.at("parent", v.span),
                format!(
                    "joint `{}` connects body `{}` to itself (a cycle)",
                    v.name, v.child
                ),
            ));
        }
        match parent_joint.get(v.child.as_str()) {
            Some(first) => errs.push(Diag::new(
                j.at("child", v.span),
                format!(
                    "body `{}` has two parent joints: `{}` (at {}) and `{}`",
                    v.child,
                    first.value.name,
                    at(first.value.span),
                    v.name
                ),
            )),
            None => {
                parent_joint.insert(v.child.as_str(), j);
            }
        }
    }
    for b in p.bodies.iter().map(|b| &b.value) {
        if b.name != GROUND && !parent_joint.contains_key(b.name.as_str()) {
            errs.push(Diag::new(
                b.span,
                format!(
                    "body `{}` has no parent joint (no joint has `child = {}`)",
                    b.name, b.name
                ),
            ));
        }
    }
    check_cycles(p, &parent_joint, errs);
}

/// Reports each loop of parent links once, at the joint of its first body in
/// file order. Self-loops were reported already.
fn check_cycles(p: &Parsed, parent_joint: &HashMap<&str, &Item<Joint>>, errs: &mut Vec<Diag>) {
    let order: HashMap<&str, usize> = p
        .bodies
        .iter()
        .enumerate()
        .map(|(i, b)| (b.value.name.as_str(), i))
        .rev() // the first of duplicate names wins
        .collect();
    // Bodies on the current walk are `OnPath`; finished ones `Done`, so each
    // body is walked once.
    #[derive(PartialEq)]
    enum State {
        OnPath,
        Done,
    }
    let mut state: HashMap<&str, State> = HashMap::new();
    for b in p.bodies.iter().map(|b| b.value.name.as_str()) {
        let mut path: Vec<&str> = Vec::new();
        let mut cur = b;
        while cur != GROUND {
            match state.get(cur) {
                Some(State::Done) => break,
                Some(State::OnPath) => {
                    let k = path.iter().position(|x| *x == cur).unwrap_or(0);
                    let ring = &path[k..];
                    if ring.len() > 1 {
                        errs.push(cycle_diag(ring, &order, parent_joint));
                    }
                    break;
                }
                None => {}
            }
            state.insert(cur, State::OnPath);
            path.push(cur);
            match parent_joint.get(cur) {
                Some(j) => cur = j.value.parent.as_str(),
                None => break,
            }
        }
        for x in path {
            state.insert(x, State::Done);
        }
    }
}

/// "a -> b -> c -> a" (parent to child) from a ring listed child to parent,
/// starting at the ring's body that comes first in the file.
fn cycle_diag(
    ring: &[&str],
    order: &HashMap<&str, usize>,
    parent_joint: &HashMap<&str, &Item<Joint>>,
) -> Diag {
    let start = (0..ring.len())
        .min_by_key(|&i| order.get(ring[i]).copied().unwrap_or(usize::MAX))
        .unwrap_or(0);
    let mut names: Vec<&str> = ring[start..]
        .iter()
        .chain(&ring[..start])
        .copied()
        .collect();
    names.reverse();
    names.rotate_right(1);
    let first = names.first().copied().unwrap_or_default();
    names.push(first);
    let chain = names.join(" -> ");
    let span = parent_joint
        .get(first)
        .map(|j| j.at("parent", j.value.span))
        .unwrap_or_default();
    Diag::new(
        span,
        format!("joints form a cycle: {chain} (no path to ground)"),
    )
}

/// Coordinate and speed names are the generalized variables: each must be
/// unique and must not clash with a parameter.
fn check_variables(p: &Parsed, errs: &mut Vec<Diag>) {
    let mut seen: HashMap<&str, (&str, &str, Span)> = HashMap::new();
    for (i, j) in p.joints.iter().enumerate() {
        let v = &j.value;
        let derived = p.derived_speed.get(i).copied().unwrap_or(false);
        let speed_span = if derived {
            j.at("coordinate", v.span)
        } else {
            j.at("speed", v.span)
        };
        let vars = [
            (
                "coordinate",
                v.coordinate.as_str(),
                j.at("coordinate", v.span),
            ),
            ("speed", v.speed.as_str(), speed_span),
        ];
        let mut coordinate_clash = false;
        for (role, name, span) in vars {
            if let Some((r0, j0, s0)) = seen.get(name) {
                // A derived speed repeats its coordinate's clash; say it once.
                if role == "speed" && derived && coordinate_clash {
                    continue;
                }
                coordinate_clash = true;
                errs.push(Diag::new(
                    span,
                    format!(
                        "{role} name `{name}` of joint `{}` is already used as the {r0} of joint `{j0}` (at {})",
                        v.name,
                        at(*s0)
                    ),
                ));
                continue;
            }
            seen.insert(name, (role, v.name.as_str(), span));
            if let Some(par) = first_parameter(p, name) {
                errs.push(Diag::new(
                    span,
                    format!(
                        "{role} name `{name}` of joint `{}` clashes with parameter `{name}` (defined at {})",
                        v.name,
                        at(par.span)
                    ),
                ));
            } else if is_builtin(name) {
                errs.push(Diag::new(
                    span,
                    format!("{role} name `{name}` of joint `{}` is reserved", v.name),
                ));
            }
        }
    }
}

fn first_parameter<'a>(p: &'a Parsed, name: &str) -> Option<&'a Parameter> {
    p.parameters.iter().find(|x| x.name == name)
}

/// Mass and inertia must be positive, angles within a full turn, and
/// everything else finite, at the parameter defaults. Expressions with
/// unknown names were reported already.
fn check_physical(p: &Parsed, errs: &mut Vec<Diag>) {
    for q in &p.parameters {
        let angle = q.unit.as_deref().map(Quantity::of_unit) == Some(Quantity::Angle);
        if angle && q.default.abs() > MAX_ANGLE_RAD {
            errs.push(Diag::new(
                q.span,
                format!(
                    "parameter `{}` = {} rad is more than a full turn: numbers are read in \
                     radians ({} degrees would be {:.4})",
                    q.name,
                    q.default,
                    q.default,
                    q.default.to_radians()
                ),
            ));
        }
    }
    let defaults: HashMap<&str, f64> = p
        .parameters
        .iter()
        .rev() // the first of duplicate names wins
        .map(|x| (x.name.as_str(), x.default))
        .collect();
    let lookup = |n: &str| defaults.get(n).copied();
    for (what, e, span) in expressions(p) {
        if what.starts_with("the mass") || what.starts_with("the inertia") {
            continue;
        }
        match e.eval(&lookup) {
            Some(x) if !x.is_finite() => errs.push(Diag::new(
                span,
                format!("{what} is {x} at the parameter defaults (expected a finite number)"),
            )),
            _ => {}
        }
    }
    for b in &p.bodies {
        let v = &b.value;
        for (key, e) in [("mass", &v.mass), ("inertia", &v.inertia)] {
            // Unknown names were reported already.
            let Some(x) = e.eval(&lookup) else { continue };
            if !(x > 0.0 && x.is_finite()) {
                // A single parameter: the number to fix is on its line.
                let source = match e {
                    Expr::Name(n, _) => first_parameter(p, n).map(|q| {
                        format!(
                            " (parameter `{n}`, given at {}:{})",
                            q.span.line, q.span.col
                        )
                    }),
                    _ => None,
                };
                errs.push(Diag::new(
                    b.at(key, v.span),
                    format!(
                        "{key} of body `{}` must be positive, but it is {x} at the parameter defaults{}",
                        v.name,
                        source.unwrap_or_default()
                    ),
                ));
            }
        }
    }
}

/// Bodies in a stable topological order (each after its parent, file order
/// otherwise) and the joints matched so that `joints[i].child == bodies[i]`.
/// Assumes the tree checks passed.
fn tree_order(bodies: &[Item<Body>], joints: &[Item<Joint>]) -> (Vec<Body>, Vec<Joint>) {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    let index: HashMap<&str, usize> = bodies
        .iter()
        .enumerate()
        .map(|(i, b)| (b.value.name.as_str(), i))
        .collect();
    // For each body: its parent joint, and the bodies hanging from it.
    let mut parent_joint: Vec<Option<&Joint>> = vec![None; bodies.len()];
    let mut children: HashMap<&str, Vec<usize>> = HashMap::new();
    for j in joints.iter().map(|j| &j.value) {
        if let Some(&c) = index.get(j.child.as_str()) {
            parent_joint[c] = Some(j);
            children.entry(j.parent.as_str()).or_default().push(c);
        }
    }
    // Kahn's algorithm taking the earliest ready body in file order.
    let mut ready: BinaryHeap<Reverse<usize>> = children
        .get(GROUND)
        .into_iter()
        .flatten()
        .map(|&c| Reverse(c))
        .collect();
    let mut out_b = Vec::with_capacity(bodies.len());
    let mut out_j = Vec::with_capacity(bodies.len());
    while let Some(Reverse(i)) = ready.pop() {
        let (Some(b), Some(j)) = (bodies.get(i), parent_joint.get(i).copied().flatten()) else {
            continue;
        };
        out_b.push(b.value.clone());
        out_j.push(j.clone());
        let kids = children.get(b.value.name.as_str()).into_iter().flatten();
        ready.extend(kids.map(|&c| Reverse(c)));
    }
    (out_b, out_j)
}

/// `; did you mean `x`?` for the closest candidate within a small edit
/// distance, or an empty string.
pub(crate) fn suggestion<'a>(name: &str, candidates: impl Iterator<Item = &'a str>) -> String {
    closest(name, candidates)
        .map(|c| format!("; did you mean `{c}`?"))
        .unwrap_or_default()
}

/// The candidate closest to `name` within a small edit distance (a typo):
/// what "did you mean" offers, for a model's names and for the tables
/// that name them (a settings file's `[model]`).
pub fn closest<'a>(name: &str, candidates: impl Iterator<Item = &'a str>) -> Option<&'a str> {
    let limit = (name.chars().count() / 3).max(1);
    candidates
        .filter(|c| *c != name)
        .map(|c| (edit_distance(name, c), c))
        .filter(|(d, _)| *d <= limit && *d < name.chars().count())
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

/// Levenshtein distance over chars.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (k, cb) in b.iter().enumerate() {
            let cur = row[k + 1];
            row[k + 1] = if ca == *cb {
                prev
            } else {
                1 + prev.min(cur).min(row[k])
            };
            prev = cur;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances() {
        assert_eq!(edit_distance("l_fot", "l_foot"), 1);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
    }

    #[test]
    fn suggestions() {
        let c = ["l_foot", "l_shank", "g"];
        assert_eq!(
            suggestion("l_fot", c.iter().copied()),
            "; did you mean `l_foot`?"
        );
        assert_eq!(suggestion("zzz", c.iter().copied()), "");
    }
}
