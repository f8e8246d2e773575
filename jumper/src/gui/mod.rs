//! The interactive jump simulator (feature `gui`): the lab's four panels.
//!
//! - inputs on the left: the control panel
//!   ([`control_panel`](crate::gui::control_panel)), with the model window
//!   it opens ([`model_panel`](crate::gui::model_panel)), and the torque
//!   editor ([`torque_editor`](crate::gui::torque_editor));
//! - outputs on the right: the animation with the report
//!   ([`animation`](crate::gui::animation)) and the result plots
//!   ([`plots`](crate::gui::plots)).
//!
//! [`JumperApp::ui`](crate::gui::app::JumperApp::ui) draws it all into one
//! `egui::Ui` (testable headless with egui_kittest); [`run`](crate::gui::run)
//! opens it in a window with eframe. The only calls into the simulation are
//! in [`sim_bridge`](crate::gui::sim_bridge), and the optimizer runs on the
//! thread of [`optimize_bridge`](crate::gui::optimize_bridge). (Full paths:
//! with the outer doc comment in `lib.rs`, rustdoc resolves these links from
//! the crate root.)

pub mod animation;
pub mod app;
pub mod control_panel;
pub mod export;
pub mod model_panel;
pub mod optimize_bridge;
pub mod plots;
pub mod sim_bridge;
pub mod torque_editor;
pub mod undo;

/// The number typed into a drag field, if it is a finite one: egui takes
/// `nan` to the top of the field's range (a knee at 180 degrees) and `inf`
/// into a node; either is now refused and the field keeps its value.
pub fn finite_number(text: &str) -> Option<f64> {
    // As egui's own parser: spaces inside (`1 234`) and the Unicode minus.
    let text: String = text
        .chars()
        .filter(|c| !c.is_whitespace())
        .map(|c| if c == '\u{2212}' { '-' } else { c })
        .collect();
    text.parse::<f64>().ok().filter(|x| x.is_finite())
}

pub use app::{Action, JumperApp, Level, Mode, QuitState};

use std::fmt;
use std::path::PathBuf;
use std::sync::{Arc, Mutex, mpsc};
use std::time::{Duration, Instant};

use eframe::egui;

/// How to start the simulator.
#[derive(Debug, Clone, Default)]
pub struct GuiOptions {
    /// A settings file to load at start.
    pub settings: Option<PathBuf>,
    /// Self-closing smoke mode: close the window after this many seconds
    /// (playing the animation meanwhile) and print the frame count.
    pub smoke_seconds: Option<f64>,
}

/// Why the simulator could not run.
#[derive(Debug, Clone, PartialEq)]
pub enum GuiError {
    /// No display to open a window on.
    NoDisplay,
    /// The window or its graphics context could not be created.
    Window(String),
}

const WITHOUT_DISPLAY: &str = "Without a display, use the command line: \
    `jumper simulate --settings FILE` runs a simulation and prints the report \
    (`jumper init` writes a settings file); see `jumper --help`.";

impl fmt::Display for GuiError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GuiError::NoDisplay => write!(
                f,
                "the interactive simulator needs a display, and none was found \
                 (DISPLAY is not set; this build draws through X11, so Wayland \
                 needs XWayland).\n{WITHOUT_DISPLAY}"
            ),
            GuiError::Window(e) => write!(
                f,
                "could not open the simulator window: {e}\n{WITHOUT_DISPLAY}"
            ),
        }
    }
}

impl std::error::Error for GuiError {}

/// Opens the simulator window and runs it until it is closed.
pub fn run(options: GuiOptions) -> Result<(), GuiError> {
    let display = std::env::var_os("DISPLAY").filter(|d| !d.is_empty());
    if display.is_none() {
        return Err(GuiError::NoDisplay);
    }
    let native = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("Jumper: Simulation Lab #1")
            .with_app_id("jumper")
            .with_inner_size([1280.0, 800.0])
            .with_min_inner_size([900.0, 600.0]),
        ..Default::default()
    };
    // winit or glutin may panic rather than fail on a broken display: turn a
    // panic during start-up into an error, with its message.
    let caught: Arc<Mutex<Option<String>>> = Arc::new(Mutex::new(None));
    let sink = caught.clone();
    let previous_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if let Ok(mut m) = sink.lock() {
            *m = Some(info.to_string());
        }
    }));
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        eframe::run_native(
            "jumper",
            native,
            Box::new(move |cc| Ok(Box::new(Window::new(cc, options)))),
        )
    }));
    std::panic::set_hook(previous_hook);
    match result {
        Ok(Ok(())) => Ok(()),
        Ok(Err(e)) => Err(GuiError::Window(e.to_string())),
        Err(_) => {
            let msg = caught
                .lock()
                .ok()
                .and_then(|m| m.clone())
                .unwrap_or_else(|| "the windowing system failed".into());
            Err(GuiError::Window(msg))
        }
    }
}

/// The eframe wrapper: window close, title, screenshots, smoke mode.
struct Window {
    app: JumperApp,
    smoke: Option<(Instant, Duration)>,
    /// Smoke mode: export the report and window images here once (the
    /// environment variable `JUMPER_SMOKE_EXPORT_DIR`, for CI).
    smoke_export: Option<PathBuf>,
    frames: u64,
    title: String,
}

impl Window {
    fn new(cc: &eframe::CreationContext<'_>, options: GuiOptions) -> Self {
        cc.egui_ctx.set_theme(egui::Theme::Dark);
        let mut app = match &options.settings {
            Some(path) => JumperApp::from_file(path),
            None => JumperApp::new(),
        };
        // The window shows why a file did not load; the terminal it was
        // started from should say so too.
        if let Some(m) = app.last_message().filter(|m| m.level == Level::Error) {
            eprintln!("error: {}", m.text);
        }
        let smoke = options
            .smoke_seconds
            .filter(|s| s.is_finite() && *s >= 0.0)
            .map(|s| (Instant::now(), Duration::from_secs_f64(s.min(3600.0))));
        if smoke.is_some() {
            app.perform(Action::Animate);
            app.anim.speed = 0.25;
        }
        let smoke_export = smoke
            .and(std::env::var_os("JUMPER_SMOKE_EXPORT_DIR"))
            .map(PathBuf::from);
        Self {
            app,
            smoke,
            smoke_export,
            frames: 0,
            title: String::new(),
        }
    }
}

impl eframe::App for Window {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        if ctx.input(|i| i.viewport().close_requested())
            && self.app.quit != QuitState::Quit
            && self.smoke.is_none()
        {
            if self.app.is_dirty() {
                ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
                self.app.quit = QuitState::Confirming;
            } else {
                self.app.quit = QuitState::Quit;
            }
        }
        egui::Frame::central_panel(ui.style()).show(ui, |ui| self.app.ui(ui));

        let title = self.app.title();
        if title != self.title {
            ctx.send_viewport_cmd(egui::ViewportCommand::Title(title.clone()));
            self.title = title;
        }
        if let Some(path) = self.app.take_window_export() {
            let (tx, rx) = mpsc::channel();
            self.app.set_screenshot_rx(rx);
            let repaint = ctx.clone();
            ctx.request_screenshot(move |img| {
                let [w, h] = img.size;
                let _ = tx.send(export::save_rgba_png(&path, w, h, img.as_raw()).map(|()| path));
                repaint.request_repaint();
            });
        }
        self.frames += 1;
        if let Some((start, limit)) = self.smoke {
            if !self.app.anim.playing {
                self.app.perform(Action::Animate);
            }
            if start.elapsed() >= Duration::from_secs(3)
                && let Some(dir) = self.smoke_export.take()
            {
                self.app.export_field = dir.join("report.png").display().to_string();
                self.app.perform(Action::ExportReport);
                self.app.perform(Action::ExportWindow);
            }
            if start.elapsed() >= limit && self.app.quit != QuitState::Quit {
                println!(
                    "smoke: window up for {:.1} s, {} frames drawn; closing",
                    start.elapsed().as_secs_f64(),
                    self.frames
                );
                for m in &self.app.messages {
                    println!("smoke: message: {}", m.text);
                }
                self.app.quit = QuitState::Quit;
            }
            ctx.request_repaint_after(Duration::from_millis(30));
        }
        if self.app.quit == QuitState::Quit {
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }
}
