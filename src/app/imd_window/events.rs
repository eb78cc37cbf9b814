//! How the IMD window takes in what the rig's worker reports: task states for the status line,
//! the data events (frames, the fused estimate, focus samples, outcomes), and the log.

use super::controls::state_text;
use super::{ImdWindow, LOG_LINES, TaskKind, TaskState};
use crate::app::imd_plots::LastPnp;
use crate::runtime::imd::ImdEvent;
use crate::tasks::{Event, LogLevel, TaskId};

impl ImdWindow {
    pub(super) fn drain_events(&mut self) {
        let Some(rig) = &self.rig else { return };
        let events: Vec<Event<ImdEvent>> = rig.events.try_iter().collect();
        for event in events {
            self.handle(event);
        }
    }

    fn handle(&mut self, event: Event<ImdEvent>) {
        match event {
            Event::Queued { .. } => {}
            Event::Started { id, .. } => {
                if let Some(kind) = self.set_state(id, TaskState::Running) {
                    match kind {
                        TaskKind::Autofocus => self.focus.clear(),
                        TaskKind::StageAlignment => {
                            self.alignment = None;
                            self.centred = None;
                        }
                        TaskKind::Run => {
                            self.run.start();
                            self.focus.clear();
                            self.alignment = None;
                            self.centred = None;
                        }
                        TaskKind::RefreshViews | TaskKind::Trajectory => {}
                    }
                }
            }
            Event::Progress { id, message } => {
                if let Some(t) = self.tasks.iter_mut().find(|t| t.id == id) {
                    t.progress = Some(message);
                }
            }
            Event::Finished { id, .. } => {
                self.set_state(id, TaskState::Finished);
            }
            Event::Failed { id, error, .. } => {
                self.set_state(id, TaskState::Failed(error));
            }
            Event::Cancelled { id, .. } => {
                self.set_state(id, TaskState::Cancelled);
            }
            Event::Log { level, message } => self.push_log(level, message),
            Event::Data(data) => self.data(data),
        }
    }

    /// Move task `id` to `state`, log it, and say which task it was.
    fn set_state(&mut self, id: TaskId, state: TaskState) -> Option<TaskKind> {
        let task = self.tasks.iter_mut().find(|t| t.id == id)?;
        let line = format!("{}: {}", task.label, state_text(&state));
        let level = match state {
            TaskState::Failed(_) => LogLevel::Error,
            _ => LogLevel::Info,
        };
        task.state = state;
        let kind = task.kind;
        self.push_log(level, line);
        Some(kind)
    }

    fn data(&mut self, data: ImdEvent) {
        match data {
            ImdEvent::ContextFrame {
                camera,
                image,
                markers,
            } => {
                if let Some(view) = self.views.context.get_mut(camera) {
                    view.set(image, markers);
                }
            }
            ImdEvent::Estimate(e) => {
                if let Some(p) = e.pnp_mm {
                    self.last_pnp = Some(LastPnp {
                        camera: e.camera,
                        t_s: e.t_s,
                        stage_mm: p,
                    });
                }
                self.estimate = Some(e);
            }
            ImdEvent::StereoFrame(image) => self.views.stereo.set(image, Vec::new()),
            ImdEvent::FocusSample { z_um, score } => self.focus.push(z_um, score),
            ImdEvent::Aligned(outcome) => self.alignment = Some(outcome),
            ImdEvent::Centred(outcome) => {
                self.push_log(
                    LogLevel::Info,
                    format!(
                        "Holder rim centred in the stereoscope view: {:.0} µm off after {} moves",
                        outcome.rim_distance_um, outcome.moves
                    ),
                );
                self.centred = Some(outcome);
            }
            ImdEvent::Focused(outcome) => self.focus.set_best(outcome.best_z_um),
            ImdEvent::Mosaic(view) => self.mosaic.set(view),
            ImdEvent::Trajectory(record, scores) => self.trajectory.set(&record, scores),
            ImdEvent::RunPhase(phase) => self.run.enter(phase),
            ImdEvent::RunPhaseDone(phase, rig_s) => self.run.ended(phase, rig_s),
            ImdEvent::RunDone(summary) => {
                self.push_log(LogLevel::Info, summary.to_string());
                self.run.done(summary);
            }
        }
    }

    pub(super) fn push_log(&mut self, level: LogLevel, line: String) {
        self.log.push_back((level, line));
        while self.log.len() > LOG_LINES {
            self.log.pop_front();
        }
    }
}
