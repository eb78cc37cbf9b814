//! The IMD window's charts and readouts: the live focus curve S(z) of the autofocus (seed 000
//! III-B, eq. 4), the trajectory experiment of seed 000 IV-A (Fig. 6) with both pipelines'
//! scores, the fused stage estimate and the alignment outcome (III-A).

use crate::vision::pose::pipeline::PoseEstimate;
use crate::workflow::imd::fine_alignment::FineAlignmentOutcome;
use crate::workflow::imd::stage_alignment::AlignmentOutcome;
use crate::workflow::imd::trajectory::TrajectoryRecord;
use crate::workflow::imd::trajectory_stats::{PipelineScores, TrajectoryScores};
use egui::{Color32, Ui};
use egui_plot::{Legend, Line, MarkerShape, Plot, PlotPoint, PlotPoints, Points, VLine};
use nalgebra::Vector3;

/// The focus samples in the order taken, and the best z once the search has ended.
#[derive(Clone, Debug, Default)]
pub struct FocusCurve {
    samples: Vec<[f64; 2]>,
    best_z_um: Option<f64>,
}

impl FocusCurve {
    /// Forget the samples (a new autofocus starts).
    pub fn clear(&mut self) {
        self.samples.clear();
        self.best_z_um = None;
    }

    /// Add a sample: stage z (µm) and S(z).
    pub fn push(&mut self, z_um: f64, score: f64) {
        self.samples.push([z_um, score]);
    }

    /// Mark the z the search settled on.
    pub fn set_best(&mut self, z_um: f64) {
        self.best_z_um = Some(z_um);
    }

    /// The samples (z µm, S) in the order taken.
    pub fn samples(&self) -> &[[f64; 2]] {
        &self.samples
    }

    /// The best z, µm, once the autofocus has finished.
    pub fn best_z_um(&self) -> Option<f64> {
        self.best_z_um
    }

    /// Draw S(z): the samples as points joined in the order taken, the best z as a line.
    pub fn ui(&self, ui: &mut Ui) {
        let n = self.samples.len();
        match self.best_z_um {
            Some(z) => ui.label(format!(
                "{n} samples, joined in the order taken; best z {z:.1} µm (green)"
            )),
            None => ui.label(format!("{n} samples, joined in the order taken")),
        };
        Plot::new("imd_focus_curve")
            .height(170.0)
            .x_axis_label("stage z (µm)")
            .y_axis_label("S(z)")
            .show(ui, |p| {
                let order = PlotPoints::from(self.samples.clone());
                p.line(
                    Line::new("order taken", order)
                        .color(Color32::from_gray(120))
                        .width(1.0),
                );
                let points = PlotPoints::from(self.samples.clone());
                p.points(
                    Points::new("S(z)", points)
                        .radius(3.0)
                        .shape(MarkerShape::Circle),
                );
                if let Some(z) = self.best_z_um {
                    p.vline(
                        VLine::new("best z", z)
                            .color(Color32::from_rgb(40, 200, 60))
                            .width(2.0),
                    );
                }
            });
    }
}

/// Names of the axes the legs move along.
const AXES: [&str; 3] = ["X", "Y", "Z"];

/// One axis's out and back legs: displacement along the leg's motion (mm) against rig time (s).
#[derive(Clone, Debug, Default)]
struct AxisSeries {
    truth: Vec<PlotPoint>,
    /// PnP per camera (index into the pose rig's cameras).
    pnp: Vec<Vec<PlotPoint>>,
    fused: Vec<PlotPoint>,
}

/// The trajectory experiment's result (seed 000 Fig. 6): the series per axis and the scores.
#[derive(Clone, Debug, Default)]
pub struct TrajectoryPlot {
    axis: usize,
    /// The camera whose PnP points are drawn; all cameras when `None`.
    pnp_camera: Option<usize>,
    series: Vec<AxisSeries>,
    scores: Option<TrajectoryScores>,
}

impl TrajectoryPlot {
    /// Show a new recording and its scores. The coordinate plotted for the legs of one axis
    /// is the displacement from the truth at the start of its out leg along that leg's true
    /// direction, so a rotated stage reads the same as an aligned one.
    pub fn set(&mut self, record: &TrajectoryRecord, scores: TrajectoryScores) {
        self.series = (0..AXES.len())
            .map(|axis| {
                let out_leg = 2 * axis;
                let Some(&u) = record.leg_directions.get(out_leg) else {
                    return AxisSeries::default();
                };
                let legs = |leg: usize| leg == out_leg || leg == out_leg + 1;
                let mut samples = record.samples.iter().filter(|s| legs(s.leg)).peekable();
                let Some(start) = samples.peek().map(|s| s.truth_mm) else {
                    return AxisSeries::default();
                };
                let along = |p: nalgebra::Vector3<f64>| (p - start).dot(&u);
                let mut series = AxisSeries::default();
                for s in samples {
                    series.truth.push(PlotPoint::new(s.t_s, along(s.truth_mm)));
                    series.fused.push(PlotPoint::new(s.t_s, along(s.fused_mm)));
                    if let Some(p) = s.pnp_mm {
                        if series.pnp.len() <= s.camera {
                            series.pnp.resize_with(s.camera + 1, Vec::new);
                        }
                        series.pnp[s.camera].push(PlotPoint::new(s.t_s, along(p)));
                    }
                }
                series
            })
            .collect();
        self.pnp_camera = Some(scores.best_pnp_camera);
        self.scores = Some(scores);
    }

    /// The scores of the recording shown.
    pub fn scores(&self) -> Option<&TrajectoryScores> {
        self.scores.as_ref()
    }

    /// Draw the axis and PnP camera selectors, the chart of the chosen axis's legs and the
    /// scores table; `cameras` names the context cameras.
    pub fn ui(&mut self, ui: &mut Ui, cameras: &[String]) {
        let Some(scores) = &self.scores else {
            ui.weak("No experiment yet: Trajectory experiment runs one (virtual rig time).");
            return;
        };
        ui.horizontal(|ui| {
            ui.label("Legs along");
            for (i, name) in AXES.iter().enumerate() {
                ui.selectable_value(&mut self.axis, i, *name);
            }
            ui.separator();
            let camera_name = |c: Option<usize>| match c {
                Some(c) => cameras
                    .get(c)
                    .cloned()
                    .unwrap_or_else(|| format!("cam {c}")),
                None => "all cameras".to_string(),
            };
            egui::ComboBox::from_label("PnP from")
                .selected_text(camera_name(self.pnp_camera))
                .show_ui(ui, |ui| {
                    for c in (0..cameras.len()).map(Some).chain([None]) {
                        ui.selectable_value(&mut self.pnp_camera, c, camera_name(c));
                    }
                });
        });
        let empty = AxisSeries::default();
        let series = self.series.get(self.axis).unwrap_or(&empty);
        Plot::new("imd_fig6")
            .height(200.0)
            .legend(Legend::default())
            .x_axis_label("rig time (s)")
            .y_axis_label(format!("{} displacement (mm)", AXES[self.axis]))
            .show(ui, |p| {
                p.line(
                    Line::new("Truth", PlotPoints::from(series.truth.as_slice()))
                        .color(Color32::GRAY),
                );
                for (camera, pnp) in series.pnp.iter().enumerate() {
                    if self.pnp_camera.is_none_or(|c| c == camera) {
                        p.points(
                            Points::new("PnP", PlotPoints::from(pnp.as_slice()))
                                .radius(1.5)
                                .color(Color32::from_rgb(230, 120, 40)),
                        );
                    }
                }
                p.line(
                    Line::new("KF + BA", PlotPoints::from(series.fused.as_slice()))
                        .color(Color32::from_rgb(60, 130, 255))
                        .width(1.5),
                );
            });
        scores_ui(ui, scores, cameras);
    }
}

/// The scores table: per-axis error and cross-axis jitter of both pipelines, and the reduction.
fn scores_ui(ui: &mut Ui, scores: &TrajectoryScores, cameras: &[String]) {
    let name = |c: usize| match cameras.get(c) {
        Some(n) => format!("cam {c} ({n})"),
        None => format!("cam {c}"),
    };
    egui::Grid::new("imd_scores")
        .striped(true)
        .num_columns(7)
        .show(ui, |ui| {
            for h in [
                "pipeline",
                "X mm",
                "Y mm",
                "Z mm",
                "mean mm",
                "jitter mm",
                "jitter %",
            ] {
                ui.strong(h);
            }
            ui.end_row();
            let by_camera = scores.pnp_by_camera.iter().map(|(c, s)| {
                let best = if *c == scores.best_pnp_camera {
                    ", best"
                } else {
                    ""
                };
                (format!("PnP {}{best}", name(*c)), s)
            });
            let rows = [("PnP all".to_string(), &scores.pnp)]
                .into_iter()
                .chain(by_camera)
                .chain([("KF + BA".to_string(), &scores.kf_ba)]);
            for (name, s) in rows {
                score_row_ui(ui, &name, s);
            }
        });
    ui.label(format!(
        "per-axis error reduction: {:.1} % (against PnP on {}, the best camera; {:.1} % against PnP over all frames); {} frames",
        scores.error_reduction_pct, name(scores.best_pnp_camera), scores.all_frames_reduction_pct, scores.frames
    ));
    egui::CollapsingHeader::new("Scores as text").show(ui, |ui| {
        ui.monospace(scores.to_string());
    });
}

fn score_row_ui(ui: &mut Ui, name: &str, s: &PipelineScores) {
    ui.label(name);
    for v in s.axis_rms_mm {
        ui.monospace(format!("{v:.4}"));
    }
    ui.monospace(format!("{:.4}", s.axis_rms_mean_mm));
    ui.monospace(format!("{:.4}", s.jitter_sd_mm));
    ui.monospace(format!("{:.2}", s.jitter_pct));
    ui.end_row();
}

/// The last PnP value: camera index, frame time (s) and stage origin (mm).
#[derive(Clone, Debug, PartialEq)]
pub struct LastPnp {
    /// Camera index in the pose rig.
    pub camera: usize,
    /// Frame time, s.
    pub t_s: f64,
    /// Stage origin, table frame, mm.
    pub stage_mm: Vector3<f64>,
}

/// The fused estimate (x, y, z ± 1σ from the covariance diagonal) and the last PnP value.
pub fn estimate_ui(
    ui: &mut Ui,
    estimate: Option<&PoseEstimate>,
    pnp: Option<&LastPnp>,
    names: &[String],
) {
    let Some(e) = estimate else {
        ui.weak("No estimate yet: Refresh views or Stage alignment starts the pose pipeline.");
        return;
    };
    let name = |i: usize| {
        names
            .get(i)
            .cloned()
            .unwrap_or_else(|| format!("camera {i}"))
    };
    egui::Grid::new("imd_estimate")
        .num_columns(4)
        .striped(true)
        .show(ui, |ui| {
            for h in ["", "x mm", "y mm", "z mm"] {
                ui.strong(h);
            }
            ui.end_row();
            ui.label("KF + BA");
            for i in 0..3 {
                let sd = e.stage_cov[(i, i)].max(0.0).sqrt();
                ui.monospace(format!("{:.3} +/- {sd:.3}", e.stage_mm[i]));
            }
            ui.end_row();
            ui.label("PnP");
            for i in 0..3 {
                ui.monospace(pnp.map_or("-".into(), |p| format!("{:.3}", p.stage_mm[i])));
            }
            ui.end_row();
        });
    let fused = if e.fused { "fused" } else { "not fused" };
    ui.small(format!(
        "last frame: {} at {:.2} s, {fused}",
        name(e.camera),
        e.t_s
    ));
    if let Some(p) = pnp {
        ui.small(format!("last PnP: {} at {:.2} s", name(p.camera), p.t_s));
    }
}

/// Coarse positioning's outcome (seed 000 III-A) and, when it followed, fine alignment's.
pub fn alignment_ui(
    ui: &mut Ui,
    outcome: Option<&AlignmentOutcome>,
    centred: Option<&FineAlignmentOutcome>,
) {
    let Some(a) = outcome else { return };
    ui.strong("Alignment outcome");
    ui.label(format!(
        "remaining {:.3} mm after {} corrections, rig time {:.1} s",
        a.remaining_mm, a.corrections, a.rig_time_s
    ));
    let f = a.final_estimate_mm;
    ui.small(format!(
        "final estimate ({:.3}, {:.3}, {:.3}) mm",
        f.x, f.y, f.z
    ));
    if let Some(c) = centred {
        ui.label(format!(
            "fine alignment: rim {:.0} µm from the image centre after {} moves, rig time {:.1} s",
            c.rim_distance_um, c.moves, c.rig_time_s
        ));
    }
}
