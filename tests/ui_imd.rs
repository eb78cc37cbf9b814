//! UI tests of the IMD workflow window (issue 6 item 7) on the real app, headless (egui_kittest
//! on wgpu): Refresh views fills the four views with markers, Stage alignment reaches the macro
//! tolerance (and writes the README's screenshot), Autofocus draws its curve, Stop cancels, the
//! one-click run shows its phases and the stitched mosaic. The
//! IMD rig runs on the wall clock, so the tests step the UI with short sleeps, one at a time.

use egui::accesskit::Role;
use egui_kittest::Harness;

#[path = "common/app.rs"]
mod app_setup;
use app_setup::{PASSWORD, USER, connected, log_in, options, save};
use egui_kittest::kittest::Queryable;
use microinject::app::MicroinjectApp;
use microinject::app::imd_window::{ImdWindow, TITLE, TaskKind, TaskState, TaskStatus};
use std::path::Path;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The wall-clock IMD rig drops late frames: running two of these tests at once on two cores
/// would starve both, so they take turns.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// The app, logged in, with the IMD window open and its rig started.
fn open_imd(dir: &Path) -> Harness<'static, MicroinjectApp> {
    let mut h = connected(&options(dir));
    log_in(&mut h, USER, PASSWORD);
    assert!(h.state().session().is_some(), "logged in");
    assert!(
        !h.state().imd().rig_started(),
        "the IMD rig starts only when its window opens"
    );
    h.get_by_label("IMD workflow").click();
    h.run_steps(3);
    // The IMD rig starts on a worker thread; the window says "connecting" meanwhile.
    let started = Instant::now();
    while h.state().imd().connecting() {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "the IMD rig never started"
        );
        std::thread::sleep(Duration::from_millis(20));
        h.step();
    }
    h.run_steps(2);
    let imd = h.state().imd();
    assert!(imd.rig_started(), "{:?}", imd.start_error());
    h
}

/// Click the button `label` inside the IMD window (the main window has a Stop of its own).
fn click(h: &mut Harness<'_, MicroinjectApp>, label: &str) {
    h.get_by_role_and_label(Role::Window, TITLE)
        .get_by_label(label)
        .click();
    h.run_steps(2);
}

/// Step the UI with short sleeps until `done` holds; fail after `timeout` with the IMD log.
fn run_until(
    h: &mut Harness<'_, MicroinjectApp>,
    what: &str,
    timeout: Duration,
    done: impl Fn(&ImdWindow) -> bool,
) -> Duration {
    let started = Instant::now();
    while !done(h.state().imd()) {
        assert!(
            started.elapsed() < timeout,
            "timed out after {timeout:?} waiting for: {what}; log: {:?}",
            log(h.state().imd())
        );
        std::thread::sleep(Duration::from_millis(20));
        h.step();
    }
    h.run_steps(2);
    started.elapsed()
}

fn log(imd: &ImdWindow) -> Vec<String> {
    imd.log().map(|(_, line)| line.clone()).collect()
}

/// The newest task of `kind`.
fn last_task(imd: &ImdWindow, kind: TaskKind) -> Option<&TaskStatus> {
    imd.tasks().filter(|t| t.kind == kind).last()
}

fn ended(imd: &ImdWindow, kind: TaskKind) -> bool {
    last_task(imd, kind).is_some_and(|t| !matches!(t.state, TaskState::Queued | TaskState::Running))
}

fn assert_finished(imd: &ImdWindow, kind: TaskKind) {
    let task = last_task(imd, kind).expect("the task was submitted");
    assert_eq!(task.state, TaskState::Finished, "log: {:?}", log(imd));
}

#[test]
fn refresh_views_shows_every_camera_with_its_markers() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let mut h = open_imd(dir.path());
    assert_eq!(
        h.state().imd().views().context.len(),
        3,
        "three context cameras"
    );
    click(&mut h, "Refresh views");
    let took = run_until(
        &mut h,
        "Refresh views to end",
        Duration::from_secs(60),
        |w| ended(w, TaskKind::RefreshViews),
    );
    println!("Refresh views took {took:?}");
    let imd = h.state().imd();
    assert_finished(imd, TaskKind::RefreshViews);
    let views = imd.views();
    for view in views.context.iter().chain([&views.stereo]) {
        assert!(view.has_image(), "{} shows an image", view.title());
        let [w, h] = view.image_size();
        assert!(w > 0 && w <= 640 && h > 0, "{}: {w} x {h}", view.title());
    }
    let most = views
        .context
        .iter()
        .map(|v| v.markers().len())
        .max()
        .unwrap_or(0);
    assert!(
        most >= 5,
        "at least one view lists 5 markers, the most was {most}"
    );
    assert!(
        imd.estimate().is_some(),
        "the pose pipeline gave a stage estimate"
    );
    click(&mut h, "Trajectory experiment");
    let took = run_until(
        &mut h,
        "the trajectory experiment to end",
        Duration::from_secs(300),
        |w| ended(w, TaskKind::Trajectory),
    );
    println!("Trajectory experiment (1000 steps per axis) took {took:?}");
    let imd = h.state().imd();
    assert_finished(imd, TaskKind::Trajectory);
    let scores = imd
        .trajectory()
        .scores()
        .expect("the Fig. 6 scores are shown");
    println!("{scores}");
    assert!(scores.frames > 0);
    h.get_by_label_contains("per-axis error reduction");
    save(&mut h, "app-imd.png");
}

#[test]
fn stage_alignment_reaches_the_macro_tolerance() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let mut h = open_imd(dir.path());
    click(&mut h, "Stage alignment");
    let took = run_until(
        &mut h,
        "Stage alignment to end",
        Duration::from_secs(180),
        |w| ended(w, TaskKind::StageAlignment),
    );
    println!("Stage alignment took {took:?}");
    let imd = h.state().imd();
    assert_finished(imd, TaskKind::StageAlignment);
    let outcome = imd.alignment().expect("the alignment outcome is shown");
    println!("{outcome:?}");
    assert!(
        outcome.remaining_mm <= 5.0,
        "{} mm left",
        outcome.remaining_mm
    );
    h.get_by_label_contains("remaining");
    assert!(
        imd.views().stereo.has_image(),
        "the stereoscope shows the holder after alignment"
    );
}

#[test]
fn autofocus_draws_the_focus_curve_and_marks_the_best_z() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let mut h = open_imd(dir.path());
    click(&mut h, "Autofocus");
    let took = run_until(&mut h, "Autofocus to end", Duration::from_secs(180), |w| {
        ended(w, TaskKind::Autofocus)
    });
    println!("Autofocus took {took:?}");
    let imd = h.state().imd();
    assert_finished(imd, TaskKind::Autofocus);
    let focus = imd.focus();
    assert!(
        focus.samples().len() >= 5,
        "{} samples",
        focus.samples().len()
    );
    let best = focus.best_z_um().expect("the best z is marked");
    println!("{} samples, best z {best:.1} um", focus.samples().len());
    assert!(best.is_finite());
}

#[test]
fn stop_cancels_a_running_stage_alignment() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let mut h = open_imd(dir.path());
    click(&mut h, "Stage alignment");
    run_until(
        &mut h,
        "Stage alignment to start",
        Duration::from_secs(20),
        |w| last_task(w, TaskKind::StageAlignment).is_some_and(|t| t.state == TaskState::Running),
    );
    std::thread::sleep(Duration::from_millis(300));
    h.run_steps(2);
    click(&mut h, "Stop");
    let pressed = Instant::now();
    let took = run_until(
        &mut h,
        "Stop to cancel the alignment",
        Duration::from_secs(5),
        |w| ended(w, TaskKind::StageAlignment),
    );
    println!("cancelled {took:?} after Stop");
    let imd = h.state().imd();
    let task = last_task(imd, TaskKind::StageAlignment).unwrap();
    assert_eq!(task.state, TaskState::Cancelled, "log: {:?}", log(imd));
    assert!(!imd.busy());
    assert!(
        imd.alignment().is_none(),
        "no outcome from a cancelled alignment"
    );
    let frame = Instant::now();
    h.run_steps(5);
    assert!(
        frame.elapsed() < Duration::from_secs(3),
        "the UI stays responsive after Stop"
    );
    assert!(pressed.elapsed() < Duration::from_secs(10));
    click(&mut h, "Refresh views");
    run_until(
        &mut h,
        "Refresh views after Stop",
        Duration::from_secs(60),
        |w| ended(w, TaskKind::RefreshViews),
    );
    assert_finished(h.state().imd(), TaskKind::RefreshViews);
}

#[test]
fn one_click_run_shows_each_phase_and_the_stitched_mosaic() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let mut h = open_imd(dir.path());
    click(&mut h, "IMD injection run");
    let took = run_until(
        &mut h,
        "the one-click run to end",
        Duration::from_secs(600),
        |w| ended(w, TaskKind::Run),
    );
    println!("the one-click run took {took:?}");
    let imd = h.state().imd();
    assert_finished(imd, TaskKind::Run);
    let summary = imd.run().last().expect("the completed run is shown");
    println!("{summary}");
    let mosaic = imd
        .mosaic()
        .view()
        .expect("the centering's mosaic is shown");
    let (registered, pairs) = mosaic.registered();
    println!(
        "mosaic {:?} px at {:.0} um/px, {} markers, {registered} of {pairs} pairs registered",
        mosaic.image.size,
        mosaic.um_per_px,
        mosaic.markers.len()
    );
    assert_eq!(pairs, 24, "a 5 x 5 scan has 24 consecutive pairs");
    assert!(mosaic.centre.is_ok(), "{:?}", mosaic.centre);
    assert_eq!(mosaic.fit.map(|(used, _)| used), Some(summary.markers));
    assert!(summary.markers >= 3 && mosaic.markers.len() >= summary.markers);
    h.get_by_label_contains("pairs registered");
    save(&mut h, "app-imd-run.png");
}
