//! Render timing and frames for a person to look at (seed 001 Fig. 1, Fig. 7 for comparison),
//! and each embryo look beside the real image of the same stage, both at the real images' scale.

use super::tests::{clean_scene_of, seed_layout, view_of};
use super::*;
use crate::sim::{EmbryoMix, Illumination, SceneOptions};
use opencv::core::{Rect, Size, Vector};
use opencv::prelude::*;
use opencv::{imgcodecs, imgproc};
use std::path::Path;
use std::time::Instant;

#[test]
fn render_time_median_of_20_frames() {
    let layout = seed_layout();
    let scene = Scene::generate(&layout, 1, &SceneOptions::default());
    let camera = CameraModel::default();
    let mut times = Vec::new();
    for i in 0..21u32 {
        let view = View {
            needle_tip_rel_axis_um: Some([-300.0, 0.0, 150.0]),
            noise_seed: u64::from(i),
            ..view_of(&layout, (1 + i % 8, 1 + i % 11), Illumination::BrightField)
        };
        let t = Instant::now();
        render(&scene, &view, &camera).expect("render");
        if i > 0 {
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
    }
    times.sort_by(f64::total_cmp);
    println!(
        "render 1280x1024: median {:.2} ms over 20 frames",
        times[times.len() / 2]
    );
}

/// Writes frames for a person to look at: `cargo test --lib write_review_frames -- --ignored`.
#[test]
#[ignore = "writes PNGs to the temp directory for visual review"]
fn write_review_frames() {
    let layout = seed_layout();
    let scene = Scene::generate(&layout, 1, &SceneOptions::default());
    let dir = std::env::temp_dir().join("simcam");
    std::fs::create_dir_all(&dir).expect("dir");
    let bf = Illumination::BrightField;
    let dark = Illumination::DarkBackground;
    let at = |well: (u32, u32), illumination, tip| View {
        needle_tip_rel_axis_um: tip,
        ..view_of(&layout, well, illumination)
    };
    let mut between = at((6, 6), bf, None);
    between.axis_dish_um[0] += layout.pitch_x_um / 2.0;
    between.axis_dish_um[1] += layout.pitch_y_um / 2.0;
    let defocus = View {
        focus_error_um: 300.0,
        ..at((4, 4), bf, Some([-400.0, 100.0, 300.0]))
    };
    let shots = [
        ("embryo", at((2, 3), bf, None)),
        ("larva-head-up", at((2, 9), bf, None)),
        ("larva-head-down", at((6, 8), bf, Some([-100.0, 0.0, 20.0]))),
        ("embryo-dark", at((5, 2), dark, None)),
        ("larva-dark", at((3, 10), dark, None)),
        ("embryo-needle", at((4, 4), bf, Some([0.0, 0.0, 40.0]))),
        ("embryo-defocus", defocus),
        ("between-wells", between),
    ];
    let shots = shots
        .into_iter()
        .map(|(name, view)| (name.to_string(), view))
        .chain(looks(&layout, &scene));
    for (name, view) in shots {
        let (img, _) = render(&scene, &view, &CameraModel::default()).expect("render");
        let none = opencv::core::Vector::new();
        let path = dir.join(format!("{name}.png"));
        opencv::imgcodecs::imwrite(&path, &img, &none).expect("write");
        let centre = Mat::roi(&img, opencv::core::Rect::new(320, 256, 640, 512)).expect("roi");
        let path = dir.join(format!("{name}-centre.png"));
        opencv::imgcodecs::imwrite(&path, &centre, &none).expect("write");
    }
}

/// A frame of the first well of each embryo look in `scene`, in bright field and on a dark
/// background.
fn looks(layout: &crate::layout::MamLayout, scene: &Scene) -> Vec<(String, View)> {
    let lights = [
        ("", Illumination::BrightField),
        ("-dark", Illumination::DarkBackground),
    ];
    [Look::CellMass, Look::Epiboly, Look::Curled, Look::Dead]
        .into_iter()
        .filter_map(|look| scene.specimens.iter().find(|s| s.look() == look))
        .flat_map(|s| {
            lights.map(|(suffix, light)| {
                let name = format!("look-{}{suffix}", s.look().word().replace(' ', "-"));
                (name, view_of(layout, s.well, light))
            })
        })
        .collect()
}

/// µm per pixel of the real KimmelNET images (`assets/real-labels/README.md`).
const REAL_UM_PER_PX: f64 = 9.0;

/// The real image for `hpf` in `dir`, gray, if there is one.
fn real_image(dir: &Path, hpf: u32) -> Option<Mat> {
    let prefix = format!("{hpf}hpf__");
    let entry = std::fs::read_dir(dir)
        .ok()?
        .filter_map(Result::ok)
        .find(|e| e.file_name().to_string_lossy().starts_with(&prefix))?;
    imgcodecs::imread(entry.path(), imgcodecs::IMREAD_GRAYSCALE).ok()
}

/// `img` (3 µm/px, BGR) cropped round `center_px` and shrunk to the real images' 9 µm/px and
/// 268 × 224 px, gray.
fn at_real_scale(img: &Mat, center_px: [f64; 2]) -> Mat {
    let k = REAL_UM_PER_PX / CameraModel::default().um_per_px;
    let (w, h) = ((268.0 * k) as i32, (224.0 * k) as i32);
    let x = (center_px[0] as i32 - w / 2).clamp(0, img.cols() - w);
    let y = (center_px[1] as i32 - h / 2).clamp(0, img.rows() - h);
    let crop = img.roi(Rect::new(x, y, w, h)).expect("crop");
    let mut gray = Mat::default();
    imgproc::cvt_color(&crop, &mut gray, imgproc::COLOR_BGR2GRAY, 0).expect("gray");
    let mut small = Mat::default();
    let size = Size::new(268, 224);
    imgproc::resize(&gray, &mut small, size, 0.0, 0.0, imgproc::INTER_AREA).expect("resize");
    small
}

/// Writes each embryo look next to the real image of the nearest stage, at 9 µm/px, as
/// `compare-<look>-<hpf>hpf.png` (simulated left, real right):
/// `cargo test --lib write_look_comparisons -- --ignored`. Needs `../shared/real-images`.
#[test]
#[ignore = "writes PNGs to the temp directory for visual review"]
fn write_look_comparisons() {
    let real_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/real-images/kimmelnet");
    let dir = std::env::temp_dir().join("simcam");
    std::fs::create_dir_all(&dir).expect("dir");
    let pairs = [
        (Look::CellMass, 5),
        (Look::Epiboly, 5),
        (Look::Epiboly, 8),
        (Look::Curled, 13),
        (Look::Curled, 19),
        (Look::Curled, 26),
        (Look::Curled, 40),
        (Look::Curled, 47),
        (Look::Dead, 33),
    ];
    for (look, hpf) in pairs {
        let scene = clean_scene_of(EmbryoMix::only(look));
        let Some((s, e)) = scene
            .specimens
            .iter()
            .filter_map(|s| match &s.body {
                Body::Embryo(e) => Some((s, e)),
                Body::Larva(_) => None,
            })
            .min_by(|a, b| {
                (a.1.hpf - f64::from(hpf))
                    .abs()
                    .total_cmp(&(b.1.hpf - f64::from(hpf)).abs())
            })
        else {
            continue;
        };
        let view = View {
            axis_dish_um: e.chorion.center_um,
            ..view_of(&seed_layout(), s.well, Illumination::BrightField)
        };
        let (img, _) = render(&scene, &view, &CameraModel::default()).expect("render");
        let sim = at_real_scale(&img, [640.0, 512.0]);
        let real = real_image(&real_dir, hpf).unwrap_or_else(|| sim.clone());
        let mut both = Mat::default();
        opencv::core::hconcat2(&sim, &real, &mut both).expect("hconcat");
        let mut big = Mat::default();
        let size = Size::new(both.cols() * 2, both.rows() * 2);
        imgproc::resize(&both, &mut big, size, 0.0, 0.0, imgproc::INTER_NEAREST).expect("zoom");
        let name = format!("compare-{}-{hpf}hpf.png", look.word().replace(' ', "-"));
        println!("{name}: simulated {:?} at {:.1} hpf", s.well, e.hpf);
        imgcodecs::imwrite(dir.join(name), &big, &Vector::new()).expect("write");
    }
}
