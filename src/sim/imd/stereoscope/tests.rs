//! Unit tests of the simulated stereoscope (seed 000 II-C, III-B, III-C): where the holder's
//! features land, that the picture moves with the stage, that the blur grows strictly with the
//! defocus, the rim's ground truth, area-true disks and model checks.

use super::defocus::{FIXED, defocused};
use super::draw::{compose, fill_disk};
use super::texture::with_cache;
use super::*;
use crate::vision::focus::focus_score;
use opencv::core::{self, Point, Rect, Scalar};
use opencv::imgproc;
use opencv::prelude::*;

/// A 12 × 8 mm view at 25 µm/px: fast, and large enough to hold the cavity.
fn coarse() -> StereoscopeModel {
    StereoscopeModel {
        width: 480,
        height: 320,
        um_per_px: 25.0,
        ..Default::default()
    }
}

fn bgr_at(img: &Mat, px: [f64; 2]) -> [f64; 3] {
    let v = img
        .at_2d::<core::Vec3b>(px[1].round() as i32, px[0].round() as i32)
        .unwrap();
    [f64::from(v[0]), f64::from(v[1]), f64::from(v[2])]
}

#[test]
fn features_appear_where_the_holder_puts_them() {
    let (model, holder) = (coarse(), SampleHolder::default());
    let c = [-2.0, -0.5, 80.0];
    let img = render_stereoscope(&model, &holder, c, 80.0, 1).unwrap();
    assert_eq!(
        (img.cols(), img.rows(), img.typ()),
        (480, 320, core::CV_8UC3)
    );
    let at = |hx: f64, hy: f64| bgr_at(&img, model.px_from_table_mm([c[0] + hx, c[1] + hy]));
    let medium = at(3.1, 0.0);
    assert!(
        medium[2] > medium[1] + 100.0,
        "red medium in the cavity: {medium:?}"
    );
    let gel = at(0.25, -0.15);
    assert!(
        gel[0] > 120.0 && gel[2] > 180.0 && gel[2] > gel[1] + 50.0,
        "gel: {gel:?}"
    );
    let resin = at(4.7, 0.0);
    assert!(resin.iter().all(|&v| v > 185.0), "resin: {resin:?}");
    // The inner marker at 22.5°: its cross centre is darker than the resin around it.
    let (s, co) = 22.5f64.to_radians().sin_cos();
    let marker = at(8.0 * co, 8.0 * s);
    assert!(marker.iter().all(|&v| v < 160.0), "marker: {marker:?}");
    // Outside the holder: the dark stage.
    let off = render_stereoscope(&model, &holder, [20.0, 0.0, 80.0], 80.0, 1).unwrap();
    assert!(bgr_at(&off, [240.0, 160.0]).iter().all(|&v| v < 80.0));
}

#[test]
fn the_picture_moves_with_the_holder() {
    let model = StereoscopeModel {
        width: 160,
        height: 128,
        noise_sigma: 0.0,
        ..Default::default()
    };
    let holder = SampleHolder::default();
    let dx_mm = 10.0 * model.um_per_px * 1e-3;
    // Away from half pixels, where the texture's whole-pixel offset could round either way.
    let a = render_stereoscope(&model, &holder, [3.31, 0.21, 80.0], 80.0, 1).unwrap();
    let b = render_stereoscope(&model, &holder, [3.31 + dx_mm, 0.21, 80.0], 80.0, 1).unwrap();
    let ra = a.roi(Rect::new(10, 10, 130, 108)).unwrap();
    let rb = b.roi(Rect::new(20, 10, 130, 108)).unwrap();
    let mut diff = Mat::default();
    core::absdiff(&ra, &rb, &mut diff).unwrap();
    let max = core::norm(&diff, core::NORM_INF, &core::no_array()).unwrap();
    assert!(max <= 1.0, "shifted by 10 px, the frames differ by {max}");
}

/// The variance of the 8-neighbour Laplacian of the fixed-point frame, in gray levels².
fn fixed_sharpness(img: &Mat) -> f64 {
    let mut gray = Mat::default();
    let mut f = Mat::default();
    img.convert_to(&mut f, core::CV_32FC3, 1.0 / FIXED, 0.0)
        .unwrap();
    imgproc::cvt_color(&f, &mut gray, imgproc::COLOR_BGR2GRAY, 0).unwrap();
    let k = Mat::from_slice_2d(&[[-1.0f32, -1.0, -1.0], [-1.0, 8.0, -1.0], [-1.0, -1.0, -1.0]])
        .unwrap();
    let mut lap = Mat::default();
    let anchor = Point::new(-1, -1);
    imgproc::filter_2d(&gray, &mut lap, -1, &k, anchor, 0.0, core::BORDER_REFLECT).unwrap();
    let (mut mean, mut sd) = (Mat::default(), Mat::default());
    core::mean_std_dev(&lap, &mut mean, &mut sd, &core::no_array()).unwrap();
    sd.at::<f64>(0).unwrap().powi(2)
}

#[test]
fn blur_grows_strictly_with_defocus_and_frames_repeat_per_seed() {
    let model = StereoscopeModel {
        width: 256,
        height: 200,
        ..Default::default()
    };
    let holder = SampleHolder::default();
    let sharp = with_cache(&model, &holder, |c| compose(c, [6.0, 2.0, 80.0])).unwrap();
    let mut last = f64::INFINITY;
    for dz in [
        0.0, 5.0, 20.0, 60.0, 120.0, 123.0, 200.0, 252.0, 400.0, 900.0, 1500.0, 2000.0,
    ] {
        let sigma = model.blur_sigma_px(dz);
        assert!(model.blur_sigma_px(dz + 1.0) > sigma || dz >= 2000.0);
        // Through every pyramid depth (σ = 2.45, 5.03, 10.2, 20.6 px), without a step.
        let s = fixed_sharpness(&defocused(&sharp, sigma).unwrap());
        assert!(
            s < last,
            "sharpness at {dz} µm ({sigma:.2} px): {s} ≥ {last}"
        );
        last = s;
    }
    let frame = |dz_um: f64, seed| {
        let z = 80.0 - dz_um * 1e-3;
        render_stereoscope(&model, &holder, [6.0, 2.0, z], 80.0, seed).unwrap()
    };
    let scores: Vec<f64> = [0.0, 30.0, 100.0]
        .iter()
        .map(|&dz| focus_score(&frame(dz, 3)).unwrap())
        .collect();
    assert!(scores[0] > scores[1] && scores[1] > scores[2], "{scores:?}");
    let same = |a: &Mat, b: &Mat| {
        let mut d = Mat::default();
        core::absdiff(a, b, &mut d).unwrap();
        core::count_non_zero(&d.reshape(1, 0).unwrap()).unwrap() == 0
    };
    assert!(same(&frame(30.0, 5), &frame(30.0, 5)));
    assert!(!same(&frame(30.0, 5), &frame(30.0, 6)));
}

#[test]
fn edge_truth_follows_the_geometry() {
    let (model, holder) = (StereoscopeModel::default(), SampleHolder::default());
    let t = holder_edge_truth(&model, &holder, [-15.0, 0.0, 80.0]);
    assert!((t.rim_distance_um - 1000.0).abs() < 1e-9);
    assert_eq!(t.towards_centre, [-1.0, 0.0]);
    assert!(t.rim_in_view);
    assert!(!holder_edge_truth(&model, &holder, [0.0, 3.0, 80.0]).rim_in_view);
    assert!(!holder_edge_truth(&model, &holder, [0.0, 25.0, 80.0]).rim_in_view);
    assert!(holder_edge_truth(&model, &holder, [0.0, 18.0, 80.0]).rim_in_view);
}

#[test]
fn disks_have_the_area_of_their_radius() {
    for line in [imgproc::LINE_8, imgproc::LINE_AA] {
        for r in [40.3, 250.7] {
            let zero = Scalar::all(0.0);
            let mut m = Mat::new_rows_cols_with_default(600, 600, core::CV_8UC1, zero).unwrap();
            fill_disk(&mut m, [300.2, 299.6], r, Scalar::all(255.0), line).unwrap();
            let area = core::sum_elems(&m).unwrap()[0] / 255.0;
            let eff = (area / std::f64::consts::PI).sqrt();
            assert!(
                (eff - r).abs() < 0.1,
                "line type {line}: radius {r} fills {eff}"
            );
        }
    }
}

#[test]
fn rejects_a_bad_model() {
    let bad = StereoscopeModel {
        width: 0,
        ..Default::default()
    };
    let r = render_stereoscope(&bad, &SampleHolder::default(), [0.0; 3], 80.0, 1);
    assert!(matches!(r, Err(VisionError::InvalidParams { .. })));
}
