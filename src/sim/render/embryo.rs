//! A chorionated embryo as the microscope sees it (seed 001 Fig. 1c; the real images of
//! [`crate::sim::stage`]): the chorion, a thin shell that darkens the perivitelline space a
//! little and its own edge much, and inside it the granular yolk with the embryo at its stage
//! (cell mass, blastoderm, curled body) or a dead mass.

use super::Ctx;
use super::draw::{Layer, add_grain, clip, shaded_disc, tint, translucent};
use super::palette::mix;
use super::{blastoderm, coagulum, curled};
use crate::sim::specimen::{Chorion, Embryo};
use crate::sim::stage::smoothstep;
use crate::sim::stage::{CellMass, Stage};
use opencv::core::{Mat, Rect, Scalar};

/// Draw `e` if any of it is in the frame.
pub(super) fn draw(img: &mut Mat, ctx: &Ctx, e: &Embryo) -> opencv::Result<()> {
    let map = &ctx.map;
    let c = &e.chorion;
    let center = map.px_from_dish(c.center_um);
    let rc = map.px(c.semi_axes_um[0].max(c.semi_axes_um[1]));
    let whole = [
        center[0] - rc,
        center[1] - rc,
        center[0] + rc,
        center[1] + rc,
    ];
    let Some(rect) = clip(whole, 4.0, ctx.width, ctx.height) else {
        return Ok(());
    };
    chorion(img, ctx, c, rect)?;
    match &e.stage {
        Stage::CellMass(cells) => cell_mass(img, ctx, e, cells),
        Stage::Epiboly(b) => {
            yolk(img, ctx, e)?;
            blastoderm::draw(img, ctx, e, b)
        }
        Stage::Curled(body) => {
            yolk(img, ctx, e)?;
            curled::draw(img, ctx, e, body)
        }
        Stage::Dead(mass) => coagulum::draw(img, ctx, e, mass),
    }
}

/// On a dark background a clear shell shows the light it scatters, which is less than what it
/// takes from transmitted light: this fraction of it.
const DARK_FIELD_SCATTER: f64 = 0.4;

/// Light through the chorion shell (Beer–Lambert over the chord through a spherical shell of
/// the chorion's thickness, stretched to its oval): the perivitelline space keeps the chorion's
/// `transmittance`, and its edge, where the line of sight runs along the shell, is a thin dark
/// line (the real images: about 0.72 inside, under 0.5 on the line at 9 µm/px).
fn chorion(img: &mut Mat, ctx: &Ctx, c: &Chorion, rect: Rect) -> opencv::Result<()> {
    let center = ctx.map.px_from_dish(c.center_um);
    let um_per_px = 1.0 / ctx.map.px(1.0);
    let outer = c.mean_radius_um();
    let inner = outer - c.thickness_um;
    let mu = -c.transmittance.ln() / (2.0 * c.thickness_um);
    let (s, k) = c.angle_rad.sin_cos();
    let [a, b] = c.semi_axes_um;
    let radius_um = |x: f64, y: f64| {
        let (dx, dy) = ((x - center[0]) * um_per_px, (y - center[1]) * um_per_px);
        let (u, v) = (k * dx + s * dy, -s * dx + k * dy);
        ((u / a).powi(2) + (v / b).powi(2)).sqrt() * outer
    };
    let path_um = |d: f64| {
        let through_outer = (outer * outer - d * d).max(0.0).sqrt();
        let through_inner = (inner * inner - d * d).max(0.0).sqrt();
        2.0 * (through_outer - through_inner)
    };
    let strength = if ctx.palette.contrast_sign < 0.0 {
        1.0
    } else {
        DARK_FIELD_SCATTER
    };
    let alpha_by_radius: Vec<f64> = (0..=(outer / LUT_STEP_UM).ceil() as usize)
        .map(|i| strength * (1.0 - (-mu * path_um(i as f64 * LUT_STEP_UM)).exp()))
        .collect();
    let alpha_at = |d: f64| {
        alpha_by_radius
            .get((d / LUT_STEP_UM).round() as usize)
            .copied()
            .unwrap_or(0.0)
    };
    let edge_band_um = 2.0 * c.thickness_um + 2.0 * um_per_px;
    tint(img, rect, ctx.palette.shadow, |x, y| {
        let d = radius_um(x, y);
        if (d - outer).abs() < edge_band_um {
            supersampled(|dx, dy| alpha_at(radius_um(x + dx, y + dy)))
        } else {
            alpha_at(d)
        }
    })
}

/// Radius step of the chorion's table of darkening, µm.
const LUT_STEP_UM: f64 = 0.1;

/// Mean of `f` over a 3 × 3 grid within one pixel, for the thin chorion line.
fn supersampled(f: impl Fn(f64, f64) -> f64) -> f64 {
    const STEPS: [f64; 3] = [-1.0 / 3.0, 0.0, 1.0 / 3.0];
    let mut sum = 0.0;
    for dy in STEPS {
        for dx in STEPS {
            sum += f(dx, dy);
        }
    }
    sum / 9.0
}

/// Width of the dark band where the yolk's edge bends the light out of the objective, as a
/// fraction of its radius (the real images' "dark rim", 2–4 px at 9 µm/px, whose outer edge
/// their labels follow), and its darkness at the edge.
const YOLK_RIM: (f64, f64) = (0.1, 0.7);

/// The yolk ball: a shaded disc with its fine granular texture and the dark band of its edge.
pub(super) fn yolk(img: &mut Mat, ctx: &Ctx, e: &Embryo) -> opencv::Result<()> {
    let p = &ctx.palette;
    let c = ctx.map.px_from_dish(e.yolk_center_um);
    let r = ctx.map.px(e.yolk_radius_um);
    let mut layer = Layer {
        mat: img,
        origin: [0.0, 0.0],
    };
    let core = mix(p.yolk, p.chorion_fill, 0.15);
    shaded_disc(&mut layer, c, r, p.yolk_rim, core)?;
    let bbox = [c[0] - r, c[1] - r, c[0] + r, c[1] + r];
    if let Some(rect) = clip(bbox, 0.0, ctx.width, ctx.height) {
        add_grain(
            img,
            rect,
            &ctx.optics.fine_grain,
            e.texture_seed,
            12.0,
            |l| l.circle(c, r - 1.0, Scalar::all(255.0), -1),
        )?;
        let (width, darkness) = YOLK_RIM;
        let band = width * r;
        tint(img, rect, p.shadow, |x, y| {
            let inside = r - (x - c[0]).hypot(y - c[1]);
            if inside >= band {
                return 0.0;
            }
            darkness * smoothstep(-0.7, 0.5, inside) * (1.0 - smoothstep(0.2 * band, band, inside))
        })?;
    }
    Ok(())
}

/// How much light the cell-mass cap takes where it is thickest.
const CELL_MASS_ABSORPTION: f64 = 0.3;

/// Cells piled on the animal pole (seed 001 Fig. 1c): a translucent cap behind the yolk,
/// darker than the perivitelline space, with a few cell boundaries, then the yolk in front.
fn cell_mass(img: &mut Mat, ctx: &Ctx, e: &Embryo, cells: &CellMass) -> opencv::Result<()> {
    let p = &ctx.palette;
    let yolk_px = ctx.map.px_from_dish(e.yolk_center_um);
    let ry = ctx.map.px(e.yolk_radius_um);
    let t = ctx.map.px(cells.thickness_um);
    let pole = [cells.animal_pole_rad.cos(), cells.animal_pole_rad.sin()];
    let cap_center = [
        yolk_px[0] + pole[0] * t / 2.0,
        yolk_px[1] + pole[1] * t / 2.0,
    ];
    let cap_r = ry + t / 2.0;
    let cap_box = [
        cap_center[0] - cap_r,
        cap_center[1] - cap_r,
        cap_center[0] + cap_r,
        cap_center[1] + cap_r,
    ];
    let Some(cap_rect) = clip(cap_box, 2.0, ctx.width, ctx.height) else {
        return yolk(img, ctx, e);
    };
    translucent(img, cap_rect, CELL_MASS_ABSORPTION, |l| {
        l.circle(cap_center, cap_r, p.shadow, -1)
    })?;
    let mut layer = Layer {
        mat: img,
        origin: [0.0, 0.0],
    };
    layer.circle(cap_center, cap_r, mix(p.cell_mass, p.yolk_rim, 0.6), 1)?;
    let boundaries = 1 + (e.texture_seed % 3) as i32;
    for k in 0..boundaries {
        let a = cells.animal_pole_rad + f64::from(k - boundaries / 2) * 0.5;
        let from = [yolk_px[0] + ry * a.cos(), yolk_px[1] + ry * a.sin()];
        let to = [
            cap_center[0] + cap_r * a.cos(),
            cap_center[1] + cap_r * a.sin(),
        ];
        layer.line(from, to, mix(p.cell_mass, p.yolk_rim, 0.5), 1)?;
    }
    let seed = e.texture_seed.rotate_left(17);
    add_grain(img, cap_rect, &ctx.optics.fine_grain, seed, 4.0, |l| {
        l.circle(cap_center, cap_r, Scalar::all(255.0), -1)
    })?;
    yolk(img, ctx, e)
}
