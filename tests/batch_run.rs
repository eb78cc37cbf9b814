//! Issue 5 items 1–4 on the simulated rig: a second layout runs to completion in the
//! serpentine order of seed 001 Fig. 5 with its Table 3 metrics and CSV, after the set-up a
//! lab does (visual calibration and B from the image, stored in the journal; without them the
//! run is refused); a groove where nothing is recognised is skipped with its image kept; Stop
//! during an injection leaves the sample "uncertain" and the needle at standby A; the visual
//! calibration recovers the camera scale and refuses a featureless field.

#[path = "common/sim_rig.rs"]
mod sim_rig;
use microinject::devices::{DeviceError, Frame};
use microinject::layout::MamLayout;
use microinject::runtime::headless::{
    HeadlessError, HeadlessOptions, HeadlessRig, calibrate_headless, run_headless,
};
use microinject::store::{Journal, Outcome, export};
use microinject::tasks::{Cancel, StopAware, StopSignal};
use microinject::workflow::DEFAULT_OBJECTIVE;
use microinject::workflow::batch::{
    AutoJudge, BatchEvent, BatchIo, BatchJob, Phase, RunLabels, run_batch, serpentine, start_run,
};
use microinject::workflow::calibration::{
    CalibrationError, CalibrationOptions, StageFromPixel, calibrate,
};
use microinject::workflow::frames::FrameSource;
use opencv::core::{CV_8UC3, Mat, Scalar};
use sim_rig::{SimBench, sim_bench_virtual};
use std::path::{Path, PathBuf};
use std::time::Duration;

fn shipped(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(name)
}

#[test]
fn plate_4x6_runs_in_serpentine_order_with_metrics_and_csv() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("j.db");
    let rig = HeadlessRig {
        rig_file: shipped("layouts/rig-sim.toml"),
        layout: shipped("layouts/plate-4x6.toml"),
        seed: 2,
        journal: db.clone(),
        objective: DEFAULT_OBJECTIVE.into(),
    };
    let options = HeadlessOptions {
        rig: rig.clone(),
        resume: None,
        pace: Duration::ZERO,
        images: dir.path().join("images"),
        operator: "tester".into(),
    };
    // Not set up yet: the run is refused before anything moves, and says what to do.
    let err = run_headless(&options, &mut |_| {}).unwrap_err();
    assert!(matches!(err, HeadlessError::NotSetUp { .. }), "{err:?}");
    assert!(err.to_string().contains("microinject calibrate"), "{err}");
    assert!(
        Journal::open(&db)
            .unwrap()
            .interrupted_runs()
            .unwrap()
            .is_empty()
    );
    calibrate_headless(&rig, "tester").unwrap();
    let mut events = Vec::new();
    let summary = run_headless(&options, &mut |e| events.push(e)).unwrap();
    let layout = MamLayout::load(shipped("layouts/plate-4x6.toml")).unwrap();
    let mut journal = Journal::open(&db).unwrap();
    let attempts = journal.attempts(summary.run).unwrap();
    let order: Vec<(u32, u32)> = serpentine(&layout).iter().map(|w| (w.m, w.n)).collect();
    let done: Vec<(u32, u32)> = attempts.iter().map(|a| (a.m, a.n)).collect();
    assert_eq!(done, order);
    assert_eq!(order[6], (2, 6));
    let total = summary.metrics.total().unwrap();
    assert_eq!(total.n_total, 24);
    assert!(total.r_suc >= 0.9, "R_suc {}", total.r_suc);
    assert!(
        attempts
            .iter()
            .filter(|a| a.outcome == Outcome::Injected)
            .all(|a| a.success.is_some() && a.success_by.as_deref() == Some("auto")),
        "the run judged each injection itself and the journal says so"
    );
    assert_eq!(summary.metrics.rows.len(), 4);
    assert!(
        events
            .iter()
            .any(|e| matches!(e, BatchEvent::Sample(s) if s.target_c_px.is_some()))
    );
    journal.set_survivors(summary.run, 20, "tester").unwrap();
    let csv = export::run_csv(&journal, summary.run, 6).unwrap();
    let last = csv.lines().last().unwrap();
    assert!(csv.lines().count() > 24 + 4);
    assert!(
        last.starts_with("24,") && last.split(',').nth(5) == Some("20"),
        "{last}"
    );
    assert_eq!(journal.run(summary.run).unwrap().run.operator, "tester");
}

/// A camera looking at nothing: every groove is unrecognisable.
struct BlankFrames;

impl FrameSource for BlankFrames {
    fn frame_after(&mut self, t: Duration, _: &Cancel) -> Result<Frame, DeviceError> {
        let image =
            Mat::new_rows_cols_with_default(1024, 1280, CV_8UC3, Scalar::all(200.0)).unwrap();
        Ok(Frame {
            image,
            timestamp_ms: t.as_secs_f64() * 1e3,
        })
    }
}

fn labels(path: &Path) -> RunLabels<'_> {
    RunLabels {
        layout_path: path,
        rig: "sim",
        seed: 1,
        operator: "tester",
    }
}

/// A run of the 4 × 6 plate started on the simulated rig, journalled in `dir`.
fn started_plate_run(dir: &Path) -> (Journal, SimBench, BatchJob) {
    let path = shipped("layouts/plate-4x6.toml");
    let layout = MamLayout::load(&path).unwrap();
    let mut journal = Journal::open(&dir.join("j.db")).unwrap();
    let mut sim = sim_bench_virtual(&layout, 1, dir.join("images"));
    let job = start_run(
        &mut journal,
        layout,
        &labels(&path),
        &mut sim.rig,
        &sim.params,
    )
    .unwrap();
    (journal, sim, job)
}

/// The run's own judgement against the simulator's truth, after the run (the referee): the
/// injections it counts as successes went into the true yolks of their grooves.
#[test]
fn the_runs_judgement_agrees_with_the_true_yolks() {
    let dir = tempfile::tempdir().unwrap();
    let (mut journal, mut sim, job) = started_plate_run(dir.path());
    let io = BatchIo {
        rig: &mut sim.rig,
        frames: &mut sim.frames,
        journal: &mut journal,
        judge: &mut AutoJudge,
        report: &mut |_| {},
    };
    let summary = run_batch(&job, &sim.params, io, &Cancel::never()).unwrap();
    let total = summary.metrics.total().unwrap();
    assert_eq!(total.n_total, 24);
    assert!(total.r_suc >= 0.9, "R_suc as recorded {}", total.r_suc);
    let verdicts = sim.referee.injections();
    let hits = verdicts.iter().filter(|v| v.hit).count();
    assert!(
        hits as f64 >= 0.9 * 24.0,
        "{hits} of 24 inside the true yolk: {verdicts:?}"
    );
    let attempts = journal.attempts(job.run).unwrap();
    let injected: Vec<_> = attempts
        .iter()
        .filter(|a| a.outcome == Outcome::Injected)
        .collect();
    assert_eq!(
        injected.len(),
        verdicts.len(),
        "one injection per injected groove"
    );
    for (a, v) in injected.iter().zip(&verdicts) {
        assert_eq!(
            v.well,
            Some((a.m, a.n)),
            "the injection went into its own groove"
        );
        if a.success == Some(true) {
            assert!(
                v.hit,
                "judged a success but {:.0} µm off the true yolk: {a:?}",
                v.miss_um
            );
        }
    }
}

#[test]
fn unrecognised_grooves_are_skipped_with_their_image() {
    let dir = tempfile::tempdir().unwrap();
    let (mut journal, mut sim, job) = started_plate_run(dir.path());
    let io = BatchIo {
        rig: &mut sim.rig,
        frames: &mut BlankFrames,
        journal: &mut journal,
        judge: &mut AutoJudge,
        report: &mut |_| {},
    };
    run_batch(&job, &sim.params, io, &Cancel::never()).unwrap();
    let attempts = journal.attempts(job.run).unwrap();
    assert_eq!(attempts.len(), 24);
    for a in &attempts {
        assert_eq!(a.outcome, Outcome::Skipped);
        assert!(Path::new(a.image_path.as_ref().unwrap()).exists());
    }
    assert!(sim.world.injections().is_empty());
    assert!(sim.referee.injections().is_empty());
}

#[test]
fn stop_during_an_injection_marks_it_uncertain_and_retracts_to_a() {
    let dir = tempfile::tempdir().unwrap();
    let (mut journal, mut sim, job) = started_plate_run(dir.path());
    let stop = StopSignal::new();
    let cancel = stop.token();
    let mut injecting = 0;
    let mut report = |e: BatchEvent| {
        if let BatchEvent::Sample(s) = e
            && s.phase == Phase::Injecting
        {
            injecting += 1;
            if injecting == 3 {
                stop.raise();
            }
        }
    };
    let io = BatchIo {
        rig: &mut sim.rig,
        frames: &mut sim.frames,
        journal: &mut journal,
        judge: &mut AutoJudge,
        report: &mut report,
    };
    let err = run_batch(&job, &sim.params, io, &cancel).unwrap_err();
    assert!(err.is_stop(), "{err}");
    let attempts = journal.attempts(job.run).unwrap();
    assert_eq!(attempts.len(), 3);
    assert_eq!(attempts[2].outcome, Outcome::Uncertain);
    assert_eq!(sim.world.injections().len(), 2);
    let a = sim.params.points.standby_point_um;
    assert_eq!(sim.world.manipulator_position_um(), a);
    assert_eq!(journal.interrupted_runs().unwrap()[0].id, job.run);
}

#[test]
fn phase_correlation_recovers_the_camera_scale() {
    let layout = MamLayout::load(shipped("layouts/mam-seed001.toml")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut sim = sim_bench_virtual(&layout, 1, dir.path().to_path_buf());
    let start = sim.rig.stage_um().unwrap();
    let options = CalibrationOptions::default();
    let cal = calibrate(&mut sim.rig, &mut sim.frames, &options, &Cancel::never()).unwrap();
    let [[a, b], [c, d]] = cal.stage_from_pixel.0;
    println!(
        "stage_from_pixel = {:?}, residual {:.3} px, moves {:?}",
        cal.stage_from_pixel.0, cal.residual_px, cal.moves
    );
    // The simulated camera: 3 µm/px, content moving opposite to the stage, axis-aligned.
    assert!(a > 0.0 && d > 0.0, "{:?}", cal.stage_from_pixel);
    assert!((a - 3.0).abs() < 0.03 && (d - 3.0).abs() < 0.03, "{cal:?}");
    assert!(b.abs() < 0.03 && c.abs() < 0.03, "{cal:?}");
    assert!(cal.residual_px < options.max_residual_px, "{cal:?}");
    assert_eq!(cal.moves.len(), 4);
    assert!(cal.moves[0].shift_px[0] < -90.0 && cal.moves[2].shift_px[1] < -90.0);
    assert_eq!(sim.rig.stage_um().unwrap(), start);

    let mut journal = Journal::open(&dir.path().join("j.db")).unwrap();
    cal.store(&mut journal, "SZ61 x2", "tester").unwrap();
    let other = StageFromPixel::isotropic(1.5);
    journal
        .save_calibration("SZ61 x4", "tester", other.0)
        .unwrap();
    assert_eq!(
        StageFromPixel::stored(&journal, "SZ61 x2").unwrap(),
        Some(cal.stage_from_pixel)
    );
    assert_eq!(
        StageFromPixel::stored(&journal, "SZ61 x4").unwrap(),
        Some(other)
    );
    assert_eq!(StageFromPixel::stored(&journal, "SZ61 x1").unwrap(), None);
}

#[test]
fn a_featureless_field_gives_an_error_not_a_scale() {
    let layout = MamLayout::load(shipped("layouts/mam-seed001.toml")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut sim = sim_bench_virtual(&layout, 1, dir.path().to_path_buf());
    // Far outside the dish: bare agarose under the fixed illumination and sensor noise.
    let empty = [100_000.0, 70_000.0];
    sim.rig.move_stage_to(empty, &Cancel::never()).unwrap();
    let options = CalibrationOptions::default();
    let err = calibrate(&mut sim.rig, &mut sim.frames, &options, &Cancel::never()).unwrap_err();
    println!("{err}");
    assert!(
        matches!(err, CalibrationError::WeakPeak { response, .. } if response < 0.5),
        "{err:?}"
    );
    assert!(err.to_string().contains("phase correlation"), "{err}");
    assert_eq!(sim.rig.stage_um().unwrap(), empty);
    // Even accepting any peak, the noise's random shifts fit no mapping.
    let lax = CalibrationOptions {
        min_response: 0.0,
        ..options
    };
    let err = calibrate(&mut sim.rig, &mut sim.frames, &lax, &Cancel::never()).unwrap_err();
    println!("{err}");
    assert!(
        matches!(
            err,
            CalibrationError::Residual { .. } | CalibrationError::ShiftOutOfRange { .. }
        ),
        "{err:?}"
    );
    let mut blank = BlankFrames;
    let err = calibrate(&mut sim.rig, &mut blank, &options, &Cancel::never()).unwrap_err();
    assert!(
        matches!(
            err,
            CalibrationError::WeakPeak { .. } | CalibrationError::Degenerate { .. }
        ),
        "{err:?}"
    );
}
