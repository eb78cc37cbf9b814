//! The operator app as the UI tests start it: a temporary users file with one operator, the
//! simulated rig on the shipped layout, headless wgpu rendering, waiting for the rig to connect
//! (it opens on a worker thread), logging in as a user does, and (for tests that are not about
//! teaching) a visual calibration and injection point B stored in the test journal beforehand.

// Each test target that includes this file uses a part of it.
#![allow(dead_code)]

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use microinject::app::running_status::RigState;
use microinject::app::{AppOptions, MicroinjectApp};
use microinject::auth::{Role, UserStore};
use microinject::runtime::RigStartOptions;
use microinject::runtime::headless::{HeadlessRig, calibrate_headless};
use microinject::sim::Illumination;
use microinject::workflow::DEFAULT_OBJECTIVE;
use std::path::Path;
use std::time::{Duration, Instant};

#[path = "screenshots.rs"]
mod screenshots;
pub use screenshots::screenshot_dir;

pub const USER: &str = "alice";
pub const PASSWORD: &str = "zebrafish-2dpf";

/// Options for an app whose files all live in `dir`, with the operator `USER` already added.
pub fn options(dir: &Path) -> AppOptions {
    let users = dir.join("users.toml");
    let mut store = UserStore::load(&users).expect("empty users file");
    store.add(USER, PASSWORD, Role::Operator).expect("add user");
    store.save().expect("save users");
    AppOptions {
        rig: RigStartOptions {
            layout_path: Path::new(env!("CARGO_MANIFEST_DIR")).join("layouts/mam-seed001.toml"),
            rig_file: Path::new(env!("CARGO_MANIFEST_DIR")).join("layouts/rig-sim.toml"),
            seed: 7,
            illumination: Illumination::BrightField,
            virtual_clock: false,
            max_fps: 30.0,
            pty_simulators: None,
            journal_path: dir.join("journal.db"),
            run_images: dir.join("runs"),
            objective: DEFAULT_OBJECTIVE.to_string(),
        },
        users_path: users,
        picture_folder: dir.join("pictures"),
        vision_config: dir.join("yolk.toml"),
    }
}

/// Store a visual calibration and injection point B for the app's rig file, layout, seed and
/// objective in its journal, the way `microinject calibrate` does (from the simulated image,
/// never from the simulator's truth), before the app starts: for tests that are not about
/// teaching B.
pub fn pre_calibrate(options: &AppOptions) {
    let rig = HeadlessRig {
        rig_file: options.rig.rig_file.clone(),
        layout: options.rig.layout_path.clone(),
        seed: options.rig.seed,
        journal: options.rig.journal_path.clone(),
        objective: options.rig.objective.clone(),
    };
    calibrate_headless(&rig, USER).expect("calibration and B from the simulated image");
}

/// The app at 1600 × 1000, rendered headless.
pub fn harness(options: &AppOptions) -> Harness<'static, MicroinjectApp> {
    let app = MicroinjectApp::new(options);
    Harness::builder()
        .with_size([1600.0, 1000.0])
        .wgpu()
        .build_ui_state(|ui, app: &mut MicroinjectApp| app.ui(ui), app)
}

/// Step the UI until the rig opened on its worker thread has connected (or failed to).
pub fn wait_connected(h: &mut Harness<'_, MicroinjectApp>) {
    let started = Instant::now();
    while h.state().status().state == RigState::Connecting {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "the rig never connected: {:?}",
            h.state().status().log
        );
        std::thread::sleep(Duration::from_millis(10));
        h.step();
    }
    h.run_steps(2);
}

/// The app of [`harness`], stepped until its rig has connected; fails when the rig did not
/// start.
pub fn connected(options: &AppOptions) -> Harness<'static, MicroinjectApp> {
    let mut h = harness(options);
    wait_connected(&mut h);
    assert!(
        h.state().rig().is_some(),
        "the rig did not start: {:?}",
        h.state().status().log
    );
    h
}

/// Open the Login window if needed, type `name` and `password`, press Log in, and wait for the
/// worker's answer.
pub fn log_in(h: &mut Harness<'_, MicroinjectApp>, name: &str, password: &str) {
    if h.query_by_label("Log in").is_none() {
        h.get_by_label("Login").click();
        h.run_steps(3);
    }
    let name_field = h.get_by_role_and_label(egui::accesskit::Role::TextInput, "User name");
    if name_field.value().as_deref() != Some(name) {
        name_field.focus();
        name_field.type_text(name);
        h.run_steps(2);
    }
    let pw = h.get_by_role_and_label(egui::accesskit::Role::PasswordInput, "Password");
    pw.focus();
    pw.type_text(password);
    h.run_steps(2);
    h.get_by_label("Log in").click();
    h.run_steps(2);
    // The password is checked on a worker thread while the window says "checking…".
    let started = Instant::now();
    while h.query_by_label("checking…").is_some() {
        assert!(
            started.elapsed() < Duration::from_secs(30),
            "the login check never answered"
        );
        std::thread::sleep(Duration::from_millis(20));
        h.step();
    }
    h.run_steps(3);
}

/// Write a screenshot for the README; only sanity-checked, never compared pixel by pixel.
pub fn save(h: &mut Harness<'_, MicroinjectApp>, name: &str) {
    // Lavapipe compiles its shaders on the first render; on a loaded 2-core machine that can
    // outlast kittest's 10 s GPU wait, and the next attempt finds them compiled.
    let mut attempts = 0;
    let image = loop {
        attempts += 1;
        let started = Instant::now();
        let rendered = h.render();
        println!("render attempt {attempts}: {:?}", started.elapsed());
        match rendered {
            Ok(image) => break image,
            Err(e) if attempts < 3 => println!("render attempt {attempts} failed: {e}"),
            Err(e) => panic!("headless render (wgpu on Mesa lavapipe): {e}"),
        }
    };
    assert_eq!((image.width(), image.height()), (1600, 1000));
    let first = image.get_pixel(0, 0);
    assert!(image.pixels().any(|p| p != first), "{name} is blank");
    let path = screenshot_dir().join(name);
    image.save(&path).expect("write screenshot");
    let written = std::fs::metadata(&path)
        .expect("the screenshot exists")
        .len();
    assert!(written > 20_000, "{name} is only {written} bytes");
}

/// Step the UI with short sleeps until `done` holds and return how long that took; fail after
/// `timeout` with the running-status log.
pub fn run_until(
    h: &mut Harness<'_, MicroinjectApp>,
    what: &str,
    timeout: Duration,
    done: impl Fn(&MicroinjectApp) -> bool,
) -> Duration {
    let started = Instant::now();
    while !done(h.state()) {
        assert!(
            started.elapsed() < timeout,
            "timed out after {timeout:?} waiting for: {what}; log: {:?}",
            h.state().status().log
        );
        std::thread::sleep(Duration::from_millis(5));
        h.step();
    }
    let took = started.elapsed();
    h.run_steps(2);
    took
}
