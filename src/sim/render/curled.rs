//! The body curled round the yolk, somites to prim (11–48 hpf, [`crate::sim::stage`]), as the
//! real images show it: a tapered tube of tissue, darker than the perivitelline space, lying
//! along the yolk's rim and over part of it, with somite chevrons and the notochord; the head
//! wider and darker, with eyes that pigment from about 24 hpf; the trunk moving out to the
//! chorion wall as it lengthens, and melanophores from about 25 hpf.

use super::Ctx;
use super::draw::{Layer, add_grain, translucent};
use super::palette::mix;
use crate::sim::specimen::Embryo;
use crate::sim::stage::{CurledBody, smoothstep};
use opencv::core::{Mat, Rect, Scalar};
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
    let tail = t * (0.12 + 0.45 * (1.0 - smoothstep(15.0, 19.0, e.hpf)));
    let knots = [
        (0.0, 0.55 * h),
        (0.05, h),
        (0.11, 0.9 * h),
        (0.19, t),
        (0.55, 0.85 * t),
        (0.85, 0.45 * t),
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

/// Draw the body of `e` (its yolk is drawn already) within `rect`, the chorion's part of the frame.
pub(super) fn draw(
    img: &mut Mat,
    ctx: &Ctx,
    e: &Embryo,
    b: &CurledBody,
    rect: Rect,
) -> opencv::Result<()> {
    let p = &ctx.palette;
    let s = stations(e, b);
    let outline = band(ctx, &s, 0, STATIONS, 1.0);
    let head_end = STATIONS * 16 / 100;
    let head = band(ctx, &s, 0, head_end, 0.95);
    translucent(img, rect, 0.32, |l| l.fill(&outline, p.shadow))?;
    translucent(img, rect, 0.22, |l| l.fill(&head, p.shadow))?;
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
    let mut layer = Layer {
        mat: img,
        origin: [0.0, 0.0],
    };
    somites(&mut layer, ctx, b, &s[trunk_from..])?;
    let edge = mix(p.body_edge, p.shadow, 0.5);
    layer.polyline(&outline, true, edge, 1)?;
    eyes(&mut layer, ctx, b, &s)?;
    melanophores(&mut layer, ctx, e, b, &s)
}

/// Chevron boundaries of the somites formed so far, head end first.
fn somites(layer: &mut Layer, ctx: &Ctx, b: &CurledBody, trunk: &[Station]) -> opencv::Result<()> {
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

/// The eyes near the front of the head: a clear optic vesicle early, darker with pigment.
fn eyes(layer: &mut Layer, ctx: &Ctx, b: &CurledBody, s: &[Station]) -> opencv::Result<()> {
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
        let fill = mix(mix(p.body, p.shadow, 0.35), p.eye, b.eye_pigment);
        layer.ellipse(c, [r, 0.85 * r], angle, fill, -1)?;
        layer.ellipse(c, [r, 0.85 * r], angle, mix(p.body_edge, p.shadow, 0.4), 1)?;
        if b.eye_pigment > 0.5 {
            layer.circle(c, 0.3 * r, p.lens, -1)?;
        }
    }
    Ok(())
}

/// Dendritic melanophores along the trunk, and from about 32 hpf some on the yolk.
fn melanophores(
    layer: &mut Layer,
    ctx: &Ctx,
    e: &Embryo,
    b: &CurledBody,
    s: &[Station],
) -> opencv::Result<()> {
    let p = &ctx.palette;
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
        layer.circle(c, ctx.map.px(rng.random_range(3.0..6.5)), color, -1)?;
        for _ in 0..rng.random_range(2..5) {
            let a = rng.random_range(0.0..std::f64::consts::TAU);
            let d = ctx.map.px(rng.random_range(6.0..16.0));
            layer.line(c, [c[0] + d * a.cos(), c[1] + d * a.sin()], color, 1)?;
        }
    }
    Ok(())
}
