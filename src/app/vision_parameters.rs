//! Region 2, vision part: the yolk detector's parameters (seed 001 Fig. 1: threshold, filter,
//! excessive dilation 9×9 × 11, particle limits, Hough circles). Any change re-runs Visual
//! recognition on the current image; Save writes them to the TOML config file.

use super::command::Command;
use crate::vision::zebrafish::YolkParams;
use crate::vision::zebrafish::background::Polarity;
use crate::vision::zebrafish::morphology::DilationMode;
use crate::vision::zebrafish::threshold::ThresholdMode;
use egui::{DragValue, Ui};
use std::path::PathBuf;

/// The detector's parameters as edited, and the file they live in.
pub struct VisionParameters {
    /// The parameters in force.
    pub params: YolkParams,
    /// The TOML file they are loaded from and saved to.
    pub path: PathBuf,
}

impl VisionParameters {
    /// Draw the editor; changes push [`Command::VisionParamsChanged`], Save pushes
    /// [`Command::SaveVisionParams`]. Saving the default file needs `may_save` (an admin).
    pub fn ui(
        &mut self,
        ui: &mut Ui,
        logged_in: bool,
        may_save: bool,
        commands: &mut Vec<Command>,
    ) {
        let before = self.params.clone();
        ui.add_enabled_ui(logged_in, |ui| {
            egui::Grid::new("vision_parameters").num_columns(2).show(ui, |ui| params_ui(ui, &mut self.params));
            ui.horizontal(|ui| {
                if ui
                    .add_enabled(may_save, egui::Button::new("Save"))
                    .on_hover_text(format!("Write to {}", self.path.display()))
                    .on_disabled_hover_text("Only an admin may change the default recognition parameters; changes apply to this session.")
                    .clicked()
                {
                    commands.push(Command::SaveVisionParams);
                }
                if ui.button("Paper's method").on_hover_text("Only the seed's steps: Kapur, filter, 9×9 × 11 dilation, largest region, largest circle").clicked() {
                    self.params = YolkParams::paper();
                }
                if ui.button("Defaults").on_hover_text("The seed's steps plus the robustness steps").clicked() {
                    self.params = YolkParams::default();
                }
            });
        });
        if self.params != before {
            commands.push(Command::VisionParamsChanged);
        }
    }
}

fn params_ui(ui: &mut Ui, p: &mut YolkParams) {
    let label = ui.label("Threshold");
    ui.horizontal(|ui| {
        ui.selectable_value(&mut p.threshold, ThresholdMode::Kapur, "Kapur (eq. 2–9)");
        ui.selectable_value(&mut p.threshold, ThresholdMode::Otsu, "Otsu");
        let is_fixed = matches!(p.threshold, ThresholdMode::Fixed(_));
        if ui.selectable_label(is_fixed, "Fixed").clicked() && !is_fixed {
            p.threshold = ThresholdMode::Fixed(128);
        }
        if let ThresholdMode::Fixed(k) = &mut p.threshold {
            ui.add(DragValue::new(k).range(0..=255))
                .labelled_by(label.id);
        }
    });
    ui.end_row();
    ui.label("Polarity");
    ui.horizontal(|ui| {
        ui.selectable_value(&mut p.polarity, Polarity::Auto, "Auto");
        ui.selectable_value(&mut p.polarity, Polarity::DarkSpecimen, "Dark specimen");
        ui.selectable_value(&mut p.polarity, Polarity::BrightSpecimen, "Bright specimen");
    });
    ui.end_row();
    number(ui, "Pixel scale", &mut p.um_per_px, 0.1..=50.0, " µm/px");
    let label = ui.label("Yolk diameter");
    ui.horizontal(|ui| {
        ui.add(
            DragValue::new(&mut p.yolk_diameter_um[0])
                .range(10.0..=5000.0)
                .suffix(" µm"),
        )
        .labelled_by(label.id);
        ui.add(
            DragValue::new(&mut p.yolk_diameter_um[1])
                .range(10.0..=5000.0)
                .suffix(" µm"),
        )
        .labelled_by(label.id);
    });
    ui.end_row();
    integer(ui, "Filter kernel", &mut p.filter_kernel_px, 0..=31, " px");
    integer(
        ui,
        "Dilation kernel",
        &mut p.dilation_kernel_px,
        1..=31,
        " px",
    );
    integer(
        ui,
        "Dilation iterations",
        &mut p.dilation_iterations,
        0..=30,
        "",
    );
    ui.label("Dilation");
    ui.horizontal(|ui| {
        ui.selectable_value(
            &mut p.dilation_mode,
            DilationMode::SingleLarge,
            "one large square",
        );
        ui.selectable_value(&mut p.dilation_mode, DilationMode::Iterated, "iterated");
    });
    ui.end_row();
    number(
        ui,
        "Min region area",
        &mut p.min_region_area_um2,
        0.0..=5_000_000.0,
        " µm²",
    );
    number(
        ui,
        "Max region fraction",
        &mut p.max_region_fraction,
        0.01..=1.0,
        "",
    );
    number(ui, "Hough dp", &mut p.hough_dp, 1.0..=4.0, "");
    number(
        ui,
        "Hough Canny threshold",
        &mut p.hough_param1,
        1.0..=255.0,
        "",
    );
    number(ui, "Hough votes", &mut p.hough_param2, 1.0..=255.0, "");
    ui.label("Robustness steps");
    ui.horizontal(|ui| {
        ui.checkbox(&mut p.flatten, "flatten background");
        ui.checkbox(&mut p.reject_walls, "reject walls");
        ui.checkbox(&mut p.yolk_test, "yolk test");
    });
    ui.end_row();
}

fn number(
    ui: &mut Ui,
    name: &str,
    v: &mut f64,
    range: std::ops::RangeInclusive<f64>,
    suffix: &str,
) {
    let label = ui.label(name);
    ui.add(DragValue::new(v).range(range).suffix(suffix))
        .labelled_by(label.id);
    ui.end_row();
}

fn integer(
    ui: &mut Ui,
    name: &str,
    v: &mut i32,
    range: std::ops::RangeInclusive<i32>,
    suffix: &str,
) {
    let label = ui.label(name);
    ui.add(DragValue::new(v).range(range).suffix(suffix))
        .labelled_by(label.id);
    ui.end_row();
}
