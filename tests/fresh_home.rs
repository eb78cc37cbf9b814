//! A fresh machine, a fresh home (issue 10 item 10): every folder the app writes to is created on
//! first use. The real binary adds a user, calibrates and runs a short batch to the end with
//! `HOME` pointing at an empty folder and no `XDG_*` variables; the app starts with its journal,
//! picture folder, run images and recognition parameters in folders that do not exist yet,
//! connects without a complaint, and Snap creates its folder.

#[path = "common/app.rs"]
mod app_setup;
use app_setup::run_until;

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use microinject::app::running_status::RigState;
use microinject::app::{AppOptions, MicroinjectApp};
use microinject::auth::UserStore;
use microinject::layout::MamLayout;
use microinject::runtime::RigStartOptions;
use microinject::sim::Illumination;
use microinject::store::{Journal, Outcome};
use std::collections::HashSet;
use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const USER: &str = "tech";
const PASSWORD: &str = "fresh-agarose";

/// A short batch: one row of three embryos and one larva.
const LAYOUT: &str = r#"
name = "fresh home 1 x 4"
rows = 1
columns = 4
pitch_x_um = 4000.0
pitch_y_um = 4000.0

[[zones]]
kind = "embryo"
rows = [1, 1]
columns = [1, 3]
groove = { width_um = 1500.0, length_um = 1500.0 }

[[zones]]
kind = "larva-head-up"
rows = [1, 1]
columns = [4, 4]
groove = { width_um = 900.0, length_um = 3400.0 }
"#;

/// `microinject ARGS` with `HOME` = `home`, no XDG or users variable, run in `cwd`, the
/// password on stdin; fails the test unless it exits 0.
fn microinject(home: &Path, cwd: &Path, args: &[&str]) {
    let mut c = Command::new(env!("CARGO_BIN_EXE_microinject"));
    c.args(args)
        .env("HOME", home)
        .current_dir(cwd)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    for var in [
        "XDG_CONFIG_HOME",
        "XDG_DATA_HOME",
        "XDG_STATE_HOME",
        "XDG_CACHE_HOME",
        "MICROINJECT_USERS",
    ] {
        c.env_remove(var);
    }
    let mut child = c.spawn().unwrap();
    writeln!(child.stdin.take().unwrap(), "{PASSWORD}").unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "microinject {args:?}: {}\nstdout: {}\nstderr: {}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn the_headless_commands_run_a_batch_to_the_end_from_an_empty_home() {
    let started = Instant::now();
    let dir = tempfile::tempdir().unwrap();
    let home = dir.path().join("home");
    let cwd = dir.path().join("cwd");
    std::fs::create_dir_all(&home).unwrap();
    std::fs::create_dir_all(&cwd).unwrap();
    let layout_path = dir.path().join("layout.toml");
    std::fs::write(&layout_path, LAYOUT).unwrap();
    let layout = layout_path.to_str().unwrap();
    let csv = home.join("run.csv");
    microinject(
        &home,
        &cwd,
        &[
            "user",
            "add",
            USER,
            "--role",
            "operator",
            "--password-stdin",
        ],
    );
    microinject(
        &home,
        &cwd,
        &["calibrate", "--user", USER, "--layout", layout],
    );
    microinject(
        &home,
        &cwd,
        &[
            "batch",
            "--user",
            USER,
            "--layout",
            layout,
            "--csv",
            csv.to_str().unwrap(),
        ],
    );

    assert!(home.join(".config/microinject/users.toml").is_file());
    let db = home.join(".local/share/microinject/journal.db");
    assert!(db.is_file(), "the journal is under the new home");
    assert!(csv.is_file(), "the run's CSV was written");
    let strays: Vec<_> = std::fs::read_dir(&cwd).unwrap().collect();
    assert!(
        strays.is_empty(),
        "nothing written to the working folder: {strays:?}"
    );
    let journal = Journal::open(&db).unwrap();
    assert!(journal.interrupted_runs().unwrap().is_empty());
    let run = journal.run(1).unwrap();
    assert!(run.finished_unix_s.is_some(), "run 1 finished");
    assert_eq!(run.run.operator, USER);
    let wells: HashSet<(u32, u32)> = MamLayout::load(&layout_path)
        .unwrap()
        .wells()
        .map(|w| (w.m, w.n))
        .collect();
    let attempts = journal.attempts(1).unwrap();
    let rows: HashSet<(u32, u32)> = attempts.iter().map(|a| (a.m, a.n)).collect();
    assert_eq!(attempts.len(), wells.len(), "one row per groove");
    assert_eq!(rows, wells, "every groove has an outcome");
    for a in &attempts {
        assert_ne!(a.outcome, Outcome::Intent, "M{} N{}", a.m, a.n);
    }
    let injected = attempts
        .iter()
        .filter(|a| a.outcome == Outcome::Injected)
        .count();
    println!(
        "empty home → user, calibration, batch of {} grooves ({injected} injected) in {:.1} s",
        wells.len(),
        started.elapsed().as_secs_f64()
    );
}

fn log_in(h: &mut Harness<'_, MicroinjectApp>) {
    app_setup::log_in(h, USER, PASSWORD);
    run_until(h, "the login", Duration::from_secs(30), |a| {
        a.session().is_some()
    });
}

#[test]
fn the_app_starts_and_snaps_into_folders_that_do_not_exist_yet() {
    let dir = tempfile::tempdir().unwrap();
    let fresh = dir.path().join("fresh");
    let users_path = fresh.join("config/microinject/users.toml");
    let mut users = UserStore::load(&users_path).unwrap();
    users
        .add(USER, PASSWORD, microinject::auth::Role::Operator)
        .unwrap();
    users.save().unwrap();
    let journal_path = fresh.join("data/microinject/journal.db");
    let picture_folder = fresh.join("data/microinject/pictures");
    let options = AppOptions {
        rig: RigStartOptions {
            layout_path: dir.path().join("layout.toml"),
            rig_file: Path::new(env!("CARGO_MANIFEST_DIR")).join("layouts/rig-sim.toml"),
            seed: 1,
            illumination: Illumination::BrightField,
            virtual_clock: false,
            max_fps: 30.0,
            journal_path: journal_path.clone(),
            run_images: fresh.join("data/microinject/runs"),
            pty_simulators: None,
            objective: microinject::workflow::DEFAULT_OBJECTIVE.into(),
        },
        users_path,
        picture_folder: picture_folder.clone(),
        vision_config: fresh.join("config/microinject/yolk.toml"),
    };
    std::fs::write(&options.rig.layout_path, LAYOUT).unwrap();
    let app = MicroinjectApp::new(&options);
    let mut h = Harness::builder()
        .with_size([1600.0, 1000.0])
        .wgpu()
        .build_ui_state(|ui, app: &mut MicroinjectApp| app.ui(ui), app);
    run_until(&mut h, "the rig to connect", Duration::from_secs(60), |a| {
        a.rig().is_some() || a.status().state == RigState::Unavailable
    });
    let app = h.state();
    let log: Vec<&str> = app.status().log.iter().map(|(_, m)| m.as_str()).collect();
    assert_ne!(app.status().state, RigState::Unavailable, "{log:?}");
    for line in &log {
        let lower = line.to_lowercase();
        for complaint in ["unavailable", "unable to open", "cannot"] {
            assert!(!lower.contains(complaint), "the app complained: {line}");
        }
    }
    assert!(journal_path.is_file(), "the journal was created");
    assert!(app.pictures().error.is_none(), "{:?}", app.pictures().error);
    assert!(
        !picture_folder.exists(),
        "no picture folder before the first Snap"
    );
    log_in(&mut h);
    run_until(&mut h, "a live frame", Duration::from_secs(30), |a| {
        a.data().live_fps > 0.0
    });
    h.get_by_label("Snap").click();
    run_until(&mut h, "the snapshot", Duration::from_secs(30), |a| {
        !a.pictures().files.is_empty() || a.status().last_error.is_some()
    });
    let app = h.state();
    assert_eq!(app.status().last_error, None);
    let saved = &app.pictures().files[0];
    assert!(saved.starts_with(&picture_folder), "{}", saved.display());
    assert!(saved.is_file(), "{} exists", saved.display());
}
