//! Coarse positioning of seed 000 III-A (issue 6 item 3): from wherever the operator left it, the
//! stage is driven under the context cameras' fused estimate (KF + BA) until the stage origin is
//! at the target within the macro-alignment tolerance (0.5 cm in the paper; we go on to a much
//! tighter goal because each correction costs well under a second). Nothing is calibrated by
//! hand: two probe moves measure how stage steps map onto the table (axis directions, scale,
//! mounting angle), and every move after that is closed-loop on the estimate. If the stage
//! markers are lost for longer than the timeout, the stage is halted at once and the task stops.

use crate::devices::context_cameras::{ContextCameras, ContextFrame};
use crate::devices::{DeviceError, Manipulator, MoveSpeed};
use crate::tasks::Cancel;
use crate::vision::VisionError;
use crate::vision::pose::kalman::KalmanTuning;
use crate::vision::pose::pipeline::{FrameReport, PosePipeline};
use nalgebra::{Matrix2, Vector2, Vector3};

/// What coarse positioning aims for and how long it may take.
#[derive(Clone, Debug, PartialEq)]
pub struct AlignmentSettings {
    /// Where the stage origin should end up on the table (x, y), mm.
    pub target_mm: [f64; 2],
    /// Macro-alignment tolerance of seed 000 III-A, mm (0.5 cm).
    pub macro_tolerance_mm: f64,
    /// The closed-loop goal, mm.
    pub goal_mm: f64,
    /// Length of each probe move, µm.
    pub probe_um: f64,
    /// Rest after each move before the estimate is read, s.
    pub settle_s: f64,
    /// Longest time without a fused stage measurement before the markers count as lost, s.
    pub marker_timeout_s: f64,
    /// Most closed-loop corrections.
    pub max_corrections: usize,
}

impl Default for AlignmentSettings {
    /// Target: the holder's front rim on the stereoscope axis (origin at y = +16 mm).
    fn default() -> Self {
        Self {
            target_mm: [0.0, 16.0],
            macro_tolerance_mm: 5.0,
            goal_mm: 0.1,
            probe_um: 1_500.0,
            settle_s: 0.3,
            marker_timeout_s: 0.5,
            max_corrections: 6,
        }
    }
}

/// How coarse positioning ended.
#[derive(Clone, Debug, PartialEq)]
pub struct AlignmentOutcome {
    /// The fused stage-origin estimate at the end, table frame, mm.
    pub final_estimate_mm: Vector3<f64>,
    /// Its distance from the target in x, y, mm.
    pub remaining_mm: f64,
    /// Closed-loop corrections made (after the two probes).
    pub corrections: usize,
    /// Measured table mm per stage µm, columns for stage x and y (x, y rows).
    pub table_mm_per_stage_um: [[f64; 2]; 2],
    /// Rig time it took, s.
    pub rig_time_s: f64,
}

/// Coarse positioning failed; the stage is at rest.
#[derive(Debug, thiserror::Error)]
pub enum AlignmentError {
    /// A device failed, or Stop was pressed.
    #[error(transparent)]
    Device(#[from] DeviceError),
    /// The pose pipeline failed.
    #[error(transparent)]
    Vision(#[from] VisionError),
    /// No fused stage measurement for too long; the stage was halted.
    #[error(
        "stage alignment: stage markers lost for {lost_s:.2} s at rig time {t_s:.2} s; stage halted"
    )]
    MarkersLost {
        /// How long no measurement was fused, s.
        lost_s: f64,
        /// When the loss was declared, s.
        t_s: f64,
    },
    /// The probe moves did not show two independent directions.
    #[error("stage alignment: the probe moves did not move the stage markers as expected ({0})")]
    ProbeFailed(String),
    /// The goal was not reached.
    #[error(
        "stage alignment: {remaining_mm:.2} mm from the target after {corrections} corrections"
    )]
    NotConverged {
        /// Distance left, mm.
        remaining_mm: f64,
        /// Corrections made.
        corrections: usize,
    },
}

/// Longest wait for the pipeline's first estimate (every camera's first frames), s.
const STARTUP_GRACE_S: f64 = 2.0;

/// The running alignment: the devices, the pipeline and what the caller watches.
struct Aligner<'a> {
    stage: &'a mut dyn Manipulator,
    cameras: &'a mut dyn ContextCameras,
    pipeline: PosePipeline,
    settings: &'a AlignmentSettings,
    cancel: &'a Cancel,
    on_frame: &'a mut dyn FnMut(&ContextFrame, &FrameReport),
    start_s: Option<f64>,
    last_s: f64,
}

impl Aligner<'_> {
    /// Process frames until the stage has stopped, `settle_s` has passed and a measurement
    /// taken after the stop was fused; the estimate then, with the frame time.
    fn observe_until_settled(&mut self) -> Result<(f64, Vector3<f64>), AlignmentError> {
        let mut stopped_at: Option<f64> = None;
        loop {
            let frame = self.cameras.next_frame(self.cancel)?;
            let t = frame.t_s;
            let start = *self.start_s.get_or_insert(t);
            self.last_s = t;
            let report = self.pipeline.process_frame(frame.camera, t, &frame.image)?;
            (self.on_frame)(&frame, &report);
            let last = self.pipeline.last_fused_s();
            let (lost_s, allowed) = match last {
                Some(l) => (t - l, self.settings.marker_timeout_s),
                None => (t - start, STARTUP_GRACE_S),
            };
            if lost_s > allowed {
                return Err(AlignmentError::MarkersLost { lost_s, t_s: t });
            }
            if stopped_at.is_none() && !self.stage.is_moving()? {
                stopped_at = Some(t);
            }
            let settled = stopped_at
                .is_some_and(|s| t - s >= self.settings.settle_s && last.is_some_and(|l| l > s));
            if let (true, Some((p, _))) = (settled, self.pipeline.estimate_at(t)) {
                return Ok((t, p));
            }
        }
    }

    /// Move by `delta_um` in stage coordinates (x, y) and return the settled estimate.
    fn move_by(&mut self, delta_um: Vector2<f64>) -> Result<(f64, Vector3<f64>), AlignmentError> {
        let mut target = self.stage.position_um()?;
        target[0] += delta_um.x;
        target[1] += delta_um.y;
        self.stage.start_move_to_um(target, MoveSpeed::Fast)?;
        self.observe_until_settled()
    }

    /// A probe of `probe_um` along stage axis `axis`, signed to stay inside the soft limits.
    fn probe(&mut self, axis: usize) -> Result<(Vector2<f64>, Vector3<f64>), AlignmentError> {
        let at = self.stage.position_um()?[axis];
        let limits = self.stage.limits_um()[axis];
        let sign = if at + self.settings.probe_um <= limits.max_um {
            1.0
        } else {
            -1.0
        };
        let mut delta = Vector2::zeros();
        delta[axis] = sign * self.settings.probe_um;
        let (_, p) = self.move_by(delta)?;
        Ok((delta, p))
    }
}

/// Drive the stage origin to `settings.target_mm` (x, y) under the context cameras' estimate.
/// `on_frame` sees every frame's detections and estimate (for the UI's overlays). Whatever ends
/// it early (Stop, lost markers, a device or vision error) halts the stage first.
pub fn align_stage(
    stage: &mut dyn Manipulator,
    cameras: &mut dyn ContextCameras,
    settings: &AlignmentSettings,
    cancel: &Cancel,
    on_frame: &mut dyn FnMut(&ContextFrame, &FrameReport),
) -> Result<AlignmentOutcome, AlignmentError> {
    let pipeline = PosePipeline::new(cameras.pose_rig().clone(), KalmanTuning::default())?;
    let mut a = Aligner {
        stage,
        cameras,
        pipeline,
        settings,
        cancel,
        on_frame,
        start_s: None,
        last_s: 0.0,
    };
    let result = drive(&mut a);
    if result.is_err()
        && let Err(e) = a.stage.halt()
    {
        tracing::error!("stage alignment: halting the stage after a failure failed too: {e}");
    }
    result
}

/// The probes and the closed loop of [`align_stage`].
fn drive(a: &mut Aligner<'_>) -> Result<AlignmentOutcome, AlignmentError> {
    let settings = a.settings;
    let (_, p0) = a.observe_until_settled()?;
    let (dx, px) = a.probe(0)?;
    let (dy, py) = a.probe(1)?;
    let col = |d: Vector3<f64>, s: f64| Vector2::new(d.x, d.y) / s;
    let j = Matrix2::from_columns(&[col(px - p0, dx.x), col(py - px, dy.y)]);
    let Some(j_inv) = j.try_inverse().filter(|_| j.determinant().abs() > 1e-9) else {
        return Err(AlignmentError::ProbeFailed(format!(
            "measured mapping {j:?} is singular"
        )));
    };
    let target = Vector2::from(settings.target_mm);
    let mut p = py;
    let mut corrections = 0;
    let remaining_mm = loop {
        let error = target - Vector2::new(p.x, p.y);
        if error.norm() <= settings.goal_mm {
            break error.norm();
        }
        if corrections == settings.max_corrections {
            if error.norm() <= settings.macro_tolerance_mm {
                tracing::warn!(
                    remaining_mm = error.norm(),
                    "stage alignment: within the macro tolerance only"
                );
                break error.norm();
            }
            return Err(AlignmentError::NotConverged {
                remaining_mm: error.norm(),
                corrections,
            });
        }
        p = a.move_by(j_inv * error)?.1;
        corrections += 1;
    };
    Ok(AlignmentOutcome {
        final_estimate_mm: p,
        remaining_mm,
        corrections,
        table_mm_per_stage_um: [[j[(0, 0)], j[(0, 1)]], [j[(1, 0)], j[(1, 1)]]],
        rig_time_s: a.last_s - a.start_s.unwrap_or(a.last_s),
    })
}
