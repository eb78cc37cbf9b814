//! `microinject replay --pipeline tip`: the pipette-tip locator of seed 000 III-D over every
//! image of a folder (each frame on its own, no stabilisation across frames). Schema, one
//! object per line: `{"file": "f.png", "found": true, "tip_px": [x, y], "ms": 4.1}`,
//! `{"file": ..., "found": false, "ms": ...}`, or `{"file": ..., "error": "..."}`.

use super::ReplayError;
use crate::app::picture_list::list_images;
use crate::vision::pipette_tip::TipLocator;
use opencv::prelude::*;
use serde::Serialize;
use std::io::Write;
use std::path::Path;
use std::time::Instant;

/// One output line.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum TipRecord {
    /// A tip was found.
    Found {
        file: String,
        found: bool,
        tip_px: [f64; 2],
        ms: f64,
    },
    /// The locator ran and saw no pipette.
    NotFound { file: String, found: bool, ms: f64 },
    /// The image could not be read or processed.
    Error { file: String, error: String },
}

/// Run `locator` over every image in `input` (sorted by name), writing one [`TipRecord`] per
/// line to `out`; an unreadable image is a line with its error and the run goes on.
pub fn replay_tip(
    input: &Path,
    out: &Path,
    locator: &mut dyn TipLocator,
    mut progress: impl FnMut(usize, usize),
) -> Result<Vec<TipRecord>, ReplayError> {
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
    let out_error = |source| ReplayError::Output {
        path: out.to_path_buf(),
        source,
    };
    let mut writer = std::io::BufWriter::new(std::fs::File::create(out).map_err(out_error)?);
    let mut records = Vec::with_capacity(files.len());
    for (i, path) in files.iter().enumerate() {
        let record = replay_one(path, locator);
        let line = serde_json::to_string(&record).map_err(|e| out_error(e.into()))?;
        writeln!(writer, "{line}").map_err(out_error)?;
        records.push(record);
        progress(i + 1, files.len());
    }
    writer.flush().map_err(out_error)?;
    Ok(records)
}

fn replay_one(path: &Path, locator: &mut dyn TipLocator) -> TipRecord {
    let file = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let error = |error: String| TipRecord::Error {
        file: file.clone(),
        error,
    };
    let frame = match opencv::imgcodecs::imread(path, opencv::imgcodecs::IMREAD_COLOR) {
        Ok(m) if !m.empty() => m,
        Ok(_) => return error("not a readable image (empty or corrupt)".into()),
        Err(e) => return error(format!("cannot read: {e}")),
    };
    let started = Instant::now();
    let sighting = locator.locate(&frame);
    let ms = (started.elapsed().as_secs_f64() * 1e4).round() / 10.0;
    match sighting {
        Ok(Some(s)) => TipRecord::Found {
            file,
            found: true,
            tip_px: s.tip_px,
            ms,
        },
        Ok(None) => TipRecord::NotFound {
            file,
            found: false,
            ms,
        },
        Err(e) => error(e.to_string()),
    }
}

/// Counts and median time of a replay, for the terminal.
pub fn summarize(records: &[TipRecord]) -> String {
    let tallies = records.iter().map(|r| match r {
        TipRecord::Found { ms, .. } => super::Tally::Found(*ms),
        TipRecord::NotFound { ms, .. } => super::Tally::NotFound(*ms),
        TipRecord::Error { .. } => super::Tally::Unreadable,
    });
    super::summary_line(tallies, "without a tip")
}
