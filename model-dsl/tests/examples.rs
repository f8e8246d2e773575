//! The two example model files parse, with spot checks of their values.

use model_dsl::*;
use std::f64::consts::PI;
use std::path::Path;

fn load(rel: &str) -> Model {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(rel);
    match parse_file(&path) {
        Ok(m) => m,
        Err(e) => panic!("{e}"),
    }
}

fn jumper() -> Model {
    load("../jumper/models/jumper.model")
}

fn eval(m: &Model, e: &Expr) -> f64 {
    m.eval_default(e).expect("expression evaluates")
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * (1.0 + b.abs())
}

#[test]
fn jumper_structure() {
    let m = jumper();
    assert_eq!(m.name, "jumper");
    assert_eq!(m.dimension, Dimension::Planar);
    let bodies: Vec<&str> = m.bodies.iter().map(|b| b.name.as_str()).collect();
    assert_eq!(bodies, ["foot", "shank", "thigh", "trunk"]);
    let joints: Vec<&str> = m.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(joints, ["toe", "ankle", "knee", "hip"]);
    for (b, j) in m.bodies.iter().zip(&m.joints) {
        assert_eq!(j.child, b.name);
        assert_eq!(j.kind, JointKind::Revolute);
    }
    let parents: Vec<&str> = m.joints.iter().map(|j| j.parent.as_str()).collect();
    assert_eq!(parents, [GROUND, "foot", "shank", "thigh"]);
    let coords: Vec<&str> = m.joints.iter().map(|j| j.coordinate.as_str()).collect();
    assert_eq!(coords, ["q1", "q2", "q3", "q4"]);
    let speeds: Vec<&str> = m.joints.iter().map(|j| j.speed.as_str()).collect();
    assert_eq!(speeds, ["u1", "u2", "u3", "u4"]);
    let signs: Vec<f64> = m.joints.iter().map(|j| j.sign).collect();
    assert_eq!(signs, [1.0, -1.0, 1.0, -1.0]);
    assert_eq!(m.actuators.len(), 4);
    assert!(
        m.actuators
            .iter()
            .all(|a| a.positive == Positive::Extension)
    );
    assert_eq!(m.actuators[2].joint, "knee");
    let points: Vec<&str> = m.points.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(points, ["toe", "ankle", "knee", "hip", "heel", "head"]);
    assert_eq!(
        m.outputs,
        Outputs {
            com: true,
            com_velocity: true,
            com_jacobian: true,
            com_jdot_u: true,
            points: true,
            body_states: true,
        }
    );
}

#[test]
fn jumper_parameters() {
    let m = jumper();
    assert_eq!(m.parameters.len(), 19);
    let g = &m.parameters[0];
    assert_eq!(g.name, "g");
    assert_eq!(g.default, 9.81);
    assert_eq!(g.unit.as_deref(), Some("m/s^2"));
    assert_eq!(g.description.as_deref(), Some("gravitational acceleration"));
    assert_eq!(g.span, Span { line: 21, col: 11 });
    let i_foot = m.parameters.iter().find(|p| p.name == "i_foot").unwrap();
    assert_eq!(i_foot.unit.as_deref(), Some("kg m^2"));
    assert_eq!(m.parameter_default("m_trunk"), Some(55.767));
    assert_eq!(m.parameter_default("l_head"), Some(0.79));
}

#[test]
fn jumper_values() {
    let m = jumper();
    let phi = 2.743;
    let ankle = &m.joints[1];
    assert_eq!(ankle.name, "ankle");
    assert_eq!(ankle.sign, -1.0);
    assert!(close(eval(&m, &ankle.offset), PI / 2.0 - phi));
    assert!(close(eval(&m, &m.joints[0].offset), phi));
    assert_eq!(eval(&m, &m.joints[2].offset), 0.0);
    assert_eq!(eval(&m, &ankle.location[0]), 0.165);
    assert_eq!(eval(&m, &m.gravity[0]), 0.0);
    assert_eq!(eval(&m, &m.gravity[1]), -9.81);
    let shank = &m.bodies[1];
    assert_eq!(eval(&m, &shank.mass), 7.074);
    assert_eq!(eval(&m, &shank.inertia), 0.136);
    assert_eq!(eval(&m, &shank.com[0]), 0.2597);
    // The heel: (-heel_back cos(phi_foot0), heel_back sin(phi_foot0)), about
    // (0.184, 0.078): 0.2 m behind the toe along the flat foot line.
    let heel = m.points.iter().find(|p| p.name == "heel").unwrap();
    assert_eq!(heel.body, "foot");
    let (x, y) = (eval(&m, &heel.location[0]), eval(&m, &heel.location[1]));
    assert!(close(x, -0.2 * phi.cos()));
    assert!(close(y, 0.2 * phi.sin()));
    assert!((x - 0.184).abs() < 1e-3 && (y - 0.0784).abs() < 1e-3);
}

#[test]
fn double_pendulum() {
    let m = load("../tests/models/double_pendulum.model");
    assert_eq!(m.name, "double_pendulum");
    assert_eq!(m.parameters.len(), 11);
    let bodies: Vec<&str> = m.bodies.iter().map(|b| b.name.as_str()).collect();
    assert_eq!(bodies, ["upper", "lower"]);
    assert_eq!(m.joints[0].name, "shoulder");
    assert!(close(eval(&m, &m.joints[0].offset), -PI / 2.0));
    assert_eq!(m.joints[1].sign, -1.0);
    assert_eq!(eval(&m, &m.joints[1].offset), 0.3);
    assert_eq!(eval(&m, &m.bodies[1].com[1]), -0.03);
    assert_eq!(m.actuators[0].positive, Positive::Flexion);
    assert_eq!(m.actuators[1].positive, Positive::Extension);
    assert_eq!(m.points.len(), 1);
    assert_eq!(eval(&m, &m.points[0].location[0]), 0.9);
    assert!(m.outputs.com_jdot_u);
}

#[test]
fn source_is_the_file_name() {
    let m = parse("model m\nparameter g = 1\ngravity = (0, -g)\nbody b { mass = 1 inertia = 1 com = (0, 0) }\njoint j { parent = ground child = b coordinate = q1 sign = 1 }", "x.model").unwrap();
    assert_eq!(m.source, "x.model");
}
