//! The simulated Nanoject III's trigger pulses, counted outside the process (issue 10 item 6):
//! one JSON line per pulse, appended and synced to disk the moment the trigger goes high, before
//! any liquid would flow. A killed process cannot take a pulse back, so a test that kills the
//! batch at random points counts the physical injections from this file, not from the journal.

use std::io::Write;
use std::path::{Path, PathBuf};

/// One trigger pulse as the simulated injector saw it start.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Pulse {
    /// Stage position in µm when the pulse started.
    pub stage_um: [f64; 2],
    /// Needle tip relative to the optical axis in µm (z = height above the agarose surface).
    pub needle_tip_rel_axis_um: [f64; 3],
    /// Programmed volume in nL.
    pub volume_nl: f64,
}

/// The append-only pulse file.
#[derive(Clone, Debug)]
pub struct PulseLog {
    path: PathBuf,
}

impl PulseLog {
    /// Pulses go to `path` (created when missing, appended to otherwise).
    pub fn new(path: &Path) -> Self {
        Self {
            path: path.to_path_buf(),
        }
    }

    /// Append `pulse` and sync the file before returning.
    pub fn record(&self, pulse: &Pulse) -> std::io::Result<()> {
        if let Some(dir) = self.path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)?;
        }
        let mut line = serde_json::to_string(pulse).map_err(std::io::Error::other)?;
        line.push('\n');
        let mut file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&self.path)?;
        file.write_all(line.as_bytes())?;
        file.sync_all()
    }

    /// Every pulse in the file, oldest first; a torn last line (a kill mid-write) is skipped.
    pub fn read(path: &Path) -> std::io::Result<Vec<Pulse>> {
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
            Err(e) => return Err(e),
        };
        Ok(text
            .lines()
            .filter_map(|l| serde_json::from_str(l).ok())
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pulses_are_appended_and_read_back_and_a_torn_line_is_skipped() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sub/pulses.jsonl");
        let log = PulseLog::new(&path);
        let p = Pulse {
            stage_um: [1.0, 2.0],
            needle_tip_rel_axis_um: [0.0, 0.0, 0.0],
            volume_nl: 2.0,
        };
        log.record(&p).unwrap();
        log.record(&p).unwrap();
        let mut f = std::fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .unwrap();
        f.write_all(b"{\"stage_um\": [1.0").unwrap();
        assert_eq!(PulseLog::read(&path).unwrap(), vec![p, p]);
    }
}
