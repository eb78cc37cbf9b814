//! Issue 5 item 6 and issue 10 item 2: each safety interlock of src/workflow/safety.rs on the
//! simulated rig, watched from outside through the simulated world (the stage never moves
//! under a low needle, also during overlapped moves and a whole batch), that a task on the
//! motion worker cannot bypass them, that Stop in the middle of a batch's move brings the needle
//! back to standby A, and that the retraction happens even when a device fails to halt.

#[path = "common/sim_rig.rs"]
mod sim_rig;
use microinject::devices::{
    AxisKinematics, AxisLimits, Clock, DeviceError, MoveSpeed, VirtualClock, XyStage,
};
use microinject::layout::MamLayout;
use microinject::sim::devices::{SimRig, SimRigConfig, SimWorld, SimXyStage};
use microinject::store::{Journal, Outcome};
use microinject::tasks::{Cancel, Event, StopSignal, TaskBoard, TaskContext};
use microinject::workflow::frames::FrameSource;
use microinject::workflow::manual::PUNCTURE_SPEED;
use microinject::workflow::rig::WorkflowError;
use microinject::workflow::safety::InterlockError;
use microinject::workflow::task::AutoRequest;
use microinject::workflow::{
    DEFAULT_OBJECTIVE, InjectionPoints, ManualTask, RigDevices, RigEvent, RunEnv, Task, execute,
};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock, Weak};
use std::time::Duration;

fn rig() -> (RigDevices, Arc<SimWorld>, InjectionPoints) {
    let config = SimRigConfig::default();
    let points = InjectionPoints::from_injection_point(config.needle_tip_at_axis_um);
    let sim = SimRig::virtual_time(config);
    let world = Arc::clone(&sim.world);
    let rig = RigDevices::new(
        Box::new(sim.stage),
        Box::new(sim.manipulator),
        Box::new(sim.injector),
        points,
    )
    .with_clock(Arc::clone(world.clock()));
    (rig, world, points)
}

fn is_interlock(e: &WorkflowError) -> bool {
    matches!(e, WorkflowError::Interlock(_))
}

fn shipped(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(name)
}

#[test]
fn stage_refuses_to_move_with_the_needle_at_b() {
    let (mut rig, world, p) = rig();
    let never = Cancel::never();
    rig.move_needle_to(p.injection_point_um, PUNCTURE_SPEED, &never)
        .unwrap();
    let before = world.stage_position_um();
    let e = rig
        .move_stage_to([before[0] + 4000.0, before[1]], &never)
        .unwrap_err();
    assert!(matches!(
        e,
        WorkflowError::Interlock(InterlockError::NeedleBelowSafeHeight { .. })
    ));
    assert_eq!(world.stage_position_um(), before);
    assert!(!world.stage_is_moving());
}

#[test]
fn stage_refuses_while_the_needle_heads_below_the_safe_height() {
    let (mut rig, world, p) = rig();
    rig.start_needle_move(p.injection_point_um, PUNCTURE_SPEED)
        .unwrap();
    let before = world.stage_position_um();
    let e = rig
        .start_stage_move([before[0] + 4000.0, before[1]])
        .unwrap_err();
    assert!(is_interlock(&e), "{e}");
    assert!(!world.stage_is_moving());
}

#[test]
fn needle_cannot_go_down_while_the_stage_moves_but_may_rise() {
    let (mut rig, world, p) = rig();
    let never = Cancel::never();
    let s = world.stage_position_um();
    rig.start_stage_move([s[0] + 8000.0, s[1]]).unwrap();
    let e = rig
        .start_needle_move(p.injection_point_um, PUNCTURE_SPEED)
        .unwrap_err();
    assert!(is_interlock(&e), "{e}");
    let e = rig.inject(&never).unwrap_err();
    assert!(is_interlock(&e), "{e}");
    assert!(world.injections().is_empty());
    let high = p.standby_point_um.map(|x| x + 100.0);
    rig.start_needle_move(high, MoveSpeed::Fast).unwrap();
    rig.wait_stage(&never).unwrap();
    rig.wait_needle(&never).unwrap();
    assert_eq!(world.stage_position_um(), [s[0] + 8000.0, s[1]]);
}

#[test]
fn overlapped_moves_never_put_the_stage_in_motion_under_a_low_needle() {
    let (mut rig, world, p) = rig();
    let never = Cancel::never();
    rig.move_needle_to(p.injection_point_um, PUNCTURE_SPEED, &never)
        .unwrap();
    rig.move_needle_to(p.safe_waypoint_um(), PUNCTURE_SPEED, &never)
        .unwrap();
    let s = world.stage_position_um();
    rig.start_stage_move([s[0] + 4000.0, s[1]]).unwrap();
    rig.start_needle_move(p.standby_point_um, MoveSpeed::Fast)
        .unwrap();
    let clock = Arc::clone(world.clock());
    while world.stage_is_moving() || world.manipulator_is_moving() {
        if world.stage_is_moving() {
            assert!(world.manipulator_position_um()[2] >= p.safe_height_um());
        }
        clock.sleep(Duration::from_millis(1));
    }
    rig.wait_stage(&never).unwrap();
    rig.wait_needle(&never).unwrap();
}

#[test]
fn soft_limits_refuse_before_anything_moves() {
    let (mut rig, world, _) = rig();
    let e = rig
        .move_stage_to([500_000.0, 0.0], &Cancel::never())
        .unwrap_err();
    assert!(matches!(e, WorkflowError::Device(_)), "{e}");
    assert_eq!(
        world.stage_position_um(),
        SimRigConfig::default().stage_start_um
    );
}

#[test]
fn stop_halts_and_retracts_the_needle_to_standby_a() {
    let (mut rig, world, p) = rig();
    rig.start_needle_move(p.injection_point_um, PUNCTURE_SPEED)
        .unwrap();
    world.clock().sleep(Duration::from_millis(1200));
    assert!(world.manipulator_position_um()[2] < p.safe_height_um());
    rig.stop_and_retract("Stop pressed").unwrap();
    assert_eq!(world.manipulator_position_um(), p.standby_point_um);
}

/// The simulated MLS203 whose halt command fails (a controller that stopped answering), for
/// the retraction that must happen anyway.
struct HaltFails(SimXyStage);

impl XyStage for HaltFails {
    fn name(&self) -> &str {
        "MLS203 (halt fails)"
    }
    fn position_um(&mut self) -> Result<[f64; 2], DeviceError> {
        self.0.position_um()
    }
    fn limits_um(&self) -> [AxisLimits; 2] {
        self.0.limits_um()
    }
    fn kinematics(&self) -> AxisKinematics {
        self.0.kinematics()
    }
    fn start_move_to_um(&mut self, target_um: [f64; 2]) -> Result<(), DeviceError> {
        self.0.start_move_to_um(target_um)
    }
    fn wait_for_move(&mut self, cancel: &Cancel) -> Result<(), DeviceError> {
        self.0.wait_for_move(cancel)
    }
    fn halt(&mut self) -> Result<(), DeviceError> {
        Err(DeviceError::Failed {
            device: self.name().to_string(),
            operation: "halt",
            reason: "no reply to MOVE_STOP".into(),
        })
    }
}

#[test]
fn stop_retracts_the_needle_even_when_the_stage_fails_to_halt_and_reports_it() {
    let config = SimRigConfig::default();
    let p = InjectionPoints::from_injection_point(config.needle_tip_at_axis_um);
    let sim = SimRig::virtual_time(config);
    let world = Arc::clone(&sim.world);
    let mut rig = RigDevices::new(
        Box::new(HaltFails(sim.stage)),
        Box::new(sim.manipulator),
        Box::new(sim.injector),
        p,
    )
    .with_clock(Arc::clone(world.clock()));
    rig.start_needle_move(p.injection_point_um, PUNCTURE_SPEED)
        .unwrap();
    world.clock().sleep(Duration::from_millis(1200));
    let low = world.manipulator_position_um();
    assert!(low[2] < p.safe_height_um() && world.manipulator_is_moving());
    let e = rig.stop_and_retract("Stop pressed").unwrap_err();
    let WorkflowError::HaltFailed {
        cause,
        halt,
        retract,
    } = &e
    else {
        panic!("{e:?}")
    };
    assert_eq!(cause, "Stop pressed");
    assert!(
        matches!(halt, DeviceError::Failed { device, operation: "halt", .. } if device == "MLS203 (halt fails)"),
        "{halt:?}"
    );
    assert!(retract.is_none(), "the retraction itself succeeded: {e}");
    let words = e.to_string();
    assert!(
        words.contains("Stop pressed")
            && words.contains("halting failed")
            && words.contains("MOVE_STOP"),
        "{words}"
    );
    assert!(!world.manipulator_is_moving());
    assert_eq!(
        world.manipulator_position_um(),
        p.standby_point_um,
        "the needle is back at A although the stage did not halt"
    );
}

/// A virtual rig clock that watches the simulated world at every step a device or the frame
/// source waits: it records any instant the stage moves while the needle is below its safe
/// height, and (armed) presses Stop the first time the needle is moving below it.
struct Watcher {
    rig_time: VirtualClock,
    world: OnceLock<Weak<SimWorld>>,
    stop: OnceLock<StopSignal>,
    safe_height_um: f64,
    /// Where the needle was when Stop was pressed.
    stopped_at: Mutex<Option<[f64; 3]>>,
    /// (stage, needle) at every step where the stage moved under a low needle.
    violations: Mutex<Vec<([f64; 2], [f64; 3])>>,
}

impl Watcher {
    fn new(safe_height_um: f64) -> Arc<Self> {
        Arc::new(Self {
            rig_time: VirtualClock::default(),
            world: OnceLock::new(),
            stop: OnceLock::new(),
            safe_height_um,
            stopped_at: Mutex::new(None),
            violations: Mutex::new(Vec::new()),
        })
    }

    fn watch(&self) {
        let Some(world) = self.world.get().and_then(Weak::upgrade) else {
            return;
        };
        let needle = world.manipulator_position_um();
        let low = needle[2] < self.safe_height_um;
        if low && world.stage_is_moving() {
            let stage = world.stage_position_um();
            self.violations.lock().unwrap().push((stage, needle));
        }
        let mut stopped = self.stopped_at.lock().unwrap();
        if let Some(stop) = self.stop.get()
            && stopped.is_none()
            && low
            && world.manipulator_is_moving()
        {
            *stopped = Some(needle);
            stop.raise();
        }
    }
}

impl Clock for Watcher {
    fn now(&self) -> Duration {
        self.rig_time.now()
    }
    fn sleep(&self, d: Duration) {
        self.rig_time.sleep(d);
        self.watch();
    }
    fn is_virtual(&self) -> bool {
        true
    }
}

#[test]
fn the_watcher_sees_a_stage_moving_under_a_low_needle_when_nothing_prevents_it() {
    use microinject::devices::Manipulator;
    let config = SimRigConfig::default();
    let p = InjectionPoints::from_injection_point(config.needle_tip_at_axis_um);
    let watcher = Watcher::new(p.safe_height_um());
    let clock: Arc<dyn Clock> = watcher.clone();
    let mut sim = SimRig::new(clock, config);
    watcher.world.set(Arc::downgrade(&sim.world)).unwrap();
    let never = Cancel::never();
    // The bare devices, without RigDevices' interlocks in between.
    sim.manipulator
        .move_to_um(p.injection_point_um, MoveSpeed::Fast, &never)
        .unwrap();
    let s = sim.world.stage_position_um();
    sim.stage.move_to_um([s[0] + 1000.0, s[1]], &never).unwrap();
    assert!(!watcher.violations.lock().unwrap().is_empty());
}

/// The simulated rig of [`sim_rig::sim_bench`] on a [`Watcher`] clock, with the run
/// environment of the motion worker (journal, layout, frames, calibration) in `dir`.
fn watched_rig(
    layout_path: &Path,
    dir: &Path,
) -> (
    RigDevices,
    RunEnv,
    Arc<SimWorld>,
    Arc<Watcher>,
    InjectionPoints,
) {
    let layout = MamLayout::load(layout_path).unwrap();
    let config = SimRigConfig::default();
    let points = InjectionPoints::from_injection_point(config.needle_tip_at_axis_um);
    let watcher = Watcher::new(points.safe_height_um());
    let clock: Arc<dyn Clock> = watcher.clone();
    let sim = sim_rig::sim_bench(&layout, 1, clock, dir.join("images"));
    watcher.world.set(Arc::downgrade(&sim.world)).unwrap();
    let frames: Box<dyn FrameSource> = Box::new(sim.frames);
    let env = RunEnv {
        journal_path: dir.join("journal.db"),
        image_dir: dir.join("images"),
        layout,
        layout_path: layout_path.to_path_buf(),
        rig_label: "tests/interlocks (simulated rig)".into(),
        seed: 1,
        objective: DEFAULT_OBJECTIVE.into(),
        frames,
        stage_from_pixel: Some(sim.params.stage_from_pixel),
    };
    (sim.rig, env, sim.world, watcher, points)
}

/// The motion worker of the app: one consumer running every task through
/// [`microinject::workflow::execute`].
fn motion_worker(
    rig: RigDevices,
    env: RunEnv,
) -> (
    TaskBoard<Task, RigEvent>,
    crossbeam_channel::Receiver<Event<RigEvent>>,
) {
    let worker = Mutex::new((rig, env));
    TaskBoard::new(
        1,
        Arc::new(move |task: &Task, ctx: &TaskContext<RigEvent>| {
            let mut guard = worker.lock().unwrap();
            let (rig, env) = &mut *guard;
            execute(task, rig, env, ctx)
        }),
        None,
    )
}

/// Outcomes of the next `n` tasks to end: "finished …", "failed …" or "stopped …".
fn outcomes(events: &crossbeam_channel::Receiver<Event<RigEvent>>, n: usize) -> Vec<String> {
    let mut outcomes = Vec::new();
    while outcomes.len() < n {
        match events.recv_timeout(Duration::from_secs(120)).unwrap() {
            Event::Finished { label, .. } => outcomes.push(format!("finished {label}")),
            Event::Failed { error, .. } => outcomes.push(format!("failed {error}")),
            Event::Cancelled { label, .. } => outcomes.push(format!("stopped {label}")),
            _ => {}
        }
    }
    outcomes
}

#[test]
fn a_jog_stage_task_cannot_bypass_the_interlock() {
    let dir = tempfile::tempdir().unwrap();
    let (rig, env, world, watcher, points) =
        watched_rig(&shipped("layouts/mam-seed001.toml"), dir.path());
    let (board, events) = motion_worker(rig, env);
    board.submit(Task::Manual(ManualTask::GoToInjection { points }));
    board.submit(Task::Manual(ManualTask::JogStage {
        dx_um: 1000.0,
        dy_um: 0.0,
        points,
    }));
    let outcomes = outcomes(&events, 2);
    assert!(outcomes[0].starts_with("finished"), "{outcomes:?}");
    assert!(
        outcomes[1].contains("cannot move while the needle is down"),
        "{outcomes:?}"
    );
    assert_eq!(
        world.stage_position_um(),
        SimRigConfig::default().stage_start_um
    );
    // A task that ends early leaves the rig safe: the refused jog's task retracted the needle
    // from B to standby A (the executor's stop-and-retract), without the stage moving.
    assert_eq!(world.manipulator_position_um(), points.standby_point_um);
    assert!(watcher.violations.lock().unwrap().is_empty());
}

#[test]
fn a_whole_batch_with_overlapped_moves_never_moves_the_stage_under_a_low_needle() {
    let dir = tempfile::tempdir().unwrap();
    let (rig, env, world, watcher, points) =
        watched_rig(&shipped("layouts/plate-4x6.toml"), dir.path());
    let yolk = microinject::runtime::headless::yolk_params_at(&env.stage_from_pixel.unwrap());
    let (board, events) = motion_worker(rig, env);
    board.submit(Task::AutoMicroinjection(Box::new(AutoRequest {
        points,
        yolk,
        operator: "tester".into(),
        resume: None,
    })));
    let outcomes = outcomes(&events, 1);
    assert!(outcomes[0].starts_with("finished"), "{outcomes:?}");
    assert!(
        world.injections().len() >= 20,
        "{} injections",
        world.injections().len()
    );
    let violations = watcher.violations.lock().unwrap();
    assert!(
        violations.is_empty(),
        "stage moving under a low needle (stage, needle): {:?}",
        &violations[..violations.len().min(5)]
    );
    assert_eq!(world.manipulator_position_um(), points.standby_point_um);
}

#[test]
fn stop_in_the_middle_of_a_batch_move_retracts_the_needle_to_a() {
    let dir = tempfile::tempdir().unwrap();
    let (rig, env, world, watcher, points) =
        watched_rig(&shipped("layouts/plate-4x6.toml"), dir.path());
    let yolk = microinject::runtime::headless::yolk_params_at(&env.stage_from_pixel.unwrap());
    let journal_path = env.journal_path.clone();
    let (board, events) = motion_worker(rig, env);
    // The app's Stop button raises the board's signal; the watcher presses it the first time
    // the needle is moving below its safe height (the puncture of the first groove).
    watcher.stop.set(board.stop_signal()).unwrap();
    board.submit(Task::AutoMicroinjection(Box::new(AutoRequest {
        points,
        yolk,
        operator: "tester".into(),
        resume: None,
    })));
    let outcomes = outcomes(&events, 1);
    assert!(outcomes[0].starts_with("stopped"), "{outcomes:?}");
    let stopped_at = watcher
        .stopped_at
        .lock()
        .unwrap()
        .expect("Stop was pressed");
    assert!(
        stopped_at[2] < points.safe_height_um() && stopped_at[2] > points.injection_point_um[2],
        "pressed mid-move, below the safe height and above B: {stopped_at:?}"
    );
    assert!(!world.manipulator_is_moving() && !world.stage_is_moving());
    assert_eq!(
        world.manipulator_position_um(),
        points.standby_point_um,
        "the needle is back at A"
    );
    assert!(world.injections().is_empty(), "nothing was injected");
    assert!(watcher.violations.lock().unwrap().is_empty());
    let journal = Journal::open(&journal_path).unwrap();
    let run = journal.interrupted_runs().unwrap()[0].id;
    let attempts = journal.attempts(run).unwrap();
    assert_eq!(attempts.len(), 1, "{attempts:?}");
    assert_eq!(attempts[0].outcome, Outcome::Uncertain);
}
