//! `microinject bench imd`: seed 000's first two stages (Table I: Stage Alignment 30.5 s,
//! Autofocus 24.2 s) on the simulated IMD rig in virtual rig time, from random placements of
//! the stage (offset, mounting angle, step scale, holder height), with the true errors.

use crate::sim::imd::ImdScene;
use crate::sim::imd::rig::SimImdRig;
use crate::sim::imd::stereoscope::{SampleHolder, StereoscopeModel, holder_edge_truth};
use crate::tasks::Cancel;
use crate::workflow::imd::autofocus::{AutofocusSettings, FocusMethod, autofocus};
use crate::workflow::imd::fine_alignment::{StageAlignmentSettings, align_and_centre};
use rand::{Rng, SeedableRng};

/// One trial's figures.
struct Trial {
    align_s: f64,
    focus_s: f64,
    align_error_mm: f64,
    rim_error_um: f64,
    focus_error_um: f64,
    images: usize,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

fn max(v: impl Iterator<Item = f64>) -> f64 {
    v.fold(f64::NAN, f64::max)
}

fn trial(seed: u64, method: FocusMethod) -> anyhow::Result<Trial> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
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
    let mut rig = SimImdRig::virtual_time(scene, seed)?;
    let settings = StageAlignmentSettings::default();
    let clock = rig.world.clock().clone();
    let t0 = clock.now().as_secs_f64();
    let SimImdRig {
        world,
        stage,
        context,
        stereoscope,
        ..
    } = &mut rig;
    align_and_centre(
        stage,
        context,
        stereoscope,
        &settings,
        &Cancel::never(),
        &mut |_, _| {},
        &mut |_, _| {},
    )?;
    let t1 = clock.now().as_secs_f64();
    let focus = AutofocusSettings {
        method,
        ..AutofocusSettings::default()
    };
    let outcome = autofocus(stage, stereoscope, &focus, &Cancel::never(), &mut |_, _| {})?;
    let t2 = clock.now().as_secs_f64();
    let at = world.stage_origin_mm_at(clock.now());
    let target = settings.coarse.target_mm;
    let rim = holder_edge_truth(
        &StereoscopeModel::default(),
        &SampleHolder::default(),
        at.into(),
    );
    Ok(Trial {
        align_s: t1 - t0,
        focus_s: t2 - t1,
        align_error_mm: (at.x - target[0]).hypot(at.y - target[1]),
        rim_error_um: rim.rim_distance_um.abs(),
        focus_error_um: (at.z - world.scene().focal_plane_z_mm).abs() * 1e3,
        images: outcome.images,
    })
}

/// Run `trials` random placements with each focus method and print the rig times.
pub fn run(trials: usize, seed: u64) -> anyhow::Result<()> {
    for method in [FocusMethod::ScanParabola, FocusMethod::Ternary] {
        let results: Vec<Trial> = (0..trials as u64)
            .map(|i| trial(seed * 1000 + i, method))
            .collect::<anyhow::Result<_>>()?;
        println!("{trials} random placements, autofocus by {method:?}:");
        println!(
            "  stage alignment: median {:.1} s rig time (seed 000 Table I: 30.5 s); holder off target by max {:.3} mm, rim off the image centre by max {:.0} um",
            median(results.iter().map(|r| r.align_s).collect()),
            max(results.iter().map(|r| r.align_error_mm)),
            max(results.iter().map(|r| r.rim_error_um)),
        );
        println!(
            "  autofocus: median {:.1} s rig time (seed 000 Table I: 24.2 s); images median {:.0}, max {:.0}; focus error median {:.1} um, max {:.1} um",
            median(results.iter().map(|r| r.focus_s).collect()),
            median(results.iter().map(|r| r.images as f64).collect()),
            max(results.iter().map(|r| r.images as f64)),
            median(results.iter().map(|r| r.focus_error_um).collect()),
            max(results.iter().map(|r| r.focus_error_um)),
        );
    }
    Ok(())
}
