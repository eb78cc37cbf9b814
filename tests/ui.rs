//! UI tests driving the real operator app on the simulated rig, as a user would (egui_kittest):
//! log in wrong then right, jog, snap, Stop during a move, disabled/enabled states; and the
//! screenshots the README shows.

use egui_kittest::Harness;

#[path = "common/app.rs"]
mod app_setup;
use app_setup::{PASSWORD, USER, harness, log_in, options, save};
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
    let deadline = Instant::now() + Duration::from_secs(20);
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

#[test]
fn login_wrong_then_right_enables_the_essential_buttons() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness(&options(dir.path()));
    h.run_steps(3);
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
    let mut h = harness(&options(dir.path()));
    log_in(&mut h, USER, PASSWORD);
    run_until(&mut h, "a live frame and telemetry", |a| {
        a.data().stage_um.is_some() && a.data().live_fps > 0.0
    });
    let before = h.state().data().stage_um.unwrap();
    h.get_by_label("Stage X+").click();
    run_until(&mut h, "the jog to finish", |a| {
        a.data().tasks_done >= 1 && idle(a)
    });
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
    let mut h = harness(&opts);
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
    let mut h = harness(&options(dir.path()));
    log_in(&mut h, USER, PASSWORD);
    run_until(&mut h, "telemetry", |a| a.data().needle_um.is_some());
    let stage_before = h.state().data().stage_um.unwrap();
    h.get_by_label("Go to injection B").click();
    h.run_steps(2);
    h.get_by_label("Stage X+").click();
    h.get_by_label("Stage Y+").click();
    h.run_steps(2);
    run_until(&mut h, "the needle to start moving", |a| {
        matches!(a.status().state, RigState::Running(_))
            && a.rig().unwrap().world.manipulator_is_moving()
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
    let app = h.state();
    let rig = app.rig().unwrap();
    assert!(rig.board.queued().is_empty(), "Stop clears the queue");
    assert!(!rig.world.manipulator_is_moving(), "Stop halts the needle");
    let needle = app.data().needle_um.unwrap();
    let b = rig.initial_points.injection_point_um;
    assert!(
        (needle[2] - b[2]).abs() > 10.0,
        "the needle never reached B"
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
    let mut h = harness(&options(dir.path()));
    run_until(&mut h, "a live frame", |a| a.data().live_fps > 0.0);
    h.get_by_label("Login").click();
    h.run_steps(3);
    save(&mut h, "app-login-disabled.png");
    log_in(&mut h, USER, PASSWORD);
    h.get_by_label("Stage X+").click();
    run_until(&mut h, "the jog to finish", |a| {
        a.data().tasks_done >= 1 && idle(a)
    });
    std::thread::sleep(Duration::from_millis(100));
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
    h.run_steps(3);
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
    h.run_steps(3);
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
    let after = h.state().data().stage_um.unwrap();
    assert!(
        (after[0] - before[0] - 500.0).abs() < 1.0,
        "the simulated stage moved {} µm",
        after[0] - before[0]
    );
}

#[test]
fn auto_microinjection_after_login_runs_the_whole_mam_to_the_end() {
    let dir = tempfile::tempdir().unwrap();
    let mut opts = options(dir.path());
    opts.rig.virtual_clock = true;
    let mut h = harness(&opts);
    assert!(
        !is_enabled(&h, "Auto microinjection"),
        "disabled before login"
    );
    log_in(&mut h, USER, PASSWORD);
    run_until(&mut h, "a live frame", |a| a.data().live_fps > 0.0);
    h.get_by_label("Auto microinjection").click();
    let deadline = Instant::now() + Duration::from_secs(240);
    while !(h.state().data().tasks_done >= 1 && idle(h.state())) {
        assert!(
            Instant::now() < deadline,
            "the run did not finish: {:?}",
            h.state().status().log.back()
        );
        assert_eq!(
            h.state().data().tasks_failed,
            0,
            "log: {:?}",
            h.state().status().log
        );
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
    let journal = microinject::store::Journal::open(&opts.rig.journal_path).unwrap();
    assert!(
        journal.interrupted_runs().unwrap().is_empty(),
        "the run is marked finished"
    );
}

#[test]
fn visual_calibration_measures_3_um_per_px_and_stores_it() {
    let dir = tempfile::tempdir().unwrap();
    let opts = options(dir.path());
    let mut h = harness(&opts);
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
    let stored = microinject::workflow::calibration::StageFromPixel::stored(
        &journal,
        microinject::app::CALIBRATED_OBJECTIVE,
    )
    .unwrap();
    assert!(stored.is_some(), "the calibration is in the journal");
}
