//! Simulation Lab #1, dynamic simulation of jumping: the four-segment planar
//! jumper (foot, shank, thigh, trunk; after Pandy et al. 1990) driven by four
//! net joint torques.
//!
//! The equations of motion are generated from `models/jumper.model` at build
//! time ([`eom`]).

pub mod activation;
pub mod actuator;
pub mod atomic;
pub mod cli;
pub mod eom;
pub mod optimize;
pub mod passive;
pub mod plots;
pub mod report;
pub mod settings;
pub mod simulate;
pub mod spline;
pub mod statics;
pub mod summary;

/// The interactive simulator (feature `gui`, on by default).
#[cfg(feature = "gui")]
pub mod gui;
