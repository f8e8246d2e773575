//! The Optimization mode's link to `jumper::optimize`: the optimizer runs on
//! its own thread and reports every generation through a channel, so the
//! panel shows its progress live, and a new best jump's settings now and
//! then (at most [`BEST_EVERY`] apart, and at the end), so the animation and
//! the curves show it as it improves; Stop raises its stop flag.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::sync::mpsc;
use std::thread;
use std::time::{Duration, Instant};

use super::app::OptimizationProgress;
use crate::optimize::Optimizer;
use crate::settings::Settings;

/// Shortest time between two best jumps sent to the window: each is
/// simulated there (about a millisecond), so a few a second keep the view
/// live without flooding it.
pub const BEST_EVERY: Duration = Duration::from_millis(250);

/// A running optimization: its progress channel and stop flag.
pub struct Running {
    pub progress: mpsc::Receiver<OptimizationProgress>,
    pub stop: Arc<AtomicBool>,
}

/// Starts the optimizer on `settings` (its `[optimize]` table, or the
/// defaults) with a wall-time budget in seconds.
pub fn start(settings: &Settings, budget_seconds: f64) -> Result<Running, String> {
    let mut config = settings.optimize.clone().unwrap_or_default();
    config.budget_seconds = budget_seconds;
    let optimizer = Optimizer::with_config(settings, config).map_err(|e| e.to_string())?;
    let (tx, rx) = mpsc::channel();
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let _ = tx.send(OptimizationProgress {
        running: true,
        message: "starting".into(),
        ..Default::default()
    });
    thread::Builder::new()
        .name("jumper-optimizer".into())
        .spawn(move || {
            let mut sent: Option<(Settings, Instant)> = None;
            let result = optimizer.run(&flag, |p| {
                let settings = &p.best.settings;
                let due = sent
                    .as_ref()
                    .is_none_or(|(last, at)| last != settings && at.elapsed() >= BEST_EVERY);
                let best = due.then(|| {
                    sent = Some((settings.clone(), Instant::now()));
                    Box::new(settings.clone())
                });
                let _ = tx.send(OptimizationProgress {
                    running: true,
                    iteration: p.generation,
                    evaluations: p.evaluations,
                    best_height: Some(p.best.assessment.height).filter(|h| h.is_finite()),
                    feasible: p.best.assessment.feasible(),
                    budget_fraction: p.budget_fraction,
                    message: format!("{}, {:.1} s", p.phase, p.seconds),
                    best,
                });
            });
            let a = &result.best.assessment;
            let _ = tx.send(OptimizationProgress {
                running: false,
                iteration: result.phases.iter().map(|p| p.generations).sum(),
                evaluations: result.evaluations,
                best_height: Some(a.height).filter(|h| h.is_finite()),
                feasible: a.feasible(),
                budget_fraction: 1.0,
                message: format!("finished ({}) after {:.1} s", result.stop, result.seconds),
                best: Some(Box::new(result.best.settings.clone())),
            });
        })
        .map_err(|e| format!("could not start the optimizer thread: {e}"))?;
    Ok(Running { progress: rx, stop })
}
