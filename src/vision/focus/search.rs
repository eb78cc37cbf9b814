//! Searches along the optical axis for the z that maximizes the focus score S(z) (seed 000
//! III-B). Each search is generic over a measurement `FnMut(z_um) -> Result<S, E>` that moves,
//! grabs one image and scores it, so the same code runs on the rig, on the simulated stereoscope
//! and on analytic curves in tests.

use thiserror::Error;

/// The outcome of a focus search.
#[derive(Clone, Debug, PartialEq)]
pub struct FocusSearch {
    /// The z the search picked, µm.
    pub best_z_um: f64,
    /// Images taken (one per measurement).
    pub images: usize,
    /// Every measurement `(z_um, S)` in the order taken, for a live S(z) plot.
    pub samples: Vec<(f64, f64)>,
    /// The final bracket `[low, high]` in µm in which the search located the peak.
    pub bracket_um: [f64; 2],
}

/// Why a focus search stopped without a result.
#[derive(Debug, Error)]
pub enum SearchError<E> {
    /// The range, tolerance or budget is unusable.
    #[error("focus search: invalid parameters: {0}")]
    InvalidParams(String),
    /// The measurement returned a score that is not a finite number.
    #[error("focus search: the focus score at z = {z_um:.1} µm is {score}, not a finite number")]
    NotFinite {
        /// Where it was measured, µm.
        z_um: f64,
        /// What the measurement returned.
        score: f64,
    },
    /// The measurement itself failed (a move, a grab, the score).
    #[error("focus search: measuring at z = {z_um:.1} µm failed: {source}")]
    Measure {
        /// Where the measurement was asked for, µm.
        z_um: f64,
        /// The measurement's own error.
        source: E,
    },
}

/// Runs the measurement and keeps every sample in order.
struct Probe<F> {
    measure: F,
    samples: Vec<(f64, f64)>,
}

impl<F> Probe<F> {
    fn at<E>(&mut self, z_um: f64) -> Result<f64, SearchError<E>>
    where
        F: FnMut(f64) -> Result<f64, E>,
    {
        let score = (self.measure)(z_um).map_err(|source| SearchError::Measure { z_um, source })?;
        if !score.is_finite() {
            return Err(SearchError::NotFinite { z_um, score });
        }
        self.samples.push((z_um, score));
        Ok(score)
    }

    /// S at exactly `z_um` if measured already, else a new measurement.
    fn at_or_known<E>(&mut self, z_um: f64) -> Result<f64, SearchError<E>>
    where
        F: FnMut(f64) -> Result<f64, E>,
    {
        match self
            .samples
            .iter()
            .find(|(z, _)| z.to_bits() == z_um.to_bits())
        {
            Some(&(_, s)) => Ok(s),
            None => self.at(z_um),
        }
    }

    fn finish(self, best_z_um: f64, bracket_um: [f64; 2]) -> FocusSearch {
        FocusSearch {
            best_z_um,
            images: self.samples.len(),
            samples: self.samples,
            bracket_um,
        }
    }
}

fn check_range<E>(l_um: f64, h_um: f64, tol_um: f64) -> Result<(), SearchError<E>> {
    if l_um.is_finite() && h_um.is_finite() && l_um <= h_um && tol_um > 0.0 {
        return Ok(());
    }
    Err(SearchError::InvalidParams(format!(
        "range [{l_um}, {h_um}] µm with tolerance {tol_um} µm: need finite l ≤ h and tolerance > 0"
    )))
}

/// The ternary search of seed 000 III-B, exactly as written: while `|h − l| > ε`, set
/// `m1 = l + (h − l)/3`, `m2 = h − (h − l)/3`, measure S(m1) and S(m2) (two images per
/// iteration, none reused: the thirds of one iteration never coincide with the next's), and set
/// `(l, h) ← (m1, h)` if `S(m1) < S(m2)`, else `(l, h) ← (l, m2)`; then return the argmax of S
/// over `{l, m1, m2, h}` (the last iteration's m1 and m2). Our reading: S is a function of z, so
/// S(l) and S(h) at the end reuse the value measured there when l or h is an earlier m1 or m2,
/// and only an original end of the range that was never measured costs an image. With
/// `|h − l| ≤ ε` from the start the candidates are {l, h}. Finds the peak within ε when S is
/// unimodal and each comparison is right; where S is flat (far from focus, at the noise floor)
/// a comparison is a coin toss and the bracket can lose the peak.
pub fn ternary_search<E>(
    l_um: f64,
    h_um: f64,
    eps_um: f64,
    measure: impl FnMut(f64) -> Result<f64, E>,
) -> Result<FocusSearch, SearchError<E>> {
    check_range(l_um, h_um, eps_um)?;
    let mut probe = Probe {
        measure,
        samples: Vec::new(),
    };
    let (mut l, mut h) = (l_um, h_um);
    let mut last = Vec::new();
    while (h - l).abs() > eps_um {
        let (m1, m2) = (l + (h - l) / 3.0, h - (h - l) / 3.0);
        if !(l < m1 && m1 < m2 && m2 < h) {
            break; // the interval cannot shrink further in f64
        }
        let (s1, s2) = (probe.at(m1)?, probe.at(m2)?);
        if s1 < s2 {
            l = m1;
        } else {
            h = m2;
        }
        last = vec![(m1, s1), (m2, s2)];
    }
    let sl = probe.at_or_known(l)?;
    let sh = probe.at_or_known(h)?;
    let candidates = [(l, sl)].into_iter().chain(last).chain([(h, sh)]);
    let best = candidates.fold((l, sl), |b, c| if c.1 > b.1 { c } else { b });
    Ok(probe.finish(best.0, [l, h]))
}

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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use std::convert::Infallible;

    fn gaussian(z0: f64, w: f64) -> impl Fn(f64) -> f64 {
        move |z| 100.0 + 50.0 * (-(z - z0).powi(2) / (2.0 * w * w)).exp()
    }

    fn lorentzian(z0: f64, w: f64, p: i32) -> impl Fn(f64) -> f64 {
        move |z| 137.0 + 300.0 / (1.0 + ((z - z0) / w).powi(2)).powi(p)
    }

    /// A measurement of `f` with Gaussian noise of `sd` (Box-Muller).
    fn noisy(
        f: impl Fn(f64) -> f64,
        sd: f64,
        rng: &mut ChaCha8Rng,
    ) -> impl FnMut(f64) -> Result<f64, Infallible> {
        move |z| {
            let (u, v): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
            Ok(f(z) + sd * (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos())
        }
    }

    #[test]
    fn ternary_follows_the_seed_and_counts_images() {
        let f = gaussian(123.0, 200.0);
        let r = ternary_search(-1000.0, 1000.0, 10.0, |z| Ok::<_, Infallible>(f(z))).unwrap();
        // 2000 · (2/3)^n ≤ 10 first at n = 14: 28 images, both ends moved off the range ends.
        assert_eq!(r.images, 28);
        assert_eq!(r.samples.len(), r.images);
        assert!((r.samples[0].0 - (-1000.0 / 3.0)).abs() < 1e-9);
        assert!((r.samples[1].0 - 1000.0 / 3.0).abs() < 1e-9);
        assert!(r.bracket_um[1] - r.bracket_um[0] <= 10.0);
        assert!((r.best_z_um - 123.0).abs() <= 10.0, "{r:?}");
        // The peak at the low end: l never moves, so S(l) costs one more image.
        let g = gaussian(-1000.0, 200.0);
        let r = ternary_search(-1000.0, 1000.0, 10.0, |z| Ok::<_, Infallible>(g(z))).unwrap();
        assert_eq!(r.images, 29);
        assert_eq!(r.best_z_um, -1000.0);
        // Nothing to narrow: only the two ends.
        let r = ternary_search(0.0, 5.0, 10.0, |z| Ok::<_, Infallible>(g(z))).unwrap();
        assert_eq!((r.images, r.best_z_um), (2, 0.0));
    }

    #[test]
    fn ternary_loses_the_peak_where_the_curve_is_flat() {
        // A narrow peak far from the first thirds: S(m1) = S(m2) on the floor, so the seed's
        // rule keeps (l, m2) and drops the peak near h.
        let f = lorentzian(900.0, 30.0, 3);
        let flat = |z: f64| Ok::<_, Infallible>((f(z) * 100.0).round() / 100.0);
        let r = ternary_search(-1000.0, 1000.0, 10.0, flat).unwrap();
        assert!((r.best_z_um - 900.0).abs() > 100.0, "{r:?}");
        let r = scan_parabola_search(-1000.0, 1000.0, &ScanParabola::default(), flat).unwrap();
        assert!((r.best_z_um - 900.0).abs() <= 10.0, "{r:?}");
    }

    fn worst_error(
        f: impl Fn(f64, &mut ChaCha8Rng) -> (f64, FocusSearch),
        trials: usize,
    ) -> (f64, usize) {
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        let (mut err, mut images) = (0.0f64, 0);
        for _ in 0..trials {
            let (z0, r) = f(rng.random_range(-1000.0..=1000.0), &mut rng);
            err = err.max((r.best_z_um - z0).abs());
            images = images.max(r.images);
        }
        (err, images)
    }

    #[test]
    fn scan_parabola_finds_noisy_analytic_peaks_with_few_images() {
        let s = ScanParabola::default();
        let cases = [
            ("gaussian w 60", 60.0, None, 0.2),
            ("lorentzian w 40", 40.0, Some(1), 0.3),
            ("lorentzian³ w 60", 60.0, Some(3), 0.2),
        ];
        for (name, w, power, sd) in cases {
            let (err, images) = worst_error(
                |z0, rng| {
                    let mut rng = ChaCha8Rng::seed_from_u64(rng.random());
                    let r = match power {
                        None => {
                            let m = noisy(gaussian(z0, w), sd, &mut rng);
                            scan_parabola_search(-1000.0, 1000.0, &s, m)
                        }
                        Some(p) => {
                            let m = noisy(lorentzian(z0, w, p), sd, &mut rng);
                            scan_parabola_search(-1000.0, 1000.0, &s, m)
                        }
                    };
                    (z0, r.unwrap())
                },
                200,
            );
            assert!(
                err <= 10.0 && images <= 12,
                "{name}: worst error {err} µm, {images} images"
            );
        }
    }

    #[test]
    fn scan_parabola_handles_a_peak_at_or_beyond_the_range_end() {
        let s = ScanParabola::default();
        for (z0, expect) in [
            (1000.0, 1000.0),
            (-1000.0, -1000.0),
            (1100.0, 1000.0),
            (-985.0, -985.0),
        ] {
            let mut rng = ChaCha8Rng::seed_from_u64(7);
            let r = scan_parabola_search(
                -1000.0,
                1000.0,
                &s,
                noisy(lorentzian(z0, 60.0, 3), 0.2, &mut rng),
            )
            .unwrap();
            assert!((r.best_z_um - expect).abs() <= 10.0, "peak at {z0}: {r:?}");
            assert!(r.images <= 12 && r.samples.iter().all(|p| (-1000.0..=1000.0).contains(&p.0)));
        }
    }

    #[test]
    fn errors_name_the_cause() {
        let s = ScanParabola::default();
        let ok = |_: f64| Ok::<_, Infallible>(1.0);
        assert!(matches!(
            ternary_search(1.0, 0.0, 1.0, ok),
            Err(SearchError::InvalidParams(_))
        ));
        assert!(matches!(
            ternary_search(0.0, 1.0, 0.0, ok),
            Err(SearchError::InvalidParams(_))
        ));
        let few = ScanParabola {
            scan_points: 2,
            ..s
        };
        assert!(matches!(
            scan_parabola_search(0.0, 1.0, &few, ok),
            Err(SearchError::InvalidParams(_))
        ));
        let nan = |_: f64| Ok::<_, Infallible>(f64::NAN);
        assert!(matches!(
            scan_parabola_search(0.0, 1.0, &s, nan),
            Err(SearchError::NotFinite { .. })
        ));
        let fail = |z: f64| if z > 0.5 { Err("grab failed") } else { Ok(1.0) };
        let e = ternary_search(0.0, 1.0, 0.1, fail).unwrap_err();
        assert!(
            matches!(
                e,
                SearchError::Measure {
                    source: "grab failed",
                    ..
                }
            ),
            "{e}"
        );
    }
}
