//! Rendering what the simulated stereo microscope sees of the MAM dish (seed 001 Fig. 1a-i,
//! Fig. 1c, Fig. 7): agarose and grooves, impurities, specimens (embryos at their stage in their
//! chorions, or dead, as real photographs show them: [`crate::sim::stage`]), defocus, the needle
//! and the dimple its tip presses into the agarose, uneven illumination and sensor noise, plus
//! the ground truth of where each specimen is.

mod background;
mod blastoderm;
mod coagulum;
mod curled;
pub(crate) mod dimple;
mod draw;
mod embryo;
mod impurities;
mod larva;
mod needle;
pub(crate) mod optics;
mod palette;
#[cfg(test)]
mod review;
#[cfg(test)]
mod stage_tests;
#[cfg(test)]
mod tests;

use self::optics::OpticsCache;
use self::palette::Palette;
use super::specimen::Body;
use super::{CameraModel, Look, PixelMap, Scene, View};
use crate::layout::SampleKind;
use opencv::core::{self, Mat};
use opencv::prelude::*;

/// A specimen whose injection target is inside the frame, in image pixels: what seed 001's
/// recognition (Fig. 1a-viii, Fig. 1c) should find.
#[derive(Clone, Debug, PartialEq)]
pub struct VisibleSpecimen {
    /// The well (m, n), 1-based as in seed 001 Fig. 5.
    pub well: (u32, u32),
    /// What the well holds.
    pub kind: SampleKind,
    /// What the specimen looks like (its stage).
    pub look: Look,
    /// The injection target: the yolk centre (of the yolk ball inside the chorion for embryos,
    /// of the yolk sac for larvae), the green circle of seed 001 Fig. 1a-viii and Fig. 1c.
    pub target_px: [f64; 2],
    /// Yolk centre in px.
    pub yolk_center_px: [f64; 2],
    /// Yolk radius in px.
    pub yolk_radius_px: f64,
    /// `[u_min, v_min, u_max, v_max]`: the chorion for embryos, body and yolk sac for larvae (the
    /// yellow box of seed 001 Fig. 1a-viii and Fig. 1c); may extend past the frame.
    pub body_bbox_px: [f64; 4],
}

/// A dead (coagulated) embryo whose mass is centred inside the frame: there is no yolk to aim
/// at, so its groove is one without a target (skipped, never injected).
#[derive(Clone, Debug, PartialEq)]
pub struct DeadSpecimen {
    /// The well (m, n), 1-based as in seed 001 Fig. 5.
    pub well: (u32, u32),
    /// What the well holds.
    pub kind: SampleKind,
    /// Centre of the coagulated mass in px.
    pub center_px: [f64; 2],
    /// `[u_min, v_min, u_max, v_max]` of the chorion; may extend past the frame.
    pub body_bbox_px: [f64; 4],
}

/// What a rendered frame shows, for tests and benchmarks of the recognition (seed 001 Fig. 1).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct GroundTruth {
    /// Live specimens whose target lies inside the frame.
    pub specimens: Vec<VisibleSpecimen>,
    /// Dead embryos centred inside the frame: nothing there to inject.
    pub dead: Vec<DeadSpecimen>,
    /// The needle tip in px when a needle is mounted and its tip is inside the frame.
    pub needle_tip_px: Option<[f64; 2]>,
}

/// What every drawing step needs: the pixel mapping, the colours, the cached optics, the size.
struct Ctx<'a> {
    map: PixelMap,
    palette: Palette,
    optics: &'a OpticsCache,
    width: i32,
    height: i32,
}

/// Render `view` of `scene` through `camera`: a BGR `CV_8UC3` frame and its ground truth.
/// Only what intersects the view is drawn; the frame is reproducible for a given
/// `view.noise_seed`.
pub fn render(
    scene: &Scene,
    view: &View,
    camera: &CameraModel,
) -> opencv::Result<(Mat, GroundTruth)> {
    optics::with_cache(camera, |cache| {
        let ctx = Ctx {
            map: PixelMap::new(view, camera),
            palette: Palette::for_illumination(view.illumination),
            optics: cache,
            width: camera.width as i32,
            height: camera.height as i32,
        };
        let zero = core::Scalar::all(0.0);
        let mut img = Mat::new_rows_cols_with_default(ctx.height, ctx.width, core::CV_8UC3, zero)?;
        img.set_to(&ctx.palette.agarose, &core::no_array())?;
        background::draw_grooves(&mut img, &ctx, &scene.grooves)?;
        impurities::draw(&mut img, &ctx, &scene.impurities)?;
        for s in &scene.specimens {
            match &s.body {
                Body::Embryo(e) => embryo::draw(&mut img, &ctx, e)?,
                Body::Larva(l) => larva::draw(&mut img, &ctx, l)?,
            }
        }
        if let Some(tip) = view.needle_tip_rel_axis_um {
            dimple::draw(&mut img, &ctx, camera, tip)?;
        }
        let mut img = optics::blurred(&img, camera.blur_sigma_px(view.focus_error_um))?;
        if let Some(tip) = view.needle_tip_rel_axis_um {
            needle::draw(&mut img, &ctx, camera, tip, view.focus_error_um)?;
        }
        let img = cache.with_noise(cache.illuminated(&img)?, view.noise_seed)?;
        Ok((img, ground_truth(scene, view, &ctx)))
    })
}

fn ground_truth(scene: &Scene, view: &View, ctx: &Ctx) -> GroundTruth {
    let (w, h) = (f64::from(ctx.width), f64::from(ctx.height));
    let inside = |p: [f64; 2]| (0.0..w).contains(&p[0]) && (0.0..h).contains(&p[1]);
    let specimens = scene
        .specimens
        .iter()
        .filter_map(|s| {
            let (yolk_um, radius_um) = s.yolk_um()?;
            let target_px = ctx.map.px_from_dish(yolk_um);
            inside(target_px).then(|| VisibleSpecimen {
                well: s.well,
                kind: s.kind,
                look: s.look(),
                target_px,
                yolk_center_px: target_px,
                yolk_radius_px: ctx.map.px(radius_um),
                body_bbox_px: ctx.map.bbox_px(s.bbox_um()),
            })
        })
        .collect();
    let dead = scene
        .specimens
        .iter()
        .filter(|s| s.yolk_um().is_none())
        .filter_map(|s| {
            let center_px = ctx.map.px_from_dish(s.center_um());
            inside(center_px).then(|| DeadSpecimen {
                well: s.well,
                kind: s.kind,
                center_px,
                body_bbox_px: ctx.map.bbox_px(s.bbox_um()),
            })
        })
        .collect();
    let needle_tip_px = view
        .needle_tip_rel_axis_um
        .map(|t| {
            ctx.map
                .px_from_dish([view.axis_dish_um[0] + t[0], view.axis_dish_um[1] + t[1]])
        })
        .filter(|&p| inside(p));
    GroundTruth {
        specimens,
        dead,
        needle_tip_px,
    }
}
