//! The run's results (seed 001 eq. 12–15, Table 3, Fig. 8): N_total, T_total, N_suc, R_suc,
//! T_suc per row of the layout, cumulative; survivors counted the next day (N_sur, R_sur,
//! T_sur); charts of cumulative successes and time against samples; CSV export.

use super::command::Command;
use crate::store::RunId;
use crate::workflow::metrics::RunMetrics;
use egui::{DragValue, Ui};
use egui_plot::{Legend, Line, Plot, PlotPoints};

/// One injected groove of the run shown and its judgement (seed 001's inspection).
#[derive(Clone, Debug, PartialEq)]
pub struct InspectedSample {
    /// Row M and column N.
    pub well: (u32, u32),
    /// Injected into the target or not, if judged.
    pub success: Option<bool>,
    /// Who judged: `auto` (the run's own check) or the operator.
    pub by: String,
}

/// The run shown, its metrics, its injected grooves for inspection, and the survivors being
/// entered.
#[derive(Default)]
pub struct RunPanel {
    /// The run shown (the newest started or resumed).
    pub run: Option<RunId>,
    /// Its metrics, from the newest progress event.
    pub metrics: Option<RunMetrics>,
    /// Interrupted runs found in the journal at start, newest first.
    pub interrupted: Vec<RunId>,
    /// The run's injected grooves, in the order they were injected.
    pub samples: Vec<InspectedSample>,
    n_sur: u32,
}

impl RunPanel {
    /// The run injected groove `well`, judged `success` by its own check.
    pub fn injected(&mut self, well: (u32, u32), success: Option<bool>) {
        self.samples.retain(|s| s.well != well);
        self.samples.push(InspectedSample {
            well,
            success,
            by: "auto".into(),
        });
    }

    /// The operator's inspection of `well` in `run` was recorded; `metrics` follow from it.
    pub fn inspected(&mut self, run: RunId, well: (u32, u32), success: bool, metrics: RunMetrics) {
        if self.run != Some(run) {
            return;
        }
        if let Some(s) = self.samples.iter_mut().find(|s| s.well == well) {
            s.success = Some(success);
            s.by = "operator".into();
        }
        self.metrics = Some(metrics);
    }

    /// The inspection list: each injected groove with its judgement and the operator's
    /// Injected / Failed buttons (seed 001: success is confirmed by inspection).
    fn inspection_ui(
        &mut self,
        ui: &mut Ui,
        run: RunId,
        logged_in: bool,
        commands: &mut Vec<Command>,
    ) {
        egui::CollapsingHeader::new(format!("Inspection ({} injected)", self.samples.len()))
            .id_salt("inspection")
            .show(ui, |ui| {
                egui::ScrollArea::vertical()
                    .max_height(160.0)
                    .show(ui, |ui| {
                        for s in &self.samples {
                            ui.horizontal(|ui| {
                                let verdict = match s.success {
                                    Some(true) => "injected",
                                    Some(false) => "failed",
                                    None => "not judged",
                                };
                                ui.monospace(format!(
                                    "M = {:>2}, N = {:>2}: {verdict} ({})",
                                    s.well.0, s.well.1, s.by
                                ));
                                ui.add_enabled_ui(logged_in, |ui| {
                                    if ui.small_button("Injected").clicked() {
                                        commands.push(Command::ConfirmSuccess(run, s.well, true));
                                    }
                                    if ui.small_button("Failed").clicked() {
                                        commands.push(Command::ConfirmSuccess(run, s.well, false));
                                    }
                                });
                            });
                        }
                    });
            });
    }

    /// Draw the Table 3 lines, the Fig. 8 charts and the export / survivors controls.
    pub fn ui(&mut self, ui: &mut Ui, logged_in: bool, commands: &mut Vec<Command>) {
        let Some(run) = self.run else {
            ui.weak("No run yet: Auto microinjection starts one.");
            return;
        };
        ui.label(format!("Run {run}"));
        let Some(m) = &self.metrics else { return };
        egui::Grid::new("table3")
            .striped(true)
            .num_columns(8)
            .show(ui, |ui| {
                for h in [
                    "N_total",
                    "T_total s",
                    "N_suc",
                    "R_suc %",
                    "T_suc s",
                    "N_sur",
                    "R_sur %",
                    "T_sur s",
                ] {
                    ui.strong(h);
                }
                ui.end_row();
                let opt = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map_or("-".to_string(), f);
                for r in &m.rows {
                    ui.monospace(r.n_total.to_string());
                    ui.monospace(format!("{:.1}", r.t_total_s));
                    ui.monospace(r.n_suc.to_string());
                    ui.monospace(format!("{:.2}", r.r_suc * 100.0));
                    ui.monospace(format!("{:.2}", r.t_suc_s));
                    ui.monospace(r.n_sur.map_or("-".into(), |n| n.to_string()));
                    ui.monospace(opt(r.r_sur, &|v| format!("{:.2}", v * 100.0)));
                    ui.monospace(opt(r.t_sur_s, &|v| format!("{v:.2}")));
                    ui.end_row();
                }
            });
        if m.uncertain > 0 {
            ui.colored_label(
                ui.visuals().warn_fg_color,
                format!(
                    "{} groove(s) uncertain after an interruption: check them by eye.",
                    m.uncertain
                ),
            );
        }
        let successes: PlotPoints = m
            .cumulative_successes
            .iter()
            .map(|&(n, s)| [n as f64, s as f64])
            .collect();
        let times: PlotPoints = m
            .cumulative_time_s
            .iter()
            .map(|&(n, t)| [n as f64, t])
            .collect();
        ui.columns(2, |cols| {
            Plot::new("cumulative_successes")
                .height(140.0)
                .legend(Legend::default())
                .x_axis_label("samples")
                .show(&mut cols[0], |p| p.line(Line::new("N_suc", successes)));
            Plot::new("cumulative_time")
                .height(140.0)
                .legend(Legend::default())
                .x_axis_label("samples")
                .show(&mut cols[1], |p| p.line(Line::new("T_total (s)", times)));
        });
        self.inspection_ui(ui, run, logged_in, commands);
        ui.horizontal(|ui| {
            if ui.button("Export CSV").clicked() {
                commands.push(Command::ExportRunCsv(run));
            }
            ui.add_enabled_ui(logged_in, |ui| {
                let label = ui.label("Survivors next day");
                ui.add(DragValue::new(&mut self.n_sur).range(0..=10_000))
                    .labelled_by(label.id);
                if ui.button("Save N_sur").clicked() {
                    commands.push(Command::SaveSurvivors(run, self.n_sur));
                }
            });
        });
    }
}
