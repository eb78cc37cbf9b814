//! Region 6 of seed 001 Fig. 3a: running status — the state, the task queue, the log, and
//! errors in plain words so the operator can find a problem quickly.

use crate::tasks::LogLevel;
use egui::{Color32, RichText, Ui};
use std::collections::VecDeque;

/// How many log lines are kept on screen.
pub const LOG_LINES: usize = 300;

/// The rig's state as the operator sees it.
#[derive(Clone, Debug, PartialEq)]
pub enum RigState {
    /// Waiting for a task.
    Idle,
    /// Running the task with this label.
    Running(String),
    /// The rig is being opened (ports, journal) on a worker thread.
    Connecting,
    /// The rig could not be started.
    Unavailable,
}

/// Region 6: state, queue, log, last error.
pub struct RunningStatus {
    /// The current state.
    pub state: RigState,
    /// The newest error in plain words, until the operator dismisses it.
    pub last_error: Option<String>,
    /// Log lines, newest last.
    pub log: VecDeque<(LogLevel, String)>,
    /// Which device plays each role, `(role, device and driver)`.
    pub devices: Vec<(&'static str, String)>,
}

impl Default for RunningStatus {
    fn default() -> Self {
        Self {
            state: RigState::Idle,
            last_error: None,
            log: VecDeque::new(),
            devices: Vec::new(),
        }
    }
}

impl RunningStatus {
    /// Add a log line; errors also become the last error.
    pub fn push(&mut self, level: LogLevel, message: impl Into<String>) {
        let message = message.into();
        if level == LogLevel::Error {
            self.last_error = Some(message.clone());
        }
        self.log.push_back((level, message));
        while self.log.len() > LOG_LINES {
            self.log.pop_front();
        }
    }

    /// Draw the state line, the error box, the queue and the log.
    pub fn ui(&mut self, ui: &mut Ui, queue: &[String]) {
        let (text, color) = match &self.state {
            RigState::Idle => ("Idle".to_string(), Color32::from_rgb(90, 170, 90)),
            RigState::Running(label) => {
                (format!("Running: {label}"), Color32::from_rgb(230, 180, 60))
            }
            RigState::Connecting => (
                "Connecting to the rig…".to_string(),
                Color32::from_rgb(200, 160, 40),
            ),
            RigState::Unavailable => (
                "Rig unavailable".to_string(),
                Color32::from_rgb(220, 70, 70),
            ),
        };
        ui.label(RichText::new(text).strong().color(color));
        if let Some(e) = self.last_error.clone() {
            ui.horizontal_wrapped(|ui| {
                ui.colored_label(ui.visuals().error_fg_color, format!("Error: {e}"));
                if ui.small_button("Dismiss").clicked() {
                    self.last_error = None;
                }
            });
        }
        egui::Grid::new("devices").num_columns(2).show(ui, |ui| {
            for (role, name) in &self.devices {
                ui.weak(*role);
                ui.label(name);
                ui.end_row();
            }
        });
        ui.separator();
        ui.label(format!("Task queue ({})", queue.len()));
        for (i, label) in queue.iter().enumerate() {
            ui.monospace(format!("{:>2}. {label}", i + 1));
        }
        ui.separator();
        egui::ScrollArea::vertical()
            .id_salt("log")
            .max_height(200.0)
            .stick_to_bottom(true)
            .show(ui, |ui| {
                for (level, line) in &self.log {
                    let color = match level {
                        LogLevel::Info => ui.visuals().text_color(),
                        LogLevel::Warn => ui.visuals().warn_fg_color,
                        LogLevel::Error => ui.visuals().error_fg_color,
                    };
                    ui.colored_label(color, line);
                }
            });
    }
}
