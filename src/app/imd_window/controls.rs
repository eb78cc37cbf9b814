//! The IMD window's buttons (each queues a task on the IMD rig's board, the one-click run
//! first; Stop is always there)
//! and its status line and log.

use super::{Command, ImdWindow, METHODS, TaskState};
use crate::runtime::imd::{ImdRunRequest, ImdTask};
use crate::tasks::LogLevel;
use crate::workflow::imd::autofocus::AutofocusSettings;
use crate::workflow::imd::stage_alignment::AlignmentSettings;
use egui::{Color32, DragValue, Ui};
use std::path::Path;

impl ImdWindow {
    pub(super) fn buttons_ui(
        &mut self,
        ui: &mut Ui,
        operator: Option<&str>,
        journal_path: &Path,
        commands: &mut Vec<Command>,
    ) {
        let ready = self.rig.is_some();
        let moves = ready && operator.is_some();
        let why = if ready {
            "Log in first: this moves the stage."
        } else {
            "The IMD rig is not running."
        };
        ui.horizontal_wrapped(|ui| {
            let run = ui.add_enabled(moves, egui::Button::new("IMD injection run"));
            if run
                .on_hover_text(
                    "One click: stage alignment, autofocus, centering, pipette alignment, \
                     contact, injection, retract (seed 000 Fig. 1); recorded in the journal.",
                )
                .on_disabled_hover_text(why)
                .clicked()
                && let Some(operator) = operator
            {
                commands.push(Command::Submit(ImdTask::Run(ImdRunRequest {
                    operator: operator.to_string(),
                    journal_path: journal_path.to_path_buf(),
                })));
            }
            ui.separator();
            let align = ui.add_enabled(moves, egui::Button::new("Stage alignment"));
            if align
                .on_hover_text("Coarse positioning from the context cameras (seed 000 III-A).")
                .on_disabled_hover_text(why)
                .clicked()
            {
                commands.push(Command::Submit(ImdTask::StageAlignment(
                    AlignmentSettings::default(),
                )));
            }
            let focus = ui.add_enabled(moves, egui::Button::new("Autofocus"));
            if focus
                .on_hover_text("Maximize the focus score S(z) on the stereoscope (seed 000 III-B).")
                .on_disabled_hover_text(why)
                .clicked()
            {
                let settings = AutofocusSettings {
                    method: self.method,
                    ..AutofocusSettings::default()
                };
                commands.push(Command::Submit(ImdTask::Autofocus(settings)));
            }
            let method_name = METHODS
                .iter()
                .find(|(m, _)| *m == self.method)
                .map_or("?", |(_, n)| n);
            egui::ComboBox::from_label("method")
                .selected_text(method_name)
                .show_ui(ui, |ui| {
                    for (m, name) in METHODS {
                        ui.selectable_value(&mut self.method, m, name);
                    }
                });
            ui.separator();
            if ui
                .add_enabled(ready, egui::Button::new("Refresh views"))
                .clicked()
            {
                commands.push(Command::Submit(ImdTask::RefreshViews));
            }
            let trajectory = ui.add_enabled(ready, egui::Button::new("Trajectory experiment"));
            if trajectory
                .on_hover_text("Seed 000 IV-A on a separate simulated table, in virtual rig time.")
                .clicked()
            {
                commands.push(Command::Submit(ImdTask::Trajectory { steps: self.steps }));
            }
            let label = ui.label("steps per axis");
            ui.add(DragValue::new(&mut self.steps).range(1..=5000))
                .labelled_by(label.id);
            ui.separator();
            let stop = ui.add(egui::Button::new("Stop").fill(Color32::from_rgb(150, 30, 30)));
            if stop
                .on_hover_text("Cancel the running task and clear the queue.")
                .clicked()
            {
                commands.push(Command::Stop);
            }
        });
    }

    pub(super) fn status_ui(&self, ui: &mut Ui) {
        ui.horizontal_wrapped(|ui| {
            if let Some(e) = &self.start_error {
                ui.colored_label(ui.visuals().error_fg_color, e);
                return;
            }
            let running = self.tasks.iter().find(|t| t.state == TaskState::Running);
            let queued = self
                .tasks
                .iter()
                .filter(|t| t.state == TaskState::Queued)
                .count();
            match running {
                Some(t) => match &t.progress {
                    Some(p) => ui.strong(format!("Running: {} ({p})", t.label)),
                    None => ui.strong(format!("Running: {}", t.label)),
                },
                None => ui.label("Idle"),
            };
            if queued > 0 {
                ui.label(format!("{queued} queued"));
            }
            let last = self.tasks.iter().rev().find(|t| {
                matches!(
                    t.state,
                    TaskState::Finished | TaskState::Failed(_) | TaskState::Cancelled
                )
            });
            if let Some(t) = last {
                let colour = match t.state {
                    TaskState::Failed(_) => ui.visuals().error_fg_color,
                    TaskState::Cancelled => ui.visuals().warn_fg_color,
                    _ => ui.visuals().text_color(),
                };
                ui.colored_label(
                    colour,
                    format!("Last: {} {}", t.label, state_text(&t.state)),
                );
            }
        });
    }
}

pub(super) fn state_text(state: &TaskState) -> String {
    match state {
        TaskState::Queued => "queued".into(),
        TaskState::Running => "running".into(),
        TaskState::Finished => "finished".into(),
        TaskState::Failed(e) => format!("failed: {e}"),
        TaskState::Cancelled => "cancelled".into(),
    }
}

pub(super) fn level_colour(ui: &Ui, level: LogLevel) -> Color32 {
    match level {
        LogLevel::Info => ui.visuals().text_color(),
        LogLevel::Warn => ui.visuals().warn_fg_color,
        LogLevel::Error => ui.visuals().error_fg_color,
    }
}
