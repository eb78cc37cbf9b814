//! The autofocus study on the simulated stereoscope (seed 000 III-B): the seed's ternary search
//! and the scan-and-parabola search from random starts. `cargo test --test autofocus --
//! --nocapture` prints the table. Frames are 640 × 512 px at the stereoscope's 6 µm/px (a
//! quarter of the full 1280 × 1024 frame) so that the study stays well under a minute on two
//! cores; the peak of S(z) is as sharp, its noise floor a little noisier. The full-size study
//! runs with `-- --ignored`.

use microinject::bench::focus::{EPS_UM, FocusStudy, focus_study};
use microinject::sim::imd::stereoscope::{SampleHolder, StereoscopeModel, render_stereoscope};
use std::time::Instant;

fn check(study: &FocusStudy) {
    let (t, s) = (&study.ternary, &study.scan_parabola);
    assert!(
        s.images_max <= 12,
        "scan + parabola took up to {} images",
        s.images_max
    );
    assert!(
        s.error_max_um <= 10.0,
        "scan + parabola off by up to {} µm",
        s.error_max_um
    );
    // The ternary search converges: every bracket narrowed to ε, and wherever the bracket kept
    // the true focus the pick lies within ε of it. Where S(z) is flat (far from focus) its
    // comparisons are coin tosses, so it can lose the focus: reported, not hidden.
    assert!(
        t.bracket_max_um <= EPS_UM,
        "ternary bracket {} µm",
        t.bracket_max_um
    );
    assert!(
        t.kept_error_max_um <= EPS_UM,
        "ternary off by {} µm",
        t.kept_error_max_um
    );
    assert!(
        2 * t.kept_focus >= study.starts,
        "ternary kept the focus in {}",
        t.kept_focus
    );
    assert!(s.images_max < t.images_max && s.images_mean < t.images_mean);
}

fn run(model: &StereoscopeModel, starts: usize) {
    let started = Instant::now();
    let study = focus_study(starts, 2024, model).expect("the study runs");
    let images = (study.ternary.images_mean + study.scan_parabola.images_mean) * starts as f64;
    let secs = started.elapsed().as_secs_f64();
    println!(
        "{study}({secs:.1} s, {:.1} ms per image rendered and scored)",
        secs * 1e3 / images
    );
    check(&study);
}

#[test]
fn scan_and_parabola_needs_fewer_images_than_the_ternary_search() {
    let model = StereoscopeModel {
        width: 640,
        height: 512,
        ..StereoscopeModel::default()
    };
    run(&model, 100);
}

#[test]
#[ignore = "full-size frames: about a minute on two cores"]
fn full_size_study() {
    let model = StereoscopeModel::default();
    let holder = SampleHolder::default();
    render_stereoscope(&model, &holder, [6.0, 2.0, 80.0], 80.0, 0).expect("renders");
    let started = Instant::now();
    for i in 0..40u32 {
        let z = 80.0 + f64::from(i % 20) * 0.1;
        render_stereoscope(&model, &holder, [6.0, 2.0, z], 80.0, u64::from(i)).expect("renders");
    }
    println!(
        "render: {:.1} ms per 1280 × 1024 frame",
        started.elapsed().as_secs_f64() * 25.0
    );
    run(&model, 50);
}
