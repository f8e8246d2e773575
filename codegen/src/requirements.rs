//! What a program written against the generated code needs of its model.
//!
//! A valid model file may still not fit the program that uses its
//! equations: the jumper lab is written for four joints (toe, ankle, knee,
//! hip) with one extension-positive actuator each, six named points in a
//! fixed order and every output. A model with a fifth body generates
//! fine, and then the lab fails to compile with dozens of nalgebra
//! dimension errors; swapped points build and draw a garbled figure.
//! Checking the program's requirements in the build script, before
//! generating, turns both into one message at the model file's line.

use model_dsl::{Expr, Model, Positive, Quantity, Span};

/// The structure a program needs: checked by [`check`].
#[derive(Debug, Clone, Copy)]
pub struct Requirements<'a> {
    /// Who needs it, for the message ("the jumper lab").
    pub program: &'a str,
    /// The joints, exactly these and in this order.
    pub joints: &'a [&'a str],
    /// One actuator per joint, in joint order, positive in extension.
    pub actuated_in_extension: bool,
    /// The named points the program reads: these first, in this order
    /// (more may follow).
    pub points: &'a [&'a str],
    /// Every `output` ([`model_dsl::Outputs::NAMES`]).
    pub all_outputs: bool,
    /// Gravity straight down, `gravity = (0, -g)`, its magnitude the
    /// parameter of this name with a positive default: the program reads
    /// the parameter itself (the body weight, the ground reaction).
    pub gravity_down: Option<&'a str>,
    /// Every length parameter (`[m]`) has a positive default: the program
    /// reads them as segment dimensions (a negative shank would build and
    /// draw a jumper folded through its own foot).
    pub positive_lengths: bool,
    /// Where to read about changing the structure (a file of the program).
    pub see: &'a str,
}

/// Checks `model` against `req`; the error is one `file:line:col: message`
/// per unmet requirement.
pub fn check(model: &Model, req: &Requirements) -> Result<(), String> {
    let mut errors = Vec::new();
    let at = |span: Span| format!("{}:{}:{}", model.source, span.line, span.col);
    let whole = || format!("{}:1:1", model.source);
    let needs = |what: &str, found: &str| {
        format!(
            "{} needs {what}; this model has {found}. A different structure needs the \
             program changed too (see {}).",
            req.program, req.see
        )
    };

    let joints: Vec<&str> = model.joints.iter().map(|j| j.name.as_str()).collect();
    if joints != req.joints {
        let spans: Vec<Span> = model.joints.iter().map(|j| j.span).collect();
        let place = place_of_difference(&joints, req.joints, &spans).map_or_else(whole, at);
        errors.push(format!(
            "{place}: error: {}",
            needs(
                &format!("the joints {} in this order", list(req.joints)),
                &list(&joints)
            )
        ));
    }

    if req.actuated_in_extension {
        let wanted: Vec<&str> = req.joints.to_vec();
        let actuated: Vec<&str> = model.actuators.iter().map(|a| a.joint.as_str()).collect();
        if actuated != wanted {
            let place = model
                .actuators
                .iter()
                .zip(&wanted)
                .find(|(a, w)| a.joint != **w)
                .map(|(a, _)| a)
                .or(model.actuators.get(wanted.len()))
                .or(model.actuators.last())
                .map_or_else(whole, |a| at(a.span));
            errors.push(format!(
                "{place}: error: {}",
                needs(
                    &format!("one actuator on each of {}, in this order", list(&wanted)),
                    &format!("actuators on {}", list(&actuated))
                )
            ));
        }
        for a in &model.actuators {
            if a.positive != Positive::Extension {
                errors.push(format!(
                    "{}: error: {} needs every actuator positive in extension (its settings \
                     files give torques that way); actuator `{}` is positive in flexion",
                    at(a.span),
                    req.program,
                    a.name
                ));
            }
        }
    }

    let points: Vec<&str> = model.points.iter().map(|p| p.name.as_str()).collect();
    if !points.starts_with(req.points) {
        let spans: Vec<Span> = model.points.iter().map(|p| p.span).collect();
        let place = place_of_difference(&points, req.points, &spans).map_or_else(whole, at);
        errors.push(format!(
            "{place}: error: {}",
            needs(
                &format!(
                    "the points {} first, in this order (more may follow)",
                    list(req.points)
                ),
                &list(&points)
            )
        ));
    }

    let missing: Vec<&str> = model
        .outputs
        .by_name()
        .iter()
        .filter(|(_, on)| !on)
        .map(|(name, _)| *name)
        .collect();
    if req.all_outputs && !missing.is_empty() {
        errors.push(format!(
            "{}: error: {} needs every output: add {} to the `output` line",
            model.output_span.map_or_else(whole, at),
            req.program,
            list(&missing)
        ));
    }

    if let Some(g) = req.gravity_down {
        let straight_down = match &model.gravity {
            [Expr::Number(x), Expr::Neg(y)] if *x == 0.0 => {
                matches!(&**y, Expr::Name(n, _) if n == g)
            }
            _ => false,
        };
        let magnitude = model.parameter_default(g);
        if !straight_down || !magnitude.is_some_and(|x| x > 0.0) {
            let found = match magnitude {
                None => format!("no parameter `{g}`"),
                Some(x) if straight_down => format!("`{g}` = {x}"),
                Some(_) => "another gravity".to_string(),
            };
            errors.push(format!(
                "{}: error: {}",
                at(model.gravity_span),
                needs(
                    &format!(
                        "`gravity = (0, -{g})` with a parameter `{g}` > 0 (it reads `{g}` for \
                         the body weight and the ground reaction)"
                    ),
                    &found
                )
            ));
        }
    }

    if req.positive_lengths {
        for p in &model.parameters {
            let length = p.unit.as_deref().map(Quantity::of_unit) == Some(Quantity::Length);
            if length && p.default <= 0.0 {
                errors.push(format!(
                    "{}: error: {} reads every length as a segment dimension: parameter `{}` \
                     must be positive, not {}",
                    at(p.span),
                    req.program,
                    p.name,
                    p.default
                ));
            }
        }
    }

    if errors.is_empty() {
        Ok(())
    } else {
        Err(errors.join("\n"))
    }
}

/// Where `found` first differs from `wanted`: the span of that item of
/// `found`, or of its last when `found` is the shorter; `None` when it has
/// none.
fn place_of_difference(found: &[&str], wanted: &[&str], spans: &[Span]) -> Option<Span> {
    let i = (0..found.len().max(wanted.len()))
        .find(|&i| found.get(i) != wanted.get(i))
        .unwrap_or(0);
    spans.get(i).or(spans.last()).copied()
}

/// `a, b, c`, or `none`.
fn list(names: &[&str]) -> String {
    if names.is_empty() {
        "none".to_string()
    } else {
        names.join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LAB: Requirements = Requirements {
        program: "the lab",
        joints: &["toe", "ankle"],
        actuated_in_extension: true,
        points: &["toe", "heel"],
        all_outputs: true,
        gravity_down: Some("g"),
        positive_lengths: true,
        see: "ARCHITECTURE.md",
    };

    /// A two-joint model whose items can be edited one at a time.
    fn model(extra: &str, points: &str, output: &str) -> Result<(), String> {
        let text = format!(
            "model two\nplanar\nparameter g = 9.81 [m/s^2]\ngravity = (0, -g)\n\
             body foot {{ mass = 1 inertia = 0.1 com = (0.1, 0) }}\n\
             body shank {{ mass = 1 inertia = 0.1 com = (0.2, 0) }}\n\
             joint toe {{ parent = ground child = foot coordinate = q1 sign = +1 }}\n\
             joint ankle {{ parent = foot child = shank at = (0.2, 0) coordinate = q2 sign = +1 }}\n\
             {extra}\n{points}\noutput {output}\n"
        );
        let m = model_dsl::parse(&text, "two.model").map_err(|e| format!("parse: {e}"))?;
        check(&m, &LAB)
    }

    const ACTUATORS: &str = "actuator t { joint = toe positive = extension }\n\
                             actuator a { joint = ankle positive = extension }";
    const POINTS: &str = "point toe { body = foot at = (0, 0) }\n\
                          point heel { body = foot at = (-0.05, 0) }";
    const ALL: &str = "com, com_velocity, com_jacobian, com_jdot_u, points, body_states";

    #[test]
    fn the_model_the_program_was_written_for_passes() {
        assert_eq!(model(ACTUATORS, POINTS, ALL), Ok(()));
        let more = format!("{POINTS}\npoint tip {{ body = shank at = (0.4, 0) }}");
        assert_eq!(model(ACTUATORS, &more, ALL), Ok(()), "points may follow");
    }

    #[test]
    fn each_unmet_requirement_is_named_at_its_line() {
        let e = model(
            "actuator t { joint = toe positive = extension }",
            POINTS,
            ALL,
        )
        .unwrap_err();
        assert!(
            e.contains("one actuator on each of toe, ankle") && e.contains("actuators on toe"),
            "{e}"
        );
        let flexion = ACTUATORS.replace(
            "joint = ankle positive = extension",
            "joint = ankle positive = flexion",
        );
        let e = model(&flexion, POINTS, ALL).unwrap_err();
        assert!(
            e.starts_with("two.model:10:") && e.contains("`a` is positive in flexion"),
            "{e}"
        );
        let swapped = "point heel { body = foot at = (-0.05, 0) }\n\
                       point toe { body = foot at = (0, 0) }";
        let e = model(ACTUATORS, swapped, ALL).unwrap_err();
        assert!(
            e.starts_with("two.model:11:") && e.contains("this model has heel, toe"),
            "{e}"
        );
        let e = model(ACTUATORS, POINTS, "com, points").unwrap_err();
        assert!(
            e.starts_with("two.model:13:1:")
                && e.contains("add com_velocity, com_jacobian, com_jdot_u, body_states"),
            "at the output line: {e}"
        );
    }

    /// The program reads `g` as the magnitude of a gravity straight down:
    /// a literal, another name, another direction or a `g` that is not
    /// positive would leave its body weight and the equations apart.
    #[test]
    fn gravity_must_be_straight_down_by_its_parameter() {
        let with_gravity = |params: &str, gravity: &str| {
            let text = format!(
                "model two\nplanar\n{params}\ngravity = {gravity}\n\
                 body foot {{ mass = 1 inertia = 0.1 com = (0.1, 0) }}\n\
                 body shank {{ mass = 1 inertia = 0.1 com = (0.2, 0) }}\n\
                 joint toe {{ parent = ground child = foot coordinate = q1 sign = +1 }}\n\
                 joint ankle {{ parent = foot child = shank at = (0.2, 0) coordinate = q2 sign = +1 }}\n\
                 {ACTUATORS}\n{POINTS}\noutput {ALL}\n"
            );
            let m = model_dsl::parse(&text, "two.model").expect("a valid model");
            check(&m, &LAB)
        };
        let g = "parameter g = 9.81 [m/s^2]";
        assert_eq!(with_gravity(g, "(0, -g)"), Ok(()));
        for (params, gravity, found) in [
            (g, "(0, -9.81)", "another gravity"),
            (
                "parameter g_earth = 9.81",
                "(0, -g_earth)",
                "no parameter `g`",
            ),
            (g, "(0, g)", "another gravity"),
            (g, "(0.1, -g)", "another gravity"),
            ("parameter g = -9.81", "(0, -g)", "`g` = -9.81"),
            ("parameter g = 0", "(0, -g)", "`g` = 0"),
        ] {
            let e = with_gravity(params, gravity).unwrap_err();
            assert!(
                e.starts_with("two.model:4:")
                    && e.contains("`gravity = (0, -g)` with a parameter `g` > 0")
                    && e.contains(&format!("this model has {found}")),
                "{params} / {gravity}: {e}"
            );
        }
    }

    /// A length in metres that is not positive is named at its line.
    #[test]
    fn lengths_must_be_positive() {
        let with_length = |l: &str| {
            let text = format!(
                "model two\nplanar\nparameter g = 9.81 [m/s^2]\nparameter l = {l} [m]\n\
                 gravity = (0, -g)\n\
                 body foot {{ mass = 1 inertia = 0.1 com = (0.1, 0) }}\n\
                 body shank {{ mass = 1 inertia = 0.1 com = (l, 0) }}\n\
                 joint toe {{ parent = ground child = foot coordinate = q1 sign = +1 }}\n\
                 joint ankle {{ parent = foot child = shank at = (0.2, 0) coordinate = q2 sign = +1 }}\n\
                 {ACTUATORS}\n{POINTS}\noutput {ALL}\n"
            );
            check(&model_dsl::parse(&text, "two.model").expect("valid"), &LAB)
        };
        assert_eq!(with_length("0.458"), Ok(()));
        let e = with_length("-0.458").unwrap_err();
        assert!(
            e.starts_with("two.model:4:11:")
                && e.contains("parameter `l` must be positive, not -0.458"),
            "{e}"
        );
    }

    #[test]
    fn a_joint_more_or_less_is_named_at_the_joint() {
        let text = |joints: &str| {
            format!(
                "model j\nplanar\nparameter g = 9.81 [m/s^2]\ngravity = (0, -g)\n\
                 body foot {{ mass = 1 inertia = 0.1 com = (0.1, 0) }}\n\
                 body shank {{ mass = 1 inertia = 0.1 com = (0.2, 0) }}\n\
                 body thigh {{ mass = 1 inertia = 0.1 com = (0.2, 0) }}\n{joints}\n\
                 {ACTUATORS}\n{POINTS}\noutput {ALL}\n"
            )
        };
        let three = "joint toe { parent = ground child = foot coordinate = q1 sign = +1 }\n\
                     joint ankle { parent = foot child = shank coordinate = q2 sign = +1 }\n\
                     joint knee { parent = shank child = thigh coordinate = q3 sign = +1 }";
        let m = model_dsl::parse(&text(three), "j.model").unwrap();
        let e = check(&m, &LAB).unwrap_err();
        assert!(e.starts_with("j.model:10:"), "at the knee joint: {e}");
        assert!(
            e.contains("the joints toe, ankle in this order; this model has toe, ankle, knee"),
            "{e}"
        );
    }
}
