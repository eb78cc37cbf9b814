//! Region 3 of seed 001 Fig. 3a: data display — stage and needle coordinates as the devices
//! report them (and where a move in progress is heading), the current well (row M, column N),
//! counts and rates.

use egui::Ui;

/// What the data display shows this frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DataSnapshot {
    /// Stage position, µm.
    pub stage_um: Option<[f64; 2]>,
    /// Where the stage is heading, while a move is in progress.
    pub stage_target_um: Option<[f64; 2]>,
    /// Needle (manipulator) position, µm.
    pub needle_um: Option<[f64; 3]>,
    /// Where the needle is heading, while a move is in progress.
    pub needle_target_um: Option<[f64; 3]>,
    /// The newest device error, in the device's words.
    pub device_error: Option<String>,
    /// Row M and column N of the groove nearest the optical axis, with its sample kind.
    pub well: Option<(u32, u32, String)>,
    /// Standby point A in force, µm (seed 001 Fig. 7a, blue dot).
    pub standby_um: Option<[f64; 3]>,
    /// Injection point B in force, µm (seed 001 Fig. 7a, red dot).
    pub injection_um: Option<[f64; 3]>,
    /// Target point C of the last recognition, px in its image (seed 001 Fig. 7, green dot).
    pub target_px: Option<[f64; 2]>,
    /// Auto microinjection progress: (sample, of total).
    pub run_progress: Option<(usize, usize)>,
    /// Tasks finished since start.
    pub tasks_done: u32,
    /// Tasks that ended with an error.
    pub tasks_failed: u32,
    /// Tasks stopped by the operator.
    pub tasks_cancelled: u32,
    /// Injections delivered and confirmed.
    pub injections: u32,
    /// Live-view frames per second over the last second.
    pub live_fps: f64,
    /// Median UI frame time over the last frames, ms.
    pub ui_frame_ms: f64,
    /// Rig clock, s.
    pub rig_time_s: f64,
}

/// Region 3: the data display.
#[derive(Default)]
pub struct DataDisplay;

impl DataDisplay {
    /// Draw the snapshot as a two-column grid.
    pub fn ui(&mut self, ui: &mut Ui, d: &DataSnapshot) {
        egui::Grid::new("data_display")
            .num_columns(2)
            .striped(true)
            .show(ui, |ui| {
                row(
                    ui,
                    "Stage X, Y",
                    d.stage_um.map(|[x, y]| format!("{x:.1}, {y:.1} µm")),
                );
                if let Some([x, y]) = d.stage_target_um {
                    row(ui, "Stage moving to", Some(format!("{x:.1}, {y:.1} µm")));
                }
                row(
                    ui,
                    "Needle X, Y, Z",
                    d.needle_um
                        .map(|[x, y, z]| format!("{x:.1}, {y:.1}, {z:.1} µm")),
                );
                if let Some([x, y, z]) = d.needle_target_um {
                    row(
                        ui,
                        "Needle moving to",
                        Some(format!("{x:.1}, {y:.1}, {z:.1} µm")),
                    );
                }
                row(
                    ui,
                    "Row M, column N",
                    d.well
                        .as_ref()
                        .map(|(m, n, kind)| format!("M = {m}, N = {n} ({kind})")),
                );
                let xyz =
                    |p: Option<[f64; 3]>| p.map(|[x, y, z]| format!("{x:.0}, {y:.0}, {z:.0} µm"));
                row(ui, "Standby A", xyz(d.standby_um));
                row(ui, "Injection B", xyz(d.injection_um));
                row(
                    ui,
                    "Target C",
                    d.target_px.map(|[x, y]| format!("{x:.1}, {y:.1} px")),
                );
                row(
                    ui,
                    "Run progress",
                    d.run_progress.map(|(k, n)| format!("{k} / {n}")),
                );
                row(ui, "Tasks done", Some(d.tasks_done.to_string()));
                row(ui, "Tasks failed", Some(d.tasks_failed.to_string()));
                row(ui, "Tasks stopped", Some(d.tasks_cancelled.to_string()));
                row(ui, "Injections", Some(d.injections.to_string()));
                row(ui, "Live view", Some(format!("{:.1} frames/s", d.live_fps)));
                row(ui, "UI frame", Some(format!("{:.1} ms", d.ui_frame_ms)));
                row(ui, "Rig time", Some(format!("{:.1} s", d.rig_time_s)));
                if let Some(e) = &d.device_error {
                    row(ui, "Last device error", Some(e.clone()));
                }
            });
    }
}

fn row(ui: &mut Ui, name: &str, value: Option<String>) {
    ui.label(name);
    ui.monospace(value.unwrap_or_else(|| "—".into()));
    ui.end_row();
}
