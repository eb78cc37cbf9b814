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
    let sheet = Sheet {
        pole: b.pole,
        margin_cos,
    };
    tint(img, rect, ctx.palette.shadow, |px, py| {
        let (x, y) = ((px - c[0]) * um_per_px, (py - c[1]) * um_per_px);
        let d2 = x * x + y * y;
        if d2 >= outer * outer {
            return 0.0;
        }
        let z_out = (outer * outer - d2).sqrt();
        let z_in = (r * r - d2).max(0.0).sqrt();
        let path = sheet.length_in(x, y, z_in, z_out) + sheet.length_in(x, y, -z_out, -z_in);
        let alpha = 1.0 - (-mu * path).exp();
        alpha * (1.0 + 0.12 * grain.at(px, py))
    })
}

/// The cap of directions within the margin of the animal pole.
struct Sheet {
    pole: [f64; 3],
    margin_cos: f64,
}

impl Sheet {
    /// How far the point (x, y, z) lies inside the cap, by sign: ≥ 0 inside.
    fn inside(&self, x: f64, y: f64, z: f64) -> f64 {
        let along = x * self.pole[0] + y * self.pole[1] + z * self.pole[2];
        along - self.margin_cos * (x * x + y * y + z * z).sqrt()
    }

    /// Length of the line of sight through (x, y) from depth `z0` to `z1` that lies in the cap:
    /// the stretches between the depths where it crosses the margin cone (the roots of
    /// (a + z·p_z)² = cos²·(d² + z²), with a = x·p_x + y·p_y), kept where their middle is inside.
    fn length_in(&self, x: f64, y: f64, z0: f64, z1: f64) -> f64 {
        let (pz, c) = (self.pole[2], self.margin_cos);
        let a = x * self.pole[0] + y * self.pole[1];
        let (qa, qb, qc) = (
            pz * pz - c * c,
            2.0 * a * pz,
            a * a - c * c * (x * x + y * y),
        );
        let mut cuts = [z0, z1, z1, z1];
        let mut n = 1;
        let mut cut = |z: f64| {
            if z0 < z && z < z1 {
                cuts[n] = z;
                n += 1;
            }
        };
        if qa.abs() < 1e-12 {
            if qb.abs() > 1e-12 {
                cut(-qc / qb);
            }
        } else {
            let disc = qb * qb - 4.0 * qa * qc;
            if disc >= 0.0 {
                let root = disc.sqrt();
                cut((-qb - root) / (2.0 * qa));
                cut((-qb + root) / (2.0 * qa));
            }
        }
        cuts[n] = z1;
        cuts[..=n].sort_by(f64::total_cmp);
        cuts[..=n]
            .windows(2)
            .filter(|w| self.inside(x, y, (w[0] + w[1]) / 2.0) >= 0.0)
            .map(|w| w[1] - w[0])
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_length_in_the_cap_matches_fine_sampling() {
        let sheet = Sheet {
            pole: [0.6, -0.48, 0.64],
            margin_cos: -0.2,
        };
        for &(x, y) in &[
            (10.0, 20.0),
            (-250.0, 100.0),
            (300.0, -40.0),
            (-120.0, -310.0),
        ] {
            let (z0, z1) = (-200.0, 250.0);
            let n = 20_000;
            let step = (z1 - z0) / f64::from(n);
            let sampled = (0..n)
                .filter(|&i| sheet.inside(x, y, z0 + (f64::from(i) + 0.5) * step) >= 0.0)
                .count() as f64
                * step;
            let exact = sheet.length_in(x, y, z0, z1);
            assert!(
                (exact - sampled).abs() < 0.1,
                "({x}, {y}): {exact} vs {sampled}"
            );
        }
    }
}
