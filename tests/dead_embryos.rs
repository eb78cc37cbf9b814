//! Issue 11: a dead (coagulated) embryo has no yolk to inject. A run over a plate of them must
//! skip every groove, as one without a target, and inject none; the referee counts any
//! injection into one as a failure.

use microinject::devices::{Clock, VirtualClock};
use microinject::layout::MamLayout;
use microinject::runtime::headless::yolk_params_at;
use microinject::sim::devices::camera::SimCamera;
use microinject::sim::devices::{SimRig, SimRigConfig};
use microinject::sim::referee::Referee;
use microinject::sim::{CameraModel, EmbryoMix, Illumination, Look, Scene, SceneOptions};
use microinject::store::{Journal, Outcome};
use microinject::tasks::Cancel;
use microinject::workflow::batch::{
    AutoJudge, BatchIo, BatchParams, RunLabels, run_batch, start_run,
};
use microinject::workflow::calibration::StageFromPixel;
use microinject::workflow::frames::CameraFrames;
use microinject::workflow::{InjectionPoints, RigDevices};
use std::path::Path;
use std::sync::Arc;

#[test]
#[ignore = "the detector does not refuse dead embryos yet: the run injects 23 of 24 and judges 22 a success (issue 11)"]
fn a_plate_of_dead_embryos_is_skipped_and_never_injected() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("layouts/plate-4x6.toml");
    let layout = MamLayout::load(&path).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let clock: Arc<dyn Clock> = Arc::new(VirtualClock::default());
    let config = SimRigConfig::default();
    let points = InjectionPoints::from_injection_point(config.needle_tip_at_axis_um);
    let sim = SimRig::new(Arc::clone(&clock), config);
    let world = Arc::clone(&sim.world);
    let options = SceneOptions {
        embryo_mix: EmbryoMix::only(Look::Dead),
        ..SceneOptions::default()
    };
    let scene = Scene::generate(&layout, 1, &options);
    let referee = Referee::new(Arc::clone(&world), &layout, &scene);
    assert_eq!(referee.dead_wells().len(), 24);
    let model = CameraModel::default();
    let scale = StageFromPixel::isotropic(model.um_per_px);
    let camera = SimCamera::new(Arc::clone(&world), scene, model, Illumination::BrightField);
    let mut frames = CameraFrames::new(camera, Arc::clone(&clock));
    let mut rig = RigDevices::new(
        Box::new(sim.stage),
        Box::new(sim.manipulator),
        Box::new(sim.injector),
        points,
    )
    .with_clock(clock);
    let params = BatchParams::new(
        points,
        scale,
        yolk_params_at(&scale),
        dir.path().join("img"),
    );
    let mut journal = Journal::open(&dir.path().join("j.db")).unwrap();
    let labels = RunLabels {
        layout_path: &path,
        rig: "sim",
        seed: 1,
        operator: "tester",
    };
    let job = start_run(&mut journal, layout, &labels, &mut rig, &params).unwrap();
    let io = BatchIo {
        rig: &mut rig,
        frames: &mut frames,
        journal: &mut journal,
        judge: &mut AutoJudge,
        report: &mut |_| {},
    };
    run_batch(&job, &params, io, &Cancel::never()).unwrap();
    let verdicts = referee.injections();
    let attempts = journal.attempts(job.run).unwrap();
    let injected = attempts
        .iter()
        .filter(|a| a.outcome == Outcome::Injected)
        .count();
    println!(
        "{} of 24 dead embryos injected, {} judged a success by the run",
        verdicts.len(),
        attempts.iter().filter(|a| a.success == Some(true)).count()
    );
    assert!(verdicts.iter().all(|v| v.dead && !v.hit), "{verdicts:?}");
    assert_eq!(injected, 0, "dead embryos were injected");
    assert!(attempts.iter().all(|a| a.outcome == Outcome::Skipped));
}
