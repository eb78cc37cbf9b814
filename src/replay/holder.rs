//! `microinject replay --pipeline holder --input DIR --out centers.jsonl` (issue 12 item 4):
//! marker-aided centering of seed 000 III-C (stitching, markers, centre) over recorded grid
//! searches. DIR holds scan folders, or is one. Each scan folder has its tiles and a
//! `manifest.json`:
//! `{"um_per_px": 8.0, "tiles": [{"file": "tile_00.png", "row": 0, "col": 0, "center_mm": [x, y]}]}`,
//! tile centres in stage mm, image +x along stage +x and image +y along stage +y. One line per
//! scan: `{"scan": "scan00", "found": true, "holder_center_mm": [x, y], "markers": n, "ms": t,
//! "centre_from": "markers"}` (or `"cavity"`: the cavity's circle, which the n markers' lines
//! pass) or `{"scan": "scan00", "found": false, "reason": "..."}`. A missing or bad manifest, or a
//! missing or unreadable tile, is that scan's reason; the other scans go on.

use crate::vision::holder::{HolderParams, Tile, locate_holder};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The manifest's name in a scan folder.
pub const MANIFEST: &str = "manifest.json";

/// A scan folder's `manifest.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScanManifest {
    /// Object-side pixel size of every tile, µm.
    pub um_per_px: f64,
    /// The tiles.
    pub tiles: Vec<ManifestTile>,
}

/// One tile of a manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ManifestTile {
    /// Image file, relative to the scan folder.
    pub file: String,
    /// Grid row.
    pub row: usize,
    /// Grid column.
    pub col: usize,
    /// Where the tile's image centre lies, stage mm.
    pub center_mm: [f64; 2],
}

/// One output line.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum CentreRecord {
    /// A centre was found.
    Found {
        /// Scan folder name.
        scan: String,
        /// Always true.
        found: bool,
        /// The holder centre, stage mm.
        holder_center_mm: [f64; 2],
        /// Markers in the final fit of eq. 10, or whose lines pass the cavity's centre.
        markers: usize,
        /// Processing time (reading the tiles excluded), ms.
        ms: f64,
        /// `"markers"` (eq. 10) or `"cavity"` (the cavity's circle the markers corroborate).
        centre_from: &'static str,
    },
    /// No centre: why.
    NotFound {
        /// Scan folder name.
        scan: String,
        /// Always false.
        found: bool,
        /// What went wrong.
        reason: String,
    },
}

/// A failure of the run itself.
#[derive(Debug, thiserror::Error)]
pub enum HolderReplayError {
    /// The input folder is missing or unreadable.
    #[error("cannot read the input folder {path}: {source}")]
    Input {
        /// The folder.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The output cannot be written.
    #[error("cannot write {path}: {source}")]
    Output {
        /// The output file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

/// Write a scan folder: each tile as `tile_RC.png` and the manifest (for scans recorded by
/// the simulators and the tests).
pub fn write_scan(dir: &Path, tiles: &[Tile], um_per_px: f64) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let mut entries = Vec::with_capacity(tiles.len());
    for t in tiles {
        let file = format!("tile_{}{}.png", t.row, t.col);
        let ok = opencv::imgcodecs::imwrite_def(dir.join(&file), &t.image)
            .map_err(std::io::Error::other)?;
        if !ok {
            return Err(std::io::Error::other(format!(
                "OpenCV did not write {}",
                dir.join(&file).display()
            )));
        }
        entries.push(ManifestTile {
            file,
            row: t.row,
            col: t.col,
            center_mm: t.center_mm,
        });
    }
    let manifest = ScanManifest {
        um_per_px,
        tiles: entries,
    };
    let text = serde_json::to_string_pretty(&manifest).map_err(std::io::Error::other)?;
    std::fs::write(dir.join(MANIFEST), text)
}

/// The scan folders of `input`: itself if it has a manifest, else its subfolders by name.
pub fn scan_folders(input: &Path) -> Result<Vec<PathBuf>, HolderReplayError> {
    let err = |source| HolderReplayError::Input {
        path: input.to_path_buf(),
        source,
    };
    if !input.is_dir() {
        return Err(err(std::io::Error::new(
            std::io::ErrorKind::NotFound,
            "not a folder",
        )));
    }
    if input.join(MANIFEST).exists() {
        return Ok(vec![input.to_path_buf()]);
    }
    let mut dirs = Vec::new();
    for entry in std::fs::read_dir(input).map_err(err)? {
        let path = entry.map_err(err)?.path();
        if path.is_dir() {
            dirs.push(path);
        }
    }
    dirs.sort();
    Ok(dirs)
}

/// Run the holder pipeline over every scan of `input`, one [`CentreRecord`] per line to `out`;
/// `progress` is called after each scan with (done, total).
pub fn replay_holder(
    input: &Path,
    out: &Path,
    params: &HolderParams,
    mut progress: impl FnMut(usize, usize),
) -> Result<Vec<CentreRecord>, HolderReplayError> {
    let scans = scan_folders(input)?;
    let out_err = |source| HolderReplayError::Output {
        path: out.to_path_buf(),
        source,
    };
    let mut writer = std::io::BufWriter::new(std::fs::File::create(out).map_err(out_err)?);
    let mut records = Vec::with_capacity(scans.len());
    for (i, dir) in scans.iter().enumerate() {
        let record = replay_scan(dir, params);
        let line = serde_json::to_string(&record).map_err(|e| out_err(e.into()))?;
        writeln!(writer, "{line}").map_err(out_err)?;
        records.push(record);
        progress(i + 1, scans.len());
    }
    writer.flush().map_err(out_err)?;
    Ok(records)
}

/// One scan folder to its record.
pub fn replay_scan(dir: &Path, params: &HolderParams) -> CentreRecord {
    let scan = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| dir.display().to_string());
    let not_found = |reason: String| CentreRecord::NotFound {
        scan: scan.clone(),
        found: false,
        reason,
    };
    let (manifest, tiles) = match read_scan(dir) {
        Ok(t) => t,
        Err(reason) => return not_found(reason),
    };
    let started = Instant::now();
    let result = match locate_holder(&tiles, manifest.um_per_px, params) {
        Ok(r) => r,
        Err(e) => return not_found(e.to_string()),
    };
    let ms = (started.elapsed().as_secs_f64() * 1e4).round() / 10.0;
    match result.centre {
        Ok(c) => CentreRecord::Found {
            scan,
            found: true,
            holder_center_mm: c.centre_mm,
            markers: c.markers_used,
            ms,
            centre_from: if c.from_cavity { "cavity" } else { "markers" },
        },
        Err(reason) => not_found(format!("{reason} ({} markers found)", result.markers.len())),
    }
}

/// The manifest and tiles of a scan folder, or what is wrong with them.
pub fn read_scan(dir: &Path) -> Result<(ScanManifest, Vec<Tile>), String> {
    let path = dir.join(MANIFEST);
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let manifest: ScanManifest =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    if !(manifest.um_per_px.is_finite() && manifest.um_per_px > 0.0) {
        return Err(format!(
            "{}: um_per_px {} is not a positive size",
            path.display(),
            manifest.um_per_px
        ));
    }
    if manifest.tiles.is_empty() {
        return Err(format!("{}: no tiles", path.display()));
    }
    let mut tiles = Vec::with_capacity(manifest.tiles.len());
    for t in &manifest.tiles {
        let file = dir.join(&t.file);
        let image = match opencv::imgcodecs::imread(&file, opencv::imgcodecs::IMREAD_COLOR) {
            Ok(m) if !opencv::prelude::MatTraitConst::empty(&m) => m,
            Ok(_) => {
                return Err(format!(
                    "{}: missing or not a readable image",
                    file.display()
                ));
            }
            Err(e) => return Err(format!("{}: cannot read: {e}", file.display())),
        };
        tiles.push(Tile {
            image,
            row: t.row,
            col: t.col,
            center_mm: t.center_mm,
        });
    }
    Ok((manifest, tiles))
}

/// Counts and median time of a replay, for the terminal.
pub fn summarize(records: &[CentreRecord]) -> String {
    let mut ms: Vec<f64> = records
        .iter()
        .filter_map(|r| match r {
            CentreRecord::Found { ms, .. } => Some(*ms),
            CentreRecord::NotFound { .. } => None,
        })
        .collect();
    ms.sort_by(f64::total_cmp);
    let median = ms.get(ms.len() / 2).copied().unwrap_or(0.0);
    format!(
        "{} scans: {} centres found, {} not; median {median:.0} ms per scan",
        records.len(),
        ms.len(),
        records.len() - ms.len()
    )
}
