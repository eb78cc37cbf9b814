//! A dead, coagulated embryo ([`crate::sim::stage`], the real 33 hpf image): an opaque,
//! irregular, granular mass, gray to dark, filling much of the chorion, with darker clumps, at
//! times a pale lobe budding from it, and granules of debris in the rest of the chorion. It has
//! no round yolk edge.

use super::Ctx;
use super::draw::{Layer, add_grain, around, around_disc, translucent};
use super::palette::mix;
use crate::sim::specimen::Embryo;
use crate::sim::stage::Coagulum;
use opencv::core::{Mat, Scalar};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::TAU;

/// Points on the outline of the mass.
const OUTLINE_POINTS: usize = 120;

/// Dish point of the mass's outline at polar angle `phi` scaled by `scale`.
fn outline_um(e: &Embryo, m: &Coagulum, phi: f64, scale: f64) -> [f64; 2] {
    let wobble: f64 = m
        .harmonics
        .iter()
        .enumerate()
        .map(|(i, (amp, phase))| amp * ((i as f64 + 2.0) * phi + phase).cos())
        .sum();
    let r = e.yolk_radius_um * (1.0 + wobble) * scale;
    let stretch = m.elongation.sqrt();
    let (u, v) = (r * stretch * phi.cos(), r / stretch * phi.sin());
    let (s, c) = m.angle_rad.sin_cos();
    [
        e.yolk_center_um[0] + c * u - s * v,
        e.yolk_center_um[1] + s * u + c * v,
    ]
}

/// Draw the mass of `e` and the debris round it.
pub(super) fn draw(img: &mut Mat, ctx: &Ctx, e: &Embryo, m: &Coagulum) -> opencv::Result<()> {
    let p = &ctx.palette;
    let mut rng = ChaCha8Rng::seed_from_u64(e.texture_seed);
    granules(img, ctx, e, m, &mut rng)?;
    let outline: Vec<[f64; 2]> = (0..OUTLINE_POINTS)
        .map(|i| {
            let phi = TAU * i as f64 / OUTLINE_POINTS as f64;
            ctx.map.px_from_dish(outline_um(e, m, phi, 1.0))
        })
        .collect();
    let Some(rect) = around(&outline, 4.0, ctx.width, ctx.height) else {
        return Ok(());
    };
    translucent(img, rect, m.opacity, |l| l.fill(&outline, p.shadow))?;
    for _ in 0..rng.random_range(5..10) {
        let phi = rng.random_range(0.0..TAU);
        let at = outline_um(e, m, phi, rng.random_range(0.0..0.6));
        let r = e.yolk_radius_um * rng.random_range(0.15..0.35);
        let axes = [ctx.map.px(r), ctx.map.px(r * rng.random_range(0.5..1.0))];
        let angle = rng.random_range(0.0..180.0);
        let c = ctx.map.px_from_dish(at);
        let alpha = rng.random_range(0.2..0.5);
        let Some(clump) = around_disc(c, axes[0], 2.0, ctx.width, ctx.height) else {
            continue;
        };
        translucent(img, clump, alpha, |l| {
            l.ellipse(c, axes, angle, p.shadow, -1)
        })?;
    }
    if let Some((phi, size)) = m.pale_lobe {
        let at = ctx.map.px_from_dish(outline_um(e, m, phi, 0.95));
        let r = ctx.map.px(e.yolk_radius_um * size);
        let pale = mix(p.chorion_fill, p.shadow, 0.3);
        if let Some(lobe) = around_disc(at, r, 2.0, ctx.width, ctx.height) {
            translucent(img, lobe, 0.8, |l| l.circle(at, r, pale, -1))?;
        }
        let mut layer = Layer {
            mat: img,
            origin: [0.0, 0.0],
        };
        layer.circle(at, r, mix(p.body_edge, p.shadow, 0.5), 1)?;
    }
    let coarse = &ctx.optics.coarse_grain;
    add_grain(img, rect, coarse, e.texture_seed, 16.0, |l| {
        l.fill(&outline, Scalar::all(255.0))
    })?;
    let fine = &ctx.optics.fine_grain;
    add_grain(img, rect, fine, e.texture_seed.rotate_left(5), 10.0, |l| {
        l.fill(&outline, Scalar::all(255.0))
    })
}

/// Specks of debris in the chorion, denser on one side.
fn granules(
    img: &mut Mat,
    ctx: &Ctx,
    e: &Embryo,
    m: &Coagulum,
    rng: &mut ChaCha8Rng,
) -> opencv::Result<()> {
    let p = &ctx.palette;
    let c = &e.chorion;
    let inner = c.semi_axes_um[0].min(c.semi_axes_um[1]) - c.thickness_um - 10.0;
    let dense = rng.random_range(0.0..TAU);
    let mut layer = Layer {
        mat: img,
        origin: [0.0, 0.0],
    };
    for _ in 0..m.granules {
        let a = dense + rng.random_range(-1.0..1.0) * rng.random_range(0.5..std::f64::consts::PI);
        let d = inner * rng.random::<f64>().sqrt();
        let at = [c.center_um[0] + d * a.cos(), c.center_um[1] + d * a.sin()];
        let color = mix(p.chorion_fill, p.shadow, rng.random_range(0.4..0.8));
        let r = ctx.map.px(rng.random_range(4.0..12.0));
        layer.circle(ctx.map.px_from_dish(at), r, color, -1)?;
    }
    Ok(())
}
