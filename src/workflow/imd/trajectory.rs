//! The trajectory experiment of seed 000 IV-A (issue 6 item 4): the stage steps 5000 × 0.924 µm
//! along one axis at a time and back to the origin, X then Y then Z, while the three context
//! cameras record; every frame runs the pose pipeline, and the PnP baseline and the KF + BA
//! estimate are compared against the true stage origin (Fig. 6).

use crate::devices::context_cameras::ContextCameras;
use crate::devices::{DeviceError, Manipulator, MoveSpeed};
use crate::tasks::Cancel;
use crate::vision::VisionError;
use crate::vision::pose::PoseRig;
use crate::vision::pose::kalman::KalmanTuning;
use crate::vision::pose::pipeline::PosePipeline;
use nalgebra::Vector3;

/// The commanded trajectory.
#[derive(Clone, Debug, PartialEq)]
pub struct TrajectorySettings {
    /// Steps per axis (seed 000 IV-A: 5000).
    pub steps_per_axis: u32,
    /// Step size, µm (seed 000 IV-A: 0.924).
    pub step_um: f64,
    /// Rest before the first move and after each leg, s.
    pub dwell_s: f64,
}

impl Default for TrajectorySettings {
    fn default() -> Self {
        Self {
            steps_per_axis: 5000,
            step_um: 0.924,
            dwell_s: 0.5,
        }
    }
}

impl TrajectorySettings {
    /// Travel per leg, mm (5000 × 0.924 µm = 4.62 mm).
    pub fn travel_mm(&self) -> f64 {
        f64::from(self.steps_per_axis) * self.step_um * 1e-3
    }
}

/// One frame of the recording: the truth and both estimates, table frame, mm.
#[derive(Clone, Debug, PartialEq)]
pub struct TrajectorySample {
    /// Frame time, s.
    pub t_s: f64,
    /// Which camera took the frame.
    pub camera: usize,
    /// Index of the leg (0: +X, 1: back, 2: +Y, 3: back, 4: +Z, 5: back).
    pub leg: usize,
    /// The true stage origin.
    pub truth_mm: Vector3<f64>,
    /// The KF + BA estimate.
    pub fused_mm: Vector3<f64>,
    /// The PnP baseline from this frame, if it showed a stage marker.
    pub pnp_mm: Option<Vector3<f64>>,
}

/// The recording of one run.
#[derive(Clone, Debug, PartialEq)]
pub struct TrajectoryRecord {
    /// The settings it ran with.
    pub settings: TrajectorySettings,
    /// Every frame after the pipeline started.
    pub samples: Vec<TrajectorySample>,
    /// The true direction of each leg's motion in the table frame (unit vectors).
    pub leg_directions: Vec<Vector3<f64>>,
}

/// The experiment failed.
#[derive(Debug, thiserror::Error)]
pub enum TrajectoryError {
    /// A device failed or Stop was pressed.
    #[error(transparent)]
    Device(#[from] DeviceError),
    /// The pose pipeline failed.
    #[error(transparent)]
    Vision(#[from] VisionError),
}

/// Where the truth comes from: the simulated world (or, on a real rig, nothing, and the
/// experiment cannot be scored).
pub trait StageTruth {
    /// The true stage origin in the table frame at rig time `t_s`, mm.
    fn stage_origin_mm(&self, t_s: f64) -> Vector3<f64>;
}

/// Run the experiment: the legs are commanded through `stage`, frames come from `cameras`.
pub fn run_trajectory(
    stage: &mut dyn Manipulator,
    cameras: &mut dyn ContextCameras,
    truth: &dyn StageTruth,
    settings: &TrajectorySettings,
    cancel: &Cancel,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<TrajectoryRecord, TrajectoryError> {
    let rig: PoseRig = cameras.pose_rig().clone();
    let mut pipeline = PosePipeline::new(rig, KalmanTuning::default())?;
    let home = stage.position_um()?;
    let travel_um = f64::from(settings.steps_per_axis) * settings.step_um;
    let mut legs = Vec::new();
    for axis in 0..3 {
        let mut out = home;
        out[axis] += travel_um;
        legs.push(out);
        legs.push(home);
    }
    let mut samples = Vec::new();
    let mut leg_directions = Vec::new();
    let mut observe = |leg: usize,
                       until_s: Option<f64>,
                       stage: &mut dyn Manipulator,
                       samples: &mut Vec<TrajectorySample>|
     -> Result<f64, TrajectoryError> {
        loop {
            let frame = cameras.next_frame(cancel)?;
            let report = pipeline.process_frame(frame.camera, frame.t_s, &frame.image)?;
            if let Some(e) = report.estimate {
                samples.push(TrajectorySample {
                    t_s: frame.t_s,
                    camera: frame.camera,
                    leg,
                    truth_mm: truth.stage_origin_mm(frame.t_s),
                    fused_mm: e.stage_mm,
                    pnp_mm: e.pnp_mm,
                });
            }
            let done = match until_s {
                Some(t) => frame.t_s >= t,
                None => !stage.is_moving()?,
            };
            if done {
                return Ok(frame.t_s);
            }
        }
    };
    let start = observe(0, None, stage, &mut samples)?;
    observe(0, Some(start + settings.dwell_s), stage, &mut samples)?;
    for (leg, target) in legs.iter().enumerate() {
        progress(leg, legs.len());
        let t0 = samples.last().map_or(0.0, |s| s.t_s);
        let from = truth.stage_origin_mm(t0);
        stage.start_move_to_um(*target, MoveSpeed::Fast)?;
        let end = observe(leg, None, stage, &mut samples)?;
        let to = truth.stage_origin_mm(end);
        leg_directions.push((to - from).try_normalize(1e-9).unwrap_or_else(Vector3::x));
        observe(leg, Some(end + settings.dwell_s), stage, &mut samples)?;
    }
    progress(legs.len(), legs.len());
    Ok(TrajectoryRecord {
        settings: settings.clone(),
        samples,
        leg_directions,
    })
}
