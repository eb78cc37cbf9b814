//! Holding the tip estimate for about a second (seed 000 III-D: "maintain the estimate for
//! ~1 s to stabilize and reject outliers"): the sightings of the last second are kept; those
//! farther than a few robust σ (at least a few px) from their coordinate-wise median are
//! rejected, and the rest are averaged.

use super::TipSighting;
use std::collections::VecDeque;

/// A stabilised tip.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StableTip {
    /// Mean of the inlying sightings, px.
    pub tip_px: [f64; 2],
    /// Sightings averaged.
    pub inliers: usize,
    /// Sightings rejected as outliers.
    pub outliers: usize,
    /// Spread (rms distance from the mean) of the inliers, px.
    pub spread_px: f64,
}

/// The sightings of the last `window_s` seconds (seed 000 III-D).
#[derive(Clone, Debug)]
pub struct TipStabiliser {
    window_s: f64,
    min_sightings: usize,
    sightings: VecDeque<(f64, [f64; 2])>,
}

impl Default for TipStabiliser {
    /// A 1 s window; at least 5 sightings before a tip is given.
    fn default() -> Self {
        Self::new(1.0, 5)
    }
}

/// Outliers lie beyond this many robust σ from the median…
const OUTLIER_SIGMAS: f64 = 3.0;
/// …and at least this many px from it.
const OUTLIER_FLOOR_PX: f64 = 4.0;
/// The window stretches to at most this many windows to hold `min_sightings`.
pub const MAX_STRETCH: f64 = 3.0;

impl TipStabiliser {
    /// Keep `window_s` seconds of sightings; give a tip once `min_sightings` are in.
    pub fn new(window_s: f64, min_sightings: usize) -> Self {
        Self {
            window_s,
            min_sightings: min_sightings.max(1),
            sightings: VecDeque::new(),
        }
    }

    /// Forget every sighting (the pipette or the view moved).
    pub fn clear(&mut self) {
        self.sightings.clear();
    }

    /// Add the sighting of a frame taken at `t_s` (a frame without one adds nothing). Sightings
    /// older than the window are forgotten, but not the newest `min_sightings` while they are
    /// within [`MAX_STRETCH`] windows: when frames come slower than `min_sightings` per window
    /// (a loaded computer, a slow camera), the window stretches instead of never holding enough.
    pub fn push(&mut self, t_s: f64, sighting: Option<&TipSighting>) {
        if let Some(s) = sighting {
            self.sightings.push_back((t_s, s.tip_px));
        }
        let older_than = |t: f64, windows: f64| t < t_s - windows * self.window_s;
        while let Some(&(t, _)) = self.sightings.front() {
            let beyond = self.sightings.len() > self.min_sightings && older_than(t, 1.0);
            if !(beyond || older_than(t, MAX_STRETCH)) {
                break;
            }
            self.sightings.pop_front();
        }
    }

    /// The stabilised tip, once enough sightings are in.
    pub fn tip(&self) -> Option<StableTip> {
        if self.sightings.len() < self.min_sightings {
            return None;
        }
        let median = |i: usize| {
            let mut v: Vec<f64> = self.sightings.iter().map(|s| s.1[i]).collect();
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let m = [median(0), median(1)];
        let mut d: Vec<f64> = self
            .sightings
            .iter()
            .map(|s| (s.1[0] - m[0]).hypot(s.1[1] - m[1]))
            .collect();
        let mut sorted = d.clone();
        sorted.sort_by(f64::total_cmp);
        let limit = (OUTLIER_SIGMAS * 1.4826 * sorted[sorted.len() / 2]).max(OUTLIER_FLOOR_PX);
        let inliers: Vec<[f64; 2]> = self
            .sightings
            .iter()
            .zip(d.iter_mut())
            .filter(|(_, d)| **d <= limit)
            .map(|(s, _)| s.1)
            .collect();
        let k = inliers.len() as f64;
        let sum = inliers
            .iter()
            .fold([0.0; 2], |a, p| [a[0] + p[0], a[1] + p[1]]);
        let mean = [sum[0] / k, sum[1] / k];
        let spread = (inliers
            .iter()
            .map(|p| (p[0] - mean[0]).powi(2) + (p[1] - mean[1]).powi(2))
            .sum::<f64>()
            / k)
            .sqrt();
        Some(StableTip {
            tip_px: mean,
            inliers: inliers.len(),
            outliers: self.sightings.len() - inliers.len(),
            spread_px: spread,
        })
    }
}
