//! Region 1 of seed 001 Fig. 3a: system, vision and motion function buttons.

use super::command::Command;
use crate::workflow::{InjectionPoints, ManualTask, Task};
use egui::{Button, Ui};

/// Why a button is disabled, in the operator's words.
pub const LOGIN_FIRST: &str = "Log in first: this needs an operator account.";
/// Why Auto microinjection is disabled before the rig is set up.
pub const SET_UP_FIRST: &str =
    "Set the rig up first: Visual calibration, then Teach B or Find needle tip.";

/// What the buttons need to know to draw themselves.
#[derive(Clone, Copy, Debug)]
pub struct ButtonState {
    /// A user is logged in.
    pub logged_in: bool,
    /// Live video is on.
    pub video_on: bool,
    /// The rig is running (it may be absent when its layout failed to load).
    pub rig_ready: bool,
    /// An image is in the large view (live, snapped or a picture).
    pub has_image: bool,
    /// The newest interrupted run in the journal, if any.
    pub interrupted_run: Option<crate::store::RunId>,
    /// Standby and injection points in force.
    pub points: InjectionPoints,
    /// Injection point B was taught for this rig and objective.
    pub taught_b: bool,
    /// A visual calibration is in force.
    pub calibrated: bool,
    /// Stage jog step, µm.
    pub stage_step_um: f64,
    /// Needle jog step, µm.
    pub needle_step_um: f64,
}

/// Region 1: the function buttons. Stateless: everything it shows comes from [`ButtonState`].
#[derive(Default)]
pub struct FunctionButtons;

impl FunctionButtons {
    /// Draw the three button groups side by side.
    pub fn ui(&mut self, ui: &mut Ui, s: &ButtonState, commands: &mut Vec<Command>) {
        ui.horizontal_top(|ui| {
            group(ui, "System", |ui| system_ui(ui, s, commands));
            group(ui, "Vision", |ui| vision_ui(ui, s, commands));
            group(ui, "Motion", |ui| motion_ui(ui, s, commands));
            group(ui, "Jog", |ui| jog_ui(ui, s, commands));
        });
    }
}

fn group(ui: &mut Ui, title: &str, add: impl FnOnce(&mut Ui)) {
    ui.group(|ui| {
        ui.vertical(|ui| {
            ui.strong(title);
            add(ui);
        });
    });
}

fn system_ui(ui: &mut Ui, s: &ButtonState, commands: &mut Vec<Command>) {
    let motion_ok = s.logged_in && s.rig_ready;
    if ui
        .add_enabled(motion_ok, Button::new("Start"))
        .on_hover_text("Initialise: clear the last run and bring the needle to standby A.")
        .on_disabled_hover_text(LOGIN_FIRST)
        .clicked()
    {
        commands.push(Command::Submit(Task::Manual(ManualTask::Start {
            points: s.points,
        })));
    }
    if s.logged_in {
        if ui.button("Logout").clicked() {
            commands.push(Command::Logout);
        }
    } else if ui.button("Login").clicked() {
        commands.push(Command::OpenLogin);
    }
    if ui.button("Help").clicked() {
        commands.push(Command::ToggleHelp);
    }
    if ui.button("Exit").clicked() {
        commands.push(Command::Exit);
    }
}

fn vision_ui(ui: &mut Ui, s: &ButtonState, commands: &mut Vec<Command>) {
    let video_label = if s.video_on {
        "Video: on"
    } else {
        "Video: off"
    };
    if ui
        .add_enabled(s.rig_ready, Button::new(video_label).selected(s.video_on))
        .on_hover_text("Switch the live microscope view on or off.")
        .clicked()
    {
        commands.push(Command::SetVideo(!s.video_on));
    }
    if ui
        .add_enabled(s.rig_ready, Button::new("Snap"))
        .on_hover_text("Freeze the current frame and save it to the picture folder.")
        .clicked()
    {
        commands.push(Command::Snap);
    }
    if ui
        .add_enabled(s.logged_in && s.rig_ready, Button::new("Visual calibration"))
        .on_hover_text("Find pixel to stage µm by moving the stage 300 µm each way and measuring the image shift.")
        .on_disabled_hover_text(LOGIN_FIRST)
        .clicked()
    {
        commands.push(Command::VisualCalibration);
    }
    if ui
        .add_enabled(s.logged_in && s.rig_ready, Button::new("Teach B"))
        .on_hover_text("Store the needle position as injection point B: jog the tip onto the crosshair until it touches the agarose first.")
        .on_disabled_hover_text(LOGIN_FIRST)
        .clicked()
    {
        commands.push(Command::TeachInjectionPoint);
    }
    if ui
        .add_enabled(
            s.logged_in && s.rig_ready && s.calibrated,
            Button::new("Find needle tip"),
        )
        .on_hover_text("Teach B by vision: find the tip in the image, bring it onto the crosshair and down to the agarose.")
        .on_disabled_hover_text("Log in and run Visual calibration first.")
        .clicked()
    {
        commands.push(Command::FindInjectionPoint);
    }
    if ui
        .add_enabled(s.has_image, Button::new("Visual recognition"))
        .on_hover_text(
            "Find the yolk (larva) or embryo centre in the image shown (seed 001 Fig. 1).",
        )
        .on_disabled_hover_text("No image yet: switch the video on or pick a picture.")
        .clicked()
    {
        commands.push(Command::Recognize);
    }
}

fn motion_ui(ui: &mut Ui, s: &ButtonState, commands: &mut Vec<Command>) {
    let motion_ok = s.logged_in && s.rig_ready;
    let set_up = s.taught_b && s.calibrated;
    if ui
        .add_enabled(motion_ok && set_up, Button::new("Auto microinjection"))
        .on_hover_text("Recognise and inject every groove of the layout in serpentine order (seed 001 Fig. 5-6).")
        .on_disabled_hover_text(if motion_ok { SET_UP_FIRST } else { LOGIN_FIRST })
        .clicked()
    {
        commands.push(Command::AutoMicroinjection);
    }
    if let Some(run) = s.interrupted_run
        && ui
            .add_enabled(motion_ok, Button::new(format!("Resume run {run}")))
            .on_hover_text("Continue the interrupted run: no groove is injected twice, none is skipped silently.")
            .on_disabled_hover_text(LOGIN_FIRST)
            .clicked()
    {
        commands.push(Command::ResumeRun(run));
    }
    let stop = Button::new(
        egui::RichText::new("Stop")
            .strong()
            .color(egui::Color32::WHITE),
    )
    .fill(egui::Color32::from_rgb(190, 30, 30));
    if ui
        .add(stop)
        .on_hover_text("Halt all motion at once and clear the task queue.")
        .clicked()
    {
        commands.push(Command::Stop);
    }
    if ui
        .add_enabled(motion_ok, Button::new("Go to standby A"))
        .on_disabled_hover_text(LOGIN_FIRST)
        .clicked()
    {
        commands.push(Command::Submit(Task::Manual(ManualTask::GoToStandby {
            points: s.points,
        })));
    }
    if ui
        .add_enabled(motion_ok && s.taught_b, Button::new("Go to injection B"))
        .on_hover_text("Needle from standby A to injection point B along the 45° diagonal.")
        .on_disabled_hover_text(if motion_ok {
            "Teach B first."
        } else {
            LOGIN_FIRST
        })
        .clicked()
    {
        commands.push(Command::Submit(Task::Manual(ManualTask::GoToInjection {
            points: s.points,
        })));
    }
}

fn jog_ui(ui: &mut Ui, s: &ButtonState, commands: &mut Vec<Command>) {
    let ok = s.logged_in && s.rig_ready;
    let step = s.stage_step_um;
    let n = s.needle_step_um;
    let mut jog = |ui: &mut Ui, label: &str, hint: &str, task: ManualTask| {
        if ui
            .add_enabled(ok, Button::new(label))
            .on_hover_text(hint)
            .on_disabled_hover_text(LOGIN_FIRST)
            .clicked()
        {
            commands.push(Command::Submit(Task::Manual(task)));
        }
    };
    let stage = |dx_um: f64, dy_um: f64| ManualTask::JogStage {
        dx_um,
        dy_um,
        points: s.points,
    };
    ui.horizontal(|ui| {
        jog(ui, "Stage X−", "Jog the stage in −X", stage(-step, 0.0));
        jog(ui, "Stage X+", "Jog the stage in +X", stage(step, 0.0));
        jog(ui, "Stage Y−", "Jog the stage in −Y", stage(0.0, -step));
        jog(ui, "Stage Y+", "Jog the stage in +Y", stage(0.0, step));
    });
    ui.horizontal(|ui| {
        for (label, d) in [
            ("X−", [-n, 0.0, 0.0]),
            ("X+", [n, 0.0, 0.0]),
            ("Y−", [0.0, -n, 0.0]),
            ("Y+", [0.0, n, 0.0]),
            ("Z−", [0.0, 0.0, -n]),
            ("Z+", [0.0, 0.0, n]),
        ] {
            let hint = format!("Jog the needle {label} by {n:.0} µm");
            jog(
                ui,
                &format!("Needle {label}"),
                &hint,
                ManualTask::JogNeedle { d_um: d },
            );
        }
    });
}
