//! The blastoderm in epiboly (5–10 hpf, [`crate::sim::stage`]): a sheet of cells over the yolk
//! from the animal pole to its margin. In transmitted light it takes a little light where the
//! line of sight crosses it face on (the real 5 hpf image: the covered half a darker gray) and
//! much where it runs along the sheet at the sphere's edge (7, 8 hpf: a dark rim round a
//! lighter yolk disc).

use super::Ctx;
use super::draw::{Grain, clip, tint};
use crate::sim::specimen::Embryo;
use crate::sim::stage::Blastoderm;
use opencv::core::Mat;

/// Fraction of the light a face-on blastoderm lets through.
const FACE_ON_TRANSMITTANCE: f64 = 0.72;

/// Points along each stretch of the line of sight tested for lying in the sheet.
const SAMPLES: usize = 6;

/// Draw the blastoderm of `e` over its yolk (the yolk is drawn already).
pub(super) fn draw(img: &mut Mat, ctx: &Ctx, e: &Embryo, b: &Blastoderm) -> opencv::Result<()> {
    let c = ctx.map.px_from_dish(e.yolk_center_um);
    let um_per_px = 1.0 / ctx.map.px(1.0);
    let r = e.yolk_radius_um;
    let outer = r + b.thickness_um;
    let reach = ctx.map.px(outer);
    let bbox = [c[0] - reach, c[1] - reach, c[0] + reach, c[1] + reach];
    let Some(rect) = clip(bbox, 1.0, ctx.width, ctx.height) else {
        return Ok(());
    };
    let margin_cos = 1.0 - 2.0 * b.coverage;
    let mu = -FACE_ON_TRANSMITTANCE.ln() / b.thickness_um;
    let grain = Grain::new(&ctx.optics.coarse_grain, e.texture_seed.rotate_left(7));
    let covered = |x: f64, y: f64, z: f64| {
        let n = (x * x + y * y + z * z).sqrt().max(1e-9);
        (x * b.pole[0] + y * b.pole[1] + z * b.pole[2]) / n >= margin_cos
    };
    let in_sheet = |x: f64, y: f64, z0: f64, z1: f64| {
        let hits = (0..SAMPLES)
            .filter(|&i| covered(x, y, z0 + (z1 - z0) * (i as f64 + 0.5) / SAMPLES as f64))
            .count();
        (z1 - z0) * hits as f64 / SAMPLES as f64
    };
    tint(img, rect, ctx.palette.shadow, |px, py| {
        let (x, y) = ((px - c[0]) * um_per_px, (py - c[1]) * um_per_px);
        let d2 = x * x + y * y;
        if d2 >= outer * outer {
            return 0.0;
        }
        let z_out = (outer * outer - d2).sqrt();
        let z_in = (r * r - d2).max(0.0).sqrt();
        let path = in_sheet(x, y, z_in, z_out) + in_sheet(x, y, -z_out, -z_in);
        let alpha = 1.0 - (-mu * path).exp();
        alpha * (1.0 + 0.12 * grain.at(px, py))
    })
}
