//! The autofocus study (seed 000 III-B): both searches, the ternary search of the seed and the
//! scan-and-parabola search, run on the simulated stereoscope from many random starts, with the
//! images each took and its error against the true focus.

use crate::sim::imd::stereoscope::{SampleHolder, StereoscopeModel, render_stereoscope};
use crate::vision::VisionError;
use crate::vision::focus::{
    FocusSearch, ScanParabola, SearchError, focus_score, scan_parabola_search, ternary_search,
};
use crate::workflow::imd::autofocus::FocusMethod;
use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::fmt;

/// Half the search range, µm (seed 000 III-B on a 2 mm range).
pub const HALF_RANGE_UM: f64 = 1000.0;
/// The ternary search's ε, µm.
pub const EPS_UM: f64 = 10.0;

/// Images and errors of one method over all starts.
#[derive(Clone, Debug, PartialEq)]
pub struct MethodStats {
    /// The method.
    pub method: FocusMethod,
    /// Mean images per start.
    pub images_mean: f64,
    /// Most images of any start.
    pub images_max: usize,
    /// Median |error| against the true focus, µm.
    pub error_median_um: f64,
    /// 90th percentile of |error|, µm.
    pub error_p90_um: f64,
    /// Largest |error|, µm.
    pub error_max_um: f64,
    /// Starts whose error was within [`EPS_UM`].
    pub within_eps: usize,
    /// Starts whose final bracket still held the true focus.
    pub kept_focus: usize,
    /// Largest |error| among the starts that kept the focus in the bracket, µm.
    pub kept_error_max_um: f64,
    /// Widest final bracket, µm.
    pub bracket_max_um: f64,
}

/// The study's result; `Display` prints a table.
#[derive(Clone, Debug, PartialEq)]
pub struct FocusStudy {
    /// Random starts.
    pub starts: usize,
    /// Frame size in px.
    pub size_px: (u32, u32),
    /// Pixel size, µm.
    pub um_per_px: f64,
    /// The ternary search of seed 000 III-B.
    pub ternary: MethodStats,
    /// The scan-and-parabola search.
    pub scan_parabola: MethodStats,
}

/// One start: the true focus within the range, and where the holder lies in the view.
struct Start {
    focus_um: f64,
    holder_mm: [f64; 2],
}

impl Start {
    /// A true focus uniform in ±[`HALF_RANGE_UM`], and the optical axis over the cavity, the
    /// resin and markers, or near the rim, a third of the starts each.
    fn random(rng: &mut ChaCha8Rng) -> Self {
        let focus_um = rng.random_range(-HALF_RANGE_UM..=HALF_RANGE_UM);
        let r = match rng.random_range(0..3) {
            0 => rng.random_range(0.0..2.5),
            1 => rng.random_range(4.0..13.0),
            _ => rng.random_range(14.5..17.0),
        };
        let a = rng.random_range(0.0..std::f64::consts::TAU);
        Self {
            focus_um,
            holder_mm: [r * a.cos(), r * a.sin()],
        }
    }
}

/// Run both searches on the simulated stereoscope (seed 000 III-B) from `starts` random starts
/// drawn by ChaCha8 from `seed`: each measurement renders the holder at z with a fresh noise
/// seed and scores it with eq. 4. The search range is ±1 mm around z = 0, the ternary ε 10 µm,
/// the scan-and-parabola search at its defaults. A smaller `model` (same µm/px) keeps the study
/// quick; the peak is as sharp, the score a little noisier.
pub fn focus_study(
    starts: usize,
    seed: u64,
    model: &StereoscopeModel,
) -> Result<FocusStudy, VisionError> {
    let holder = SampleHolder::default();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut runs: [Vec<(f64, FocusSearch)>; 2] = [Vec::new(), Vec::new()];
    for _ in 0..starts {
        let start = Start::random(&mut rng);
        let mut noise = ChaCha8Rng::seed_from_u64(rng.next_u64());
        let mut measure = |z_um: f64| -> Result<f64, VisionError> {
            let [x, y] = start.holder_mm;
            let z = 80.0 + (z_um - start.focus_um) * 1e-3;
            let img = render_stereoscope(model, &holder, [x, y, z], 80.0, noise.next_u64())?;
            focus_score(&img)
        };
        let (l, h) = (-HALF_RANGE_UM, HALF_RANGE_UM);
        let t = ternary_search(l, h, EPS_UM, &mut measure).map_err(unwrap_search)?;
        let s = scan_parabola_search(l, h, &ScanParabola::default(), &mut measure)
            .map_err(unwrap_search)?;
        runs[0].push((start.focus_um, t));
        runs[1].push((start.focus_um, s));
    }
    let [t, s] = runs;
    Ok(FocusStudy {
        starts,
        size_px: (model.width, model.height),
        um_per_px: model.um_per_px,
        ternary: stats(FocusMethod::Ternary, &t),
        scan_parabola: stats(FocusMethod::ScanParabola, &s),
    })
}

fn unwrap_search(e: SearchError<VisionError>) -> VisionError {
    match e {
        SearchError::Measure { source, .. } => source,
        other => VisionError::InvalidParams {
            op: "focus study",
            reason: other.to_string(),
        },
    }
}

fn stats(method: FocusMethod, runs: &[(f64, FocusSearch)]) -> MethodStats {
    let mut err: Vec<f64> = runs.iter().map(|(z, r)| (r.best_z_um - z).abs()).collect();
    err.sort_by(f64::total_cmp);
    let pick = |q: f64| {
        err.get(((err.len() as f64 - 1.0) * q).round() as usize)
            .copied()
    };
    let kept: Vec<f64> = runs
        .iter()
        .filter(|(z, r)| (r.bracket_um[0]..=r.bracket_um[1]).contains(z))
        .map(|(z, r)| (r.best_z_um - z).abs())
        .collect();
    let images: Vec<usize> = runs.iter().map(|(_, r)| r.images).collect();
    MethodStats {
        method,
        images_mean: images.iter().sum::<usize>() as f64 / images.len().max(1) as f64,
        images_max: images.iter().copied().max().unwrap_or(0),
        error_median_um: pick(0.5).unwrap_or(0.0),
        error_p90_um: pick(0.9).unwrap_or(0.0),
        error_max_um: err.last().copied().unwrap_or(0.0),
        within_eps: err.iter().filter(|&&e| e <= EPS_UM).count(),
        kept_focus: kept.len(),
        kept_error_max_um: kept.iter().copied().fold(0.0, f64::max),
        bracket_max_um: runs
            .iter()
            .map(|(_, r)| r.bracket_um[1] - r.bracket_um[0])
            .fold(0.0, f64::max),
    }
}

impl fmt::Display for FocusStudy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "autofocus study (seed 000 III-B): {} starts, {} × {} px at {} µm/px, range ±{} µm, ε = {} µm",
            self.starts, self.size_px.0, self.size_px.1, self.um_per_px, HALF_RANGE_UM, EPS_UM
        )?;
        writeln!(
            f,
            "{:<16} {:>11} {:>4} {:>13} {:>10} {:>10} {:>8} {:>11}",
            "method", "images mean", "max", "|err| median", "p90", "max", "≤ ε", "kept focus"
        )?;
        for m in [&self.ternary, &self.scan_parabola] {
            let name = match m.method {
                FocusMethod::Ternary => "ternary (III-B)",
                FocusMethod::ScanParabola => "scan + parabola",
            };
            writeln!(
                f,
                "{:<16} {:>11.1} {:>4} {:>10.1} µm {:>7.1} µm {:>7.1} µm {:>8} {:>11}",
                name,
                m.images_mean,
                m.images_max,
                m.error_median_um,
                m.error_p90_um,
                m.error_max_um,
                format!("{}/{}", m.within_eps, self.starts),
                format!("{}/{}", m.kept_focus, self.starts),
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_small_study_runs_and_prints() {
        let model = StereoscopeModel {
            width: 256,
            height: 200,
            ..StereoscopeModel::default()
        };
        let study = focus_study(3, 9, &model).unwrap();
        assert_eq!(study.starts, 3);
        assert!(study.scan_parabola.images_max <= 12);
        assert!(study.ternary.images_max >= 28);
        let table = study.to_string();
        assert!(
            table.contains("ternary (III-B)") && table.contains("scan + parabola"),
            "{table}"
        );
    }
}
