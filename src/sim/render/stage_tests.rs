//! Each embryo look as the real bright-field images show it ([`crate::sim::stage`]): the
//! chorion's dark line round a slightly darker perivitelline space, the blastoderm darker than
//! the bare yolk, the curled body hiding part of the yolk's rim, and the dead mass without a
//! target. Contrasts are checked against the measured real ones, at the camera's 3 µm/px.

use super::tests::{clean_scene_of, mean_gray_in_circle};
use super::*;
use crate::sim::specimen::{Embryo, Specimen};
use crate::sim::stage::{Blastoderm, CurledBody, Stage};
use crate::sim::{EmbryoMix, Illumination, Look};
use opencv::core::Mat;

/// The first embryo of a clean scene of `look`, changed by `edit`, rendered in bright field
/// with its chorion centre on the optical axis.
fn rendered(look: Look, edit: impl FnOnce(&mut Embryo)) -> (Mat, GroundTruth, Specimen) {
    let mut scene = clean_scene_of(EmbryoMix::only(look));
    let i = scene
        .specimens
        .iter()
        .position(|s| matches!(s.body, Body::Embryo(_)))
        .expect("an embryo well");
    if let Body::Embryo(e) = &mut scene.specimens[i].body {
        edit(e);
    }
    let s = scene.specimens[i].clone();
    let Body::Embryo(e) = &s.body else {
        unreachable!("checked above")
    };
    let view = View {
        axis_dish_um: e.chorion.center_um,
        focus_error_um: 0.0,
        needle_tip_rel_axis_um: None,
        illumination: Illumination::BrightField,
        noise_seed: 3,
    };
    let (img, truth) = render(&scene, &view, &CameraModel::default()).expect("render");
    (img, truth, s)
}

fn embryo(s: &Specimen) -> &Embryo {
    match &s.body {
        Body::Embryo(e) => e,
        Body::Larva(_) => panic!("not an embryo"),
    }
}

/// Mean gray in a 4 px disc at dish offset `from_center_um` from the frame centre.
fn gray_at(img: &Mat, from_center_um: [f64; 2]) -> f64 {
    gray_in(img, from_center_um, 4.0)
}

/// Mean gray in a disc of `r_px` at dish offset `from_center_um` from the frame centre.
fn gray_in(img: &Mat, from_center_um: [f64; 2], r_px: f64) -> f64 {
    let um_per_px = CameraModel::default().um_per_px;
    let c = [
        640.0 + from_center_um[0] / um_per_px,
        512.0 + from_center_um[1] / um_per_px,
    ];
    mean_gray_in_circle(img, c, r_px)
}

#[test]
fn the_chorion_is_a_thin_dark_line_round_a_slightly_darker_space() {
    let layout = super::tests::seed_layout();
    let (img, _, s) = rendered(Look::CellMass, |e| {
        e.chorion.center_um = layout.well_center_um(1, 1);
        e.chorion.semi_axes_um = [575.0, 575.0];
        e.chorion.thickness_um = 7.5;
        e.chorion.transmittance = 0.72;
        e.yolk_center_um = [e.chorion.center_um[0], e.chorion.center_um[1] - 150.0];
        e.yolk_radius_um = 280.0;
        e.stage = Stage::CellMass(crate::sim::stage::CellMass {
            animal_pole_rad: -std::f64::consts::FRAC_PI_2,
            thickness_um: 60.0,
        });
    });
    let outside = gray_at(&img, [0.0, 640.0]);
    let inside = gray_at(&img, [0.0, 300.0]);
    let line = (555..=578)
        .step_by(3)
        .map(|y| gray_in(&img, [0.0, f64::from(y)], 1.0))
        .fold(f64::MAX, f64::min);
    println!(
        "{:?}: agarose {outside:.0}, perivitelline {inside:.0} ({:.2}), line {line:.0} ({:.2})",
        s.well,
        inside / outside,
        line / outside
    );
    assert!(
        (0.6..0.85).contains(&(inside / outside)),
        "{inside} vs {outside}"
    );
    assert!(line / outside < 0.5, "line {line} vs agarose {outside}");
    let beyond = gray_in(&img, [0.0, 600.0], 1.0);
    assert!(
        beyond / outside > 0.9,
        "the line is thin: {beyond} at 25 µm out"
    );
}

#[test]
fn the_blastoderm_is_darker_than_the_bare_yolk() {
    let (img, truth, s) = rendered(Look::Epiboly, |e| {
        e.yolk_center_um = e.chorion.center_um;
        e.yolk_radius_um = 330.0;
        e.stage = Stage::Epiboly(Blastoderm {
            pole: [1.0, 0.0, 0.0],
            coverage: 0.5,
            thickness_um: 30.0,
        });
    });
    let covered = gray_at(&img, [150.0, 0.0]);
    let bare = gray_at(&img, [-150.0, 0.0]);
    let limb = gray_at(&img, [338.0, 0.0]);
    println!(
        "{:?}: covered {covered:.0}, bare {bare:.0}, limb {limb:.0}",
        s.well
    );
    assert!(covered < 0.85 * bare, "covered {covered} vs bare {bare}");
    assert!(limb < 0.5 * bare, "the sheet seen edge-on: {limb}");
    let t = truth.specimens.iter().find(|t| t.well == s.well);
    assert_eq!(t.map(|t| t.look), Some(Look::Epiboly));
}

#[test]
fn the_curled_body_hides_part_of_the_yolk_rim() {
    let body = CurledBody {
        head_rad: 0.0,
        turn: 1.0,
        sweep_rad: 200f64.to_radians(),
        trunk_width_um: 130.0,
        head_width_um: 190.0,
        rim_overlap: 0.35,
        outward: 0.0,
        eye_radius_um: 90.0,
        eye_pigment: 1.0,
        two_eyes: false,
        somites: 20,
        melanophores: 0,
    };
    let (img, truth, s) = rendered(Look::Curled, |e| {
        e.yolk_center_um = e.chorion.center_um;
        e.yolk_radius_um = 290.0;
        e.stage = Stage::Curled(body);
    });
    let rim_gray = |deg: f64| {
        let a = f64::to_radians(deg);
        gray_at(&img, [300.0 * a.cos(), 300.0 * a.sin()])
    };
    let under_body = (-150..=-60).step_by(30).map(|d| rim_gray(f64::from(d)));
    let free = (60..=120).step_by(30).map(|d| rim_gray(f64::from(d)));
    let (under_body, free) = (
        under_body.fold(0.0, f64::max),
        free.fold(f64::MAX, f64::min),
    );
    println!(
        "{:?}: rim under the body ≤ {under_body:.0}, free ≥ {free:.0}",
        s.well
    );
    assert!(under_body + 20.0 < free, "{under_body} vs {free}");
    let t = truth.specimens.iter().find(|t| t.well == s.well);
    assert_eq!(t.map(|t| t.look), Some(Look::Curled));
    let e = embryo(&s);
    assert_eq!(t.map(|t| t.yolk_radius_px), Some(e.yolk_radius_um / 3.0));
}

#[test]
fn a_dead_embryo_is_a_dark_mass_without_a_target() {
    let (img, truth, s) = rendered(Look::Dead, |_| ());
    assert!(truth.specimens.iter().all(|t| t.well != s.well));
    let dead = truth.dead.iter().find(|d| d.well == s.well).expect("dead");
    let mass = mean_gray_in_circle(&img, dead.center_px, 30.0);
    let agarose = gray_at(&img, [0.0, 700.0]);
    println!("{:?}: mass {mass:.0}, agarose {agarose:.0}", s.well);
    assert!(mass < 0.6 * agarose, "{mass} vs {agarose}");
    assert_eq!(s.target_um(), None);
}

#[test]
fn every_look_renders_in_both_illuminations() {
    for look in [Look::CellMass, Look::Epiboly, Look::Curled, Look::Dead] {
        let scene = clean_scene_of(EmbryoMix::only(look));
        let layout = super::tests::seed_layout();
        for well in [(2, 3), (5, 2)] {
            for illumination in [Illumination::BrightField, Illumination::DarkBackground] {
                let view = super::tests::view_of(&layout, well, illumination);
                let (_, truth) = render(&scene, &view, &CameraModel::default()).expect("render");
                let live = truth.specimens.iter().any(|t| t.well == well);
                let dead = truth.dead.iter().any(|t| t.well == well);
                assert_eq!((live, dead), (look != Look::Dead, look == Look::Dead));
            }
        }
    }
}
