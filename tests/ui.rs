//! UI tests driving the real operator app on the simulated rig, as a user would (egui_kittest):
//! log in wrong then right, jog, snap, Stop during a move, disabled/enabled states, the set-up
//! a lab does on day one (Visual calibration, B taught by jogging the needle and Teach B)
//! before Auto microinjection of the whole MAM; and the screenshots the README shows. The rig
//! opens on a worker thread: each test waits for it to connect. Tests that are not about
//! setting the rig up store a calibration and B in their journal first ([`pre_calibrate`], as
//! `microinject calibrate` does).

use egui_kittest::Harness;

#[path = "common/app.rs"]
mod app_setup;
use app_setup::{
    PASSWORD, USER, connected, harness, log_in, options, pre_calibrate, save, wait_connected,
};
use egui_kittest::kittest::{NodeT, Queryable};
use microinject::app::MicroinjectApp;
use microinject::app::running_status::RigState;
use std::path::Path;
use std::time::{Duration, Instant};

/// Step the UI until `done` holds, failing after a generous deadline (rig moves take real time).
fn run_until(
    h: &mut Harness<'_, MicroinjectApp>,
    what: &str,
    done: impl Fn(&MicroinjectApp) -> bool,
) {
    run_until_within(h, what, Duration::from_secs(20), done);
}

/// [`run_until`] with its own deadline.
fn run_until_within(
    h: &mut Harness<'_, MicroinjectApp>,
    what: &str,
    timeout: Duration,
    done: impl Fn(&MicroinjectApp) -> bool,
) {
    let deadline = Instant::now() + timeout;
    while !done(h.state()) {
        assert!(Instant::now() < deadline, "timed out waiting for: {what}");
        std::thread::sleep(Duration::from_millis(10));
        h.step();
    }
    h.run_steps(2);
}

fn is_enabled(h: &Harness<'_, MicroinjectApp>, label: &str) -> bool {
    !h.get_by_label(label).accesskit_node().is_disabled()
}

fn idle(app: &MicroinjectApp) -> bool {
    app.status().state == RigState::Idle
}

/// Step the UI until the stage has reported a position, at rest, read after `since` (the idle
/// poller reads the devices every 250 ms: a move that ended shows with the next read).
fn stage_report_after(h: &mut Harness<'_, MicroinjectApp>, since: Instant) {
    run_until(h, "a stage position report", |a| {
        a.rig()
            .unwrap()
            .reports()
            .stage
            .is_some_and(|s| s.at > since && s.moving_to_um.is_none())
    });
}

#[test]
fn login_wrong_then_right_enables_the_essential_buttons() {
    let dir = tempfile::tempdir().unwrap();
    let opts = options(dir.path());
    pre_calibrate(&opts);
    let mut h = connected(&opts);
    for label in [
        "Start",
        "Go to standby A",
        "Go to injection B",
        "Stage X+",
        "Auto microinjection",
    ] {
        assert!(
            !is_enabled(&h, label),
            "{label} must be disabled before login"
        );
    }
    assert!(is_enabled(&h, "Stop"), "Stop is always available");

    log_in(&mut h, USER, "not-the-password");
    assert!(h.state().session().is_none());
    h.get_by_label_contains("Wrong user name or password");
    assert!(
        !is_enabled(&h, "Go to standby A"),
        "wrong credentials keep buttons disabled"
    );

    log_in(&mut h, USER, PASSWORD);
    assert_eq!(h.state().session().map(|s| s.user.as_str()), Some(USER));
    for label in [
        "Start",
        "Go to standby A",
        "Go to injection B",
        "Stage X+",
        "Auto microinjection",
    ] {
        assert!(is_enabled(&h, label), "{label} must be enabled after login");
    }
}

#[test]
fn jog_moves_the_stage_by_the_step_and_the_live_view_follows() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = connected(&options(dir.path()));
    log_in(&mut h, USER, PASSWORD);
    run_until(&mut h, "a live frame and telemetry", |a| {
        a.data().stage_um.is_some() && a.data().live_fps > 0.0
    });
    let before = h.state().data().stage_um.unwrap();
    h.get_by_label("Stage X+").click();
    run_until(&mut h, "the jog to finish", |a| {
        a.data().tasks_done >= 1 && idle(a)
    });
    stage_report_after(&mut h, Instant::now());
    let after = h.state().data().stage_um.unwrap();
    assert!(
        (after[0] - before[0] - 500.0).abs() < 0.5,
        "x moved {} µm",
        after[0] - before[0]
    );
    assert!((after[1] - before[1]).abs() < 0.5);
}

#[test]
fn snap_saves_a_picture_and_shows_it() {
    let dir = tempfile::tempdir().unwrap();
    let opts = options(dir.path());
    let mut h = connected(&opts);
    run_until(&mut h, "a live frame", |a| a.data().live_fps > 0.0);
    h.get_by_label("Snap").click();
    run_until(&mut h, "the snapshot to be saved", |a| {
        !a.pictures().files.is_empty()
    });
    let saved = &h.state().pictures().files[0];
    assert!(saved.starts_with(&opts.picture_folder));
    let img = image::open(saved).expect("a readable PNG");
    assert_eq!((img.width(), img.height()), (1280, 1024));
    assert!(matches!(
        h.state().view_source(),
        microinject::app::image_display::ViewSource::Snapped(_)
    ));
}

#[test]
fn stop_during_a_move_halts_it_and_clears_the_queue() {
    let dir = tempfile::tempdir().unwrap();
    let opts = options(dir.path());
    pre_calibrate(&opts);
    let mut h = connected(&opts);
    log_in(&mut h, USER, PASSWORD);
    run_until(&mut h, "telemetry", |a| a.data().needle_um.is_some());
    let stage_before = h.state().data().stage_um.unwrap();
    let shown = h.state().data();
    let (standby, b) = (shown.standby_um.unwrap(), shown.injection_um.unwrap());
    let taught = h.state().rig().unwrap().stored.taught.as_ref().unwrap();
    assert_eq!(b, taught.injection_point_um, "B in force is the stored one");
    h.get_by_label("Go to injection B").click();
    h.run_steps(2);
    h.get_by_label("Stage X+").click();
    h.get_by_label("Stage Y+").click();
    h.run_steps(2);
    // The manipulator reports the move it started (the data display's "Needle moving to").
    run_until(&mut h, "the needle to start moving", |a| {
        matches!(a.status().state, RigState::Running(_)) && a.data().needle_target_um.is_some()
    });
    assert_eq!(
        h.state().rig().unwrap().board.queued().len(),
        2,
        "two jogs wait behind the move"
    );
    h.get_by_label("Stop").click();
    run_until(&mut h, "the stop to take effect", |a| {
        a.data().tasks_cancelled >= 3 && idle(a)
    });
    // A position read after the stop (the idle poller reads the devices every 250 ms).
    let stopped = Instant::now();
    run_until(&mut h, "a position report after the stop", |a| {
        a.rig()
            .unwrap()
            .reports()
            .needle
            .is_some_and(|n| n.at > stopped)
    });
    let app = h.state();
    let rig = app.rig().unwrap();
    assert!(rig.board.queued().is_empty(), "Stop clears the queue");
    let reported = rig.reports().needle.unwrap();
    assert_eq!(reported.moving_to_um, None, "Stop halts the needle");
    let needle = reported.position_um;
    assert!(
        (needle[2] - b[2]).abs() > 10.0,
        "the needle never reached B"
    );
    // Stopped below the safe height, it was retracted to A; above, it stays where it halted.
    let safe = microinject::workflow::InjectionPoints::from_injection_point(b).safe_height_um();
    assert!(
        needle[2] >= safe - 1.0,
        "the needle is not left low after a Stop: z {} µm, safe height {safe} µm, A {standby:?}",
        needle[2]
    );
    let stage_after = app.data().stage_um.unwrap();
    assert_eq!(stage_after, stage_before, "the queued jogs never ran");
    assert_eq!(app.data().tasks_done, 0);
}

/// Writes the README's pictures. Regenerated on every run; only sanity-checked, never compared
/// pixel by pixel (renderers differ between machines).
#[test]
fn screenshots_of_the_app() {
    let dir = tempfile::tempdir().unwrap();
    let opts = options(dir.path());
    pre_calibrate(&opts);
    let mut h = connected(&opts);
    run_until(&mut h, "a live frame", |a| a.data().live_fps > 0.0);
    h.get_by_label("Login").click();
    h.run_steps(3);
    save(&mut h, "app-login-disabled.png");
    log_in(&mut h, USER, PASSWORD);
    h.get_by_label("Stage X+").click();
    run_until(&mut h, "the jog to finish", |a| {
        a.data().tasks_done >= 1 && idle(a)
    });
    stage_report_after(&mut h, Instant::now());
    h.run_steps(3);
    save(&mut h, "app-main.png");
}

#[test]
fn a_malformed_layout_or_users_file_is_reported_and_the_app_still_starts() {
    let dir = tempfile::tempdir().unwrap();
    let mut opts = options(dir.path());
    let layout = dir.path().join("broken-layout.toml");
    std::fs::write(
        &layout,
        "name = \"broken\"\nrows = 8\ncolumns = 11\npitch_x_um = 0\n",
    )
    .unwrap();
    opts.rig.layout_path = layout;
    std::fs::write(&opts.users_path, "[[user]]\nname = \"bob\"\nrole = \n").unwrap();
    let mut h = harness(&opts);
    wait_connected(&mut h);
    let app = h.state();
    assert!(app.rig().is_none());
    assert_eq!(app.status().state, RigState::Unavailable);
    let log: Vec<&str> = app.status().log.iter().map(|(_, m)| m.as_str()).collect();
    assert!(
        log.iter()
            .any(|m| m.contains("broken-layout.toml") && m.contains("line")),
        "layout error names the file and line: {log:?}"
    );
    assert!(
        log.iter()
            .any(|m| m.contains("users.toml") && m.contains("line 3")),
        "users error names the file and line: {log:?}"
    );
    h.get_by_label("Login").click();
    h.run_steps(3);
    h.get_by_label_contains("Nothing was changed");
    let users = std::fs::read_to_string(&opts.users_path).unwrap();
    assert!(
        users.contains("name = \"bob\""),
        "the broken users file is left as it was"
    );
}

#[test]
fn visual_recognition_marks_target_c_and_a_parameter_change_reruns_it() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness(&options(dir.path()));
    log_in(&mut h, USER, PASSWORD);
    run_until(&mut h, "a live frame", |a| a.data().live_fps > 0.0);
    h.get_by_label("Visual recognition").click();
    run_until(&mut h, "the recognition result", |a| {
        a.image_display().overlay.is_some()
    });
    let app = h.state();
    assert_eq!(
        app.view_source(),
        &microinject::app::image_display::ViewSource::Frozen
    );
    assert!(
        app.image_display().has_steps(),
        "the six step windows show the pipeline"
    );
    let target = app
        .image_display()
        .overlay
        .as_ref()
        .unwrap()
        .target
        .expect("the embryo in groove M=1, N=1 is found");
    assert!((0.0..1280.0).contains(&target.0[0]) && (0.0..1024.0).contains(&target.0[1]));
    assert_eq!(app.data().target_px, Some(target.0));
    let runs = |a: &MicroinjectApp| {
        a.status()
            .log
            .iter()
            .filter(|(_, m)| m.starts_with("Visual recognition:"))
            .count()
    };
    assert_eq!(runs(h.state()), 1);

    h.get_by_label("Recognition parameters").click();
    h.run_steps(3);
    h.get_by_label("yolk test").click();
    run_until(&mut h, "the re-run after the parameter change", |a| {
        runs(a) >= 2
    });
    assert!(!h.state().vision_params().yolk_test);
    h.get_by_label("Back to live").click();
    run_until(&mut h, "the live view", |a| {
        a.view_source() == &microinject::app::image_display::ViewSource::Live
    });
    assert!(
        h.state().image_display().overlay.is_none(),
        "marks belong to the frozen frame only"
    );
}

#[test]
fn the_app_runs_its_real_drivers_against_the_pty_simulators() {
    let dir = tempfile::tempdir().unwrap();
    let links = dir.path().join("links");
    let rig_text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("layouts/rig-sim-pty.toml"),
    )
    .unwrap()
    .replace("/tmp/microinject-sim", &links.to_string_lossy());
    let rig_file = dir.path().join("rig.toml");
    std::fs::write(&rig_file, rig_text).unwrap();
    let mut opts = options(dir.path());
    opts.rig.rig_file = rig_file;
    opts.rig.pty_simulators = Some(links);
    let mut h = harness(&opts);
    wait_connected(&mut h);
    let app = h.state();
    assert!(app.rig().is_some(), "log: {:?}", app.status().log);
    let devices: Vec<String> = app
        .status()
        .devices
        .iter()
        .map(|(r, n)| format!("{r}: {n}"))
        .collect();
    assert!(
        devices.iter().any(|d| d.starts_with("stage: BBD103")),
        "{devices:?}"
    );
    assert!(
        devices
            .iter()
            .any(|d| d.starts_with("manipulator: MPC-200")),
        "{devices:?}"
    );
    log_in(&mut h, USER, PASSWORD);
    run_until(&mut h, "the BBD103's first position report", |a| {
        a.data().stage_um.is_some()
    });
    let before = h.state().data().stage_um.unwrap();
    h.get_by_label("Stage X+").click();
    run_until(&mut h, "a jog over the BBD103 driver", |a| {
        a.data().tasks_done + a.data().tasks_failed >= 1 && idle(a)
    });
    assert_eq!(
        h.state().data().tasks_failed,
        0,
        "log: {:?}",
        h.state().status().log
    );
    stage_report_after(&mut h, Instant::now());
    let after = h.state().data().stage_um.unwrap();
    assert!(
        (after[0] - before[0] - 500.0).abs() < 1.0,
        "the simulated stage moved {} µm",
        after[0] - before[0]
    );
}

/// Press `label` `times` times, then step the UI until each of those tasks has ended.
fn press(h: &mut Harness<'_, MicroinjectApp>, label: &str, times: u32) {
    let ended = |a: &MicroinjectApp| a.data().tasks_done + a.data().tasks_failed;
    let until = ended(h.state()) + times;
    for _ in 0..times {
        h.get_by_label(label).click();
        h.run_steps(1);
    }
    run_until_within(h, label, Duration::from_secs(60), |a| {
        ended(a) >= until && idle(a)
    });
}

/// The user's path on day one: log in, Visual calibration, move to clear agarose, jog the
/// needle tip onto the crosshair down to the agarose and press Teach B (stored), then Auto
/// microinjection of the whole MAM, judged by the run itself.
#[test]
fn auto_microinjection_after_login_and_set_up_runs_the_whole_mam_to_the_end() {
    let dir = tempfile::tempdir().unwrap();
    let mut opts = options(dir.path());
    opts.rig.virtual_clock = true;
    let mut h = connected(&opts);
    assert!(
        !is_enabled(&h, "Auto microinjection"),
        "disabled before login"
    );
    log_in(&mut h, USER, PASSWORD);
    run_until(&mut h, "a live frame", |a| a.data().live_fps > 0.0);
    for label in [
        "Auto microinjection",
        "Go to injection B",
        "Find needle tip",
    ] {
        assert!(
            !is_enabled(&h, label),
            "{label} waits for the set-up (B not taught, no calibration)"
        );
    }
    let no_failure = |h: &Harness<'_, MicroinjectApp>| {
        assert_eq!(
            h.state().data().tasks_failed,
            0,
            "log: {:?}",
            h.state().status().log
        );
    };
    h.get_by_label("Visual calibration").click();
    run_until_within(
        &mut h,
        "the visual calibration",
        Duration::from_secs(60),
        |a| a.data().tasks_done + a.data().tasks_failed >= 1 && idle(a),
    );
    no_failure(&h);
    assert!(!is_enabled(&h, "Auto microinjection"), "still waits for B");
    assert!(is_enabled(&h, "Find needle tip"), "calibrated");
    // Clear agarose: half a pitch (4 × 500 µm) right and down, between four grooves.
    press(&mut h, "Stage X+", 4);
    press(&mut h, "Stage Y+", 4);
    // The needle starts at the simulated mounting's standby point, 2000 µm back from the
    // crosshair in x and 2000 µm above the agarose (the test knows the simulator): 20 jogs of
    // 100 µm forward, then 20 down.
    press(&mut h, "Needle X+", 20);
    press(&mut h, "Needle Z−", 20);
    press(&mut h, "Teach B", 1);
    // A run starts with groove (1, 1) in view (it is the run's origin): the needle goes back
    // up to standby A and the stage back to the first groove.
    press(&mut h, "Go to standby A", 1);
    press(&mut h, "Stage X−", 4);
    press(&mut h, "Stage Y−", 4);
    no_failure(&h);
    let journal = microinject::store::Journal::open(&opts.rig.journal_path).unwrap();
    let label = opts.rig.rig_file.display().to_string();
    let taught = journal
        .injection_point(&label, &opts.rig.objective)
        .unwrap()
        .expect("B stored for the rig and objective");
    assert_eq!(taught.how, microinject::store::TaughtBy::Hand);
    let mounting = microinject::sim::devices::SimRigConfig::default().needle_tip_at_axis_um;
    assert_eq!(
        taught.injection_point_um, mounting,
        "the needle was jogged onto B"
    );
    assert_eq!(
        h.state().data().injection_um,
        Some(taught.injection_point_um),
        "the taught B is in force"
    );
    assert!(is_enabled(&h, "Auto microinjection"), "set up");

    h.get_by_label("Auto microinjection").click();
    let deadline = Instant::now() + Duration::from_secs(240);
    let until = h.state().data().tasks_done + 1;
    while !(h.state().data().tasks_done >= until && idle(h.state())) {
        assert!(
            Instant::now() < deadline,
            "the run did not finish: {:?}",
            h.state().status().log.back()
        );
        no_failure(&h);
        std::thread::sleep(Duration::from_millis(20));
        h.step();
    }
    h.run_steps(2);
    let app = h.state();
    let metrics = app
        .run_panel()
        .metrics
        .as_ref()
        .expect("metrics of the run");
    let total = metrics.total().expect("a total line");
    assert_eq!(total.n_total, 88, "every groove of the seed 001 MAM");
    assert_eq!(metrics.rows.len(), 8, "one Table 3 line per row of 11");
    assert!(total.r_suc >= 0.98, "R_suc {:.1} %", total.r_suc * 100.0);
    assert!(
        app.data().injections >= 86,
        "{} injections",
        app.data().injections
    );
    assert!(
        journal.interrupted_runs().unwrap().is_empty(),
        "the run is marked finished"
    );
    let run = app.run_panel().run.expect("the run's id");
    let attempts = journal.attempts(run).unwrap();
    assert!(
        attempts
            .iter()
            .filter(|a| a.outcome == microinject::store::Outcome::Injected)
            .all(|a| a.success.is_some() && a.success_by.as_deref() == Some("auto")),
        "every injection is judged and the journal says who judged it"
    );
}

#[test]
fn visual_calibration_measures_3_um_per_px_and_stores_it() {
    let dir = tempfile::tempdir().unwrap();
    let opts = options(dir.path());
    let mut h = connected(&opts);
    assert!(
        !is_enabled(&h, "Visual calibration"),
        "disabled before login"
    );
    log_in(&mut h, USER, PASSWORD);
    run_until(&mut h, "a live frame", |a| a.data().live_fps > 0.0);
    h.get_by_label("Visual calibration").click();
    run_until(&mut h, "the calibration", |a| {
        a.data().tasks_done + a.data().tasks_failed >= 1 && idle(a)
    });
    let log: Vec<&str> = h
        .state()
        .status()
        .log
        .iter()
        .map(|(_, m)| m.as_str())
        .collect();
    assert_eq!(h.state().data().tasks_failed, 0, "{log:?}");
    let line = log
        .iter()
        .find(|m| m.contains("stage from pixel"))
        .expect("the fitted matrix is reported");
    let a: f64 = line
        .split("[[")
        .nth(1)
        .unwrap()
        .split(',')
        .next()
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    assert!((a - 3.0).abs() < 0.03, "{line}");
    let journal = microinject::store::Journal::open(&opts.rig.journal_path).unwrap();
    let stored =
        microinject::workflow::calibration::StageFromPixel::stored(&journal, &opts.rig.objective)
            .unwrap();
    assert!(stored.is_some(), "the calibration is in the journal");
}
