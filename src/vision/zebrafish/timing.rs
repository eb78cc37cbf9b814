//! Per-step timing of the yolk pipeline (seed 001 Fig. 1a) on simulated 1280×1024 frames: an
//! ignored test that prints the median of each step, to show where the time goes. It asserts
//! only that the steps agree with [`detect_yolk_fast`], never on time.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};

use super::background::{
    BackgroundRule, Polarity, contrast_image, decide_polarity, estimate_background,
};
use super::detect::detect_yolk_fast;
use super::gray::{as_bgr8, mean_gray};
use super::morphology::{excessive_dilation, low_pass_filter};
use super::params::YolkParams;
use super::regions::particle_analysis;
use super::rim_choice::RimInputs;
use super::target::choose_target;
use super::threshold::{binarize, choose_threshold, clamp_to_noise};
use super::walls::{WallRules, reject_walls};
use super::yolk_map::YolkMapSource;
use crate::layout::MamLayout;
use crate::sim::CameraModel;
use crate::sim::dataset::{DatasetOptions, labelled_frames};

/// Runs `f`, adds its duration to `step`'s list and returns its value.
fn timed<T>(
    times: &mut BTreeMap<&'static str, Vec<Duration>>,
    step: &'static str,
    f: impl FnOnce() -> T,
) -> T {
    let started = Instant::now();
    let out = f();
    times.entry(step).or_default().push(started.elapsed());
    out
}

#[test]
#[ignore = "timing report, run with --ignored --nocapture"]
fn per_step_medians_on_ten_simulated_frames() {
    let layout =
        MamLayout::load(Path::new(env!("CARGO_MANIFEST_DIR")).join("layouts/mam-seed001.toml"))
            .unwrap();
    let camera = CameraModel::default();
    let options = DatasetOptions {
        seed: 9,
        well_stride: 7,
        ..DatasetOptions::default()
    };
    let frames = labelled_frames(&layout, &camera, &options, 10).unwrap();
    let p = YolkParams {
        um_per_px: camera.um_per_px,
        ..YolkParams::default()
    };
    let px = |um: f64| um / p.um_per_px;
    let (mut times, mut candidates) = (BTreeMap::new(), 0);
    for frame in &frames {
        let t = &mut times;
        let bgr = timed(t, "01 as_bgr8", || as_bgr8(&frame.image)).unwrap();
        let gray = timed(t, "02 mean_gray", || mean_gray(&bgr)).unwrap();
        let window = (px(p.flatten_window_um), px(p.flatten_sigma_um));
        let bg = timed(t, "03 background", || {
            estimate_background(&gray, window.0, window.1, BackgroundRule::Median)
        })
        .unwrap();
        let polarity = timed(t, "04 polarity", || {
            decide_polarity(&gray, &bg, p.noise_floor_sigmas)
        })
        .unwrap();
        let dark = polarity == Polarity::DarkSpecimen;
        let contrast = timed(t, "05 contrast", || contrast_image(&gray, Some(&bg), dark)).unwrap();
        let k = timed(t, "06 histogram+K", || {
            let hist = contrast.histogram;
            let k = choose_threshold(&hist, p.threshold);
            let sigmas = [p.noise_floor_sigmas, p.threshold_ceiling_sigmas];
            clamp_to_noise(k, contrast.noise_sigma, sigmas)
        });
        let binary = timed(t, "07 binarize", || binarize(&contrast.image, k)).unwrap();
        let filtered = timed(t, "08 low-pass", || {
            low_pass_filter(&binary, p.filter_kernel_px)
        })
        .unwrap();
        let rules = WallRules {
            min_length_px: px(p.wall_length_um),
            core_diameter_px: (0.5 * px(p.yolk_diameter_um[0])).round() as i32,
            border_fraction: p.wall_border_fraction,
            opening_shrink: (p.wall_opening_um_per_px / p.um_per_px).max(1.0),
        };
        let cleaned = timed(t, "09 walls", || reject_walls(&filtered, rules))
            .unwrap()
            .0;
        let (side, n) = (p.dilation_kernel_px, p.dilation_iterations);
        let dilated = timed(t, "10 dilation", || {
            excessive_dilation(&cleaned, side, n, p.dilation_mode)
        })
        .unwrap();
        let regions = timed(t, "11 particles", || particle_analysis(&dilated, &cleaned)).unwrap();
        let yolk = timed(t, "12 yolk map tint", || {
            YolkMapSource::new(&bgr, &contrast.image, p.chroma_weight, p.tint_sample_step)
        })
        .unwrap();
        let inputs = RimInputs {
            gray: &gray,
            rim_source: &contrast.image,
            specimen_is_dark: false,
            yolk: Some(&yolk),
            foreground: &filtered,
        };
        let choice = timed(t, "13 target (candidates, rim score and fit)", || {
            choose_target(&regions, &inputs, &p)
        })
        .unwrap();
        let whole = timed(t, "99 detect_yolk_fast", || {
            detect_yolk_fast(&frame.image, &p)
        })
        .unwrap();
        assert_eq!(choice.outcome, whole.outcome, "steps and pipeline agree");
        candidates += choice.candidates.len();
    }
    let median = |v: &Vec<Duration>| {
        let mut v = v.clone();
        v.sort();
        v[v.len() / 2]
    };
    for (step, v) in &times {
        println!(
            "{step:<36} median {:>8.2} ms",
            median(v).as_secs_f64() * 1e3
        );
    }
    println!("{candidates} candidates in {} frames", frames.len());
}
