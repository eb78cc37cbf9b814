//! End-to-end tests of [`super::detect_yolk`] on synthetic frames (seed 001 Fig. 1–2).

use opencv::core::{self, CV_8UC3, Mat, Scalar};
use opencv::imgproc;

use super::detect::{detect_yolk, detect_yolk_fast};
use super::params::YolkParams;
use super::target::{NotFoundReason, Outcome};
use crate::sim::synth::{Kind, Scene, UM_PER_PX, render};

fn params() -> YolkParams {
    YolkParams {
        um_per_px: UM_PER_PX,
        ..YolkParams::default()
    }
}

fn hit(scene: &Scene, outcome: &Outcome) -> bool {
    match outcome {
        Outcome::Found { center_px, .. } => {
            let d =
                (center_px[0] - scene.yolk_center[0]).hypot(center_px[1] - scene.yolk_center[1]);
            d <= 0.5 * scene.yolk_radius
        }
        Outcome::NotFound { .. } => false,
    }
}

const FRAMES: u64 = 20;
const KINDS: [Kind; 3] = [Kind::Embryo, Kind::LarvaHeadUp, Kind::LarvaHeadDown];

/// The frame as a monochrome camera would give it (no colour for the yolk test).
fn monochrome(frame: &Mat) -> Mat {
    let mut gray = Mat::default();
    imgproc::cvt_color(frame, &mut gray, imgproc::COLOR_BGR2GRAY, 0).unwrap();
    gray
}

/// Frames of `kind` (seeds `first..first + FRAMES`) whose target lies within half the yolk
/// radius of the truth.
fn hits(kind: Kind, dark_field: bool, mono: bool, first: u64, p: &YolkParams) -> u64 {
    (first..first + FRAMES)
        .filter(|&seed| {
            let scene = render(kind, dark_field, seed, None);
            let frame = if mono {
                monochrome(&scene.frame)
            } else {
                scene.frame.clone()
            };
            hit(&scene, &detect_yolk_fast(&frame, p).unwrap().outcome)
        })
        .count() as u64
}

#[test]
fn finds_the_yolk_on_95_percent_of_every_kind_and_polarity() {
    let paper = YolkParams {
        um_per_px: UM_PER_PX,
        ..YolkParams::paper()
    };
    let (mut robust_all, mut mono_all, mut total) = (0, 0, 0);
    for kind in KINDS {
        for dark_field in [false, true] {
            let robust = hits(kind, dark_field, false, 1000, &params());
            let seed_method = hits(kind, dark_field, false, 1000, &paper);
            let mono = hits(kind, dark_field, true, 1000, &params());
            println!(
                "{kind:?} dark_field={dark_field}: default {robust}/{FRAMES}, \
                 monochrome {mono}/{FRAMES}, paper {seed_method}/{FRAMES}"
            );
            (robust_all, mono_all, total) = (robust_all + robust, mono_all + mono, total + FRAMES);
        }
    }
    println!("all kinds: default {robust_all}/{total}, monochrome {mono_all}/{total}");
    assert!(
        100 * robust_all >= 95 * total && 100 * mono_all >= 95 * total,
        "below 95 % over all kinds (issue 11's target for another generator)"
    );
}

#[test]
#[ignore = "slow (720 frames); the held-out hit rates quoted in the report"]
fn held_out_hit_rates() {
    for mono in [false, true] {
        for kind in KINDS {
            for dark_field in [false, true] {
                let found: u64 = (0..3)
                    .map(|i| hits(kind, dark_field, mono, 5000 + 20 * i, &params()))
                    .sum();
                println!("held-out mono={mono} {kind:?} dark_field={dark_field}: {found}/60");
            }
        }
    }
}

#[test]
fn uniform_and_noise_only_frames_are_not_found() {
    let uniform = Mat::new_rows_cols_with_default(480, 640, CV_8UC3, Scalar::all(180.0)).unwrap();
    let mut noisy = uniform.clone();
    core::randn(&mut noisy, &Scalar::all(180.0), &Scalar::all(5.0)).unwrap();
    for frame in [uniform, noisy] {
        let det = detect_yolk(&frame, &params()).unwrap();
        let Outcome::NotFound { reason } = det.outcome else {
            panic!("found a target in a blank frame: {:?}", det.outcome);
        };
        assert!(
            matches!(reason, NotFoundReason::NoRegion { .. }),
            "{reason}"
        );
        assert!(
            reason
                .to_string()
                .starts_with("no foreground region larger than"),
            "{reason}"
        );
    }
}

#[test]
fn bad_input_is_an_error_naming_the_operation() {
    let err = detect_yolk(&Mat::default(), &params()).err().unwrap();
    assert!(err.to_string().contains("input normalisation"), "{err}");
    let scene = render(Kind::Embryo, false, 1, None);
    let bad = YolkParams {
        um_per_px: 0.0,
        ..params()
    };
    let err = detect_yolk(&scene.frame, &bad).err().unwrap();
    assert!(err.to_string().contains("um_per_px"), "{err}");
}

#[test]
fn fast_and_full_detection_agree() {
    let scene = render(Kind::LarvaHeadDown, true, 9, None);
    let started = std::time::Instant::now();
    let full = detect_yolk(&scene.frame, &params()).unwrap();
    let full_time = started.elapsed();
    let started = std::time::Instant::now();
    let fast = detect_yolk_fast(&scene.frame, &params()).unwrap();
    println!(
        "800x600 frame: detect_yolk {full_time:?}, detect_yolk_fast {:?}",
        started.elapsed()
    );
    assert_eq!(full.outcome, fast.outcome);
    assert_eq!(
        (full.threshold, full.polarity_used),
        (fast.threshold, fast.polarity_used)
    );
    assert!(full.steps.is_some() && fast.steps.is_none());
}

#[test]
fn works_at_other_resolutions_given_the_scale() {
    let (mut found_all, mut total) = (0, 0);
    for factor in [0.6f64, 1.6] {
        let p = YolkParams {
            um_per_px: UM_PER_PX / factor,
            ..YolkParams::default()
        };
        for kind in KINDS {
            for dark_field in [false, true] {
                let found = (7000..7010)
                    .filter(|&seed| {
                        let scene = render(kind, dark_field, seed, None);
                        let mut frame = Mat::default();
                        let size = core::Size::new(0, 0);
                        let area = imgproc::INTER_AREA;
                        imgproc::resize(&scene.frame, &mut frame, size, factor, factor, area)
                            .unwrap();
                        let Outcome::Found { center_px, .. } =
                            detect_yolk_fast(&frame, &p).unwrap().outcome
                        else {
                            return false;
                        };
                        let [x, y] = center_px.map(|c| c / factor);
                        let [tx, ty] = scene.yolk_center;
                        (x - tx).hypot(y - ty) <= 0.5 * scene.yolk_radius
                    })
                    .count();
                println!("x{factor} {kind:?} dark_field={dark_field}: {found}/10");
                assert!(
                    found >= 9,
                    "x{factor} {kind:?} dark_field={dark_field}: {found}/10"
                );
                (found_all, total) = (found_all + found, total + 10);
            }
        }
    }
    assert!(
        100 * found_all >= 95 * total,
        "{found_all}/{total} below 95 %"
    );
}
