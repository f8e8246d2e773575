//! Event location on the dense output: both directions, terminal and not, forward
//! and backward, compared with the analytic crossing times of y = (sin t, cos t).

use std::f64::consts::PI;

use integrators::{
    Direction, Event, Method, OdeProblem, Options, Output, Radau5, Status, Stepper, solve,
    solve_ivp,
};
use nalgebra::{Const, Vector2};

/// y1' = y2, y2' = -y1 with y(0) = (0, 1): y1 = sin t crosses zero at k pi,
/// rising at even k, falling at odd k.
struct Oscillator;

impl OdeProblem<Const<2>> for Oscillator {
    fn dim(&self) -> Const<2> {
        Const
    }
    fn rhs(&mut self, _t: f64, y: &Vector2<f64>, dy: &mut Vector2<f64>) {
        dy[0] = y[1];
        dy[1] = -y[0];
    }
    fn jacobian(&mut self, _t: f64, _y: &Vector2<f64>, jac: &mut nalgebra::Matrix2<f64>) -> bool {
        *jac = nalgebra::Matrix2::new(0.0, 1.0, -1.0, 0.0);
        true
    }
}

const RTOL: f64 = 1e-10;
/// The crossing times are those of the numerical solution, which is accurate to
/// about the tolerance: allow a small multiple of it.
const T_TOL: f64 = 1e-7;

fn run(
    method: Method,
    t0: f64,
    t_end: f64,
    events: &mut [Event<Const<2>>],
) -> integrators::Solution<Const<2>> {
    let options = Options::with_tol(RTOL, RTOL);
    let y0 = Vector2::new(t0.sin(), t0.cos());
    solve_ivp(
        method,
        &mut Oscillator,
        t0,
        y0,
        t_end,
        &options,
        Output::Steps,
        events,
    )
    .unwrap()
}

fn times(sol: &integrators::Solution<Const<2>>, index: usize) -> Vec<f64> {
    sol.events
        .iter()
        .filter(|e| e.index == index)
        .map(|e| e.t)
        .collect()
}

fn assert_times(got: &[f64], want: &[f64]) {
    assert_eq!(got.len(), want.len(), "{got:?} vs {want:?}");
    for (g, w) in got.iter().zip(want) {
        assert!((g - w).abs() < T_TOL, "{g} vs {w}: {:e}", (g - w).abs());
    }
}

#[test]
fn non_terminal_events_in_both_directions() {
    for method in [Method::Radau5, Method::DoPri5] {
        let mut events = [
            Event::new(|_t, y: &Vector2<f64>| y[0], Direction::Either, false),
            Event::new(|_t, y: &Vector2<f64>| y[0], Direction::Rising, false),
            Event::new(|_t, y: &Vector2<f64>| y[0], Direction::Falling, false),
        ];
        let sol = run(method, 0.0, 10.0, &mut events);
        assert_eq!(sol.status, Status::Finished, "{method:?}");
        assert_eq!(*sol.t.last().unwrap(), 10.0);
        assert_times(&times(&sol, 0), &[PI, 2.0 * PI, 3.0 * PI]);
        assert_times(&times(&sol, 1), &[2.0 * PI]);
        assert_times(&times(&sol, 2), &[PI, 3.0 * PI]);
        // Hits are reported in time order.
        assert!(sol.events.windows(2).all(|w| w[0].t <= w[1].t));
        for hit in &sol.events {
            // The state at the event is the dense output there, and the root is that of
            // g on the dense output to (nearly) machine precision.
            assert!(hit.y[0].abs() < 1e-14, "{method:?}: g = {:e}", hit.y[0]);
            assert!((hit.y[1].abs() - 1.0).abs() < 1e-8);
        }
    }
}

#[test]
fn terminal_event_stops_the_solve_at_the_root() {
    for method in [Method::Radau5, Method::DoPri5] {
        let mut events = [
            Event::new(|_t, y: &Vector2<f64>| y[0] - 0.5, Direction::Rising, false),
            Event::new(|_t, y: &Vector2<f64>| y[0], Direction::Falling, true),
        ];
        let sol = run(method, 0.0, 10.0, &mut events);
        assert_eq!(sol.status, Status::Terminated { event: 1 }, "{method:?}");
        let (t, y) = sol.last().unwrap();
        assert!((t - PI).abs() < T_TOL, "{method:?}: stopped at {t}");
        assert!(y[0].abs() < 1e-14 && (y[1] + 1.0).abs() < 1e-8, "{y}");
        // The non-terminal event before it was recorded, nothing after.
        assert_times(&times(&sol, 0), &[PI / 6.0]);
        assert_times(&times(&sol, 1), &[PI]);
        assert!(sol.t.iter().all(|&s| s <= t));
        assert_eq!(sol.events.last().unwrap().t, t);
    }
}

#[test]
fn several_roots_in_one_step_come_in_time_order() {
    // Loose tolerances give long steps that contain several crossings.
    let options = Options::with_tol(1e-3, 1e-3);
    let mut events = [
        Event::new(|_t, y: &Vector2<f64>| y[0] - 0.6, Direction::Rising, false),
        Event::new(|_t, y: &Vector2<f64>| y[0] - 0.5, Direction::Rising, false),
        Event::new(|_t, y: &Vector2<f64>| y[0] - 0.55, Direction::Rising, true),
    ];
    let sol = solve_ivp(
        Method::Radau5,
        &mut Oscillator,
        0.0,
        Vector2::new(0.0, 1.0),
        3.0,
        &options,
        Output::Steps,
        &mut events,
    )
    .unwrap();
    let order: Vec<usize> = sol.events.iter().map(|e| e.index).collect();
    // 0.5 first, then 0.55 (terminal): the 0.6 crossing is after the stop.
    assert_eq!(order, [1, 2]);
    assert!((sol.events[0].t - 0.5f64.asin()).abs() < 1e-3);
    assert!((sol.events[1].t - 0.55f64.asin()).abs() < 1e-3);
    assert_eq!(sol.status, Status::Terminated { event: 2 });
}

#[test]
fn backward_integration_directions_follow_the_integration() {
    // From t = 10 down to 0.5, sin t crosses zero at 3 pi, 2 pi and pi; seen in the
    // order of integration it rises at 3 pi and pi and falls at 2 pi. (Not down to 0,
    // where the end value's error decides whether a crossing is seen.)
    for method in [Method::Radau5, Method::DoPri5] {
        let mut events = [
            Event::new(|_t, y: &Vector2<f64>| y[0], Direction::Rising, false),
            Event::new(|_t, y: &Vector2<f64>| y[0], Direction::Falling, false),
        ];
        let sol = run(method, 10.0, 0.5, &mut events);
        assert_times(&times(&sol, 0), &[3.0 * PI, PI]);
        assert_times(&times(&sol, 1), &[2.0 * PI]);
    }
}

#[test]
fn events_with_output_times_and_a_time_dependent_function() {
    // g = t - 1.25 (known root) with Output::Times: the terminal point is appended.
    let options = Options::with_tol(1e-8, 1e-8);
    let mut p = Oscillator;
    let stepper = Radau5::new(&mut p, 0.0, Vector2::new(0.0, 1.0), 5.0, &options).unwrap();
    assert_eq!(stepper.t_end(), Some(5.0));
    let mut events = [Event::new(
        |t, _y: &Vector2<f64>| t - 1.25,
        Direction::Either,
        true,
    )];
    let sol = solve(
        stepper,
        &mut p,
        Output::Times(vec![0.0, 0.5, 1.0, 1.5, 2.0]),
        &mut events,
    )
    .unwrap();
    assert_eq!(sol.status, Status::Terminated { event: 0 });
    assert_eq!(sol.t.len(), 4);
    assert_eq!(&sol.t[..3], &[0.0, 0.5, 1.0]);
    assert!((sol.t[3] - 1.25).abs() <= 4.0 * f64::EPSILON);
    let y = sol.y[3];
    assert!((y[0] - 1.25f64.sin()).abs() < 1e-6);
}

#[test]
fn the_driver_runs_bdf_too() {
    let mut events = [
        Event::new(|_t, y: &Vector2<f64>| y[0], Direction::Rising, false),
        Event::new(|_t, y: &Vector2<f64>| y[0], Direction::Falling, true),
    ];
    let options = Options::with_tol(1e-8, 1e-8);
    let sol = solve_ivp(
        Method::Bdf,
        &mut Oscillator,
        0.0,
        Vector2::new(0.0, 1.0),
        10.0,
        &options,
        Output::Steps,
        &mut events,
    )
    .unwrap();
    assert_eq!(sol.status, Status::Terminated { event: 1 });
    let (t, _) = sol.last().unwrap();
    // BDF is less accurate per tolerance than Radau: a looser check of the crossing.
    assert!((t - PI).abs() < 1e-4, "stopped at {t}");
    assert!(times(&sol, 0).is_empty());
}
