//! `microinject bench imd`: seed 000's one-click run (Fig. 1, Table I: Stage Alignment 30.5 s,
//! Autofocus 24.2 s, Centering 56.3 s, Injection 47.1 s, 158.1 s in all; IV-B: 30 trials) on
//! the simulated IMD rig in virtual rig time, from random placements of the stage (offset,
//! mounting angle, step scale, holder height) and of the pipette on its injector. Each trial
//! takes the lab's path ([`run_imd`], journal and all); the referee judges it after the run
//! from the simulator's truth. With `--ternary`, stage alignment and autofocus are also timed
//! with the ternary search as written in III-B.

use crate::sim::imd::pipette::PipetteMount;
use crate::sim::imd::rig::SimImdRig;
use crate::sim::imd::stereoscope::{SampleHolder, StereoscopeModel};
use crate::sim::imd::{ImdScene, ImdStageConfig, ImdWorld};
use crate::sim::referee::imd::ImdReferee;
use crate::store::Journal;
use crate::tasks::Cancel;
use crate::workflow::imd::autofocus::{AutofocusSettings, FocusMethod, autofocus};
use crate::workflow::imd::fine_alignment::{StageAlignmentSettings, align_and_centre};
use crate::workflow::imd::run::{ImdPhase, ImdRunSettings, TrialLabel, Unwatched, run_imd};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;

/// A random placement of the stage on the default table (seed 000 III-A: "the sample stage may
/// start outside the stereoscope's FoV"): its origin 6–20 mm left of the axis and within
/// ±8 mm front to back, the holder ±0.8 mm off the focal plane, mounted at ±6° with steps ±3 %
/// off their nominal size.
pub fn random_scene(seed: u64) -> ImdScene {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut scene = ImdScene::default();
    scene.stage.origin_mm = [
        rng.random_range(-20.0..-6.0),
        rng.random_range(-8.0..6.0),
        80.0 + rng.random_range(-0.8..0.8),
    ];
    scene.stage.yaw_deg = rng.random_range(-6.0..6.0);
    scene.stage.step_scale = [
        rng.random_range(0.97..1.03),
        rng.random_range(0.97..1.03),
        1.0,
    ];
    scene
}

/// A random mounting of the pipette (seed 000 III-D: "mounting the glass pipette introduces
/// placement error"): its tip within ±0.5 mm across and ±0.3 mm in height of the default
/// mounting, the glass at 30–40° elevation and 50–70° azimuth, a 30–50 µm tip.
pub fn random_mount(seed: u64) -> PipetteMount {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x005E_ED0F_7195);
    let d = PipetteMount::default();
    PipetteMount {
        tip_at_zero_mm: [
            d.tip_at_zero_mm[0] + rng.random_range(-0.5..0.5),
            d.tip_at_zero_mm[1] + rng.random_range(-0.5..0.5),
            d.tip_at_zero_mm[2] + rng.random_range(-0.3..0.3),
        ],
        elevation_deg: rng.random_range(30.0..40.0),
        azimuth_deg: rng.random_range(50.0..70.0),
        tip_diameter_um: rng.random_range(30.0..50.0),
        ..d
    }
}

/// The simulated IMD rig of trial `seed`: [`random_scene`] and [`random_mount`] on virtual rig
/// time.
pub fn random_rig(seed: u64) -> anyhow::Result<SimImdRig> {
    let clock = Arc::new(crate::devices::VirtualClock::default());
    let world = ImdWorld::with_pipette(
        clock,
        random_scene(seed),
        ImdStageConfig::default(),
        random_mount(seed),
    );
    Ok(SimImdRig::on_world(world, seed)?)
}

/// One full run's figures, judged after it.
struct Trial {
    phase_s: Vec<(ImdPhase, f64)>,
    /// Pipette alignment's steps, s.
    alignment_s: Vec<(&'static str, f64)>,
    off_axis_um: f64,
    success: bool,
    depth_um: f64,
    rim_clearance_um: f64,
}

/// How one trial ended: its figures, or the phase it ended in and why.
type TrialResult = Result<Trial, (ImdPhase, String)>;

fn full_trial(seed: u64, journal: &mut Journal) -> anyhow::Result<TrialResult> {
    let mut rig = random_rig(seed)?;
    let referee = ImdReferee::new(
        rig.world.clone(),
        SampleHolder::default(),
        StereoscopeModel::default(),
    );
    let mut devices = rig.imd_devices();
    let label = TrialLabel {
        rig: "sim (bench imd)".into(),
        operator: "bench".into(),
        seed,
    };
    let result = run_imd(
        &mut devices,
        &ImdRunSettings::default(),
        journal,
        &label,
        &Cancel::never(),
        &mut Unwatched,
    );
    let outcome = match result {
        Ok(o) => o,
        Err(crate::workflow::imd::run::ImdRunError::Phase { phase, source, .. }) => {
            return Ok(Err((phase, source.to_string())));
        }
        Err(e) => return Err(e.into()),
    };
    let deliveries = referee.deliveries();
    let verdict = deliveries.last();
    Ok(Ok(Trial {
        phase_s: outcome.phase_s.clone(),
        alignment_s: outcome.pipette.steps_s.clone(),
        off_axis_um: referee.off_axis_um_at(outcome.centering.stage_um),
        success: deliveries.len() == 1 && verdict.is_some_and(|v| v.success),
        depth_um: verdict.map_or(f64::NAN, |v| v.depth_um),
        rim_clearance_um: verdict.map_or(f64::NAN, |v| v.rim_clearance_um),
    }))
}

/// The median and p90 of each of pipette alignment's steps (0 in a trial that skipped it).
fn print_alignment_steps(done: &[Trial]) {
    let mut names: Vec<&str> = Vec::new();
    for (name, _) in done.iter().flat_map(|t| &t.alignment_s) {
        if !names.contains(name) {
            names.push(name);
        }
    }
    for name in names {
        let v: Vec<f64> = done
            .iter()
            .map(|t| {
                t.alignment_s
                    .iter()
                    .filter(|(n, _)| *n == name)
                    .map(|(_, s)| s)
                    .sum()
            })
            .collect();
        println!(
            "| · · {name} | {:.1} s | {:.1} s | | |",
            quantile(&v, 0.5),
            quantile(&v, 0.9)
        );
    }
}

fn quantile(v: &[f64], p: f64) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    v[((v.len() - 1) as f64 * p).round() as usize]
}

/// Table I's rows: its stage, our phases in it, its average time (s) and our target (s).
const TABLE_I: [(&str, &[ImdPhase], f64, Option<f64>); 4] = [
    ("Stage alignment", &[ImdPhase::StageAlignment], 30.5, None),
    ("Autofocus", &[ImdPhase::Autofocus], 24.2, None),
    ("Centering", &[ImdPhase::Centering], 56.3, Some(15.0)),
    (
        "Injection (pipette alignment, contact, delivery, retract)",
        &[
            ImdPhase::PipetteAlignment,
            ImdPhase::Contact,
            ImdPhase::Injection,
            ImdPhase::Retract,
        ],
        47.1,
        Some(10.0),
    ),
];

fn print_full_runs(trials: usize, seed: u64) -> anyhow::Result<()> {
    let dir = super::tempfile_dir()?;
    let result = full_runs(trials, seed, &dir.join("bench-imd.sqlite"));
    let _ = std::fs::remove_dir_all(&dir);
    result
}

fn full_runs(trials: usize, seed: u64, journal_path: &std::path::Path) -> anyhow::Result<()> {
    let mut journal = Journal::open(journal_path)?;
    let mut done = Vec::new();
    for i in 0..trials as u64 {
        let s = seed * 1000 + i;
        match full_trial(s, &mut journal)? {
            Ok(t) => done.push(t),
            Err((phase, why)) => println!("trial {i} (seed {s}): ended in {phase}: {why}"),
        }
    }
    let time = |t: &Trial, phases: &[ImdPhase]| -> f64 {
        t.phase_s
            .iter()
            .filter(|(p, _)| phases.contains(p))
            .map(|(_, s)| s)
            .sum()
    };
    println!(
        "{trials} one-click runs from random placements of the stage and the pipette ({} completed), virtual rig time:",
        done.len()
    );
    println!("| stage | median | p90 | seed 000 Table I | target |");
    println!("|---|---|---|---|---|");
    for (name, phases, paper, target) in TABLE_I {
        let v: Vec<f64> = done.iter().map(|t| time(t, phases)).collect();
        let target = target.map_or(String::new(), |t| format!("≤ {t:.0} s"));
        println!(
            "| {name} | {:.1} s | {:.1} s | {paper:.1} s | {target} |",
            quantile(&v, 0.5),
            quantile(&v, 0.9)
        );
    }
    for phase in TABLE_I[3].1 {
        let v: Vec<f64> = done.iter().map(|t| time(t, &[*phase])).collect();
        println!(
            "| · {phase} | {:.1} s | {:.1} s | | |",
            quantile(&v, 0.5),
            quantile(&v, 0.9)
        );
        if *phase == ImdPhase::PipetteAlignment {
            print_alignment_steps(&done);
        }
    }
    let total: Vec<f64> = done.iter().map(|t| time(t, &ImdPhase::ALL)).collect();
    println!(
        "| Total | {:.1} s | {:.1} s | 158.1 s | |",
        quantile(&total, 0.5),
        quantile(&total, 0.9)
    );
    let successes = done.iter().filter(|t| t.success).count();
    let off: Vec<f64> = done.iter().map(|t| t.off_axis_um).collect();
    let depth: Vec<f64> = done.iter().map(|t| t.depth_um).collect();
    let rim: Vec<f64> = done.iter().map(|t| t.rim_clearance_um).collect();
    println!(
        "success (referee: the device released into the gel, 20–200 µm deep, ≥ 100 µm inside its rim): {successes} of {trials} ({:.1} %)",
        100.0 * successes as f64 / trials.max(1) as f64
    );
    println!(
        "holder centre off the axis after centering: median {:.1} µm, max {:.1} µm (target ≤ 50 µm); device depth median {:.1} µm; inside the gel's rim by median {:.0} µm, min {:.0} µm",
        quantile(&off, 0.5),
        quantile(&off, 1.0),
        quantile(&depth, 0.5),
        quantile(&rim, 0.5),
        quantile(&rim, 0.0),
    );
    Ok(())
}

/// Stage alignment and autofocus by the ternary search as written (III-B), for comparison.
fn print_ternary(trials: usize, seed: u64) -> anyhow::Result<()> {
    let (mut align, mut focus, mut error, mut images) = (vec![], vec![], vec![], vec![]);
    for i in 0..trials as u64 {
        let s = seed * 1000 + i;
        let mut rig = random_rig(s)?;
        let referee = ImdReferee::new(
            rig.world.clone(),
            SampleHolder::default(),
            StereoscopeModel::default(),
        );
        let t0 = referee.rig_time_s();
        let SimImdRig {
            stage,
            context,
            stereoscope,
            ..
        } = &mut rig;
        let never = Cancel::never();
        let settings = StageAlignmentSettings::default();
        align_and_centre(
            stage,
            context,
            stereoscope,
            &settings,
            &never,
            &mut |_, _| {},
            &mut |_, _| {},
        )?;
        let t1 = referee.rig_time_s();
        let ternary = AutofocusSettings {
            method: FocusMethod::Ternary,
            ..AutofocusSettings::default()
        };
        let outcome = autofocus(stage, stereoscope, &ternary, &never, &mut |_, _| {})?;
        align.push(t1 - t0);
        focus.push(referee.rig_time_s() - t1);
        error.push(referee.holder(settings.coarse.target_mm).defocus_um.abs());
        images.push(outcome.images as f64);
    }
    println!(
        "{trials} placements, autofocus by the ternary search as written: stage alignment median {:.1} s; autofocus median {:.1} s, {:.0} images, focus error median {:.1} µm, max {:.1} µm",
        quantile(&align, 0.5),
        quantile(&focus, 0.5),
        quantile(&images, 0.5),
        quantile(&error, 0.5),
        quantile(&error, 1.0),
    );
    Ok(())
}

/// Run `trials` one-click runs from random placements and print Table I's rows; with
/// `ternary`, also time stage alignment and autofocus by the ternary search.
pub fn run(trials: usize, seed: u64, ternary: bool) -> anyhow::Result<()> {
    print_full_runs(trials, seed)?;
    if ternary {
        print_ternary(trials, seed)?;
    }
    Ok(())
}
