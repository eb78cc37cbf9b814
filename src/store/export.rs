//! CSV export of a run (issue 5 item 4): every groove's row in the serpentine order of seed 001
//! Fig. 5, then the lines of Table 3 (cumulative per row of the layout, eq. 12–15).

use super::journal::{Journal, JournalError, RunId};
use crate::workflow::metrics::run_metrics;
use std::fmt::Write as _;
use std::path::Path;

/// Why an export failed.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The journal could not be read.
    #[error(transparent)]
    Journal(#[from] JournalError),
    /// The CSV file could not be written.
    #[error("cannot write {file}: {source}")]
    Write {
        /// The CSV file.
        file: String,
        /// The OS's words.
        #[source]
        source: std::io::Error,
    },
}

/// A CSV field, quoted when it holds a comma, quote or line break (RFC 4180).
pub(super) fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn opt<T: std::fmt::Display>(v: Option<T>) -> String {
    v.map_or(String::new(), |v| v.to_string())
}

/// The CSV text of run `run`, with Table 3 lines every `group` samples.
pub fn run_csv(journal: &Journal, run: RunId, group: usize) -> Result<String, JournalError> {
    let info = journal.run(run)?;
    let attempts = journal.attempts(run)?;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "seq,M,N,kind,outcome,success,target_u_px,target_v_px,stage_x_um,stage_y_um,volume_nl,cycle_s,detect_real_ms,image_path,detection,note"
    );
    for a in &attempts {
        let [u, v] = a
            .target_px
            .map_or([None, None], |p| [Some(p[0]), Some(p[1])]);
        let [x, y] = a
            .stage_um
            .map_or([None, None], |p| [Some(p[0]), Some(p[1])]);
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{:.3},{},{},{},{}",
            a.seq + 1,
            a.m,
            a.n,
            field(&a.kind),
            field(a.outcome.as_str()),
            opt(a.success),
            opt(u.map(|u| format!("{u:.1}"))),
            opt(v.map(|v| format!("{v:.1}"))),
            opt(x.map(|x| format!("{x:.1}"))),
            opt(y.map(|y| format!("{y:.1}"))),
            opt(a.volume_nl),
            a.cycle_s,
            opt(a.detect_real_ms.map(|t| format!("{t:.1}"))),
            field(a.image_path.as_deref().unwrap_or("")),
            field(&a.detection),
            field(&a.note),
        );
    }
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "N_total,T_total_s,N_suc,R_suc_pct,T_suc_s,N_sur,R_sur_pct,T_sur_s"
    );
    for r in run_metrics(&attempts, group, info.n_sur).rows {
        let _ = writeln!(
            out,
            "{},{:.2},{},{:.2},{:.2},{},{},{}",
            r.n_total,
            r.t_total_s,
            r.n_suc,
            r.r_suc * 100.0,
            r.t_suc_s,
            opt(r.n_sur),
            opt(r.r_sur.map(|x| format!("{:.2}", x * 100.0))),
            opt(r.t_sur_s.map(|x| format!("{x:.2}"))),
        );
    }
    Ok(out)
}

/// Write the CSV of run `run` to `path`.
pub fn write_run_csv(
    journal: &Journal,
    run: RunId,
    group: usize,
    path: &Path,
) -> Result<(), ExportError> {
    let text = run_csv(journal, run, group)?;
    let write = |source| ExportError::Write {
        file: path.display().to_string(),
        source,
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(write)?;
    }
    std::fs::write(path, text).map_err(write)
}
