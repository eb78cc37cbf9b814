//! The running rig behind the UI (DESIGN.md "The shape"): the roles a rig file names (every role
//! simulated by default, or real drivers on their ports), opened by [`crate::rig`] on a worker
//! thread; a motion worker that runs every task through [`crate::workflow::execute`]; the
//! camera grabber; and a poller that reads the devices' positions for the data display when
//! no task holds them. The UI holds a [`RigHandle`] and never a device.

use crate::devices::Illumination;
use crate::devices::{DeviceReports, InjectorSettings, Microscope, Telemetry};
use crate::layout::{LayoutError, MamLayout};
use crate::rig::file::{RigError, RigFile};
use crate::rig::{RigNames, RigOptions, RigRoles, open_rig};
use crate::runtime::grabber::GrabberFrames;
use crate::sim::plugin::SimSetup;
use crate::store::{Journal, JournalError, RunInfo, TaughtPoint};
use crate::tasks::{Event, TaskBoard};
use crate::workflow::calibration::StageFromPixel;
use crate::workflow::{InjectionPoints, RigDevices, RigEvent, RunEnv, Task, execute};
use crossbeam_channel::Receiver;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Duration;

/// How to build the rig.
#[derive(Clone, Debug)]
pub struct RigStartOptions {
    /// The MAM layout file (`layouts/*.toml`).
    pub layout_path: PathBuf,
    /// The rig file naming which driver plays which role (`layouts/rig-sim.toml`: every role
    /// simulated).
    pub rig_file: PathBuf,
    /// Seed of the simulated dish (specimen variation, impurities).
    pub seed: u64,
    /// Bright-field or dark-background illumination of the simulated microscope.
    pub illumination: Illumination,
    /// Run on the virtual clock when every role is simulated.
    pub virtual_clock: bool,
    /// Highest live-view frame rate.
    pub max_fps: f64,
    /// The journal (SQLite) of runs, calibrations and taught points.
    pub journal_path: PathBuf,
    /// Where the images of skipped grooves are kept.
    pub run_images: PathBuf,
    /// Serve the MPC-200 and BBD103 simulators on ptys inside the app, on the same world as
    /// the simulated camera, linked into this folder (for `layouts/rig-sim-pty.toml`).
    pub pty_simulators: Option<PathBuf>,
    /// The objective whose calibration and point B are used.
    pub objective: String,
}

/// Why the rig could not start.
#[derive(Debug, thiserror::Error)]
pub enum RigStartError {
    /// The layout file is missing or malformed.
    #[error(transparent)]
    Layout(#[from] LayoutError),
    /// The rig file is malformed or a device did not open.
    #[error(transparent)]
    Rig(#[from] RigError),
    /// The journal could not be opened or read.
    #[error(transparent)]
    Journal(#[from] JournalError),
}

/// What the journal held for this rig at start.
#[derive(Clone, Debug, Default)]
pub struct StoredSetup {
    /// Runs that never finished, newest first.
    pub interrupted: Vec<RunInfo>,
    /// Injection point B taught for this rig and objective.
    pub taught: Option<TaughtPoint>,
    /// The newest visual calibration for the objective.
    pub calibration: Option<StageFromPixel>,
}

/// The running rig as the UI sees it.
pub struct RigHandle {
    /// The task queue and its motion worker.
    pub board: TaskBoard<Task, RigEvent>,
    /// Events from the workers, drained by the UI each frame.
    pub events: Receiver<Event<RigEvent>>,
    /// The live microscope camera.
    pub grabber: super::Grabber<Box<dyn crate::devices::Camera>>,
    /// What the devices last reported.
    pub telemetry: Telemetry,
    /// The rig clock.
    pub clock: Arc<dyn crate::devices::Clock>,
    /// Focus and illumination, where a driver can set them (the simulated microscope).
    pub microscope: Option<Arc<dyn Microscope>>,
    /// The MAM layout on the stage.
    pub layout: MamLayout,
    /// Which device plays each role, for the status region.
    pub names: RigNames,
    /// Settings a device did not accept, in its words.
    pub warnings: Vec<String>,
    /// What the journal held for this rig at start.
    pub stored: StoredSetup,
    /// The injector's programming at start-up.
    pub initial_injector: InjectorSettings,
    poller: Arc<AtomicBool>,
    _pty_simulators: Option<crate::sim::pty::SimDevices>,
}

/// How often the idle poller reads the devices' positions.
const POLL_PERIOD: Duration = Duration::from_millis(250);

impl RigHandle {
    /// Build and start the rig (blocking: opening ports and the journal take time, so the app
    /// calls this on a worker thread). `repaint` is set once the UI has a context.
    pub fn start(
        options: &RigStartOptions,
        repaint: Arc<OnceLock<egui::Context>>,
    ) -> Result<Self, RigStartError> {
        let layout = MamLayout::load(&options.layout_path)?;
        let file = RigFile::load(&options.rig_file)?;
        let rig_options = RigOptions {
            sim: SimSetup {
                config: Default::default(),
                layout: layout.clone(),
                seed: options.seed,
                illumination: options.illumination,
                virtual_clock: options.virtual_clock,
            },
            pty_simulators: options.pty_simulators.clone(),
        };
        let (roles, _referee) = open_rig(&file, &rig_options)?;
        let RigRoles {
            stage,
            manipulator,
            injector,
            camera,
            microscope,
            clock,
            telemetry,
            label,
            names,
            warnings,
            pty_simulators,
        } = roles;
        let journal = Journal::open(&options.journal_path)?;
        let stored = StoredSetup {
            interrupted: journal.interrupted_runs()?,
            taught: journal.injection_point(&label, &options.objective)?,
            calibration: StageFromPixel::stored(&journal, &options.objective)?,
        };
        drop(journal);
        let request_repaint: Arc<dyn Fn() + Send + Sync> = Arc::new(move || {
            if let Some(ctx) = repaint.get() {
                ctx.request_repaint();
            }
        });
        let grabber = super::Grabber::start(camera, options.max_fps, Arc::clone(&request_repaint));
        let initial_injector = injector.settings();
        let mut manipulator = manipulator;
        let points = match &stored.taught {
            Some(t) => InjectionPoints::from_injection_point(t.injection_point_um),
            None => InjectionPoints::holding(manipulator.position_um().map_err(|source| {
                RigError::Device {
                    file: options.rig_file.display().to_string(),
                    role: "manipulator",
                    source,
                }
            })?),
        };
        let devices = RigDevices::new(stage, manipulator, injector, points)
            .with_clock(Arc::clone(&clock))
            .with_telemetry(telemetry.clone());
        let frames: GrabberFrames = grabber.frames();
        let env = RunEnv {
            journal_path: options.journal_path.clone(),
            image_dir: options.run_images.clone(),
            layout: layout.clone(),
            layout_path: options.layout_path.clone(),
            rig_label: label,
            seed: options.seed,
            objective: options.objective.clone(),
            frames: Box::new(frames),
            stage_from_pixel: stored.calibration,
        };
        let worker = Arc::new(Mutex::new((devices, env)));
        let poller = Arc::new(AtomicBool::new(true));
        spawn_poller(Arc::clone(&worker), Arc::clone(&poller), &request_repaint);
        let (board, events) = TaskBoard::new(
            1,
            Arc::new(
                move |task: &Task, ctx: &crate::tasks::TaskContext<RigEvent>| {
                    let mut guard = worker.lock().unwrap_or_else(|p| p.into_inner());
                    let (rig, env) = &mut *guard;
                    execute(task, rig, env, ctx)
                },
            ),
            Some(request_repaint),
        );
        Ok(Self {
            board,
            events,
            grabber,
            telemetry,
            clock,
            microscope,
            layout,
            names,
            warnings,
            stored,
            initial_injector,
            poller,
            _pty_simulators: pty_simulators,
        })
    }

    /// What the devices last reported.
    pub fn reports(&self) -> DeviceReports {
        self.telemetry.reports()
    }
}

impl Drop for RigHandle {
    fn drop(&mut self) {
        self.poller.store(false, Ordering::SeqCst);
    }
}

/// Read the stage and needle positions every [`POLL_PERIOD`] when no task holds the devices
/// (the reads land in the telemetry through the roles), off the UI thread.
fn spawn_poller(
    worker: Arc<Mutex<(RigDevices, RunEnv)>>,
    running: Arc<AtomicBool>,
    repaint: &Arc<dyn Fn() + Send + Sync>,
) {
    let repaint = Arc::clone(repaint);
    let spawned = std::thread::Builder::new()
        .name("telemetry".into())
        .spawn(move || {
            while running.load(Ordering::SeqCst) {
                if let Ok(mut guard) = worker.try_lock() {
                    let rig = &mut guard.0;
                    let stage = rig.stage_um();
                    let needle = rig.needle_um();
                    drop(guard);
                    if stage.is_ok() || needle.is_ok() {
                        repaint();
                    }
                }
                std::thread::sleep(POLL_PERIOD);
            }
        });
    if let Err(e) = spawned {
        tracing::error!("telemetry poller did not start: {e}");
    }
}
