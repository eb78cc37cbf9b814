//! The tasks a button press produces (seed 001 Fig. 3b: elements a, b, c, d of the task queue).
//! Each task carries the values it needs at press time, so a queued task never reads the UI.

use crate::devices::InjectorSettings;
use crate::store::RunId;
use crate::tasks::TaskLabel;
use crate::vision::zebrafish::YolkParams;
use crate::workflow::InjectionPoints;

/// One unit of work for the motion worker.
#[derive(Clone, Debug, PartialEq)]
pub enum Task {
    /// A button of the function region that drives the devices directly.
    Manual(ManualTask),
    /// Visual calibration (issue 5 item 2): pixel → stage µm by phase correlation, stored in the
    /// journal for the objective and used by the following runs.
    VisualCalibration {
        /// Who is logged in.
        operator: String,
    },
    /// Teach B by hand: the operator jogged the needle tip onto the crosshair, touching the
    /// agarose; its position becomes injection point B for this rig and objective.
    TeachInjectionPoint {
        /// Who is logged in.
        operator: String,
    },
    /// Teach B by vision: find the needle tip in the image, bring it onto the crosshair and
    /// down to the agarose surface, and store that position as injection point B.
    FindInjectionPoint {
        /// Who is logged in.
        operator: String,
    },
    /// Auto microinjection of the whole layout (seed 001 Fig. 6), or resume an interrupted run.
    AutoMicroinjection(Box<AutoRequest>),
}

/// The tasks of seed 001's function region that move the devices directly.
#[derive(Clone, Debug, PartialEq)]
pub enum ManualTask {
    /// "Start" of seed 001 Fig. 6: initialise and bring the needle to standby point A.
    Start { points: InjectionPoints },
    /// Jog the XY stage by a relative offset (µm).
    JogStage {
        dx_um: f64,
        dy_um: f64,
        points: InjectionPoints,
    },
    /// Jog the manipulator by a relative offset (µm).
    JogNeedle { d_um: [f64; 3] },
    /// Move the needle to standby point A.
    GoToStandby { points: InjectionPoints },
    /// Move the needle from A to injection point B along the 45° diagonal (via A if elsewhere).
    GoToInjection { points: InjectionPoints },
    /// Program the injector's volume and rate.
    SetInjector(InjectorSettings),
}

impl TaskLabel for Task {
    fn label(&self) -> String {
        match self {
            Task::Manual(m) => m.label(),
            Task::VisualCalibration { .. } => "Visual calibration".into(),
            Task::TeachInjectionPoint { .. } => "Teach B (needle position)".into(),
            Task::FindInjectionPoint { .. } => "Find needle tip (teach B)".into(),
            Task::AutoMicroinjection(r) => match r.resume {
                Some(run) => format!("Auto microinjection: resume run {run}"),
                None => "Auto microinjection".into(),
            },
        }
    }
}

impl TaskLabel for ManualTask {
    fn label(&self) -> String {
        match self {
            ManualTask::Start { .. } => "Start: needle to standby A".into(),
            ManualTask::JogStage { dx_um, dy_um, .. } => {
                format!("Jog stage by ({dx_um:+.0}, {dy_um:+.0}) µm")
            }
            ManualTask::JogNeedle { d_um: [x, y, z] } => {
                format!("Jog needle by ({x:+.0}, {y:+.0}, {z:+.0}) µm")
            }
            ManualTask::GoToStandby { .. } => "Go to standby A".into(),
            ManualTask::GoToInjection { .. } => "Go to injection B".into(),
            ManualTask::SetInjector(s) => format!(
                "Set injector to {:.1} nL at {:.1} nL/s",
                s.volume_nl, s.rate_nl_per_s
            ),
        }
    }
}

/// One Auto microinjection request, with the values at press time.
#[derive(Clone, Debug, PartialEq)]
pub struct AutoRequest {
    /// Standby A and injection B.
    pub points: InjectionPoints,
    /// Recognition parameters.
    pub yolk: YolkParams,
    /// Who is logged in.
    pub operator: String,
    /// Continue this interrupted run instead of starting a new one.
    pub resume: Option<RunId>,
}
