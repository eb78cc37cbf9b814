//! Reproductions of seed 001 Fig. 1a (every step image, written for inspection) and Fig. 2b
//! (without excessive dilation a transparent larva falls apart), plus per-frame polarity.

use opencv::core::{self, Mat, Scalar, Vector};
use opencv::imgcodecs;
use opencv::imgproc;
use opencv::prelude::*;

use super::background::Polarity;
use super::detect::{detect_yolk, detect_yolk_fast};
use super::params::YolkParams;
use crate::sim::synth::{Kind, UM_PER_PX, render};

/// Writes `image` to `/tmp/vision/{name}.png` for viewing.
fn write(name: &str, image: &Mat) {
    let dir = std::path::Path::new("/tmp/vision");
    std::fs::create_dir_all(dir).unwrap();
    let path = dir.join(format!("{name}.png"));
    assert!(imgcodecs::imwrite(path.to_str().unwrap(), image, &Vector::new()).unwrap());
}

/// The seed's thresholding with the robustness steps, flattened against the median: Fig. 2b
/// shows what dilation joins, and the bright-envelope flattening already joins more of a
/// transparent body before any dilation.
fn params() -> YolkParams {
    YolkParams {
        um_per_px: UM_PER_PX,
        flatten_envelope: false,
        ..YolkParams::default()
    }
}

/// Number of 8-connected components of `binary` that touch the specimen.
fn specimen_components(binary: &Mat, specimen: &Mat) -> usize {
    let (mut labels, mut on) = (Mat::default(), Mat::default());
    imgproc::connected_components(binary, &mut labels, 8, core::CV_32S).unwrap();
    core::bitwise_and(binary, specimen, &mut on, &core::no_array()).unwrap();
    let mut seen = std::collections::BTreeSet::new();
    for (label, &mask) in labels
        .data_typed::<i32>()
        .unwrap()
        .iter()
        .zip(on.data_bytes().unwrap())
    {
        if mask > 0 {
            seen.insert(*label);
        }
    }
    seen.len()
}

#[test]
fn excessive_dilation_joins_a_transparent_body_fig_2b() {
    for seed in 0..5 {
        let scene = render(Kind::LarvaHeadUp, false, 500 + seed, Some(true));
        let without = YolkParams {
            dilation_iterations: 0,
            ..params()
        };
        let undilated = detect_yolk(&scene.frame, &without).unwrap().steps.unwrap();
        let pieces = specimen_components(&undilated.filtered, &scene.specimen);
        let dilated = detect_yolk(&scene.frame, &params()).unwrap().steps.unwrap();
        let joined = specimen_components(&dilated.dilated, &scene.specimen);
        write(&format!("fig2b_{seed}_0_frame"), &scene.frame);
        write(&format!("fig2b_{seed}_1_undilated"), &undilated.filtered);
        write(&format!("fig2b_{seed}_2_dilated"), &dilated.dilated);
        println!("seed {seed}: {pieces} pieces without dilation, {joined} with 9x9 x11");
        assert!(
            pieces >= 2,
            "seed {seed}: body in {pieces} pieces without dilation"
        );
        assert_eq!(
            joined, 1,
            "seed {seed}: body in {joined} regions after dilation"
        );
    }
}

#[test]
fn polarity_is_decided_per_frame() {
    for (dark_field, expected) in [
        (false, Polarity::DarkSpecimen),
        (true, Polarity::BrightSpecimen),
    ] {
        for kind in [Kind::Embryo, Kind::LarvaHeadUp, Kind::LarvaHeadDown] {
            let scene = render(kind, dark_field, 77, None);
            assert_eq!(
                detect_yolk_fast(&scene.frame, &params())
                    .unwrap()
                    .polarity_used,
                expected,
                "{kind:?}"
            );
        }
    }
}

#[test]
fn writes_step_images_for_inspection() {
    let paper = YolkParams {
        um_per_px: UM_PER_PX,
        ..YolkParams::paper()
    };
    for (name, kind, dark_field, p) in [
        ("embryo", Kind::Embryo, false, params()),
        ("larva_up", Kind::LarvaHeadUp, false, params()),
        ("larva_down_dark", Kind::LarvaHeadDown, true, params()),
        ("larva_up_paper", Kind::LarvaHeadUp, false, paper),
    ] {
        let scene = render(kind, dark_field, 3, None);
        let det = detect_yolk(&scene.frame, &p).unwrap();
        println!("{name}: {:?}, truth {:?}", det.outcome, scene.yolk_center);
        let steps = det.steps.unwrap();
        let size = scene.frame.size().unwrap();
        for binary in [&steps.binary, &steps.filtered, &steps.dilated] {
            assert_eq!(
                (binary.typ(), binary.size().unwrap()),
                (core::CV_8UC1, size)
            );
            let ones = core::count_non_zero(binary).unwrap();
            let mut full = Mat::default();
            core::compare(binary, &Scalar::all(255.0), &mut full, core::CMP_EQ).unwrap();
            assert_eq!(
                core::count_non_zero(&full).unwrap(),
                ones,
                "{name}: not 0/255"
            );
        }
        assert_eq!(
            (steps.result.typ(), steps.result.size().unwrap()),
            (core::CV_8UC3, size)
        );
        assert_eq!(steps.histogram.size().unwrap(), core::Size::new(512, 200));
        assert_eq!(steps.yolk_map.is_some(), p.yolk_test, "{name}");
        let mut images = vec![
            ("0_frame", scene.frame.clone()),
            ("1_gray", steps.gray),
            ("2_contrast", steps.contrast),
            ("3_histogram", steps.histogram),
            ("4_binary", steps.binary),
            ("5_filtered", steps.filtered),
            ("7_dilated", steps.dilated),
            ("9_result", steps.result),
        ];
        images.extend(steps.walls_removed.map(|m| ("6_walls_removed", m)));
        images.extend(steps.yolk_map.map(|m| ("8_yolk_map", m)));
        for (step, image) in images {
            write(&format!("{name}_{step}"), &image);
        }
    }
}
