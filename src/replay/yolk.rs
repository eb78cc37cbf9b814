//! `microinject replay --pipeline yolk`: seed 001's yolk / embryo-centre detector over every image
//! of a folder. Schema (kept stable, other tools read it), one object per line:
//! `{"file": "name.png", "found": true, "center_px": [x, y], "radius_px": r, "roi": [x, y, w, h], "ms": 12.3}`,
//! `{"file": ..., "found": false, "reason": "..."}`, or `{"file": ..., "error": "..."}`.

use crate::app::picture_list::list_images;
use crate::vision::zebrafish::step_clock::StepTimes;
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

/// What a replay gave: one record per image, and the step times of every image that was read.
#[derive(Debug)]
pub struct YolkReplay {
    /// One per image, in file-name order.
    pub records: Vec<YolkRecord>,
    /// Where each read image's time went.
    pub times: Vec<StepTimes>,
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
) -> Result<YolkReplay, ReplayError> {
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
    let mut times = Vec::with_capacity(files.len());
    for (i, path) in files.iter().enumerate() {
        let (record, time) = replay_one(path, overlays, params);
        times.extend(time);
        let line = serde_json::to_string(&record).map_err(|e| ReplayError::Output {
            path: out.to_path_buf(),
            source: e.into(),
        })?;
        writeln!(writer, "{line}").map_err(out_error(out))?;
        records.push(record);
        progress(i + 1, files.len());
    }
    writer.flush().map_err(out_error(out))?;
    Ok(YolkReplay { records, times })
}

fn replay_one(
    path: &Path,
    overlays: Option<&Path>,
    params: &YolkParams,
) -> (YolkRecord, Option<StepTimes>) {
    let file = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let error = |error: String| {
        let record = YolkRecord::Error {
            file: file.clone(),
            error,
        };
        (record, None)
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
    let record = match detection.outcome {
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
    };
    (record, Some(detection.times))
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

/// The median time of each step over the images, in pipeline order, and their sum, for the
/// terminal: where a frame's time goes (issue 13, hot paths).
pub fn step_medians(times: &[StepTimes]) -> String {
    let mut order: Vec<&'static str> = Vec::new();
    let mut by_step: std::collections::HashMap<&'static str, Vec<f64>> = Default::default();
    for (name, ms) in times.iter().flat_map(|t| t.steps.iter().copied()) {
        if !by_step.contains_key(name) {
            order.push(name);
        }
        by_step.entry(name).or_default().push(ms);
    }
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(0.0)
    };
    let mut out = String::from("median ms per step:\n");
    let mut sum = 0.0;
    for name in order {
        let m = median(by_step.remove(name).unwrap_or_default());
        sum += m;
        out.push_str(&format!("  {m:8.2}  {name}\n"));
    }
    let total = median(times.iter().map(StepTimes::total_ms).collect());
    out.push_str(&format!(
        "  {sum:8.2}  sum of the step medians ({total:.2} median of the totals)"
    ));
    out
}
