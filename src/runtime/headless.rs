//! The headless batch and set-up (issue 5 item 8, issue 10 items 4 and 7): the same workflow
//! as Auto microinjection, without a window, on any rig file (every role simulated: on a
//! virtual clock), journalled, resumable after a kill, and run by a logged-in user. The pixel
//! scale and injection point B come from the journal; without them the batch refuses to move.

use crate::devices::{Camera, Clock};
use crate::layout::{LayoutError, MamLayout};
use crate::rig::file::{RigError, RigFile};
use crate::rig::{RigOptions, RigRoles, open_rig};
use crate::sim::referee::Referee;
use crate::store::{Journal, JournalError, RunId, TaughtBy};
use crate::tasks::Cancel;
use crate::vision::zebrafish::YolkParams;
use crate::workflow::batch::{
    AutoJudge, BatchError, BatchEvent, BatchIo, BatchParams, BatchSummary, RunLabels, resume_run,
    run_batch, start_run,
};
use crate::workflow::calibration::{
    CalibrationError, CalibrationOptions, StageFromPixel, calibrate, find_injection_point,
};
use crate::workflow::frames::CameraFrames;
use crate::workflow::{InjectionPoints, RigDevices};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

/// Which run to resume.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Resume {
    /// This run.
    Run(RunId),
    /// The newest interrupted run of the journal.
    Last,
}

/// The rig, layout and journal a headless command works on.
#[derive(Clone, Debug)]
pub struct HeadlessRig {
    /// The rig file (every role `"sim"`: the simulated rig on a virtual clock).
    pub rig_file: PathBuf,
    /// The MAM layout on the stage (a resumed run uses its own).
    pub layout: PathBuf,
    /// Seed of the simulated dish (a resumed run uses its own).
    pub seed: u64,
    /// The journal file.
    pub journal: PathBuf,
    /// The objective whose calibration and point B are used.
    pub objective: String,
}

/// Options of `microinject batch`.
#[derive(Clone, Debug)]
pub struct HeadlessOptions {
    /// Rig, layout, journal.
    pub rig: HeadlessRig,
    /// Resume instead of starting a new run.
    pub resume: Option<Resume>,
    /// Real time slept after each physical step.
    pub pace: Duration,
    /// Folder for the frames of skipped grooves.
    pub images: PathBuf,
    /// The logged-in user who runs it.
    pub operator: String,
}

/// Why a headless command could not run.
#[derive(Debug, thiserror::Error)]
pub enum HeadlessError {
    /// The run failed or was stopped; it can be resumed.
    #[error("run {run} interrupted: {source}; resume it with --resume {run}")]
    Batch {
        /// The run.
        run: RunId,
        /// Why.
        #[source]
        source: BatchError,
    },
    /// Setting up the run failed.
    #[error(transparent)]
    Setup(#[from] BatchError),
    /// The journal could not be opened or read.
    #[error(transparent)]
    Journal(#[from] JournalError),
    /// The layout is unreadable.
    #[error(transparent)]
    Layout(#[from] LayoutError),
    /// The rig file is malformed or a device did not open.
    #[error(transparent)]
    Rig(#[from] RigError),
    /// A calibration or teaching step failed.
    #[error(transparent)]
    Calibration(#[from] CalibrationError),
    /// `--resume last` with nothing to resume.
    #[error("journal {journal}: no interrupted run to resume")]
    NothingToResume {
        /// The journal file.
        journal: String,
    },
    /// The rig has not been calibrated or taught for this objective.
    #[error(
        "rig {rig}, objective \"{objective}\": {missing}; run `microinject calibrate --rig {rig}` (or Visual calibration and Teach B in the app) first"
    )]
    NotSetUp {
        /// The rig file.
        rig: String,
        /// The objective.
        objective: String,
        /// What is missing.
        missing: &'static str,
    },
}

/// An opened rig: the interlocked devices, its frames, and (simulated) its referee.
pub struct OpenedRig {
    /// The devices behind the interlocks, on the rig clock.
    pub rig: RigDevices,
    /// Frames from the microscope camera on the rig clock.
    pub frames: CameraFrames<Box<dyn Camera>>,
    /// The journal label of the rig (its file).
    pub label: String,
    /// The final judgement of a simulated dish, for benchmarks and tests.
    pub referee: Option<Referee>,
    /// In-process pty simulators, kept alive with the rig.
    _roles_keep: Option<crate::sim::pty::SimDevices>,
}

/// Open the rig file over `layout` and `seed` (every role simulated: on a virtual clock), with
/// points `points` until others are taught.
pub fn open_headless_rig(
    rig_file: &Path,
    layout: &MamLayout,
    seed: u64,
    points: InjectionPoints,
) -> Result<OpenedRig, HeadlessError> {
    let file = RigFile::load(rig_file)?;
    let options = RigOptions::simulated(layout.clone(), seed);
    let (roles, referee) = open_rig(&file, &options)?;
    let RigRoles {
        stage,
        manipulator,
        injector,
        camera,
        clock,
        telemetry,
        label,
        pty_simulators,
        ..
    } = roles;
    let rig = RigDevices::new(stage, manipulator, injector, points)
        .with_clock(Arc::clone(&clock))
        .with_telemetry(telemetry);
    let clock: Arc<dyn Clock> = clock;
    Ok(OpenedRig {
        rig,
        frames: CameraFrames::new(camera, clock),
        label,
        referee,
        _roles_keep: pty_simulators,
    })
}

/// The calibration and injection point B stored for `label` and `objective`.
pub fn stored_setup(
    journal: &Journal,
    label: &str,
    objective: &str,
) -> Result<(StageFromPixel, InjectionPoints), HeadlessError> {
    let not_set_up = |missing| HeadlessError::NotSetUp {
        rig: label.to_string(),
        objective: objective.to_string(),
        missing,
    };
    let scale = StageFromPixel::stored(journal, objective)?
        .ok_or_else(|| not_set_up("no visual calibration"))?;
    let b = journal
        .injection_point(label, objective)?
        .ok_or_else(|| not_set_up("injection point B was never taught"))?;
    Ok((
        scale,
        InjectionPoints::from_injection_point(b.injection_point_um),
    ))
}

/// What setting a rig up found, and how long each step took in rig time.
#[derive(Clone, Debug)]
pub struct SetUp {
    /// The visual calibration.
    pub calibration: crate::workflow::calibration::Calibration,
    /// Injection point B, manipulator µm.
    pub injection_point_um: [f64; 3],
    /// Rig time of the calibration, s.
    pub calibration_s: f64,
    /// Rig time of finding B, s.
    pub teach_s: f64,
}

/// Set an opened rig up the way a lab does on day one, with groove (1, 1) in view: visual
/// calibration of the pixel scale, then injection point B found in the image
/// ([`teach_b_between_grooves`]); both stored in `journal` for the rig and `objective` by
/// `operator`. Until B is known the needle may not go lower than it is.
pub fn set_up_by_vision(
    opened: &mut OpenedRig,
    layout: &MamLayout,
    journal: &mut Journal,
    objective: &str,
    operator: &str,
) -> Result<SetUp, HeadlessError> {
    let here = opened
        .rig
        .needle_um()
        .map_err(crate::workflow::rig::WorkflowError::from)
        .map_err(CalibrationError::from)?;
    opened.rig.set_points(InjectionPoints::holding(here));
    let cancel = Cancel::never();
    let clock = Arc::clone(opened.rig.clock());
    let t0 = clock.now();
    let calibration = calibrate(
        &mut opened.rig,
        &mut opened.frames,
        &CalibrationOptions::default(),
        &cancel,
    )?;
    calibration.store(journal, objective, operator)?;
    let t1 = clock.now();
    let b = teach_b_between_grooves(opened, layout, &calibration.stage_from_pixel, &cancel)?;
    journal.save_injection_point(&opened.label, objective, operator, TaughtBy::Vision, b)?;
    Ok(SetUp {
        calibration,
        injection_point_um: b,
        calibration_s: (t1 - t0).as_secs_f64(),
        teach_s: (clock.now() - t1).as_secs_f64(),
    })
}

/// `microinject calibrate`: [`set_up_by_vision`] on the rig file, in the journal.
pub fn calibrate_headless(o: &HeadlessRig, operator: &str) -> Result<SetUp, HeadlessError> {
    let mut journal = Journal::open(&o.journal)?;
    let layout = MamLayout::load(&o.layout)?;
    let start = InjectionPoints::from_injection_point([0.0; 3]);
    let mut opened = open_headless_rig(&o.rig_file, &layout, o.seed, start)?;
    set_up_by_vision(&mut opened, &layout, &mut journal, &o.objective, operator)
}

/// Injection point B found in the image over clear agarose: with groove (1, 1) in view, the
/// stage moves half a pitch in x and y (between four grooves), the needle tip is brought onto
/// the crosshair and down to the agarose there ([`find_injection_point`]), then the needle goes
/// back to standby A and the stage back to groove (1, 1).
pub fn teach_b_between_grooves(
    opened: &mut OpenedRig,
    layout: &MamLayout,
    scale: &StageFromPixel,
    cancel: &Cancel,
) -> Result<[f64; 3], HeadlessError> {
    let groove = opened
        .rig
        .stage_um()
        .map_err(crate::workflow::rig::WorkflowError::from)
        .map_err(CalibrationError::from)?;
    let clear = [
        groove[0] + layout.pitch_x_um / 2.0,
        groove[1] + layout.pitch_y_um / 2.0,
    ];
    opened
        .rig
        .move_stage_to(clear, cancel)
        .map_err(CalibrationError::from)?;
    let b = find_injection_point(&mut opened.rig, &mut opened.frames, scale, cancel)?;
    opened
        .rig
        .set_points(InjectionPoints::from_injection_point(b));
    opened
        .rig
        .retract_to_standby(cancel)
        .map_err(CalibrationError::from)?;
    opened
        .rig
        .move_stage_to(groove, cancel)
        .map_err(CalibrationError::from)?;
    Ok(b)
}

/// Recognition parameters at the calibrated scale: the yolk size limits follow the µm per px
/// the calibration measured (√|det| of the pixel → stage matrix).
pub fn yolk_params_at(scale: &StageFromPixel) -> YolkParams {
    let [[a, b], [c, d]] = scale.0;
    YolkParams {
        um_per_px: (a * d - b * c).abs().sqrt(),
        ..YolkParams::default()
    }
}

/// Run or resume a batch headlessly; `report` gets every progress event.
pub fn run_headless(
    o: &HeadlessOptions,
    report: &mut dyn FnMut(BatchEvent),
) -> Result<BatchSummary, HeadlessError> {
    let mut journal = Journal::open(&o.rig.journal)?;
    let resume = match o.resume {
        Some(Resume::Run(id)) => Some(id),
        Some(Resume::Last) => match journal.interrupted_runs()?.first() {
            Some(run) => Some(run.id),
            None => {
                return Err(HeadlessError::NothingToResume {
                    journal: o.rig.journal.display().to_string(),
                });
            }
        },
        None => None,
    };
    let (layout, seed) = match resume {
        Some(id) => {
            let info = journal.run(id)?;
            (MamLayout::load(&info.run.layout_path)?, info.run.seed)
        }
        None => (MamLayout::load(&o.rig.layout)?, o.rig.seed),
    };
    let label = RigFile::load(&o.rig.rig_file)?.path.display().to_string();
    let (scale, points) = stored_setup(&journal, &label, &o.rig.objective)?;
    let mut opened = open_headless_rig(&o.rig.rig_file, &layout, seed, points)?;
    let mut params = BatchParams::new(points, scale, yolk_params_at(&scale), o.images.clone());
    params.pace = o.pace;
    let job = match resume {
        Some(id) => resume_run(&mut journal, id, &o.operator)?.0,
        None => {
            let layout_path =
                std::fs::canonicalize(&o.rig.layout).unwrap_or_else(|_| o.rig.layout.clone());
            let labels = RunLabels {
                layout_path: Path::new(&layout_path),
                rig: &opened.label,
                seed,
                operator: &o.operator,
            };
            start_run(&mut journal, layout, &labels, &mut opened.rig, &params)?
        }
    };
    let io = BatchIo {
        rig: &mut opened.rig,
        frames: &mut opened.frames,
        journal: &mut journal,
        judge: &mut AutoJudge,
        report,
    };
    run_batch(&job, &params, io, &Cancel::never()).map_err(|source| HeadlessError::Batch {
        run: job.run,
        source,
    })
}
