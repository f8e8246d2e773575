//! Where does the error of a loose run come from? Every 10 ms of one
//! example jump: the toe angle and the ground torque (is the kink there?),
//! and the largest error of the angles, the speeds and the ground forces
//! (relative to body weight) against an `rtol = 1e-12` run.
//!
//! ```sh
//! cargo run --release -p jumper --example error_growth -- task3-ground 2e-8 [radau|bdf|dopri]
//! ```

use jumper::settings::Settings;
use jumper::simulate::{Integrator, Jumper, SimOptions, simulate_jumper};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let name = args.first().map_or("task3-ground", String::as_str);
    let rtol: f64 = args.get(1).map_or(Ok(2e-8), |s| s.parse())?;
    let integrator: Integrator = args.get(2).map_or(Ok(Integrator::Radau), |s| s.parse())?;
    let path = format!(
        "{}/examples/settings/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let jumper = Jumper::new(&Settings::load(&path)?)?;
    let tight = SimOptions {
        rtol: 1e-12,
        atol: 1e-13,
        ..SimOptions::default()
    };
    let reference = simulate_jumper(&jumper, &tight)?;
    let loose = SimOptions {
        integrator,
        rtol,
        atol: rtol / 10.0,
        ..SimOptions::default()
    };
    let r = simulate_jumper(&jumper, &loose)?;
    let bw = r.summary.body_weight;
    let largest = |d: &mut dyn Iterator<Item = f64>| d.fold(0.0, f64::max);
    println!("t s      q1 rad     T_ground N m | err q     err u     err F/bw");
    for (a, b) in r.samples.iter().zip(&reference.samples).step_by(10) {
        let eq = largest(&mut (0..4).map(|j| (a.q[j] - b.q[j]).abs()));
        let eu = largest(&mut (0..4).map(|j| (a.u[j] - b.u[j]).abs()));
        let ef = (a.tangential_force - b.tangential_force)
            .abs()
            .max((a.normal_force - b.normal_force).abs())
            / bw;
        println!(
            "{:.3}  {:+.2e}  {:8.2}     | {eq:.1e}   {eu:.1e}   {ef:.1e}",
            a.t, b.q[0], b.passive[0]
        );
    }
    Ok(())
}
