//! Scoring the trajectory experiment (seed 000 IV-A, Fig. 6) for the PnP baseline and KF + BA,
//! over the same frames (those in which PnP had a stage marker). Definitions:
//! - **per-axis error**: RMS over a leg's frames of the error component along the leg's true
//!   direction of motion (the "moving axis"), pooled over the out and back legs of that axis; the
//!   headline figure is the mean over X, Y, Z.
//! - **cross-axis jitter**: the error components perpendicular to the leg's motion, each
//!   de-meaned per leg (a steady offset is not jitter), as a standard deviation per axis pooled
//!   over all legs; in % of the travel per leg (5000 × 0.924 µm = 4.62 mm).
//! - **per-axis error reduction**: 1 − (KF + BA per-axis error) / (PnP per-axis error), the PnP
//!   figure being that of the best single camera (in the default scene the HD camera: the USB
//!   cameras' PnP is far worse); the reduction against PnP over all frames is given too.

use super::trajectory::TrajectoryRecord;
use nalgebra::Vector3;

/// One pipeline's scores.
#[derive(Clone, Debug, PartialEq)]
pub struct PipelineScores {
    /// Per-axis RMS error on the moving axis for X, Y, Z legs, mm.
    pub axis_rms_mm: [f64; 3],
    /// Mean of `axis_rms_mm`, mm.
    pub axis_rms_mean_mm: f64,
    /// Cross-axis jitter (standard deviation per axis), mm.
    pub jitter_sd_mm: f64,
    /// Cross-axis jitter in % of the travel per leg.
    pub jitter_pct: f64,
}

/// Both pipelines' scores on one recording.
#[derive(Clone, Debug, PartialEq)]
pub struct TrajectoryScores {
    /// The baseline.
    pub pnp: PipelineScores,
    /// KF + BA.
    pub kf_ba: PipelineScores,
    /// Per-axis error reduction of KF + BA against the best single camera's PnP, %.
    pub error_reduction_pct: f64,
    /// The camera whose PnP was best.
    pub best_pnp_camera: usize,
    /// Per-axis error reduction against PnP over every camera's frames, %.
    pub all_frames_reduction_pct: f64,
    /// The baseline on each camera's frames alone (camera index, scores).
    pub pnp_by_camera: Vec<(usize, PipelineScores)>,
    /// Frames scored.
    pub frames: usize,
}

fn score(
    record: &TrajectoryRecord,
    estimate: impl Fn(usize) -> Option<Vector3<f64>>,
) -> PipelineScores {
    let legs = record.leg_directions.len();
    let mut along = [(0.0, 0usize); 3];
    let (mut jitter_ss, mut jitter_n) = (0.0, 0usize);
    for leg in 0..legs {
        let u = record.leg_directions[leg];
        let errors: Vec<Vector3<f64>> = record
            .samples
            .iter()
            .enumerate()
            .filter(|(_, s)| s.leg == leg)
            .filter_map(|(i, s)| estimate(i).map(|e| e - s.truth_mm))
            .collect();
        if errors.is_empty() {
            continue;
        }
        let axis = (leg / 2).min(2);
        for e in &errors {
            along[axis].0 += e.dot(&u).powi(2);
            along[axis].1 += 1;
        }
        let perp: Vec<Vector3<f64>> = errors.iter().map(|e| e - u * e.dot(&u)).collect();
        let mean = perp.iter().sum::<Vector3<f64>>() / perp.len() as f64;
        jitter_ss += perp.iter().map(|p| (p - mean).norm_squared()).sum::<f64>();
        jitter_n += 2 * perp.len();
    }
    let axis_rms_mm = along.map(|(ss, n)| {
        if n > 0 {
            (ss / n as f64).sqrt()
        } else {
            f64::NAN
        }
    });
    let jitter_sd_mm = if jitter_n > 0 {
        (jitter_ss / jitter_n as f64).sqrt()
    } else {
        f64::NAN
    };
    PipelineScores {
        axis_rms_mm,
        axis_rms_mean_mm: axis_rms_mm.iter().sum::<f64>() / 3.0,
        jitter_sd_mm,
        jitter_pct: 100.0 * jitter_sd_mm / record.settings.travel_mm(),
    }
}

/// Score both pipelines on the frames where the PnP baseline had an answer.
pub fn score_trajectory(record: &TrajectoryRecord) -> TrajectoryScores {
    let pnp = score(record, |i| record.samples[i].pnp_mm);
    let kf_ba = score(record, |i| {
        record.samples[i].pnp_mm.map(|_| record.samples[i].fused_mm)
    });
    let mut cameras: Vec<usize> = record.samples.iter().map(|s| s.camera).collect();
    cameras.sort_unstable();
    cameras.dedup();
    let pnp_by_camera = cameras
        .into_iter()
        .map(|c| {
            let only = |i: usize| {
                record.samples[i]
                    .pnp_mm
                    .filter(|_| record.samples[i].camera == c)
            };
            (c, score(record, only))
        })
        .collect::<Vec<(usize, PipelineScores)>>();
    let reduction = |baseline: &PipelineScores| {
        100.0 * (1.0 - kf_ba.axis_rms_mean_mm / baseline.axis_rms_mean_mm)
    };
    let (best_pnp_camera, best) = pnp_by_camera
        .iter()
        .min_by(|a, b| a.1.axis_rms_mean_mm.total_cmp(&b.1.axis_rms_mean_mm))
        .map_or((0, pnp.clone()), |(c, s)| (*c, s.clone()));
    TrajectoryScores {
        error_reduction_pct: reduction(&best),
        best_pnp_camera,
        all_frames_reduction_pct: reduction(&pnp),
        pnp_by_camera,
        frames: record.samples.iter().filter(|s| s.pnp_mm.is_some()).count(),
        pnp,
        kf_ba,
    }
}

/// Seed 000 IV-A's figures: KF + BA cut the per-axis error by 21.2 % and the jitter from 10.5 %
/// to 2.7 %.
pub const PAPER_ERROR_REDUCTION_PCT: f64 = 21.2;
/// The paper's PnP jitter, %.
pub const PAPER_PNP_JITTER_PCT: f64 = 10.5;
/// The paper's KF + BA jitter, %.
pub const PAPER_KF_BA_JITTER_PCT: f64 = 2.7;

impl std::fmt::Display for TrajectoryScores {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let row = |f: &mut std::fmt::Formatter<'_>, name: &str, s: &PipelineScores| {
            writeln!(
                f,
                "{name:<10} per-axis error X {:.4} Y {:.4} Z {:.4} mean {:.4} mm; cross-axis jitter {:.4} mm = {:.2} %",
                s.axis_rms_mm[0],
                s.axis_rms_mm[1],
                s.axis_rms_mm[2],
                s.axis_rms_mean_mm,
                s.jitter_sd_mm,
                s.jitter_pct
            )
        };
        writeln!(f, "frames scored: {}", self.frames)?;
        row(f, "PnP all", &self.pnp)?;
        row(f, "KF + BA", &self.kf_ba)?;
        for (camera, s) in &self.pnp_by_camera {
            row(f, &format!("PnP cam {camera}"), s)?;
        }
        writeln!(
            f,
            "per-axis error reduction: {:.1} % (against PnP on cam {} alone, the best camera; {:.1} % against PnP over all frames)",
            self.error_reduction_pct, self.best_pnp_camera, self.all_frames_reduction_pct
        )?;
        writeln!(
            f,
            "seed 000 IV-A for comparison: reduction {PAPER_ERROR_REDUCTION_PCT} %, jitter {PAPER_PNP_JITTER_PCT} % (PnP) -> {PAPER_KF_BA_JITTER_PCT} % (KF + BA); targets here: reduction >= 40 %, KF + BA jitter <= 1.5 %"
        )
    }
}
