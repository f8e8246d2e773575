//! The Optimization mode's link to the optimizer: it runs on its own thread
//! and reports every generation through a channel, so the panel shows its
//! progress live; Stop raises its stop flag.
//!
//! The optimizer (`jumper::optimize`) has not landed in this tree yet:
//! [`start`] says so, and the panel shows the message.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::sync::mpsc;

use super::app::OptimizationProgress;
use crate::settings::Settings;

/// A running optimization: its progress channel and stop flag.
pub struct Running {
    pub progress: mpsc::Receiver<OptimizationProgress>,
    pub stop: Arc<AtomicBool>,
}

/// Starts the optimizer on `settings` with a wall-time budget in seconds.
pub fn start(_settings: &Settings, _budget_seconds: f64) -> Result<Running, String> {
    Err(
        "the optimizer is not available yet; use Simulation mode and edit the torques by hand"
            .into(),
    )
}
