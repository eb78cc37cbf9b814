//! `microinject replay --pipeline pose --rig FILE --input DIR --out poses.jsonl` (issue 6 item
//! 6): the pose pipeline of seed 000 III-A (PnP, bundle adjustment, Kalman filter) over frames
//! recorded elsewhere. DIR holds one folder per camera name of the rig file, frames named by
//! their timestamp in ms (`hd/000120.png`); all frames are processed in time order. Output, one
//! line per fused estimate: `{"t_ms": 120, "stage_mm": [x, y, z], "pnp_mm": [x, y, z] or null}`
//! (the stage origin in the table frame of the static markers). A missing camera folder, a file
//! whose name is not a timestamp, an unreadable frame or a marker id the rig file does not list
//! is reported in the summary and skipped; the run fails only if nothing can be read or written.

use crate::app::picture_list::list_images;
use crate::vision::pose::kalman::KalmanTuning;
use crate::vision::pose::pipeline::PosePipeline;
use crate::vision::pose::rig::{PoseRig, PoseRigError};
use opencv::imgcodecs;
use opencv::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// A failure of the run itself.
#[derive(Debug, thiserror::Error)]
pub enum PoseReplayError {
    /// The rig file is unreadable or inconsistent.
    #[error(transparent)]
    Rig(#[from] PoseRigError),
    /// No camera folder of the rig file exists under the input.
    #[error("{input}: none of the camera folders {names:?} exists")]
    NoCameraFolders {
        /// The input folder.
        input: PathBuf,
        /// The camera names looked for.
        names: Vec<String>,
    },
    /// The output cannot be written.
    #[error("cannot write {path}: {source}")]
    Output {
        /// The output file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The pipeline failed (an OpenCV call).
    #[error(transparent)]
    Vision(#[from] crate::vision::VisionError),
}

/// One output line.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PoseRecord {
    /// Frame timestamp, ms.
    pub t_ms: u64,
    /// KF + BA stage origin, mm.
    pub stage_mm: [f64; 3],
    /// PnP from this frame alone, mm, or null.
    pub pnp_mm: Option<[f64; 3]>,
}

/// What the run did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PoseReplaySummary {
    /// Frames read and processed.
    pub frames: usize,
    /// Lines written.
    pub estimates: usize,
    /// Problems reported and skipped, one line each.
    pub problems: Vec<String>,
}

impl std::fmt::Display for PoseReplaySummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{} frames, {} fused estimates, {} problems",
            self.frames,
            self.estimates,
            self.problems.len()
        )?;
        for p in &self.problems {
            writeln!(f, "  skipped: {p}")?;
        }
        Ok(())
    }
}

/// Run the pose pipeline over the recording in `input`, writing `out`; `progress(done, total)`.
pub fn replay_pose(
    rig_path: &Path,
    input: &Path,
    out: &Path,
    mut progress: impl FnMut(usize, usize),
) -> Result<PoseReplaySummary, PoseReplayError> {
    let rig = PoseRig::load(rig_path)?;
    let mut summary = PoseReplaySummary::default();
    let mut frames: Vec<(u64, usize, PathBuf)> = Vec::new();
    let mut found_any = false;
    for (camera, c) in rig.cameras.iter().enumerate() {
        let dir = input.join(&c.name);
        if !dir.is_dir() {
            summary
                .problems
                .push(format!("camera {:?}: no folder {}", c.name, dir.display()));
            continue;
        }
        let files = match list_images(&dir) {
            Ok(files) => files,
            Err(e) => {
                summary.problems.push(format!(
                    "camera {:?}: folder {}: {e}",
                    c.name,
                    dir.display()
                ));
                continue;
            }
        };
        found_any = true;
        for path in files {
            let stem = path
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or_default();
            match stem.parse::<u64>() {
                Ok(t_ms) => frames.push((t_ms, camera, path)),
                Err(_) => summary
                    .problems
                    .push(format!("{}: name is not a timestamp in ms", path.display())),
            }
        }
    }
    if !found_any {
        return Err(PoseReplayError::NoCameraFolders {
            input: input.to_path_buf(),
            names: rig.cameras.iter().map(|c| c.name.clone()).collect(),
        });
    }
    frames.sort();
    let output_error = |source| PoseReplayError::Output {
        path: out.to_path_buf(),
        source,
    };
    let mut writer = std::io::BufWriter::new(std::fs::File::create(out).map_err(output_error)?);
    let mut pipeline = PosePipeline::new(rig.clone(), KalmanTuning::default())?;
    let mut unknown: BTreeMap<i32, (String, usize)> = BTreeMap::new();
    let total = frames.len();
    for (done, (t_ms, camera, path)) in frames.iter().enumerate() {
        progress(done, total);
        let image = imgcodecs::imread(path, imgcodecs::IMREAD_COLOR);
        let image = match image {
            Ok(m) if !m.empty() => m,
            _ => {
                summary
                    .problems
                    .push(format!("{}: unreadable image", path.display()));
                continue;
            }
        };
        summary.frames += 1;
        let report = pipeline.process_frame(*camera, *t_ms as f64 / 1e3, &image)?;
        for id in report.unknown_ids {
            unknown
                .entry(id)
                .or_insert_with(|| (path.display().to_string(), 0))
                .1 += 1;
        }
        if let Some(e) = report.estimate {
            let record = PoseRecord {
                t_ms: *t_ms,
                stage_mm: e.stage_mm.into(),
                pnp_mm: e.pnp_mm.map(Into::into),
            };
            let line = serde_json::to_string(&record).map_err(|e| output_error(e.into()))?;
            writeln!(writer, "{line}").map_err(output_error)?;
            summary.estimates += 1;
        }
    }
    progress(total, total);
    writer.flush().map_err(output_error)?;
    for (id, (first, count)) in unknown {
        summary.problems.push(format!(
            "marker id {id} is not in the rig file: ignored in {count} frames, first {first}"
        ));
    }
    Ok(summary)
}
