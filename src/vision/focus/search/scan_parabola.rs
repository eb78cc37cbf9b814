//! A coarse scan then Brent-style safeguarded parabolic refinement along the optical axis
//! (seed 000 III-B): an alternative to the seed's ternary search that needs fewer images and
//! copes with the flat tails of S(z) far from focus.

use super::{FocusSearch, Probe, SearchError, check_range};

/// Settings of [`scan_parabola_search`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ScanParabola {
    /// Evenly spaced samples of the coarse scan, both range ends included (≥ 3).
    pub scan_points: usize,
    /// Most images in all (≥ `scan_points`).
    pub max_images: usize,
    /// Closest spacing of samples and the bracket width to stop at, µm.
    pub tol_um: f64,
}

impl Default for ScanParabola {
    /// 8 scan samples (286 µm apart over 2 mm), 12 images at most, 6 µm tolerance.
    fn default() -> Self {
        Self {
            scan_points: 8,
            max_images: 12,
            tol_um: 6.0,
        }
    }
}

/// How many noise standard deviations above the floor make a sample informative.
const NOISE_K: f64 = 6.0;
/// The golden-section fraction.
const GOLDEN: f64 = 0.381_966_011_250_105;

/// A coarse scan, then Brent-style safeguarded parabolic refinement; an alternative to the
/// ternary search of seed 000 III-B that needs fewer images and copes with flat tails.
///
/// 1. Scan: `scan_points` samples evenly over `[l, h]`. Far from focus S sits on a noise floor;
///    the floor B is the median of the scan without its two highest samples, its noise σ is
///    1.4826 × their median absolute deviation, and a sample is informative when
///    `S − B > 6σ`. The scan step must be below twice the distance over which S rises above
///    the floor (about 2 × 150 µm on the simulated stereoscope).
/// 2. Refine around the best sample b and its neighbours a < b < c: when all three are
///    informative, step to the vertex of the parabola through `(z, (S − B)^(−1/2))`, a
///    transform that makes a squared-Lorentzian peak `B + A/(1 + ((z − z₀)/w)²)²` exactly
///    parabolic (between the σ⁻³ law of blurred edges and the σ⁻⁶ law of blurred fine texture);
///    at a range end the two inner neighbours stand in for the missing one. Otherwise a
///    golden-section step into the wider side (the side with the higher neighbour when they are
///    alike). Steps closer than `tol` to a sample are pushed `tol` away or end the search.
/// 3. Stop when the bracket `[a, c]` is within `2·tol` or after `max_images`; return the last
///    vertex (clamped to the bracket), else the best sample.
pub fn scan_parabola_search<E>(
    l_um: f64,
    h_um: f64,
    settings: &ScanParabola,
    measure: impl FnMut(f64) -> Result<f64, E>,
) -> Result<FocusSearch, SearchError<E>> {
    check_range(l_um, h_um, settings.tol_um)?;
    if settings.scan_points < 3 || settings.max_images < settings.scan_points || l_um >= h_um {
        return Err(SearchError::InvalidParams(format!(
            "{settings:?} on [{l_um}, {h_um}] µm: need ≥ 3 scan points, max_images ≥ scan_points, l < h"
        )));
    }
    let mut probe = Probe {
        measure,
        samples: Vec::new(),
    };
    let n = settings.scan_points;
    for i in 0..n {
        let z = l_um + (h_um - l_um) * i as f64 / (n - 1) as f64;
        probe.at(if i + 1 == n { h_um } else { z })?;
    }
    let floor = Floor::of(&probe.samples);
    let tol = settings.tol_um;
    loop {
        let mut ps = probe.samples.clone();
        ps.sort_by(|p, q| p.0.total_cmp(&q.0));
        let ib = (0..ps.len()).fold(0, |b, i| if ps[i].1 > ps[b].1 { i } else { b });
        let b = ps[ib];
        let lo = if ib > 0 { ps[ib - 1].0 } else { b.0 };
        let hi = ps.get(ib + 1).map_or(b.0, |c| c.0);
        let v = floor.vertex(&ps, ib).map(|v| v.clamp(lo, hi));
        if probe.samples.len() >= settings.max_images || hi - lo <= 2.0 * tol {
            return Ok(probe.finish(v.unwrap_or(b.0), [lo, hi]));
        }
        let wider_right = hi - b.0 > b.0 - lo;
        let x = match v {
            Some(v) => {
                let x = match (v - b.0).abs() < tol {
                    true if wider_right => b.0 + tol,
                    true => b.0 - tol,
                    false => v,
                };
                let nearest = ps
                    .iter()
                    .map(|p| (p.0 - x).abs())
                    .fold(f64::INFINITY, f64::min);
                if nearest < tol / 2.0 {
                    return Ok(probe.finish(v, [lo, hi]));
                }
                x
            }
            None => golden_step(&ps, ib, lo, hi),
        };
        probe.at(x)?;
    }
}

/// A golden-section step from the best sample `ps[ib]` into the wider side of `[lo, hi]`, or
/// towards the higher neighbour when the sides are alike.
fn golden_step(ps: &[(f64, f64)], ib: usize, lo: f64, hi: f64) -> f64 {
    let b = ps[ib].0;
    let right = if ib == 0 {
        true
    } else if ib + 1 == ps.len() {
        false
    } else if hi - b > 1.5 * (b - lo) {
        true
    } else if b - lo > 1.5 * (hi - b) {
        false
    } else {
        ps[ib + 1].1 >= ps[ib - 1].1
    };
    if right {
        b + GOLDEN * (hi - b)
    } else {
        b - GOLDEN * (b - lo)
    }
}

/// The noise floor of S far from focus, estimated from the scan.
struct Floor {
    level: f64,
    threshold: f64,
}

impl Floor {
    fn of(scan: &[(f64, f64)]) -> Self {
        let mut s: Vec<f64> = scan.iter().map(|p| p.1).collect();
        s.sort_by(f64::total_cmp);
        s.truncate(s.len().saturating_sub(2).max(1));
        let level = median(&mut s.clone());
        let mut dev: Vec<f64> = s.iter().map(|v| (v - level).abs()).collect();
        let sigma = (1.4826 * median(&mut dev))
            .max(1e-4 * level.abs())
            .max(1e-12);
        Self {
            level,
            threshold: NOISE_K * sigma,
        }
    }

    fn informative(&self, p: (f64, f64)) -> bool {
        p.1 - self.level > self.threshold
    }

    /// The vertex of the parabola through three informative samples around the best `ps[ib]`
    /// in `(S − B)^(−1/2)`; `None` without three or when the parabola opens the wrong way.
    fn vertex(&self, ps: &[(f64, f64)], ib: usize) -> Option<f64> {
        let pick = |i: Option<usize>| i.and_then(|i| ps.get(i)).copied();
        let triple = if ib == 0 {
            [pick(Some(0)), pick(Some(1)), pick(Some(2))]
        } else if ib + 1 == ps.len() {
            [pick(ib.checked_sub(2)), pick(Some(ib - 1)), pick(Some(ib))]
        } else {
            [pick(Some(ib - 1)), pick(Some(ib)), pick(Some(ib + 1))]
        };
        let mut pts = [(0.0, 0.0); 3];
        for (slot, p) in pts.iter_mut().zip(triple) {
            let p = p.filter(|&p| self.informative(p))?;
            *slot = (p.0, (p.1 - self.level).powf(-0.5));
        }
        parabola_vertex_min(pts)
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    match n {
        0 => 0.0,
        _ if n % 2 == 1 => v[n / 2],
        _ => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// The vertex of the parabola through three points when it opens upwards (a minimum).
fn parabola_vertex_min(p: [(f64, f64); 3]) -> Option<f64> {
    let [(x1, y1), (x2, y2), (x3, y3)] = p;
    let d = (x1 - x2) * (x1 - x3) * (x2 - x3);
    if d == 0.0 {
        return None;
    }
    let a = (x3 * (y2 - y1) + x2 * (y1 - y3) + x1 * (y3 - y2)) / d;
    let b = (x3 * x3 * (y1 - y2) + x2 * x2 * (y3 - y1) + x1 * x1 * (y2 - y3)) / d;
    let v = -b / (2.0 * a);
    (a > 0.0 && v.is_finite()).then_some(v)
}
