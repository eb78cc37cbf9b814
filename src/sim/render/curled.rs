//! The body curled round the yolk, somites to prim (11–48 hpf, [`crate::sim::stage`]), as the
//! real images show it: a tapered tube of tissue, darker than the perivitelline space, lying
//! along the yolk's rim and over part of it, with somite chevrons and the notochord; the head
//! wider and darker, with eyes that pigment from about 24 hpf; the trunk moving out to the
//! chorion wall as it lengthens, and melanophores from about 25 hpf.

use super::Ctx;
use super::draw::{Layer, add_grain, around, around_disc, translucent};
use super::palette::mix;
use crate::sim::specimen::Embryo;
use crate::sim::stage::{CurledBody, smoothstep};
use opencv::core::{Mat, Scalar};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Stations along the body from the head (index 0) to the tail tip.
const STATIONS: usize = 96;

/// One station of the body's centre line, in dish µm.
#[derive(Clone, Copy)]
struct Station {
    /// Centre-line point.
    at_um: [f64; 2],
    /// Unit vector across the body, pointing away from the yolk.
    across: [f64; 2],
    /// Half-width of the body here.
    half_um: f64,
}

impl Station {
    /// The point `lateral` half-widths across the body (−1 the yolk side, +1 the outer side).
    fn side(&self, lateral: f64) -> [f64; 2] {
        let d = lateral * self.half_um;
        [
            self.at_um[0] + d * self.across[0],
            self.at_um[1] + d * self.across[1],
        ]
    }
}

/// Half-width in µm at `u` (0 head … 1 tail tip): a wide head, the trunk, a tapering tail
/// ending in a round tail bud before about 18 hpf.
fn half_width_um(e: &Embryo, b: &CurledBody, u: f64) -> f64 {
    let (h, t) = (b.head_width_um / 2.0, b.trunk_width_um / 2.0);
    let tail = t * (0.2 + 0.4 * (1.0 - smoothstep(15.0, 19.0, e.hpf)));
    let knots = [
        (0.0, 0.55 * h),
        (0.05, h),
        (0.11, 0.9 * h),
        (0.19, t),
        (0.55, 0.9 * t),
        (0.85, 0.6 * t),
        (1.0, tail),
    ];
    let i = knots
        .partition_point(|k| k.0 <= u)
        .clamp(1, knots.len() - 1);
    let (a, z) = (knots[i - 1], knots[i]);
    a.1 + (z.1 - a.1) * ((u - a.0) / (z.0 - a.0)).clamp(0.0, 1.0)
}

/// The centre line: round the yolk from the head, hugging its rim with part of the width over
/// it, then moving out toward the chorion wall by `outward`, never through the wall.
fn stations(e: &Embryo, b: &CurledBody) -> Vec<Station> {
    let y = e.yolk_center_um;
    let ry = e.yolk_radius_um;
    (0..STATIONS)
        .map(|i| {
            let u = i as f64 / (STATIONS - 1) as f64;
            let psi = b.head_rad - b.turn * b.sweep_rad * u;
            let half_um = half_width_um(e, b, u);
            let hug = ry + half_um * (1.0 - 2.0 * b.rim_overlap);
            let wall = e.chorion.distance_to_wall_um(y, psi) - half_um - 5.0;
            let out = b.outward * smoothstep(0.06, 0.4, u);
            let rho = (hug + out * (wall - hug).max(0.0)).min(wall.max(ry));
            let across = [psi.cos(), psi.sin()];
            Station {
                at_um: [y[0] + rho * across[0], y[1] + rho * across[1]],
                across,
                half_um,
            }
        })
        .collect()
}

/// The outline of stations `from..to` as a closed polygon in px, `width` of the half-width.
fn band(ctx: &Ctx, s: &[Station], from: usize, to: usize, width: f64) -> Vec<[f64; 2]> {
    let part = &s[from..to.min(s.len())];
    let inner = part.iter().map(|st| ctx.map.px_from_dish(st.side(-width)));
    let outer = part
        .iter()
        .rev()
        .map(|st| ctx.map.px_from_dish(st.side(width)));
    inner.chain(outer).collect()
}

/// The whole body's outline in px with round head and tail ends.
fn rounded_outline(ctx: &Ctx, s: &[Station]) -> Vec<[f64; 2]> {
    let cap = |end: Station, next: Station| -> Vec<[f64; 2]> {
        let forward = [end.at_um[0] - next.at_um[0], end.at_um[1] - next.at_um[1]];
        let len = forward[0].hypot(forward[1]).max(1e-9);
        let forward = [forward[0] / len, forward[1] / len];
        (1..12)
            .map(|k| {
                let a = std::f64::consts::PI * f64::from(k) / 12.0;
                let (across, ahead) = (-a.cos() * end.half_um, a.sin() * end.half_um);
                ctx.map.px_from_dish([
                    end.at_um[0] + across * end.across[0] + ahead * forward[0],
                    end.at_um[1] + across * end.across[1] + ahead * forward[1],
                ])
            })
            .collect()
    };
    let inner = s.iter().map(|st| ctx.map.px_from_dish(st.side(-1.0)));
    let outer = s.iter().rev().map(|st| ctx.map.px_from_dish(st.side(1.0)));
    let n = s.len();
    let tail_cap = cap(s[n - 1], s[n - 2]);
    let head_cap = cap(s[0], s[1]).into_iter().rev();
    inner.chain(tail_cap).chain(outer).chain(head_cap).collect()
}

/// Draw the body of `e`. The yolk is drawn already; the epidermis that has covered it since the
/// end of epiboly darkens it a little.
pub(super) fn draw(img: &mut Mat, ctx: &Ctx, e: &Embryo, b: &CurledBody) -> opencv::Result<()> {
    let p = &ctx.palette;
    let s = stations(e, b);
    let outline = rounded_outline(ctx, &s);
    let head_end = STATIONS * 16 / 100;
    let head = band(ctx, &s, 0, head_end, 0.95);
    let (yolk, ry) = (
        ctx.map.px_from_dish(e.yolk_center_um),
        ctx.map.px(e.yolk_radius_um),
    );
    if let Some(rect) = around_disc(yolk, ry, 2.0, ctx.width, ctx.height) {
        translucent(img, rect, 0.12, |l| l.circle(yolk, ry, p.shadow, -1))?;
    }
    let Some(rect) = around(&outline, 4.0, ctx.width, ctx.height) else {
        return Ok(());
    };
    translucent(img, rect, 0.45, |l| l.fill(&outline, p.shadow))?;
    translucent(img, rect, 0.3, |l| l.fill(&head, p.shadow))?;
    add_grain(
        img,
        rect,
        &ctx.optics.coarse_grain,
        e.texture_seed.rotate_left(11),
        5.0,
        |l| l.fill(&outline, Scalar::all(255.0)),
    )?;
    let trunk_from = STATIONS * 18 / 100;
    let notochord = band(ctx, &s, trunk_from, STATIONS * 95 / 100, 0.12);
    translucent(img, rect, 0.25, |l| l.fill(&notochord, p.notochord))?;
    somites(img, ctx, b, &s[trunk_from..])?;
    let edge = ctx.map.px(6.0).round().max(1.0) as i32;
    translucent(img, rect, 0.5, |l| {
        l.polyline(&outline, true, p.shadow, edge)
    })?;
    eyes(img, ctx, b, &s)?;
    melanophores(img, ctx, e, b, &s)
}

/// Chevron boundaries of the somites formed so far, head end first.
fn somites(img: &mut Mat, ctx: &Ctx, b: &CurledBody, trunk: &[Station]) -> opencv::Result<()> {
    let mut layer = Layer {
        mat: img,
        origin: [0.0, 0.0],
    };
    let color = mix(ctx.palette.body_edge, ctx.palette.shadow, 0.3);
    let span = (trunk.len() as f64 * (f64::from(b.somites) / 32.0).min(0.85)) as usize;
    let n = b.somites.max(1) as usize;
    for k in 1..n {
        let i = k * span / n;
        let (Some(at), Some(ahead)) = (trunk.get(i), trunk.get(i.saturating_sub(1))) else {
            continue;
        };
        let pts = [
            ctx.map.px_from_dish(at.side(-0.85)),
            ctx.map.px_from_dish(ahead.side(0.0)),
            ctx.map.px_from_dish(at.side(0.85)),
        ];
        layer.polyline(&pts, false, color, 1)?;
    }
    Ok(())
}

/// The eyes near the front of the head: a faint optic vesicle early, darker with pigment.
fn eyes(img: &mut Mat, ctx: &Ctx, b: &CurledBody, s: &[Station]) -> opencv::Result<()> {
    if b.eye_radius_um <= 0.0 {
        return Ok(());
    }
    let p = &ctx.palette;
    let at = s[STATIONS * 6 / 100];
    let along = [-at.across[1], at.across[0]];
    let angle = along[1].atan2(along[0]).to_degrees();
    let r = ctx.map.px(b.eye_radius_um);
    let laterals: &[f64] = if b.two_eyes { &[-0.5, 0.5] } else { &[0.1] };
    for &lateral in laterals {
        let c = ctx.map.px_from_dish(at.side(lateral));
        let axes = [r, 0.85 * r];
        let dark = 0.2 + 0.75 * b.eye_pigment;
        let Some(rect) = around_disc(c, r, 3.0, ctx.width, ctx.height) else {
            continue;
        };
        translucent(img, rect, dark, |l| l.ellipse(c, axes, angle, p.eye, -1))?;
        translucent(img, rect, 0.4, |l| l.ellipse(c, axes, angle, p.shadow, 1))?;
        if b.eye_pigment > 0.5 {
            let lens = mix(p.eye, p.lens, 0.5);
            translucent(img, rect, 0.6, |l| l.circle(c, 0.28 * r, lens, -1))?;
        }
    }
    Ok(())
}

/// Dendritic melanophores along the trunk, and from about 32 hpf some on the yolk.
fn melanophores(
    img: &mut Mat,
    ctx: &Ctx,
    e: &Embryo,
    b: &CurledBody,
    s: &[Station],
) -> opencv::Result<()> {
    let p = &ctx.palette;
    let mut layer = Layer {
        mat: img,
        origin: [0.0, 0.0],
    };
    let mut rng = ChaCha8Rng::seed_from_u64(e.texture_seed.rotate_left(23));
    let on_yolk = smoothstep(30.0, 36.0, e.hpf) * 0.25;
    for _ in 0..b.melanophores {
        let c_um = if rng.random::<f64>() < on_yolk {
            let a = rng.random_range(0.0..std::f64::consts::TAU);
            let d = e.yolk_radius_um * 0.85 * rng.random::<f64>().sqrt();
            [
                e.yolk_center_um[0] + d * a.cos(),
                e.yolk_center_um[1] + d * a.sin(),
            ]
        } else {
            let st = s[rng.random_range(STATIONS * 15 / 100..STATIONS * 95 / 100)];
            st.side(rng.random_range(-0.8..0.8))
        };
        let c = ctx.map.px_from_dish(c_um);
        let color = mix(p.body, p.pigment, rng.random_range(0.5..0.9));
        layer.circle(c, ctx.map.px(rng.random_range(5.0..10.0)), color, -1)?;
        for _ in 0..rng.random_range(2..5) {
            let a = rng.random_range(0.0..std::f64::consts::TAU);
            let d = ctx.map.px(rng.random_range(10.0..25.0));
            layer.line(c, [c[0] + d * a.cos(), c[1] + d * a.sin()], color, 1)?;
        }
    }
    Ok(())
}
