use super::*;
use crate::layout::MamLayout;
use crate::sim::{EmbryoMix, Illumination, SceneOptions};
use opencv::core::{Point, Scalar};
use opencv::imgproc;
use opencv::prelude::*;

pub(super) fn seed_layout() -> MamLayout {
    MamLayout::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/layouts/mam-seed001.toml"
    ))
    .expect("seed layout loads")
}

/// The seed layout with seed 5, no impurities, and embryos of `mix`.
pub(super) fn clean_scene_of(mix: EmbryoMix) -> Scene {
    let opts = SceneOptions {
        embryo_mix: mix,
        dust_per_mm2: 0.0,
        fibres_per_mm2: 0.0,
        bubbles_per_mm2: 0.0,
        impurity_near_specimen: 0.0,
        ..SceneOptions::default()
    };
    Scene::generate(&seed_layout(), 5, &opts)
}

/// [`clean_scene_of`] with the classic cell-mass embryos of seed 001 Fig. 1c.
fn clean_scene() -> Scene {
    clean_scene_of(EmbryoMix::only(crate::sim::Look::CellMass))
}

pub(super) fn view_of(layout: &MamLayout, well: (u32, u32), illumination: Illumination) -> View {
    View {
        axis_dish_um: layout.well_center_um(well.0, well.1),
        focus_error_um: 0.0,
        needle_tip_rel_axis_um: None,
        illumination,
        noise_seed: 1,
    }
}

pub(super) fn mean_gray_in_circle(img: &Mat, c: [f64; 2], r: f64) -> f64 {
    let mut mask = Mat::zeros(img.rows(), img.cols(), opencv::core::CV_8UC1)
        .and_then(|m| m.to_mat())
        .expect("mask");
    let center = Point::new(c[0].round() as i32, c[1].round() as i32);
    imgproc::circle(
        &mut mask,
        center,
        r.round() as i32,
        Scalar::all(255.0),
        -1,
        8,
        0,
    )
    .expect("circle");
    let m = opencv::core::mean(img, &mask).expect("mean");
    (m[0] + m[1] + m[2]) / 3.0
}

fn laplacian_variance(img: &Mat) -> f64 {
    let mut gray = Mat::default();
    imgproc::cvt_color(img, &mut gray, imgproc::COLOR_BGR2GRAY, 0).expect("gray");
    let mut lap = Mat::default();
    imgproc::laplacian(
        &gray,
        &mut lap,
        opencv::core::CV_64F,
        1,
        1.0,
        0.0,
        opencv::core::BORDER_DEFAULT,
    )
    .expect("laplacian");
    let (mut mean, mut sd) = (Mat::default(), Mat::default());
    opencv::core::mean_std_dev(&lap, &mut mean, &mut sd, &opencv::core::no_array()).expect("sd");
    sd.at::<f64>(0).expect("sd value").powi(2)
}

fn differing_pixels(a: &Mat, b: &Mat) -> i32 {
    let mut diff = Mat::default();
    opencv::core::absdiff(a, b, &mut diff).expect("absdiff");
    let mut gray = Mat::default();
    imgproc::cvt_color(&diff, &mut gray, imgproc::COLOR_BGR2GRAY, 0).expect("gray");
    let mut hot = Mat::default();
    imgproc::threshold(&gray, &mut hot, 8.0, 255.0, imgproc::THRESH_BINARY).expect("threshold");
    opencv::core::count_non_zero(&hot).expect("count")
}

/// Yolk mean gray and the mean gray of agarose between the grooves, 1.8 mm right of the well.
fn yolk_and_background(well: (u32, u32), illumination: Illumination) -> (f64, f64) {
    let layout = seed_layout();
    let scene = clean_scene();
    let view = view_of(&layout, well, illumination);
    let camera = CameraModel::default();
    let (img, truth) = render(&scene, &view, &camera).expect("render");
    assert_eq!(
        (img.cols(), img.rows(), img.typ()),
        (1280, 1024, opencv::core::CV_8UC3)
    );
    let s = truth
        .specimens
        .iter()
        .find(|s| s.well == well)
        .expect("well in view");
    assert!((0.0..1280.0).contains(&s.target_px[0]) && (0.0..1024.0).contains(&s.target_px[1]));
    assert!(s.yolk_radius_px > 50.0, "{}", s.yolk_radius_px);
    let yolk = mean_gray_in_circle(&img, s.yolk_center_px, 0.7 * s.yolk_radius_px);
    let agarose = mean_gray_in_circle(&img, [640.0 + 1800.0 / camera.um_per_px, 512.0], 30.0);
    (yolk, agarose)
}

#[test]
fn embryo_yolk_is_darker_in_bright_field_and_brighter_on_dark_background() {
    let (yolk, agarose) = yolk_and_background((2, 3), Illumination::BrightField);
    assert!(
        yolk + 40.0 < agarose,
        "yolk {yolk:.1} vs agarose {agarose:.1}"
    );
    let (yolk, agarose) = yolk_and_background((2, 3), Illumination::DarkBackground);
    assert!(
        yolk > agarose + 40.0,
        "yolk {yolk:.1} vs agarose {agarose:.1}"
    );
}

#[test]
fn larva_yolk_is_darker_in_bright_field_and_brighter_on_dark_background() {
    for well in [(2, 8), (6, 10)] {
        let (yolk, agarose) = yolk_and_background(well, Illumination::BrightField);
        assert!(
            yolk + 40.0 < agarose,
            "{well:?}: yolk {yolk:.1} vs agarose {agarose:.1}"
        );
        let (yolk, agarose) = yolk_and_background(well, Illumination::DarkBackground);
        assert!(
            yolk > agarose + 40.0,
            "{well:?}: yolk {yolk:.1} vs agarose {agarose:.1}"
        );
    }
}

#[test]
fn one_specimen_per_view_and_its_target_is_the_yolk_centre() {
    let layout = seed_layout();
    let scene = clean_scene();
    let view = view_of(&layout, (4, 6), Illumination::BrightField);
    let (_, truth) = render(&scene, &view, &CameraModel::default()).expect("render");
    assert_eq!(truth.specimens.len(), 1);
    let s = &truth.specimens[0];
    assert_eq!((s.well, s.kind), ((4, 6), SampleKind::Embryo));
    assert_eq!(s.target_px, s.yolk_center_px);
    let [u0, v0, u1, v1] = s.body_bbox_px;
    assert!(
        u0 < s.target_px[0] && s.target_px[0] < u1 && v0 < s.target_px[1] && s.target_px[1] < v1
    );
    assert_eq!(truth.needle_tip_px, None);
}

#[test]
fn defocus_lowers_sharpness_monotonically() {
    let layout = seed_layout();
    let scene = Scene::generate(&layout, 5, &SceneOptions::default());
    let camera = CameraModel::default();
    let sharpness: Vec<f64> = [0.0, 100.0, 300.0]
        .iter()
        .map(|&focus_error_um| {
            let view = View {
                focus_error_um,
                ..view_of(&layout, (3, 2), Illumination::BrightField)
            };
            laplacian_variance(&render(&scene, &view, &camera).expect("render").0)
        })
        .collect();
    assert!(
        sharpness[0] > sharpness[1] && sharpness[1] > sharpness[2],
        "{sharpness:?}"
    );
}

#[test]
fn needle_appears_only_when_its_tip_is_in_view() {
    let layout = seed_layout();
    let scene = clean_scene();
    let camera = CameraModel::default();
    let bare = view_of(&layout, (1, 8), Illumination::BrightField);
    let with_tip = |tip: [f64; 3]| View {
        needle_tip_rel_axis_um: Some(tip),
        ..bare.clone()
    };
    let (none, _) = render(&scene, &bare, &camera).expect("render");
    let (near, truth) = render(&scene, &with_tip([0.0, 0.0, 0.0]), &camera).expect("render");
    let (far, far_truth) =
        render(&scene, &with_tip([-9000.0, 0.0, 2000.0]), &camera).expect("render");
    assert!(differing_pixels(&none, &near) > 5000);
    assert_eq!(differing_pixels(&none, &far), 0);
    assert_eq!(truth.needle_tip_px, Some([640.0, 512.0]));
    assert_eq!(far_truth.needle_tip_px, None);
}

#[test]
fn frames_are_reproducible_per_noise_seed() {
    let layout = seed_layout();
    let scene = Scene::generate(&layout, 9, &SceneOptions::default());
    let camera = CameraModel::default();
    let view = view_of(&layout, (7, 4), Illumination::BrightField);
    let a = render(&scene, &view, &camera).expect("render").0;
    let b = render(&scene, &view, &camera).expect("render").0;
    let other = View {
        noise_seed: 2,
        ..view.clone()
    };
    let c = render(&scene, &other, &camera).expect("render").0;
    let mut diff = Mat::default();
    opencv::core::absdiff(&a, &b, &mut diff).expect("absdiff");
    assert_eq!(
        opencv::core::norm(&diff, opencv::core::NORM_INF, &opencv::core::no_array()).expect("norm"),
        0.0
    );
    opencv::core::absdiff(&a, &c, &mut diff).expect("absdiff");
    assert!(
        opencv::core::norm(&diff, opencv::core::NORM_INF, &opencv::core::no_array()).expect("norm")
            > 0.0
    );
}
