//! The one-click IMD run in the window: each phase as it is entered and its rig time once it
//! ended, against seed 000 Table I, and the last completed trial.

use crate::runtime::imd::ImdRunSummary;
use crate::workflow::imd::run::ImdPhase;
use egui::Ui;

/// Seed 000 Table I's average time of the stage a phase belongs to (the injection stage's
/// steps share its 47.1 s, shown on its first row).
fn table_i(phase: ImdPhase) -> &'static str {
    match phase {
        ImdPhase::StageAlignment => "30.5 s",
        ImdPhase::Autofocus => "24.2 s",
        ImdPhase::Centering => "56.3 s",
        ImdPhase::PipetteAlignment => "47.1 s (injection, to the retract)",
        ImdPhase::Contact | ImdPhase::Injection | ImdPhase::Retract => "",
    }
}

/// Where the newest run is.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunProgress {
    /// Phases entered, with their rig time once ended well.
    phases: Vec<(ImdPhase, Option<f64>)>,
    /// The newest completed run.
    last: Option<ImdRunSummary>,
}

impl RunProgress {
    /// A run started: forget the phases of the one before.
    pub(super) fn start(&mut self) {
        self.phases.clear();
    }

    /// The run entered `phase`.
    pub(super) fn enter(&mut self, phase: ImdPhase) {
        self.phases.push((phase, None));
    }

    /// `phase` ended well after `rig_s`.
    pub(super) fn ended(&mut self, phase: ImdPhase, rig_s: f64) {
        if let Some(p) = self.phases.iter_mut().rev().find(|(p, _)| *p == phase) {
            p.1 = Some(rig_s);
        }
    }

    /// The run completed.
    pub(super) fn done(&mut self, summary: ImdRunSummary) {
        self.last = Some(summary);
    }

    /// The phases of the newest run, entered so far, with their rig times once ended.
    pub fn phases(&self) -> &[(ImdPhase, Option<f64>)] {
        &self.phases
    }

    /// The newest completed run.
    pub fn last(&self) -> Option<&ImdRunSummary> {
        self.last.as_ref()
    }

    pub(super) fn ui(&self, ui: &mut Ui) {
        if self.phases.is_empty() {
            return;
        }
        egui::CollapsingHeader::new("IMD injection run (Table I)")
            .default_open(true)
            .show(ui, |ui| {
                egui::Grid::new("imd_run_phases")
                    .striped(true)
                    .show(ui, |ui| {
                        ui.strong("phase");
                        ui.strong("rig time");
                        ui.strong("seed 000 Table I");
                        ui.end_row();
                        for (phase, rig_s) in &self.phases {
                            ui.label(phase.name());
                            match rig_s {
                                Some(s) => ui.label(format!("{s:.1} s")),
                                None => ui.label("…"),
                            };
                            ui.label(table_i(*phase));
                            ui.end_row();
                        }
                    });
                if let Some(last) = &self.last {
                    ui.label(last.to_string());
                }
            });
    }
}
