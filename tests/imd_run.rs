//! The one-click IMD run of seed 000 (issue 12 item 10) on the simulated IMD rig, through the
//! device roles and the journal: from a random placement of the stage and of the pipette, the
//! device ends in the gel (the referee judges after the run), every phase is in the journal;
//! Stop in any phase halts every device, withdraws a low pipette and leaves the trial `stopped`
//! (`uncertain` while the injector fires, `injected` after it confirmed).

use microinject::bench::imd::{random_mount, random_rig, random_scene};
use microinject::sim::devices::world::testing::StopAt;
use microinject::sim::imd::rig::SimImdRig;
use microinject::sim::imd::stereoscope::{SampleHolder, StereoscopeModel};
use microinject::sim::imd::{ImdStageConfig, ImdWorld};
use microinject::sim::referee::imd::ImdReferee;
use microinject::store::{Journal, TrialOutcome};
use microinject::tasks::{Cancel, StopAware, StopSignal};
use microinject::workflow::imd::run::{
    ImdPhase, ImdRunError, ImdRunOutcome, ImdRunSettings, TrialLabel, Unwatched, run_imd,
};
use std::sync::Arc;
use std::time::Duration;

const SEED: u64 = 7;

fn label() -> TrialLabel {
    TrialLabel {
        rig: "sim".into(),
        operator: "ann".into(),
        seed: SEED,
    }
}

fn referee(rig: &SimImdRig) -> ImdReferee {
    ImdReferee::new(
        rig.world.clone(),
        SampleHolder::default(),
        StereoscopeModel::default(),
    )
}

fn run(
    rig: &mut SimImdRig,
    journal: &mut Journal,
    cancel: &Cancel,
) -> Result<ImdRunOutcome, ImdRunError> {
    let mut devices = rig.imd_devices();
    run_imd(
        &mut devices,
        &ImdRunSettings::default(),
        journal,
        &label(),
        cancel,
        &mut Unwatched,
    )
}

#[test]
fn one_click_run_delivers_the_device_into_the_gel_and_journals_every_phase() {
    let dir = tempfile::tempdir().unwrap();
    let mut journal = Journal::open(&dir.path().join("j.sqlite")).unwrap();
    let mut rig = random_rig(SEED).unwrap();
    let referee = referee(&rig);
    let outcome = run(&mut rig, &mut journal, &Cancel::never()).unwrap_or_else(|e| panic!("{e}"));
    let times: Vec<String> = outcome
        .phase_s
        .iter()
        .map(|(p, s)| format!("{p} {s:.1} s"))
        .collect();
    println!("{}", times.join(", "));
    let deliveries = referee.deliveries();
    assert_eq!(deliveries.len(), 1, "{deliveries:?}");
    let v = deliveries[0];
    println!("{v:?}; {:?}", outcome.pipette);
    assert!(v.success, "{v:?}");
    let off = referee.off_axis_um_at(outcome.centering.stage_um);
    assert!(
        off <= 50.0,
        "centering left the holder {off:.1} µm off the axis"
    );
    assert!(referee.at_rest());
    assert!(
        referee.tip_height_um() > 1000.0,
        "the pipette is back at its park"
    );
    let trial = journal.imd_trial(outcome.trial).unwrap();
    assert_eq!(trial.outcome, TrialOutcome::Injected);
    assert!(trial.finished);
    let phases: Vec<(&str, &str)> = trial
        .phases
        .iter()
        .map(|p| (p.phase.as_str(), p.ended.as_str()))
        .collect();
    let expected: Vec<(&str, &str)> = ImdPhase::ALL.iter().map(|p| (p.name(), "done")).collect();
    assert_eq!(phases, expected);
    assert_eq!(trial.volume_nl, Some(outcome.volume_nl));
    assert_eq!(trial.target_px, Some(outcome.pipette.target_px));
}

/// The rig of `SEED` on a clock that presses Stop at rig time `at_s`.
fn rig_stopping_at(at_s: f64, stop: &StopSignal) -> SimImdRig {
    let clock = Arc::new(StopAt::new(stop, Duration::from_secs_f64(at_s)));
    let world = ImdWorld::with_pipette(
        clock,
        random_scene(SEED),
        ImdStageConfig::default(),
        random_mount(SEED),
    );
    SimImdRig::on_world(world, SEED).unwrap()
}

#[test]
fn stop_in_every_phase_halts_the_devices_and_leaves_nothing_half_done() {
    let dir = tempfile::tempdir().unwrap();
    let mut journal = Journal::open(&dir.path().join("j.sqlite")).unwrap();
    let mut reference = random_rig(SEED).unwrap();
    let whole = run(&mut reference, &mut journal, &Cancel::never()).expect("the reference run");
    let mut start_s = 0.0;
    for (phase, duration_s) in whole.phase_s.iter().copied() {
        let at_s = start_s + 0.5 * duration_s;
        start_s += duration_s;
        let stop = StopSignal::new();
        let mut rig = rig_stopping_at(at_s, &stop);
        let referee = referee(&rig);
        let err = run(&mut rig, &mut journal, &stop.token()).expect_err("Stop ends the run early");
        assert!(err.is_stop(), "{phase}: {err}");
        let ImdRunError::Phase {
            phase: ended_in,
            trial,
            ..
        } = &err
        else {
            panic!("{phase}: {err}");
        };
        assert_eq!(*ended_in, phase, "stopped at {at_s:.2} s: {err}");
        assert!(referee.at_rest(), "{phase}: a device still moves");
        let deliveries = referee.deliveries();
        let delivered = phase == ImdPhase::Retract;
        assert_eq!(
            deliveries.len(),
            usize::from(delivered),
            "{phase}: {deliveries:?}"
        );
        let height = referee.tip_height_um();
        assert!(
            height > 1000.0,
            "{phase}: the tip was left {height:.0} µm above the focus"
        );
        let trial = journal.imd_trial(*trial).unwrap();
        let expected = match phase {
            ImdPhase::Injection => TrialOutcome::Uncertain,
            ImdPhase::Retract => TrialOutcome::Injected,
            _ => TrialOutcome::Stopped,
        };
        assert_eq!(trial.outcome, expected, "{phase}: {trial:?}");
        assert!(trial.finished);
        let last = trial.phases.last().expect("the stopped phase is recorded");
        assert_eq!(
            (last.phase.as_str(), last.ended.as_str()),
            (phase.name(), "stopped")
        );
        assert!(
            trial.phases[..trial.phases.len() - 1]
                .iter()
                .all(|p| p.ended == "done")
        );
        println!("Stop at {at_s:.2} s in {phase}: {}", trial.note);
    }
}
