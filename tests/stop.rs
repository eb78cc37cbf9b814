//! Stop reaches every device (issue 10 item 2), from the app as a user sees it on the simulated
//! rig (wall clock, egui_kittest): the main window's Stop during a long manual stage jog, during
//! Auto microinjection with the needle below its safe height, and during an IMD task. Each time
//! the task ends cancelled, the devices report no move in progress and their positions stay put,
//! and after the batch the needle is back at standby point A.

#[path = "common/app.rs"]
mod app_setup;
use app_setup::run_until;

use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};
use microinject::app::imd_window::{TITLE, TaskKind, TaskState};
use microinject::app::running_status::RigState;
use microinject::app::{AppOptions, MicroinjectApp};
use microinject::auth::{Role as UserRole, UserStore};
use microinject::devices::DeviceReports;
use microinject::runtime::RigStartOptions;
use microinject::runtime::headless::{HeadlessRig, calibrate_headless};
use microinject::sim::Illumination;
use microinject::store::{Journal, Outcome};
use microinject::workflow::{DEFAULT_OBJECTIVE, InjectionPoints};
use std::path::Path;
use std::sync::Mutex;
use std::time::{Duration, Instant};

const USER: &str = "ines";
const PASSWORD: &str = "stop-means-stop";
/// The stage jog step the parameters allow at most, µm (20 mm: about 0.2 s at the MLS203's
/// 250 mm/s and 2000 mm/s²).
const LONG_JOG_UM: f64 = 20_000.0;
/// How many long jogs are queued: one runs, the others wait behind it.
const JOGS: usize = 3;
/// How often the jog-and-Stop is tried before a Stop between two jogs fails the test.
const ATTEMPTS: usize = 3;
/// The stage's x travel (layouts/rig-sim.toml), µm.
const STAGE_X_MAX_UM: f64 = 110_000.0;

/// The rig runs on the wall clock: two apps at once on two cores would starve each other.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// App options with every file in `dir` and the operator `USER` in the users file.
fn options(dir: &Path) -> AppOptions {
    let users_path = dir.join("users.toml");
    let mut users = UserStore::load(&users_path).unwrap();
    users.add(USER, PASSWORD, UserRole::Operator).unwrap();
    users.save().unwrap();
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR"));
    AppOptions {
        rig: RigStartOptions {
            layout_path: shipped.join("layouts/mam-seed001.toml"),
            rig_file: shipped.join("layouts/rig-sim.toml"),
            seed: 7,
            illumination: Illumination::BrightField,
            virtual_clock: false,
            max_fps: 30.0,
            journal_path: dir.join("journal.db"),
            run_images: dir.join("runs"),
            pty_simulators: None,
            objective: DEFAULT_OBJECTIVE.into(),
        },
        users_path,
        picture_folder: dir.join("pictures"),
        vision_config: dir.join("yolk.toml"),
    }
}

/// The app at 1600 × 1000, logged in as `USER`, with the rig connected and reporting.
fn logged_in_app(options: &AppOptions) -> Harness<'static, MicroinjectApp> {
    let app = MicroinjectApp::new(options);
    let mut h = Harness::builder()
        .with_size([1600.0, 1000.0])
        .wgpu()
        .build_ui_state(|ui, app: &mut MicroinjectApp| app.ui(ui), app);
    run_until(&mut h, "the rig to connect", Duration::from_secs(60), |a| {
        a.rig().is_some() || a.status().state == RigState::Unavailable
    });
    assert!(h.state().rig().is_some(), "{:?}", h.state().status().log);
    app_setup::log_in(&mut h, USER, PASSWORD);
    run_until(&mut h, "login", Duration::from_secs(30), |a| {
        a.session().is_some()
    });
    run_until(&mut h, "telemetry", Duration::from_secs(10), |a| {
        let r = a.rig().unwrap().reports();
        r.stage.is_some() && r.needle.is_some()
    });
    h
}

fn reports(h: &Harness<'_, MicroinjectApp>) -> DeviceReports {
    h.state().rig().expect("the rig").reports()
}

/// Press the main window's Stop (by its accessibility action: the IMD window may lie over it).
fn press_main_stop(h: &mut Harness<'_, MicroinjectApp>) {
    let in_imd_window = |node: &egui_kittest::Node<'_>| {
        let mut up = node.parent();
        while let Some(n) = up {
            let a = n.accesskit_node();
            if a.role() == Role::Window && a.label().as_deref() == Some(TITLE) {
                return true;
            }
            up = n.parent();
        }
        false
    };
    let stops: Vec<_> = h
        .get_all_by_label("Stop")
        .filter(|n| !in_imd_window(n))
        .collect();
    assert_eq!(stops.len(), 1, "one Stop in the main window");
    stops[0].click_accesskit();
    h.step();
}

/// Wait until the rig is idle with the Stop's tasks cancelled and its queue empty; how long
/// that took.
fn wait_until_stopped(
    h: &mut Harness<'_, MicroinjectApp>,
    what: &str,
    cancelled_before: u32,
) -> Duration {
    let took = run_until(h, "the Stop to take effect", Duration::from_secs(10), |a| {
        a.status().state == RigState::Idle && a.data().tasks_cancelled > cancelled_before
    });
    let rig = h.state().rig().unwrap();
    assert!(
        rig.board.queued().is_empty(),
        "{what}: Stop clears the queue"
    );
    took
}

/// No device reports a move in progress, and the positions read over a second (several
/// telemetry polls) do not change. Returns the last reports.
fn assert_at_rest(h: &mut Harness<'_, MicroinjectApp>, what: &str) -> DeviceReports {
    // A halted move leaves its last reading until the poller reads the devices again.
    let stopped = Instant::now();
    run_until(h, "fresh readings", Duration::from_secs(5), |a| {
        let r = a.rig().unwrap().reports();
        r.stage.unwrap().at > stopped && r.needle.unwrap().at > stopped
    });
    let first = reports(h);
    let read_at = Instant::now();
    let mut last = first.clone();
    while read_at.elapsed() < Duration::from_millis(1200) {
        std::thread::sleep(Duration::from_millis(50));
        h.step();
        last = reports(h);
        let (stage, needle) = (last.stage.unwrap(), last.needle.unwrap());
        assert_eq!(stage.moving_to_um, None, "{what}: the stage still moving");
        assert_eq!(needle.moving_to_um, None, "{what}: the needle still moving");
        assert_eq!(
            stage.position_um,
            first.stage.unwrap().position_um,
            "{what}: stage"
        );
        assert_eq!(
            needle.position_um,
            first.needle.unwrap().position_um,
            "{what}: needle"
        );
    }
    assert!(
        last.stage.unwrap().at > first.stage.unwrap().at,
        "{what}: the positions were read again while at rest"
    );
    last
}

#[test]
fn stop_halts_a_long_stage_jog_and_clears_the_queued_ones() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let mut h = logged_in_app(&options(dir.path()));
    let step = h
        .get_all_by_role(Role::SpinButton)
        .find(|n| n.accesskit_node().max_numeric_value() == Some(LONG_JOG_UM))
        .expect("the stage jog step");
    step.set_value_accesskit(LONG_JOG_UM);
    h.run_steps(2);
    // A 20 mm jog lasts 0.2 s: a Stop that lands between two jogs is tried again.
    for attempt in 1..=ATTEMPTS {
        let start = reports(&h).stage.unwrap().position_um;
        let sign = if start[0] + JOGS as f64 * LONG_JOG_UM < STAGE_X_MAX_UM {
            1.0
        } else {
            -1.0
        };
        let jog = if sign > 0.0 { "Stage X+" } else { "Stage X−" };
        let (done_before, cancelled_before) = {
            let d = h.state().data();
            (d.tasks_done, d.tasks_cancelled)
        };
        for _ in 0..JOGS {
            h.get_by_label(jog).click();
            h.step();
        }
        run_until(&mut h, "the stage to move", Duration::from_secs(5), |a| {
            let stage = a.rig().unwrap().reports().stage.unwrap();
            stage.moving_to_um.is_some()
        });
        let target = reports(&h).stage.unwrap().moving_to_um.unwrap();
        press_main_stop(&mut h);
        let stopped_in = wait_until_stopped(&mut h, "stage jog", cancelled_before);
        let r = assert_at_rest(&mut h, "stage jog");
        let [x, y] = r.stage.unwrap().position_um;
        let travelled = sign * (x - start[0]);
        println!(
            "attempt {attempt}: Stop during the jog to x = {:.1}: halted at x = {x:.1} µm, \
             {:.2} of {JOGS} jogs from the start, idle {stopped_in:?} after Stop",
            target[0],
            travelled / LONG_JOG_UM,
        );
        assert!(
            (0.0..JOGS as f64 * LONG_JOG_UM - 1.0).contains(&travelled),
            "the queued jogs never ran: {travelled} µm travelled"
        );
        assert!((y - start[1]).abs() < 0.5);
        let jogs_done = h.state().data().tasks_done - done_before;
        assert_eq!(
            jogs_done,
            (travelled / LONG_JOG_UM) as u32,
            "{travelled} µm"
        );
        let into_jog = travelled.rem_euclid(LONG_JOG_UM);
        if into_jog > 1.0 && into_jog < LONG_JOG_UM - 1.0 {
            return;
        }
    }
    panic!("in {ATTEMPTS} attempts the Stop never landed mid-move");
}

#[test]
fn stop_during_auto_microinjection_retracts_the_needle_to_standby_a() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let options = options(dir.path());
    let setup = HeadlessRig {
        rig_file: options.rig.rig_file.clone(),
        layout: options.rig.layout_path.clone(),
        seed: options.rig.seed,
        journal: options.rig.journal_path.clone(),
        objective: DEFAULT_OBJECTIVE.into(),
    };
    let set_up = calibrate_headless(&setup, USER).unwrap();
    let points = InjectionPoints::from_injection_point(set_up.injection_point_um);
    let a = points.standby_point_um;
    let b = points.injection_point_um;
    let mut h = logged_in_app(&options);
    run_until(&mut h, "a live frame", Duration::from_secs(20), |a| {
        a.data().live_fps > 0.0
    });
    h.get_by_label("Auto microinjection").click();
    let safe_z = points.safe_height_um();
    run_until(
        &mut h,
        "the needle to go down to B",
        Duration::from_secs(60),
        |app| {
            let needle = app.rig().unwrap().reports().needle.unwrap();
            needle.moving_to_um.is_some_and(|t| t[2] < safe_z)
        },
    );
    // A tenth of a second into the puncture: the needle is well below its safe height.
    std::thread::sleep(Duration::from_millis(100));
    press_main_stop(&mut h);
    let stopped_in = wait_until_stopped(&mut h, "Auto microinjection", 0);
    let r = assert_at_rest(&mut h, "Auto microinjection");
    let needle = r.needle.unwrap().position_um;
    println!(
        "Stop to idle (needle back at A) in {stopped_in:?}: the needle is at {needle:?}; \
         A = {a:?}, B = {b:?}"
    );
    assert!(
        (needle[2] - a[2]).abs() < 1.0,
        "the needle is back at A's height: z = {} µm, A z = {} µm",
        needle[2],
        a[2]
    );
    for axis in 0..3 {
        assert!(
            (needle[axis] - a[axis]).abs() < 1.0,
            "at A: {needle:?} vs {a:?}"
        );
    }
    let app = h.state();
    assert_eq!(app.data().tasks_failed, 0, "{:?}", app.status().log);
    let journal = Journal::open(&options.rig.journal_path).unwrap();
    let run = journal.interrupted_runs().unwrap();
    assert_eq!(run.len(), 1, "the stopped run can be resumed");
    let rows = journal.attempts(run[0].id).unwrap();
    let last = rows.last().expect("the groove being injected has a row");
    println!(
        "journal: {} row(s), the last M{} N{}: {:?} ({})",
        rows.len(),
        last.m,
        last.n,
        last.outcome,
        last.note
    );
    assert!(rows.iter().all(|a| a.outcome != Outcome::Intent));
    assert_eq!(
        last.outcome,
        Outcome::Uncertain,
        "stopped below the safe height"
    );
}

#[test]
fn the_main_stop_cancels_an_imd_stage_alignment() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let mut h = logged_in_app(&options(dir.path()));
    h.get_by_label("IMD workflow").click();
    run_until(&mut h, "the IMD rig", Duration::from_secs(60), |a| {
        a.imd().rig_started() || a.imd().start_error().is_some()
    });
    assert!(
        h.state().imd().rig_started(),
        "{:?}",
        h.state().imd().start_error()
    );
    h.get_by_role_and_label(Role::Window, TITLE)
        .get_by_label("Stage alignment")
        .click();
    let alignment = |a: &MicroinjectApp| {
        a.imd()
            .tasks()
            .filter(|t| t.kind == TaskKind::StageAlignment)
            .last()
            .map(|t| t.state.clone())
    };
    run_until(
        &mut h,
        "the alignment to run",
        Duration::from_secs(20),
        |a| alignment(a) == Some(TaskState::Running),
    );
    std::thread::sleep(Duration::from_millis(300));
    h.step();
    press_main_stop(&mut h);
    let took = run_until(
        &mut h,
        "the alignment to stop",
        Duration::from_secs(5),
        |a| alignment(a) != Some(TaskState::Running),
    );
    println!("IMD stage alignment cancelled {took:?} after the main Stop");
    let app = h.state();
    let log: Vec<_> = app.imd().log().map(|(_, l)| l.clone()).collect();
    assert_eq!(alignment(app), Some(TaskState::Cancelled), "{log:?}");
    assert!(!app.imd().busy());
    assert!(
        app.imd().alignment().is_none(),
        "no outcome from a stopped alignment"
    );
    assert_at_rest(&mut h, "IMD stage alignment");
    // The IMD stage reports to no telemetry: two views a second apart see it in one place,
    // within the noise of one frame's fused estimate (σ 0.1–0.25 mm from a USB camera) and
    // well under the alignment's 1.5 mm probe moves.
    let first = refreshed_estimate(&mut h);
    std::thread::sleep(Duration::from_secs(1));
    let second = refreshed_estimate(&mut h);
    let moved_mm = (second - first).norm();
    println!("IMD stage estimate {first:?} mm, {moved_mm:.3} mm apart a second later");
    assert!(
        moved_mm < 0.75,
        "the IMD stage moved {moved_mm} mm after Stop"
    );
}

/// Refresh the IMD views and return the fused stage estimate they gave, mm.
fn refreshed_estimate(h: &mut Harness<'_, MicroinjectApp>) -> nalgebra::Vector3<f64> {
    let before = h.state().imd().estimate().map(|e| e.t_s);
    h.get_by_role_and_label(Role::Window, TITLE)
        .get_by_label("Refresh views")
        .click();
    let took = run_until(h, "Refresh views", Duration::from_secs(60), |a| {
        let refreshed = a
            .imd()
            .tasks()
            .filter(|t| t.kind == TaskKind::RefreshViews)
            .last()
            .is_some_and(|t| t.state == TaskState::Finished);
        refreshed && a.imd().estimate().map(|e| e.t_s) != before
    });
    println!("Refresh views took {took:?}");
    h.state().imd().estimate().unwrap().stage_mm
}
