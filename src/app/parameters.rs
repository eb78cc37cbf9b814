//! Region 2 of seed 001 Fig. 3a: parameter settings. Editing needs a logged-in user.

use super::command::Command;
use crate::devices::Illumination;
use crate::devices::InjectorSettings;
use crate::workflow::InjectionPoints;
use egui::{DragValue, Ui};

/// The operator's parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Parameters {
    /// Stage jog step, µm.
    pub stage_step_um: f64,
    /// Needle jog step, µm.
    pub needle_step_um: f64,
    /// Standby point A and injection point B.
    pub points: InjectionPoints,
    /// B was taught on this rig (Teach B, Find needle tip, or stored in the journal).
    pub taught_b: bool,
    /// Injector volume and rate.
    pub injector: InjectorSettings,
    /// Microscope focus of the simulated rig, µm from the agarose surface.
    pub focus_um: f64,
    /// Illumination of the simulated rig.
    pub illumination: Illumination,
}

impl Parameters {
    /// Defaults for a rig with these taught points and this injector programming.
    pub fn new(points: InjectionPoints, injector: InjectorSettings) -> Self {
        Self {
            stage_step_um: 500.0,
            needle_step_um: 100.0,
            points,
            taught_b: false,
            injector,
            focus_um: 0.0,
            illumination: Illumination::BrightField,
        }
    }

    /// Draw the settings; disabled (read-only) until `logged_in`.
    pub fn ui(&mut self, ui: &mut Ui, logged_in: bool, commands: &mut Vec<Command>) {
        if !logged_in {
            ui.weak("Log in to change parameters.");
        }
        ui.add_enabled_ui(logged_in, |ui| self.settings_ui(ui, commands));
    }

    fn settings_ui(&mut self, ui: &mut Ui, commands: &mut Vec<Command>) {
        let Self {
            stage_step_um,
            needle_step_um,
            points,
            taught_b,
            injector,
            focus_um,
            illumination,
        } = self;
        egui::Grid::new("parameters").num_columns(2).show(ui, |ui| {
            ui.label("Stage jog step");
            ui.add(
                DragValue::new(stage_step_um)
                    .range(1.0..=20000.0)
                    .suffix(" µm"),
            );
            ui.end_row();
            ui.label("Needle jog step");
            ui.add(
                DragValue::new(needle_step_um)
                    .range(1.0..=5000.0)
                    .suffix(" µm"),
            );
            ui.end_row();
            ui.label("Injection point B");
            let b_changed = if *taught_b {
                xyz_ui(ui, &mut points.injection_point_um)
            } else {
                ui.weak("not taught: Teach B or Find needle tip");
                false
            };
            ui.end_row();
            if b_changed {
                *points = InjectionPoints::from_injection_point(points.injection_point_um);
            }
            ui.label("Standby point A");
            xyz_ui(ui, &mut points.standby_point_um);
            ui.end_row();
            ui.label("Volume");
            let v = ui.add(
                DragValue::new(&mut injector.volume_nl)
                    .range(0.1..=1000.0)
                    .speed(0.1)
                    .suffix(" nL"),
            );
            ui.end_row();
            ui.label("Rate");
            let r = ui.add(
                DragValue::new(&mut injector.rate_nl_per_s)
                    .range(1.0..=500.0)
                    .suffix(" nL/s"),
            );
            ui.end_row();
            if v.drag_stopped() || v.lost_focus() || r.drag_stopped() || r.lost_focus() {
                commands.push(Command::ApplyInjector(*injector));
            }
            ui.label("Focus");
            if ui
                .add(
                    DragValue::new(focus_um)
                        .range(-2000.0..=2000.0)
                        .suffix(" µm"),
                )
                .changed()
            {
                commands.push(Command::SetFocus(*focus_um));
            }
            ui.end_row();
            let label = ui.label("Illumination");
            let before = *illumination;
            egui::ComboBox::from_id_salt("illumination")
                .selected_text(illumination_name(*illumination))
                .show_ui(ui, |ui| {
                    for i in [Illumination::BrightField, Illumination::DarkBackground] {
                        ui.selectable_value(illumination, i, illumination_name(i));
                    }
                })
                .response
                .labelled_by(label.id);
            if *illumination != before {
                commands.push(Command::SetIllumination(*illumination));
            }
            ui.end_row();
        });
    }
}

/// The operator's name for an illumination style.
pub fn illumination_name(i: Illumination) -> &'static str {
    match i {
        Illumination::BrightField => "Bright-field (transmitted light)",
        Illumination::DarkBackground => "Dark background",
    }
}

fn xyz_ui(ui: &mut Ui, p: &mut [f64; 3]) -> bool {
    ui.horizontal(|ui| {
        let mut changed = false;
        for (axis, v) in ["x", "y", "z"].into_iter().zip(p.iter_mut()) {
            let label = ui.label(axis);
            changed |= ui
                .add(DragValue::new(v).range(0.0..=25000.0).speed(5.0))
                .labelled_by(label.id)
                .changed();
        }
        changed
    })
    .inner
}
