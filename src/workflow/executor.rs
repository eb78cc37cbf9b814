//! The one executor of the motion worker (seed 001 Fig. 3b, the consumer): every [`Task`] a
//! button or the headless batch produces runs here, over the rig's roles and the run
//! environment. Whatever ends a task early (Stop or a failure) leaves the rig halted and, with
//! the needle below its safe height, retracted to standby point A.

use crate::layout::MamLayout;
use crate::store::{Journal, TaughtBy};
use crate::tasks::{StopAware, TaskContext, TaskError};
use crate::workflow::batch::{
    AutoJudge, BatchError, BatchIo, BatchParams, RunLabels, resume_run, run_batch, start_run,
};
use crate::workflow::calibration::{CalibrationOptions, StageFromPixel, calibrate};
use crate::workflow::frames::FrameSource;
use crate::workflow::task::AutoRequest;
use crate::workflow::{InjectionPoints, RigDevices, RigEvent, Task, manual};
use std::path::PathBuf;

/// The objective a calibration and a taught point belong to until the UI lets the operator
/// name objectives (seed 001's SZ61 at its working zoom).
pub const DEFAULT_OBJECTIVE: &str = "SZ61 default zoom";

/// What the tasks need besides the devices: the journal, where skipped grooves' images go,
/// the layout, the frames, and what was calibrated and taught on this rig.
pub struct RunEnv {
    /// The journal file (SQLite).
    pub journal_path: PathBuf,
    /// Folder for the images of skipped grooves, one sub-folder per run.
    pub image_dir: PathBuf,
    /// The layout on the stage.
    pub layout: MamLayout,
    /// The layout file, recorded with the run.
    pub layout_path: PathBuf,
    /// The rig file, recorded with the run and naming its taught points.
    pub rig_label: String,
    /// Seed of the simulated dish (0 on a real rig), recorded with the run.
    pub seed: u64,
    /// The objective in use.
    pub objective: String,
    /// Frames for recognition and calibration.
    pub frames: Box<dyn FrameSource>,
    /// Pixel → stage µm from the newest visual calibration, if one was made.
    pub stage_from_pixel: Option<StageFromPixel>,
}

/// Run one task; Stop becomes [`TaskError::Cancelled`], anything else a failure in the
/// device's or file's words. After either, the rig is halted and the needle retracted.
pub fn execute(
    task: &Task,
    rig: &mut RigDevices,
    env: &mut RunEnv,
    ctx: &TaskContext<RigEvent>,
) -> Result<(), TaskError> {
    rig.watch(ctx.cancel());
    let result = run(task, rig, env, ctx);
    if let Err(e) = &result
        && let Err(after) = rig.stop_and_retract(&e.to_string())
    {
        return Err(TaskError::Failed(after.to_string()));
    }
    result.map_err(|e| {
        if e.is_stop() {
            TaskError::Cancelled
        } else {
            TaskError::Failed(e.to_string())
        }
    })
}

/// Why a task ended early, from whichever layer it came.
#[derive(Debug, thiserror::Error)]
enum ExecuteError {
    #[error(transparent)]
    Workflow(#[from] crate::workflow::rig::WorkflowError),
    #[error(transparent)]
    Batch(#[from] BatchError),
    #[error(transparent)]
    Calibration(#[from] crate::workflow::calibration::CalibrationError),
    #[error(transparent)]
    Journal(#[from] crate::store::JournalError),
    #[error("{0}")]
    Refused(String),
}

impl StopAware for ExecuteError {
    fn is_stop(&self) -> bool {
        match self {
            ExecuteError::Workflow(e) => e.is_stop(),
            ExecuteError::Batch(e) => e.is_stop(),
            ExecuteError::Calibration(e) => e.is_stop(),
            ExecuteError::Journal(_) | ExecuteError::Refused(_) => false,
        }
    }
}

fn run(
    task: &Task,
    rig: &mut RigDevices,
    env: &mut RunEnv,
    ctx: &TaskContext<RigEvent>,
) -> Result<(), ExecuteError> {
    match task {
        Task::AutoMicroinjection(request) => run_auto(request, rig, env, ctx),
        Task::VisualCalibration { operator } => calibrate_visually(operator, rig, env, ctx),
        Task::TeachInjectionPoint { operator } => {
            let b = rig
                .needle_um()
                .map_err(crate::workflow::rig::WorkflowError::from)?;
            store_b(env, operator, TaughtBy::Hand, b)?;
            let points = InjectionPoints::from_injection_point(b);
            rig.set_points(points);
            ctx.send(RigEvent::Taught(points));
            Ok(())
        }
        Task::FindInjectionPoint { operator } => {
            let scale = env.stage_from_pixel.ok_or_else(|| {
                ExecuteError::Refused("run Visual calibration before Find needle tip".into())
            })?;
            let found = crate::workflow::calibration::find_injection_point(
                rig,
                env.frames.as_mut(),
                &scale,
                ctx.cancel(),
            )?;
            ctx.progress(format!(
                "needle tip found: B = ({:.1}, {:.1}, {:.1}) µm",
                found[0], found[1], found[2]
            ));
            store_b(env, operator, TaughtBy::Vision, found)?;
            let points = InjectionPoints::from_injection_point(found);
            rig.set_points(points);
            ctx.send(RigEvent::Taught(points));
            Ok(())
        }
        Task::Manual(manual_task) => Ok(manual::execute(manual_task, rig, ctx)?),
    }
}

fn store_b(env: &RunEnv, operator: &str, how: TaughtBy, b: [f64; 3]) -> Result<(), ExecuteError> {
    let mut journal = Journal::open(&env.journal_path)?;
    journal.save_injection_point(&env.rig_label, &env.objective, operator, how, b)?;
    Ok(())
}

/// Run (or resume) a whole layout (seed 001 Fig. 6); Stop halts, retracts the needle to A and
/// leaves the run resumable.
fn run_auto(
    request: &AutoRequest,
    rig: &mut RigDevices,
    env: &mut RunEnv,
    ctx: &TaskContext<RigEvent>,
) -> Result<(), ExecuteError> {
    let scale = env.stage_from_pixel.ok_or_else(|| {
        ExecuteError::Refused(
            "no visual calibration for this objective: run Visual calibration first".into(),
        )
    })?;
    rig.set_points(request.points);
    let mut journal = Journal::open(&env.journal_path)?;
    let params = BatchParams::new(
        request.points,
        scale,
        request.yolk.clone(),
        env.image_dir.clone(),
    );
    let job = match request.resume {
        Some(run) => resume_run(&mut journal, run, &request.operator)?.0,
        None => {
            let labels = RunLabels {
                layout_path: &env.layout_path,
                rig: &env.rig_label,
                seed: env.seed,
                operator: &request.operator,
            };
            start_run(&mut journal, env.layout.clone(), &labels, rig, &params)?
        }
    };
    let io = BatchIo {
        rig,
        frames: env.frames.as_mut(),
        journal: &mut journal,
        judge: &mut AutoJudge,
        report: &mut |e| ctx.send(RigEvent::Batch(e)),
    };
    run_batch(&job, &params, io, ctx.cancel())?;
    Ok(())
}

/// Visual calibration (issue 5 item 2) on the live frames: the fitted pixel → stage matrix is
/// stored in the journal for the objective and used by the following runs.
fn calibrate_visually(
    operator: &str,
    rig: &mut RigDevices,
    env: &mut RunEnv,
    ctx: &TaskContext<RigEvent>,
) -> Result<(), ExecuteError> {
    let options = CalibrationOptions::default();
    let calibration = calibrate(rig, env.frames.as_mut(), &options, ctx.cancel())?;
    let mut journal = Journal::open(&env.journal_path)?;
    calibration.store(&mut journal, &env.objective, operator)?;
    env.stage_from_pixel = Some(calibration.stage_from_pixel);
    let [[a, b], [c, d]] = calibration.stage_from_pixel.0;
    ctx.progress(format!(
        "stage from pixel = [[{a:.4}, {b:.4}], [{c:.4}, {d:.4}]] µm/px, residual {:.3} px, stored for {}",
        calibration.residual_px, env.objective
    ));
    ctx.send(RigEvent::Calibrated(calibration.stage_from_pixel));
    Ok(())
}
