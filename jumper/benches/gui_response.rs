//! Responsiveness of the interactive simulator: the time from a torque-node
//! edit to updated plot data (re-simulation plus the plot series rebuilt),
//! and a whole UI frame of a node drag (widgets, plots, layout and
//! tessellation, headless: no GPU upload). Target: one frame, 16 ms.
//!
//! `cargo bench -p jumper --bench gui_response`
//!
//! Measured (2 shared cores, load about 2, December 2026), median:
//! - node edit -> re-simulation + plot data: 1.75 ms (the simulation alone
//!   1.67 ms; plot series and figure frames 0.09 ms);
//! - a whole headless UI frame of a knee-node drag, re-simulation included:
//!   3.45 ms.
//!
//! Both well inside one 16 ms frame. Under Xvfb with Mesa's llvmpipe the
//! window draws 11-16 frames/s on this machine: the software rasterizer
//! (about 75% of the samples in `perf`), not the simulator.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use eframe::egui;
use egui_kittest::Harness;
use jumper::gui::JumperApp;

const KNEE: usize = 2;

fn edit_to_plot_data(c: &mut Criterion) {
    let mut app = JumperApp::new();
    let base = app.settings.controls.knee[5];
    let mut k = 0u32;
    // What a drag frame does after the node moved: re-simulate, rebuild the
    // plot series and the stick-figure frames.
    c.bench_function("node edit -> re-simulation + plot data", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            // A different value every time: a real edit, never a cached result.
            app.settings.controls.knee[5] = base + 40.0 + f64::from(k % 64);
            app.resimulate();
            black_box(app.run.as_ref().map(|r| r.plots.height.len()))
        })
    });
    assert!(app.sim_error.is_none(), "{:?}", app.sim_error);

    // The simulation alone (the library call), for the split.
    let mut settings = app.settings.clone();
    let options = jumper::simulate::SimOptions::default();
    c.bench_function("simulation alone (jumper::simulate)", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            settings.controls.knee[5] = base + 40.0 + f64::from(k % 64);
            black_box(jumper::simulate::simulate(&settings, &options).map(|r| r.samples.len()))
        })
    });
}

fn drag_frame(c: &mut Criterion) {
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .build_ui_state(|ui, app: &mut JumperApp| app.ui(ui), JumperApp::new());
    h.run();
    let app = h.state();
    let start = app
        .editor
        .node_screen_pos(&app.settings.controls, KNEE, 5)
        .expect("the knee curve is drawn");
    h.drag_at(start);
    h.step();
    let mut k = 0u32;
    c.bench_function("UI frame of a node drag (headless)", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let dy = -20.0 - (k % 40) as f32;
            h.drag_at(start + egui::vec2(0.0, dy));
            h.step();
        })
    });
    h.drop_at(start);
    h.step();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(50);
    targets = edit_to_plot_data, drag_frame
}
criterion_main!(benches);
