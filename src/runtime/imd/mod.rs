//! The IMD rig behind the UI's IMD window (seed 000 Fig. 1): a task board whose worker owns the
//! simulated IMD rig and runs Stage alignment, Autofocus and the one-click IMD run as queued
//! tasks that obey Stop. The worker sends what the window draws: context frames with their
//! marker overlays (downscaled, at most a few per second per camera), the fused stage
//! estimate, stereoscope frames, each focus sample S(z), the centering's mosaic, and the run's
//! phases.

use crate::devices::context_cameras::{ContextCameras, ContextFrame};
use crate::devices::{Camera, DeviceError};
use crate::sim::imd::ImdScene;
use crate::sim::imd::experiment::simulated_trajectory;
use crate::sim::imd::rig::SimImdRig;
use crate::tasks::{Event, Handler, Repaint, TaskBoard, TaskContext, TaskError, TaskLabel};
use crate::vision::holder_edge::HolderEdge;
use crate::vision::pose::PoseRig;
use crate::vision::pose::pipeline::{FrameReport, PoseEstimate, PosePipeline};
use crate::workflow::imd::autofocus::{AutofocusOutcome, AutofocusSettings, autofocus};
use crate::workflow::imd::fine_alignment::{
    FineAlignmentError, FineAlignmentOutcome, StageAlignmentError, StageAlignmentSettings,
    align_and_centre,
};
use crate::workflow::imd::run::ImdPhase;
use crate::workflow::imd::stage_alignment::{AlignmentError, AlignmentOutcome, AlignmentSettings};
use crate::workflow::imd::trajectory::{TrajectoryError, TrajectoryRecord};
use crate::workflow::imd::trajectory_stats::{TrajectoryScores, score_trajectory};
use crossbeam_channel::Receiver;
use opencv::core::Mat;
use std::sync::{Arc, Mutex};

mod mosaic;
mod run;
mod shown;

pub use mosaic::MosaicView;
pub use run::{ImdRunRequest, ImdRunSummary};
pub use shown::MarkerOverlay;
use shown::{Shown, send_stereo_image};

/// What the IMD window can ask of the rig.
#[derive(Clone, Debug, PartialEq)]
pub enum ImdTask {
    /// Coarse positioning from the context cameras (seed 000 III-A).
    StageAlignment(AlignmentSettings),
    /// Autofocus on the stereoscope (seed 000 III-B).
    Autofocus(AutofocusSettings),
    /// One frame from every camera, to show the rig as it is.
    RefreshViews,
    /// The trajectory experiment of seed 000 IV-A on a separate simulated table in virtual
    /// rig time (Fig. 6), with this many steps per axis.
    Trajectory {
        /// Steps of 0.924 µm per axis.
        steps: u32,
    },
    /// The one-click IMD run: stage alignment → autofocus → centering → pipette alignment →
    /// contact → injection → retract (seed 000 Fig. 1, Table I).
    Run(ImdRunRequest),
}

impl TaskLabel for ImdTask {
    fn label(&self) -> String {
        match self {
            ImdTask::StageAlignment(_) => "Stage alignment".into(),
            ImdTask::Autofocus(s) => format!("Autofocus ({:?})", s.method),
            ImdTask::RefreshViews => "Refresh IMD views".into(),
            ImdTask::Trajectory { steps } => {
                format!("Trajectory experiment ({steps} steps per axis)")
            }
            ImdTask::Run(_) => "IMD injection run".into(),
        }
    }
}

/// What the IMD worker reports.
#[derive(Clone, Debug)]
pub enum ImdEvent {
    /// A context camera's frame (downscaled for display) and its markers.
    ContextFrame {
        /// Camera index in the pose rig.
        camera: usize,
        /// The image to show.
        image: Arc<egui::ColorImage>,
        /// Markers in the shown image's px.
        markers: Vec<MarkerOverlay>,
    },
    /// The fused stage estimate after a frame.
    Estimate(PoseEstimate),
    /// A stereoscope frame.
    StereoFrame(Arc<egui::ColorImage>),
    /// One autofocus sample: stage z (µm) and focus score S(z) (eq. 4).
    FocusSample {
        /// Stage z, µm.
        z_um: f64,
        /// S(z).
        score: f64,
    },
    /// Coarse positioning ended.
    Aligned(AlignmentOutcome),
    /// Fine alignment ended: the holder rim is in the middle of the stereoscope view.
    Centred(FineAlignmentOutcome),
    /// Autofocus ended.
    Focused(AutofocusOutcome),
    /// The centering's grid search was stitched (eq. 5–10).
    Mosaic(Arc<MosaicView>),
    /// The trajectory experiment ended: its recording and both pipelines' scores.
    Trajectory(Arc<TrajectoryRecord>, TrajectoryScores),
    /// The one-click run entered a phase.
    RunPhase(ImdPhase),
    /// A phase of the one-click run ended well after this many seconds of rig time.
    RunPhaseDone(ImdPhase, f64),
    /// The one-click run completed.
    RunDone(ImdRunSummary),
}

/// Longest wait in Refresh views for a camera's pose (so its markers get axes), s of rig time.
const REFRESH_WAIT_S: f64 = 2.0;

/// The running IMD rig: its task board and the events it sends.
pub struct ImdRigHandle {
    /// Where the window submits tasks and presses Stop.
    pub board: TaskBoard<ImdTask, ImdEvent>,
    /// The worker's events, drained by the window each frame.
    pub events: Receiver<Event<ImdEvent>>,
    /// The pose rig the pipeline is told (camera names for the views).
    pub pose_rig: PoseRig,
}

impl ImdRigHandle {
    /// Start the simulated IMD rig on the wall clock with the default table.
    pub fn start_simulated(noise_seed: u64, repaint: Option<Repaint>) -> Result<Self, DeviceError> {
        let rig = SimImdRig::real_time(ImdScene::default(), noise_seed)?;
        Ok(Self::start(rig, repaint))
    }

    /// Start the worker that owns `rig`.
    pub fn start(rig: SimImdRig, repaint: Option<Repaint>) -> Self {
        let pose_rig = rig.context.pose_rig().clone();
        let rig = Arc::new(Mutex::new(rig));
        let handler: Handler<ImdTask, ImdEvent> = Arc::new(move |task, ctx| {
            let mut rig = rig.lock().unwrap_or_else(|p| p.into_inner());
            run_task(&mut rig, task, ctx)
        });
        let (board, events) = TaskBoard::new(1, handler, repaint);
        Self {
            board,
            events,
            pose_rig,
        }
    }
}

pub(super) fn device_error(e: DeviceError) -> TaskError {
    match e {
        DeviceError::Cancelled { .. } => TaskError::Cancelled,
        other => TaskError::failed(other),
    }
}

fn run_task(
    rig: &mut SimImdRig,
    task: &ImdTask,
    ctx: &TaskContext<ImdEvent>,
) -> Result<(), TaskError> {
    match task {
        ImdTask::StageAlignment(coarse) => {
            let pose_rig = rig.context.pose_rig().clone();
            let mut shown = Shown::new(pose_rig.cameras.len());
            let settings = StageAlignmentSettings {
                coarse: coarse.clone(),
                ..Default::default()
            };
            let SimImdRig {
                stage,
                context,
                stereoscope,
                ..
            } = rig;
            let mut on_frame = |frame: &ContextFrame, report: &FrameReport| {
                shown.send(ctx, &pose_rig, frame, report)
            };
            let mut on_stereo = |image: &Mat, _: Option<&HolderEdge>| send_stereo_image(image, ctx);
            let result = align_and_centre(
                stage,
                context,
                stereoscope,
                &settings,
                ctx.cancel(),
                &mut on_frame,
                &mut on_stereo,
            );
            match result {
                Ok(outcome) => {
                    ctx.send(ImdEvent::Aligned(outcome.coarse));
                    ctx.send(ImdEvent::Centred(outcome.fine));
                    Ok(())
                }
                Err(StageAlignmentError::Coarse(AlignmentError::Device(e)))
                | Err(StageAlignmentError::Fine(FineAlignmentError::Device(e))) => {
                    Err(device_error(e))
                }
                Err(e) => Err(TaskError::failed(e)),
            }
        }
        ImdTask::Autofocus(settings) => {
            let SimImdRig {
                stage, stereoscope, ..
            } = rig;
            let mut on_sample =
                |z_um: f64, score: f64| ctx.send(ImdEvent::FocusSample { z_um, score });
            let outcome = autofocus(stage, stereoscope, settings, ctx.cancel(), &mut on_sample)
                .map_err(|e| {
                    if ctx.cancel().is_cancelled() {
                        TaskError::Cancelled
                    } else {
                        TaskError::failed(e)
                    }
                })?;
            ctx.send(ImdEvent::Focused(outcome));
            send_stereo_frame(rig, ctx)
        }
        ImdTask::Trajectory { steps } => {
            let mut progress =
                |leg: usize, legs: usize| ctx.progress(format!("leg {leg} of {legs}"));
            let record = simulated_trajectory(*steps, 1, None, ctx.cancel(), &mut progress)
                .map_err(|e| match e {
                    TrajectoryError::Device(d) => device_error(d),
                    other => TaskError::failed(other),
                })?;
            let scores = score_trajectory(&record);
            ctx.send(ImdEvent::Trajectory(Arc::new(record), scores));
            Ok(())
        }
        ImdTask::Run(request) => run::run(rig, request, ctx),
        ImdTask::RefreshViews => {
            let pose_rig = rig.context.pose_rig().clone();
            let mut pipeline = PosePipeline::new(pose_rig.clone(), Default::default())
                .map_err(TaskError::failed)?;
            let mut shown = Shown::new(pose_rig.cameras.len());
            let mut seen = vec![false; pose_rig.cameras.len()];
            let mut first_s = None;
            while seen.iter().any(|s| !s) {
                let frame = rig.context.next_frame(ctx.cancel()).map_err(device_error)?;
                let report = pipeline
                    .process_frame(frame.camera, frame.t_s, &frame.image)
                    .map_err(TaskError::failed)?;
                let waited_s = frame.t_s - *first_s.get_or_insert(frame.t_s);
                let posed = report.camera_pose.is_some() || waited_s > REFRESH_WAIT_S;
                if !seen[frame.camera] && posed {
                    shown.send(ctx, &pose_rig, &frame, &report);
                    seen[frame.camera] = true;
                }
            }
            send_stereo_frame(rig, ctx)
        }
    }
}

fn send_stereo_frame(rig: &mut SimImdRig, ctx: &TaskContext<ImdEvent>) -> Result<(), TaskError> {
    let frame = rig.stereoscope.grab().map_err(device_error)?;
    send_stereo_image(&frame.image, ctx);
    Ok(())
}
