//! Unit tests of the holder rim detector (seed 000 III-C) on frames of the simulated
//! stereoscope: the rim where the ground truth puts it, in and out of focus, and no rim on the
//! holder, off it, or in a gray image.

use super::*;
use crate::sim::imd::stereoscope::{
    SampleHolder, StereoscopeModel, holder_edge_truth, render_stereoscope,
};

fn model() -> StereoscopeModel {
    StereoscopeModel {
        width: 640,
        height: 512,
        ..StereoscopeModel::default()
    }
}

#[test]
fn finds_the_rim_where_the_truth_puts_it() {
    let (model, holder) = (model(), SampleHolder::default());
    let params = HolderEdgeParams::default();
    for (i, (r_mm, deg, dz_um)) in [
        (16.0, 0.0, 0.0),
        (15.2, 130.0, 0.0),
        (17.1, -70.0, 0.0),
        (16.4, 200.0, 80.0),
    ]
    .into_iter()
    .enumerate()
    {
        let a = f64::to_radians(deg);
        let c = [r_mm * a.cos(), r_mm * a.sin(), 80.0 + dz_um * 1e-3];
        let truth = holder_edge_truth(&model, &holder, c);
        assert!(truth.rim_in_view);
        let img = render_stereoscope(&model, &holder, c, 80.0, i as u64).unwrap();
        let edge = detect_holder_edge(&img, &params)
            .unwrap()
            .expect("rim in view");
        let err = edge.rim_distance_um - truth.rim_distance_um;
        let dot = edge.towards_centre[0] * truth.towards_centre[0]
            + edge.towards_centre[1] * truth.towards_centre[1];
        assert!(
            err.abs() < 4.0,
            "{r_mm} mm at {deg}°: rim off by {err:.1} µm, {edge:?}"
        );
        assert!(
            dot > 2f64.to_radians().cos(),
            "direction off: {edge:?} vs {truth:?}"
        );
        assert!(edge.rms_px < 1.5, "{edge:?}");
    }
}

#[test]
fn no_rim_on_the_holder_or_off_it() {
    let (model, holder) = (model(), SampleHolder::default());
    let params = HolderEdgeParams::default();
    for c in [
        [0.0, 0.0, 80.0],
        [9.0, 3.0, 80.0],
        [13.0, 0.0, 80.0],
        [22.0, 0.0, 80.0],
    ] {
        assert!(!holder_edge_truth(&model, &holder, c).rim_in_view);
        let img = render_stereoscope(&model, &holder, c, 80.0, 1).unwrap();
        assert_eq!(
            detect_holder_edge(&img, &params).unwrap(),
            None,
            "holder at {c:?}"
        );
    }
    let gray = Mat::new_rows_cols_with_default(8, 8, core::CV_8UC1, 0.0.into()).unwrap();
    assert!(matches!(
        detect_holder_edge(&gray, &params),
        Err(VisionError::InvalidImage { .. })
    ));
}
