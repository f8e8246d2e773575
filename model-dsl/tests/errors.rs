//! Every error case of the model format, each with its full first message
//! (exact line:col and text), on small inline models.

use model_dsl::parse;

/// Lines 1-3 of most snippets.
const HEAD: &str = "model m\nparameter g = 9.81\ngravity = (0, -g)\n";
/// A valid body `a` (line 4 after HEAD) and its joint `j` (line 5).
const A: &str = "body a { mass = 1 inertia = 1 com = (0, 0) }\n";
const JA: &str = "joint j { parent = ground child = a coordinate = q1 sign = +1 }\n";

/// The first problem's headline.
fn first(src: &str) -> String {
    match parse(src, "t.model") {
        Ok(_) => panic!("expected an error for:\n{src}"),
        Err(e) => e.headline(),
    }
}

/// Every problem's message with its line:col.
fn all(src: &str) -> Vec<String> {
    match parse(src, "t.model") {
        Ok(_) => panic!("expected an error for:\n{src}"),
        Err(e) => e
            .diagnostics()
            .map(|d| {
                let s = d.span.expect("located");
                format!("{}:{}: {}", s.line, s.col, d.message)
            })
            .collect(),
    }
}

fn with(rest: &str) -> String {
    format!("{HEAD}{rest}")
}

#[test]
fn the_base_snippet_is_valid() {
    let m = parse(&with(&format!("{A}{JA}")), "t.model").unwrap();
    assert_eq!(m.bodies.len(), 1);
}

// ---- syntax ----

#[test]
fn missing_equals_after_parameter_name() {
    assert_eq!(
        first("model m\nparameter g 9.81 [m/s^2]\n"),
        "t.model:2:13: error: expected '=' after parameter name, found number 9.81"
    );
}

#[test]
fn display_has_excerpt_and_caret() {
    let e = parse("model jumper\n\nparameter g 9.81\n", "jumper.model").unwrap_err();
    assert_eq!(
        e.to_string(),
        "jumper.model:3:13: error: expected '=' after parameter name, found number 9.81\n  \
         |\n3 | parameter g 9.81\n  |             ^"
    );
}

#[test]
fn caret_follows_tabs() {
    let e = parse("model m\n\tparameter\tg 1\n", "t.model").unwrap_err();
    assert_eq!(
        e.to_string(),
        "t.model:2:14: error: expected '=' after parameter name, found number 1\n  \
         |\n2 | \tparameter\tg 1\n  | \t         \t  ^"
    );
}

#[test]
fn model_must_come_first() {
    assert_eq!(
        first("parameter g = 1\n"),
        "t.model:1:1: error: expected `model NAME` at the start of the file, found name `parameter`"
    );
    assert_eq!(
        first(""),
        "t.model:1:1: error: expected `model NAME` at the start of the file, found end of file"
    );
    assert_eq!(
        first("model m\nmodel n\n"),
        "t.model:2:1: error: duplicate `model` declaration (the model was named at 1:7)"
    );
}

#[test]
fn spatial_is_not_supported_yet() {
    assert_eq!(
        first("model m\nspatial\n"),
        "t.model:2:1: error: spatial models are not supported yet (only planar)"
    );
}

#[test]
fn parameter_default_must_be_a_number() {
    assert_eq!(
        first("model m\nparameter g = 2 * 3\n"),
        "t.model:2:17: error: the default of parameter `g` must be a plain number (no expressions), found '*'"
    );
    assert_eq!(
        first("model m\nparameter g = x\n"),
        "t.model:2:15: error: expected a number as the default of parameter `g`, found name `x`"
    );
    let m = parse(
        &format!("model m\nparameter g = -9.81 \"no unit\"\ngravity = (0, g)\n{A}{JA}"),
        "t.model",
    )
    .unwrap();
    assert_eq!(m.parameters[0].default, -9.81);
    assert_eq!(m.parameters[0].unit, None);
}

#[test]
fn unknown_item() {
    assert_eq!(
        first("model m\nbodies a {}\n"),
        "t.model:2:1: error: expected an item (parameter, gravity, body, joint, actuator, point or output), found name `bodies`"
    );
}

#[test]
fn unclosed_things() {
    assert_eq!(
        first(&with("body a { mass = 1 inertia = 1 com = (0, 0 }\n")),
        "t.model:4:43: error: expected ')' to close `com` of body `a` (x, y) (opened at 4:37), found '}'"
    );
    assert_eq!(
        first(&with("body a { mass = 1 inertia = 1 com = (0, 0)\n")),
        "t.model:5:1: error: expected '}' to close body `a` (opened at 4:8), found end of file"
    );
    // The next item, not a key: the `}` before it is missing.
    assert_eq!(
        first(&with(&format!(
            "body a {{ mass = 1 inertia = 1 com = (0, 0)
{JA}"
        ))),
        "t.model:5:1: error: expected '}' to close body `a` (opened at 4:8), found name `joint`"
    );
    // A key of the block missing its `=` is that key's error.
    let actuator = "actuator k { joint j positive = extension }\n";
    assert_eq!(
        first(&with(&format!("{A}{JA}{actuator}"))),
        "t.model:6:20: error: expected '=' after key `joint`, found name `j`"
    );
    // A point's `body = ...` key is a key, not the next item.
    let point = "point p { body = a at = (0, 0) }\n";
    assert!(parse(&with(&format!("{A}{JA}{point}")), "t.model").is_ok());
    assert_eq!(
        first(&with("parameter x = 1 [m \"desc\"\n")),
        "t.model:4:17: error: unterminated unit: expected ']'"
    );
    assert_eq!(
        first(&with("parameter x = 1 [m] \"desc\n")),
        "t.model:4:21: error: unterminated string: expected '\"'"
    );
}

#[test]
fn bad_characters_and_expressions() {
    assert_eq!(
        first(&with("body a { mass = 1 inertia = 1 com = (0, 0) } @\n")),
        "t.model:4:46: error: unexpected character '@'"
    );
    assert_eq!(
        first(&with("body a { mass = 1 inertia = 1 com = (0, tan(1)) }\n")),
        "t.model:4:41: error: unknown function `tan` (expected sin, cos or sqrt)"
    );
    assert_eq!(
        first(&with("body a { mass = 1 inertia = 2^0.5 com = (0, 0) }\n")),
        "t.model:4:31: error: expected an integer exponent after '^', found number 0.5"
    );
    assert_eq!(
        first(&with("body a { mass = 1 * inertia = 1 com = (0, 0) }\n")),
        "t.model:4:21: error: expected an expression, found key `inertia`"
    );
}

// ---- blocks ----

/// A misspelt key is named as what it was meant to be, and not reported
/// as a missing key first; an unknown key that is no typo leaves the
/// missing one reported.
#[test]
fn unknown_key() {
    assert_eq!(
        all(&with(&format!(
            "body a {{ mass = 1 inertia = 1 cm = (0, 0) }}\n{JA}"
        ))),
        ["4:31: unknown key `cm` in body `a` (expected mass, inertia or com); did you mean `com`?"]
    );
    assert_eq!(
        all(&with(&format!(
            "body a {{ mass = 1 inertai = 1 com = (0, 0) }}\n{JA}"
        ))),
        [
            "4:19: unknown key `inertai` in body `a` (expected mass, inertia or com); did you mean `inertia`?"
        ]
    );
    assert_eq!(
        all(&with(&format!(
            "body a {{ mass = 1 inertia = 1 position = (0, 0) }}\n{JA}"
        ))),
        [
            "4:6: body `a` is missing required key `com`",
            "4:31: unknown key `position` in body `a` (expected mass, inertia or com)",
        ]
    );
}

#[test]
fn missing_required_key() {
    assert_eq!(
        first(&with(&format!("body a {{ mass = 1 com = (0, 0) }}\n{JA}"))),
        "t.model:4:6: error: body `a` is missing required key `inertia`"
    );
    assert_eq!(
        first(&with(&format!(
            "{A}joint j {{ parent = ground child = a sign = +1 }}\n"
        ))),
        "t.model:5:7: error: joint `j` is missing required key `coordinate`"
    );
}

#[test]
fn duplicate_key() {
    assert_eq!(
        first(&with(&format!(
            "body a {{ mass = 1 mass = 2 inertia = 1 com = (0, 0) }}\n{JA}"
        ))),
        "t.model:4:19: error: duplicate key `mass` in body `a` (first given at 4:17)"
    );
}

#[test]
fn sign_must_be_unit() {
    let joint = "joint j { parent = ground child = a coordinate = q1 sign = 2 }\n";
    assert_eq!(
        first(&with(&format!("{A}{joint}"))),
        "t.model:5:60: error: sign must be +1 or -1, found 2"
    );
    let joint = "joint j { parent = ground child = a coordinate = q1 sign = -0.5 }\n";
    assert_eq!(
        first(&with(&format!("{A}{joint}"))),
        "t.model:5:60: error: sign must be +1 or -1, found -0.5"
    );
}

#[test]
fn bad_joint_type_and_positive() {
    let joint = "joint j { type = prismatic parent = ground child = a coordinate = q1 sign = 1 }\n";
    assert_eq!(
        first(&with(&format!("{A}{joint}"))),
        "t.model:5:18: error: unsupported joint type `prismatic` (expected revolute)"
    );
    let act = "actuator t { joint = j positive = up }\n";
    assert_eq!(
        first(&with(&format!("{A}{JA}{act}"))),
        "t.model:6:35: error: expected extension or flexion for `positive`, found `up`"
    );
}

#[test]
fn unknown_output() {
    assert_eq!(
        first(&with(&format!("{A}{JA}output com, pionts\n"))),
        "t.model:6:13: error: unknown output `pionts`; did you mean `points`? (expected com, com_velocity, com_jacobian, com_jdot_u, points or body_states)"
    );
}

// ---- names ----

#[test]
fn unknown_parameter_with_suggestion() {
    let body = "body a { mass = m_a inertia = 1 com = (0, 0) }\nparameter m_b = 1\n";
    assert_eq!(
        first(&with(&format!("{body}{JA}"))),
        "t.model:4:17: error: unknown parameter `m_a` in the mass of body `a`; did you mean `m_b`?"
    );
    let body = "body a { mass = 1 inertia = 1 com = (zzz, 0) }\n";
    assert_eq!(
        first(&with(&format!("{body}{JA}"))),
        "t.model:4:38: error: unknown parameter `zzz` in the com of body `a`"
    );
}

#[test]
fn coordinate_in_expression() {
    let body = "body a { mass = 1 inertia = 1 com = (q1, 0) }\n";
    assert_eq!(
        first(&with(&format!("{body}{JA}"))),
        "t.model:4:38: error: `q1` in the com of body `a` is the coordinate of joint `j`: expressions are constant and may use only parameters"
    );
    let point = "point p { body = a at = (0, 2 * u1) }\n";
    assert_eq!(
        first(&with(&format!("{A}{JA}{point}"))),
        "t.model:6:33: error: `u1` in `at` of point `p` is the speed of joint `j`: expressions are constant and may use only parameters"
    );
}

#[test]
fn unknown_bodies_and_joints() {
    let joint = "joint j { parent = grund child = a coordinate = q1 sign = +1 }\n";
    assert_eq!(
        first(&with(&format!("{A}{joint}"))),
        "t.model:5:20: error: unknown body `grund` as parent of joint `j`; did you mean `ground`?"
    );
    let joint = "joint j { parent = ground child = b coordinate = q1 sign = +1 }\n";
    assert_eq!(
        all(&with(&format!("{A}{joint}"))),
        [
            "4:6: body `a` has no parent joint (no joint has `child = a`)",
            "5:35: unknown body `b` as child of joint `j`",
        ]
    );
    let rest = "actuator t { joint = jj positive = extension }\npoint p { body = b at = (1, 0) }\n";
    assert_eq!(
        all(&with(&format!("{A}{JA}{rest}"))),
        [
            "6:22: unknown joint `jj` in actuator `t`; did you mean `j`?",
            "7:18: unknown body `b` in point `p`",
        ]
    );
    let joint = "joint j { parent = ground child = ground coordinate = q1 sign = +1 }\n";
    assert_eq!(
        first(&with(&format!("{A}{joint}"))),
        "t.model:4:6: error: body `a` has no parent joint (no joint has `child = a`)"
    );
    assert_eq!(
        all(&with(&format!("{A}{joint}")))[1],
        "5:35: joint `j` has ground as its child: the child must be a body"
    );
}

#[test]
fn duplicate_names() {
    assert_eq!(
        first(&with(&format!("{A}{JA}parameter g = 1\n"))),
        "t.model:6:11: error: duplicate parameter `g` (first defined at 2:11)"
    );
    assert_eq!(
        first(&with(&format!("{A}{JA}{A}"))),
        "t.model:6:6: error: duplicate body `a` (first defined at 4:6)"
    );
    let rest = "actuator t { joint = j positive = extension }\nactuator t { joint = j positive = flexion }\n\
                point p { body = a at = (1, 0) }\npoint p { body = ground at = (1, 0) }\n";
    assert_eq!(
        all(&with(&format!("{A}{JA}{rest}"))),
        [
            "7:10: duplicate actuator `t` (first defined at 6:10)",
            "9:7: duplicate point `p` (first defined at 8:7)",
        ]
    );
    let joint2 = "joint j { parent = a child = b coordinate = q2 sign = +1 }\n";
    let b = "body b { mass = 1 inertia = 1 com = (0, 0) }\n";
    assert_eq!(
        first(&with(&format!("{A}{b}{JA}{joint2}"))),
        "t.model:7:7: error: duplicate joint `j` (first defined at 6:7)"
    );
}

#[test]
fn reserved_names() {
    assert_eq!(
        first(&with(&format!("{A}{JA}parameter pi = 3\n"))),
        "t.model:6:11: error: parameter name `pi` is reserved (a built-in constant or function)"
    );
}

// ---- tree structure ----

#[test]
fn body_without_parent() {
    let b = "body b { mass = 1 inertia = 1 com = (0, 0) }\n";
    assert_eq!(
        first(&with(&format!("{A}{b}{JA}"))),
        "t.model:5:6: error: body `b` has no parent joint (no joint has `child = b`)"
    );
}

#[test]
fn body_with_two_parents() {
    let k = "joint k { parent = ground child = a coordinate = q2 sign = +1 }\n";
    assert_eq!(
        first(&with(&format!("{A}{JA}{k}"))),
        "t.model:6:35: error: body `a` has two parent joints: `j` (at 5:7) and `k`"
    );
}

#[test]
fn body_is_its_own_parent() {
    let j = "joint j { parent = a child = a coordinate = q1 sign = +1 }\n";
    assert_eq!(
        first(&with(&format!("{A}{j}"))),
        "t.model:5:20: error: joint `j` connects body `a` to itself (a cycle)"
    );
}

#[test]
fn cycle_through_joints() {
    let bodies: String = ["a", "b", "c"]
        .iter()
        .map(|n| format!("body {n} {{ mass = 1 inertia = 1 com = (0, 0) }}\n"))
        .collect();
    let joints = "joint j { parent = c child = a coordinate = q1 sign = +1 }\n\
                  joint k { parent = a child = b coordinate = q2 sign = +1 }\n\
                  joint l { parent = b child = c coordinate = q3 sign = +1 }\n";
    assert_eq!(
        all(&with(&format!("{bodies}{joints}"))),
        ["7:20: joints form a cycle: a -> b -> c -> a (no path to ground)"]
    );
}

// ---- generalized variables ----

#[test]
fn coordinate_used_twice() {
    let b = "body b { mass = 1 inertia = 1 com = (0, 0) }\n";
    let k = "joint k { parent = a child = b coordinate = q1 sign = +1 }\n";
    assert_eq!(
        all(&with(&format!("{A}{b}{JA}{k}"))),
        [
            "7:45: coordinate name `q1` of joint `k` is already used as the coordinate of joint `j` (at 6:50)"
        ]
    );
}

#[test]
fn speed_used_twice() {
    let j = "joint j { parent = ground child = a coordinate = q1 speed = q1 sign = +1 }\n";
    assert_eq!(
        first(&with(&format!("{A}{j}"))),
        "t.model:5:61: error: speed name `q1` of joint `j` is already used as the coordinate of joint `j` (at 5:50)"
    );
}

#[test]
fn coordinate_clashes_with_parameter() {
    let j = "joint j { parent = ground child = a coordinate = g sign = +1 }\n";
    assert_eq!(
        first(&with(&format!("{A}{j}"))),
        "t.model:5:50: error: coordinate name `g` of joint `j` clashes with parameter `g` (defined at 2:11)"
    );
}

#[test]
fn default_speed_names() {
    let j = "joint j { parent = ground child = a coordinate = theta sign = -1 }\n";
    let m = parse(&with(&format!("{A}{j}")), "t.model").unwrap();
    assert_eq!(m.joints[0].speed, "u_theta");
    let m = parse(&with(&format!("{A}{JA}")), "t.model").unwrap();
    assert_eq!(m.joints[0].speed, "u1");
    assert_eq!(m.joints[0].offset, model_dsl::Expr::Number(0.0));
    assert_eq!(
        m.joints[0].location,
        [model_dsl::Expr::Number(0.0), model_dsl::Expr::Number(0.0)]
    );
}

// ---- values and required items ----

#[test]
fn non_positive_mass_and_inertia() {
    let body = "body a { mass = -g inertia = 0 com = (0, 0) }\n";
    assert_eq!(
        all(&with(&format!("{body}{JA}"))),
        [
            "4:17: mass of body `a` must be positive, but it is -9.81 at the parameter defaults",
            "4:30: inertia of body `a` must be positive, but it is 0 at the parameter defaults",
        ]
    );
}

/// A unit is never converted: one that is not SI is an error, not 48.5 m
/// of thigh.
#[test]
fn a_unit_that_is_not_si_is_an_error() {
    let src = format!("{HEAD}parameter l = 48.5 [cm] \"thigh\"\n{A}{JA}");
    assert_eq!(
        all(&src),
        [
            "4:20: unit [cm] of parameter `l` is not SI (`cm`): units are not converted, and every number is read in m, kg, s and rad (48.5 cm is 0.485 [m])"
        ]
    );
    let inertia = format!("{HEAD}parameter i = 1 [g cm^2]\n{A}{JA}");
    assert!(all(&inertia)[0].contains("(`g`)"));
    assert!(all(&inertia)[0].ends_with("(1 g is 0.001 [kg])"));
    // The hint converts the number itself when it can: 157 degrees is not 48.5 cm.
    let angle = format!("{HEAD}parameter phi = 157 [deg]\n{A}{JA}");
    assert!(
        all(&angle)[0].ends_with("(157 deg is 2.74017 [rad])"),
        "{:?}",
        all(&angle)
    );
    // A small number is not rounded to 0.
    let tiny = format!("{HEAD}parameter gap = 0.0001 [mm]\n{A}{JA}");
    assert!(
        all(&tiny)[0].ends_with("(0.0001 mm is 0.0000001 [m])"),
        "{:?}",
        all(&tiny)
    );
    let si = format!("{HEAD}parameter i = 1 [kg m^2]\nparameter w = 2 [rad/s]\n{A}{JA}");
    assert!(parse(&si, "t.model").is_ok());
}

/// A decimal comma and a unit without brackets are named as such, not as
/// a strange next item.
#[test]
fn a_decimal_comma_and_a_bare_unit_say_what_they_are() {
    assert_eq!(
        first(&format!("{HEAD}parameter m = 16,944 [kg]\n{A}{JA}")),
        "t.model:4:17: error: the default of parameter `m` is followed by ',': write decimals with a point (16.944, not 16,944)"
    );
    assert_eq!(
        first(&format!("{HEAD}parameter m = 16.944 kg\n{A}{JA}")),
        "t.model:4:22: error: `kg` after the default of parameter `m`: a unit goes in brackets, [kg]"
    );
    // The next item straight after a default is fine, and a misspelt one
    // on the next line is the item's error.
    assert!(parse(&format!("{HEAD}parameter m = 2\n{A}{JA}"), "t.model").is_ok());
    assert!(first(&format!("{HEAD}parameter m = 2\nbodies a {{}}\n")).contains("expected an item"));
}

/// A bad number held in a parameter: the message gives the parameter's
/// line, where the number is.
#[test]
fn a_non_positive_parameter_is_named_with_its_line() {
    let src = format!(
        "{HEAD}parameter m_a = -2 [kg]\nbody a {{ mass = m_a inertia = 1 com = (0, 0) }}\n{JA}"
    );
    assert_eq!(
        all(&src),
        [
            "5:17: mass of body `a` must be positive, but it is -2 at the parameter defaults (parameter `m_a`, given at 4:11)"
        ]
    );
}

#[test]
fn non_finite_values() {
    let point = "point p { body = a at = (1/0, 0) }\n";
    assert_eq!(
        first(&with(&format!("{A}{JA}{point}"))),
        "t.model:6:25: error: `at` of point `p` is inf at the parameter defaults (expected a finite number)"
    );
}

#[test]
fn gravity_missing() {
    assert_eq!(
        first(&format!("model m\n{A}{JA}")),
        "t.model:1:7: error: model `m` has no gravity: expected `gravity = (gx, gy)`"
    );
}

#[test]
fn no_bodies() {
    assert_eq!(
        first(HEAD),
        "t.model:1:7: error: model `m` has no bodies: expected at least one `body NAME { ... }`"
    );
}

#[test]
fn several_errors_in_file_order() {
    let src = with("body a { mass = 0 inertia = 1 com = (0, 0) }\nparameter g = 1\n");
    let e = parse(&src, "t.model").unwrap_err();
    assert_eq!(
        e.diagnostics()
            .map(|d| d.message.as_str())
            .collect::<Vec<_>>(),
        [
            "body `a` has no parent joint (no joint has `child = a`)",
            "mass of body `a` must be positive, but it is 0 at the parameter defaults",
            "duplicate parameter `g` (first defined at 2:11)",
        ]
    );
    assert!(e.to_string().ends_with("3 errors in t.model"));
}

#[test]
fn unreadable_file() {
    let e = model_dsl::parse_file(std::path::Path::new("/nonexistent/x.model")).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("/nonexistent/x.model: error: cannot read model file: "),
        "{e}"
    );
    assert_eq!(e.span(), None);
}

#[test]
fn topological_order_keeps_file_order_otherwise() {
    // Bodies written child-first; two branches off ground.
    let src = with(
        "body c { mass = 1 inertia = 1 com = (0, 0) }\n\
         body b { mass = 1 inertia = 1 com = (0, 0) }\n\
         body a { mass = 1 inertia = 1 com = (0, 0) }\n\
         body d { mass = 1 inertia = 1 com = (0, 0) }\n\
         joint jc { parent = b child = c coordinate = q3 sign = 1 }\n\
         joint jd { parent = ground child = d coordinate = q4 sign = 1 }\n\
         joint ja { parent = ground child = a coordinate = q1 sign = 1 }\n\
         joint jb { parent = a child = b coordinate = q2 sign = 1 }\n",
    );
    let m = parse(&src, "t.model").unwrap();
    let bodies: Vec<&str> = m.bodies.iter().map(|b| b.name.as_str()).collect();
    assert_eq!(bodies, ["a", "b", "c", "d"]);
    let joints: Vec<&str> = m.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(joints, ["ja", "jb", "jc", "jd"]);
}

#[test]
fn duplicate_gravity_and_dimension() {
    assert_eq!(
        first(&format!("{HEAD}gravity = (0, 0)\n{A}{JA}")),
        "t.model:4:1: error: duplicate gravity (first given at 3:11)"
    );
    assert_eq!(
        first("model m\nplanar\nplanar\n"),
        "t.model:3:1: error: duplicate dimension (first given at 2:1)"
    );
}

#[test]
fn function_and_power_syntax() {
    let body = |mass: &str| {
        with(&format!(
            "body a {{ mass = {mass} inertia = 1 com = (0, 0) }}\n{JA}"
        ))
    };
    assert_eq!(
        first(&body("sin + 1")),
        "t.model:4:21: error: expected '(' after function `sin`, found '+'"
    );
    assert_eq!(
        first(&body("g^2^2")),
        "t.model:4:20: error: chained '^' is ambiguous: use parentheses, e.g. (x^2)^3"
    );
    assert_eq!(
        first(&body("(g")),
        "t.model:4:20: error: expected ')' to close the '(' at 4:17, found name `inertia`"
    );
    let m = parse(&body("(g/9.81)^2 * sqrt(4) - -1"), "t.model").unwrap();
    assert_eq!(m.eval_default(&m.bodies[0].mass), Some(3.0));
}

#[test]
fn too_deep_nesting() {
    let deep = format!("model m\ngravity = ({}", "(".repeat(200));
    assert_eq!(
        first(&deep),
        "t.model:2:76: error: expression nested too deeply (more than 64 levels)"
    );
}

/// An angle beyond a full turn is degrees typed where radians belong,
/// however its unit is spelt; one within a turn, of either sign, is fine.
#[test]
fn an_angle_beyond_a_full_turn_is_an_error() {
    for unit in ["rad", "radians"] {
        let src = format!("{HEAD}parameter phi = 157 [{unit}]\n{A}{JA}");
        assert_eq!(
            all(&src),
            [
                "4:11: parameter `phi` = 157 rad is more than a full turn: numbers are read in radians (157 degrees would be 2.7402)"
            ]
        );
    }
    let within = format!("{HEAD}parameter phi = -6.2 [rad]\nparameter w = 157 [rad/s]\n{A}{JA}");
    assert!(parse(&within, "t.model").is_ok());
}

/// A missing `)` is named with the `(` it should close: the error itself
/// is at the next token, often on the next line.
#[test]
fn an_unclosed_parenthesis_names_where_it_opened() {
    let src = format!("{HEAD}body a {{ mass = 1 inertia = 1 com = (0.1, 0\n}}\n{JA}");
    assert_eq!(
        first(&src),
        "t.model:5:1: error: expected ')' to close `com` of body `a` (x, y) (opened at 4:37), found '}'"
    );
    let src = format!("{HEAD}body a {{ mass = (1 + 2 inertia = 1 com = (0, 0) }}\n{JA}");
    assert!(
        first(&src).contains("')' to close the '(' at 4:17"),
        "{}",
        first(&src)
    );
}
