//! `microinject replay --pipeline yolk`: seed 001's yolk / embryo-centre detector over every image
//! of a folder. Schema (kept stable, other tools read it), one object per line:
//! `{"file": "name.png", "found": true, "center_px": [x, y], "radius_px": r, "roi": [x, y, w, h], "ms": 12.3}`,
//! `{"file": ..., "found": false, "reason": "..."}`, or `{"file": ..., "error": "..."}`.

use crate::app::picture_list::list_images;
use crate::vision::zebrafish::{Outcome, YolkParams, detect_yolk, detect_yolk_fast};
use opencv::prelude::*;
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A failure of the run itself (not of one image): the exit code becomes non-zero.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The input folder is missing or unreadable.
    #[error("cannot read the input folder {path}: {source}")]
    Input {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The output file or overlay folder cannot be written.
    #[error("cannot write {path}: {source}")]
    Output {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// One output line.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum YolkRecord {
    /// A target was found.
    Found {
        file: String,
        found: bool,
        center_px: [f64; 2],
        radius_px: f64,
        roi: [i32; 4],
        ms: f64,
    },
    /// The pipeline ran and found no target.
    NotFound {
        file: String,
        found: bool,
        reason: String,
        ms: f64,
    },
    /// The image could not be read or processed.
    Error { file: String, error: String },
}

/// Run the yolk pipeline over every image in `input` (png, jpg, tif, bmp; sorted by name),
/// writing one [`YolkRecord`] per line to `out` and, when `overlays` is given, the result image
/// of each frame there. `progress` is called after each image with (done, total).
pub fn replay_yolk(
    input: &Path,
    out: &Path,
    overlays: Option<&Path>,
    params: &YolkParams,
    mut progress: impl FnMut(usize, usize),
) -> Result<Vec<YolkRecord>, ReplayError> {
    let input_error = |source| ReplayError::Input {
        path: input.to_path_buf(),
        source,
    };
    if !input.is_dir() {
        return Err(input_error(std::io::Error::new(
            std::io::ErrorKind::NotFound,
            "not a folder",
        )));
    }
    let files = list_images(input).map_err(input_error)?;
    let out_error = |path: &Path| {
        let path = path.to_path_buf();
        move |source| ReplayError::Output { path, source }
    };
    if let Some(dir) = overlays {
        std::fs::create_dir_all(dir).map_err(out_error(dir))?;
    }
    let mut writer = std::io::BufWriter::new(std::fs::File::create(out).map_err(out_error(out))?);
    let mut records = Vec::with_capacity(files.len());
    for (i, path) in files.iter().enumerate() {
        let record = replay_one(path, overlays, params);
        let line = serde_json::to_string(&record).map_err(|e| ReplayError::Output {
            path: out.to_path_buf(),
            source: e.into(),
        })?;
        writeln!(writer, "{line}").map_err(out_error(out))?;
        records.push(record);
        progress(i + 1, files.len());
    }
    writer.flush().map_err(out_error(out))?;
    Ok(records)
}

fn replay_one(path: &Path, overlays: Option<&Path>, params: &YolkParams) -> YolkRecord {
    let file = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let error = |error: String| YolkRecord::Error {
        file: file.clone(),
        error,
    };
    let frame = match opencv::imgcodecs::imread(path, opencv::imgcodecs::IMREAD_COLOR) {
        Ok(m) if !m.empty() => m,
        Ok(_) => return error("not a readable image (empty or corrupt)".into()),
        Err(e) => return error(format!("cannot read: {e}")),
    };
    let started = Instant::now();
    let detection = if overlays.is_some() {
        detect_yolk(&frame, params)
    } else {
        detect_yolk_fast(&frame, params)
    };
    let ms = (started.elapsed().as_secs_f64() * 1e4).round() / 10.0;
    let detection = match detection {
        Ok(d) => d,
        Err(e) => return error(e.to_string()),
    };
    if let (Some(dir), Some(steps)) = (overlays, &detection.steps) {
        let target = dir.join(&file).with_extension("png");
        match opencv::imgcodecs::imwrite_def(&target, &steps.result) {
            Ok(true) => {}
            Ok(false) => return error(format!("cannot write overlay {}", target.display())),
            Err(e) => return error(format!("cannot write overlay {}: {e}", target.display())),
        }
    }
    match detection.outcome {
        Outcome::Found {
            center_px,
            radius_px,
            roi,
        } => YolkRecord::Found {
            file,
            found: true,
            center_px,
            radius_px,
            roi,
            ms,
        },
        Outcome::NotFound { reason } => YolkRecord::NotFound {
            file,
            found: false,
            reason: reason.to_string(),
            ms,
        },
    }
}

/// Counts and median time of a replay, for the terminal.
pub fn summarize(records: &[YolkRecord]) -> String {
    let tallies = records.iter().map(|r| match r {
        YolkRecord::Found { ms, .. } => super::Tally::Found(*ms),
        YolkRecord::NotFound { ms, .. } => super::Tally::NotFound(*ms),
        YolkRecord::Error { .. } => super::Tally::Unreadable,
    });
    super::summary_line(tallies, "not found")
}
