//! The parsed and validated model: plain data, no behaviour beyond evaluation
//! of parameter expressions. The code generator consumes this.

/// Where something was written: 1-based line and column in the model file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Span {
    pub line: usize,
    pub col: usize,
}

/// Built-in functions allowed in expressions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Func {
    Sin,
    Cos,
    Sqrt,
}

/// A constant expression over named parameters (time-invariant: no coordinates).
#[derive(Debug, Clone, PartialEq)]
pub enum Expr {
    Number(f64),
    /// A parameter name, or the constant `pi`.
    Name(String, Span),
    Neg(Box<Expr>),
    Add(Box<Expr>, Box<Expr>),
    Sub(Box<Expr>, Box<Expr>),
    Mul(Box<Expr>, Box<Expr>),
    Div(Box<Expr>, Box<Expr>),
    /// Power with an integer exponent (`x^2`).
    Pow(Box<Expr>, i32),
    Call(Func, Box<Expr>),
}

impl Expr {
    /// Evaluates with `lookup` giving each parameter's value (`pi` is built in).
    /// Returns `None` if a name is unknown.
    pub fn eval(&self, lookup: &dyn Fn(&str) -> Option<f64>) -> Option<f64> {
        Some(match self {
            Expr::Number(x) => *x,
            Expr::Name(n, _) if n == "pi" => std::f64::consts::PI,
            Expr::Name(n, _) => lookup(n)?,
            Expr::Neg(a) => -a.eval(lookup)?,
            Expr::Add(a, b) => a.eval(lookup)? + b.eval(lookup)?,
            Expr::Sub(a, b) => a.eval(lookup)? - b.eval(lookup)?,
            Expr::Mul(a, b) => a.eval(lookup)? * b.eval(lookup)?,
            Expr::Div(a, b) => a.eval(lookup)? / b.eval(lookup)?,
            Expr::Pow(a, k) => a.eval(lookup)?.powi(*k),
            Expr::Call(Func::Sin, a) => a.eval(lookup)?.sin(),
            Expr::Call(Func::Cos, a) => a.eval(lookup)?.cos(),
            Expr::Call(Func::Sqrt, a) => a.eval(lookup)?.sqrt(),
        })
    }

    /// Every parameter name the expression refers to (not `pi`), with its span.
    pub fn names(&self, out: &mut Vec<(String, Span)>) {
        match self {
            Expr::Number(_) => {}
            Expr::Name(n, s) => {
                if n != "pi" {
                    out.push((n.clone(), *s))
                }
            }
            Expr::Neg(a) | Expr::Pow(a, _) | Expr::Call(_, a) => a.names(out),
            Expr::Add(a, b) | Expr::Sub(a, b) | Expr::Mul(a, b) | Expr::Div(a, b) => {
                a.names(out);
                b.names(out)
            }
        }
    }
}

/// A 2-D vector of expressions, components in some frame.
pub type Vec2 = [Expr; 2];

/// The kinematic setting. Only planar models are supported now; the keyword
/// leaves room for `spatial`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Dimension {
    #[default]
    Planar,
}

/// A named, user-changeable number with its default, unit and description.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    pub name: String,
    pub default: f64,
    pub unit: Option<String>,
    pub description: Option<String>,
    pub span: Span,
}

/// A rigid body. Its frame has its origin at the body's joint (the point where
/// it hangs on its parent); `com` is the mass centre in that frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    pub name: String,
    pub mass: Expr,
    /// Central moment of inertia about the z axis through the mass centre.
    pub inertia: Expr,
    /// Mass-centre offset in the body frame (x, y).
    pub com: Vec2,
    pub span: Span,
}

/// Joint kinds. Planar revolute joints rotate about z.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    Revolute,
}

/// The name of the fixed frame every tree hangs from.
pub const GROUND: &str = "ground";

/// A joint connecting `child` to `parent` (a body or `ground`).
///
/// The child frame's origin is at `location` (parent-frame coordinates) and its
/// orientation relative to the parent frame is `offset + sign * coordinate`.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    pub parent: String,
    pub child: String,
    pub location: Vec2,
    pub offset: Expr,
    /// Name of the generalized coordinate (a joint angle, rad).
    pub coordinate: String,
    /// Name of the generalized speed (u = q').
    pub speed: String,
    /// +1 or -1: which rotation sense of the child is positive for the coordinate.
    pub sign: f64,
    pub span: Span,
}

/// Which rotation sense a positive actuator torque has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Positive {
    /// Positive torque drives the joint coordinate toward positive values (flexion).
    Flexion,
    /// Positive torque drives the joint coordinate toward negative values: the
    /// generalized force on the joint's own coordinate is -T.
    Extension,
}

/// A net joint torque actuator.
#[derive(Debug, Clone, PartialEq)]
pub struct Actuator {
    pub name: String,
    pub joint: String,
    pub positive: Positive,
    pub span: Span,
}

/// A named point fixed in a body (or ground), for drawing, contact and output.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    pub name: String,
    pub body: String,
    pub location: Vec2,
    pub span: Span,
}

/// Which extra outputs to generate besides M, c, g and the actuator map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Outputs {
    /// Whole-body mass centre position.
    pub com: bool,
    /// Mass-centre velocity.
    pub com_velocity: bool,
    /// Mass-centre Jacobian d(com)/dq.
    pub com_jacobian: bool,
    /// The Jacobian-rate term (dJ/dt) u of the mass-centre acceleration.
    pub com_jdot_u: bool,
    /// Positions of the named points (and joint centres).
    pub points: bool,
    /// Each body's mass-centre position and velocity, angle and angular velocity.
    pub body_states: bool,
}

impl Outputs {
    /// The output names, in the order the `output` item documents them.
    pub const NAMES: [&'static str; 6] = [
        "com",
        "com_velocity",
        "com_jacobian",
        "com_jdot_u",
        "points",
        "body_states",
    ];

    /// Each output's name (in [`Outputs::NAMES`] order) and whether it is
    /// asked for.
    pub fn by_name(&self) -> [(&'static str, bool); 6] {
        let o = *self;
        let on = [
            o.com,
            o.com_velocity,
            o.com_jacobian,
            o.com_jdot_u,
            o.points,
            o.body_states,
        ];
        std::array::from_fn(|i| (Self::NAMES[i], on[i]))
    }

    /// The switch of the output called `name`; `None` for a name that is
    /// not an output.
    pub fn switch_mut(&mut self, name: &str) -> Option<&mut bool> {
        match name {
            "com" => Some(&mut self.com),
            "com_velocity" => Some(&mut self.com_velocity),
            "com_jacobian" => Some(&mut self.com_jacobian),
            "com_jdot_u" => Some(&mut self.com_jdot_u),
            "points" => Some(&mut self.points),
            "body_states" => Some(&mut self.body_states),
            _ => None,
        }
    }
}

/// A whole validated model. Bodies are in topological order (every body after
/// its parent) and `joints[i]` is the joint whose child is `bodies[i]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    pub name: String,
    /// The file the model was read from (for messages and generated headers).
    pub source: String,
    pub dimension: Dimension,
    pub parameters: Vec<Parameter>,
    pub gravity: Vec2,
    /// Where `gravity` is given.
    pub gravity_span: Span,
    pub bodies: Vec<Body>,
    pub joints: Vec<Joint>,
    pub actuators: Vec<Actuator>,
    pub points: Vec<Point>,
    pub outputs: Outputs,
    /// Where the first `output` item is, if there is one.
    pub output_span: Option<Span>,
}

impl Model {
    /// The default value of parameter `name`.
    pub fn parameter_default(&self, name: &str) -> Option<f64> {
        self.parameters
            .iter()
            .find(|p| p.name == name)
            .map(|p| p.default)
    }

    /// Evaluates an expression with the parameters at their defaults.
    pub fn eval_default(&self, e: &Expr) -> Option<f64> {
        e.eval(&|n| self.parameter_default(n))
    }

    /// Index of the body called `name`, `None` for ground or unknown.
    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == name)
    }
}

#[cfg(test)]
mod tests {
    use super::Outputs;

    /// The names, the switches and `by_name` agree: each name turns on its
    /// own output and no other.
    #[test]
    fn each_output_name_switches_its_own_output() {
        for (i, name) in Outputs::NAMES.iter().enumerate() {
            let mut o = Outputs::default();
            *o.switch_mut(name).expect("a name of an output") = true;
            let on: Vec<bool> = o.by_name().iter().map(|&(_, on)| on).collect();
            let expect: Vec<bool> = (0..Outputs::NAMES.len()).map(|j| j == i).collect();
            assert_eq!(on, expect, "{name}");
            assert_eq!(o.by_name()[i].0, *name);
        }
        assert!(Outputs::default().switch_mut("comm").is_none());
    }
}
