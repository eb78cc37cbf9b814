//! The SQLite journal of seed 001's batch runs (Fig. 6, Table 3): opened in WAL mode with
//! `synchronous = FULL`, so a row committed before a physical action survives a kill.

use super::audit::{AuditEvent, AuditKind};
use rusqlite::{Connection, OptionalExtension, params};
use std::path::{Path, PathBuf};

/// Row id of a run.
pub type RunId = i64;

/// An error of the journal, naming its file and the operation.
#[derive(Debug, thiserror::Error)]
pub enum JournalError {
    /// SQLite refused an operation.
    #[error("journal {file}: {operation}: {source}")]
    Sqlite {
        /// The journal file.
        file: String,
        /// What was being done.
        operation: &'static str,
        /// SQLite's words.
        #[source]
        source: rusqlite::Error,
    },
    /// The journal's folder does not exist and could not be created.
    #[error("journal {file}: cannot create its folder: {reason}")]
    Folder {
        /// The journal file.
        file: String,
        /// The file system's words.
        reason: String,
    },
    /// The groove already has an outcome in this run; nothing was changed.
    #[error("journal {file}: run {run} groove {well:?} already has an outcome")]
    AlreadyDone {
        /// The journal file.
        file: String,
        /// The run.
        run: RunId,
        /// (M, N).
        well: (u32, u32),
    },
    /// Success can only be recorded for a groove that was injected (or may have been).
    #[error("journal {file}: run {run} groove {well:?} was not injected")]
    NotInjected {
        /// The journal file.
        file: String,
        /// The run.
        run: RunId,
        /// (M, N).
        well: (u32, u32),
    },
    /// No run with this id.
    #[error("journal {file}: there is no run {run}")]
    NoSuchRun {
        /// The journal file.
        file: String,
        /// The id asked for.
        run: RunId,
    },
}

/// What a new run records (seed 001 Fig. 6 "initialize"): layout, rig, dish seed, who is
/// logged in, where groove M = 1, N = 1 was on the stage and the parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct NewRun {
    /// The layout file.
    pub layout_path: String,
    /// The layout's name.
    pub layout_name: String,
    /// The rig file or `sim`.
    pub rig: String,
    /// Seed of the simulated dish (0 on a real rig).
    pub seed: u64,
    /// The user logged in.
    pub operator: String,
    /// Stage position in µm with groove (1, 1) under the optical axis.
    pub origin_stage_um: [f64; 2],
    /// Parameters as (name, value) pairs, each written to the `parameters` table.
    pub parameters: Vec<(String, String)>,
}

/// A run as stored.
#[derive(Clone, Debug, PartialEq)]
pub struct RunInfo {
    /// Row id.
    pub id: RunId,
    /// What it was started with.
    pub run: NewRun,
    /// Unix time of the start, s.
    pub started_unix_s: f64,
    /// Unix time the run completed every groove, if it did.
    pub finished_unix_s: Option<f64>,
    /// Survivors counted the next day (seed 001 N_sur), once entered.
    pub n_sur: Option<u32>,
}

/// The journal: one SQLite file.
pub struct Journal {
    pub(super) conn: Connection,
    pub(super) file: PathBuf,
}

const SCHEMA: &str = "
CREATE TABLE IF NOT EXISTS runs (
    id INTEGER PRIMARY KEY, layout_path TEXT NOT NULL, layout_name TEXT NOT NULL,
    rig TEXT NOT NULL, seed INTEGER NOT NULL, operator TEXT NOT NULL,
    origin_x_um REAL NOT NULL, origin_y_um REAL NOT NULL, started_unix_s REAL NOT NULL,
    finished_unix_s REAL, n_sur INTEGER, n_sur_entered_by TEXT);
CREATE TABLE IF NOT EXISTS parameters (
    run_id INTEGER NOT NULL REFERENCES runs(id), name TEXT NOT NULL, value TEXT NOT NULL,
    PRIMARY KEY (run_id, name));
CREATE TABLE IF NOT EXISTS attempts (
    run_id INTEGER NOT NULL REFERENCES runs(id), seq INTEGER NOT NULL,
    m INTEGER NOT NULL, n INTEGER NOT NULL, kind TEXT NOT NULL, outcome TEXT NOT NULL,
    target_u_px REAL, target_v_px REAL, detection TEXT NOT NULL, image_path TEXT,
    stage_x_um REAL, stage_y_um REAL, volume_nl REAL, success INTEGER,
    cycle_s REAL NOT NULL, detect_real_ms REAL, note TEXT NOT NULL,
    started_unix_s REAL NOT NULL, finished_unix_s REAL, success_by TEXT,
    tries INTEGER NOT NULL DEFAULT 1,
    PRIMARY KEY (run_id, m, n));
CREATE TABLE IF NOT EXISTS calibrations (
    id INTEGER PRIMARY KEY, objective TEXT NOT NULL, created_unix_s REAL NOT NULL,
    operator TEXT NOT NULL, stage_from_pixel TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS taught_points (
    id INTEGER PRIMARY KEY, rig TEXT NOT NULL, objective TEXT NOT NULL,
    created_unix_s REAL NOT NULL, operator TEXT NOT NULL, how TEXT NOT NULL,
    b_x_um REAL NOT NULL, b_y_um REAL NOT NULL, b_z_um REAL NOT NULL);
";

/// Columns added to `attempts` after the first release, added to older journals on open.
const ADDED_ATTEMPT_COLUMNS: [(&str, &str); 2] = [
    ("success_by", "TEXT"),
    ("tries", "INTEGER NOT NULL DEFAULT 1"),
];

/// Seconds since the Unix epoch (0 if the system clock is before it).
pub(super) fn unix_now_s() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

impl Journal {
    /// Open (creating it and its folder if needed) the journal at `path`, in WAL mode.
    pub fn open(path: &Path) -> Result<Self, JournalError> {
        let file = path.to_path_buf();
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| JournalError::Folder {
                file: path.display().to_string(),
                reason: e.to_string(),
            })?;
        }
        let conn = Connection::open(path).map_err(|source| JournalError::Sqlite {
            file: path.display().to_string(),
            operation: "open",
            source,
        })?;
        let journal = Self { conn, file };
        let setup = journal
            .conn
            .pragma_update(None, "journal_mode", "WAL")
            .and_then(|()| {
                journal.conn.pragma_update(None, "synchronous", "FULL")?;
                journal
                    .conn
                    .busy_timeout(std::time::Duration::from_secs(5))?;
                journal.conn.execute_batch(SCHEMA)?;
                journal.conn.execute_batch(super::audit::AUDIT_SCHEMA)?;
                journal.conn.execute_batch(super::imd_trials::IMD_SCHEMA)
            });
        journal.check("create the schema", setup)?;
        journal.add_missing_columns()?;
        Ok(journal)
    }

    /// Bring a journal written by an older version up to the current `attempts` columns.
    fn add_missing_columns(&self) -> Result<(), JournalError> {
        let names = self
            .conn
            .prepare("PRAGMA table_info(attempts)")
            .and_then(|mut s| {
                s.query_map([], |r| r.get::<_, String>(1))?
                    .collect::<Result<Vec<_>, _>>()
            });
        let names = self.check("read the attempts columns", names)?;
        for (column, kind) in ADDED_ATTEMPT_COLUMNS {
            if !names.iter().any(|n| n == column) {
                let sql = format!("ALTER TABLE attempts ADD COLUMN {column} {kind}");
                self.check("add a column", self.conn.execute_batch(&sql))?;
            }
        }
        Ok(())
    }

    /// SQLite's own check of the whole file (`PRAGMA integrity_check`): `ok` when it is sound,
    /// else its list of problems, one a line.
    pub fn integrity_check(&self) -> Result<String, JournalError> {
        let rows = self
            .conn
            .prepare("PRAGMA integrity_check")
            .and_then(|mut s| {
                s.query_map([], |r| r.get::<_, String>(0))?
                    .collect::<Result<Vec<_>, _>>()
            });
        Ok(self.check("check its integrity", rows)?.join("\n"))
    }

    /// The journal file.
    pub fn path(&self) -> &Path {
        &self.file
    }

    /// `result` with an SQLite error turned into a [`JournalError`] naming the file.
    pub(super) fn check<T>(
        &self,
        operation: &'static str,
        result: rusqlite::Result<T>,
    ) -> Result<T, JournalError> {
        result.map_err(|source| JournalError::Sqlite {
            file: self.file.display().to_string(),
            operation,
            source,
        })
    }

    /// Record a new run and its parameters, with its audit row; returns its id.
    pub fn start_run(&mut self, run: &NewRun) -> Result<RunId, JournalError> {
        let conn = &mut self.conn;
        let result = (|| {
            let tx = conn.transaction()?;
            tx.execute(
                "INSERT INTO runs (layout_path, layout_name, rig, seed, operator, origin_x_um, \
                 origin_y_um, started_unix_s) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)",
                params![
                    run.layout_path,
                    run.layout_name,
                    run.rig,
                    run.seed as i64,
                    run.operator,
                    run.origin_stage_um[0],
                    run.origin_stage_um[1],
                    unix_now_s()
                ],
            )?;
            let id = tx.last_insert_rowid();
            for (name, value) in &run.parameters {
                tx.execute(
                    "INSERT OR REPLACE INTO parameters (run_id, name, value) VALUES (?1, ?2, ?3)",
                    params![id, name, value],
                )?;
            }
            let what = format!(
                "run {id}: {} on {} (seed {})",
                run.layout_name, run.rig, run.seed
            );
            let settings: Vec<String> = run
                .parameters
                .iter()
                .map(|(name, value)| format!("{name} = {value}"))
                .collect();
            let event = AuditEvent::new(&run.operator, AuditKind::RunStarted, what)
                .new_value(settings.join("; "));
            super::audit::insert(&tx, &event, unix_now_s())?;
            tx.commit().map(|()| id)
        })();
        self.check("start a run", result)
    }

    /// The run with id `id`.
    pub fn run(&self, id: RunId) -> Result<RunInfo, JournalError> {
        let row = self.conn.query_row(
            "SELECT layout_path, layout_name, rig, seed, operator, origin_x_um, origin_y_um, \
             started_unix_s, finished_unix_s, n_sur FROM runs WHERE id = ?1",
            params![id],
            |r| {
                Ok((
                    NewRun {
                        layout_path: r.get(0)?,
                        layout_name: r.get(1)?,
                        rig: r.get(2)?,
                        seed: r.get::<_, i64>(3)? as u64,
                        operator: r.get(4)?,
                        origin_stage_um: [r.get(5)?, r.get(6)?],
                        parameters: Vec::new(),
                    },
                    r.get(7)?,
                    r.get(8)?,
                    r.get::<_, Option<i64>>(9)?,
                ))
            },
        );
        let Some((mut run, started, finished, n_sur)) = self.check("read a run", row.optional())?
        else {
            return Err(JournalError::NoSuchRun {
                file: self.file.display().to_string(),
                run: id,
            });
        };
        let mut stmt = self.check(
            "read parameters",
            self.conn
                .prepare("SELECT name, value FROM parameters WHERE run_id = ?1 ORDER BY name"),
        )?;
        let rows = stmt.query_map(params![id], |r| Ok((r.get(0)?, r.get(1)?)));
        run.parameters = self.check("read parameters", rows.and_then(Iterator::collect))?;
        Ok(RunInfo {
            id,
            run,
            started_unix_s: started,
            finished_unix_s: finished,
            n_sur: n_sur.map(|n| n as u32),
        })
    }

    /// Runs that never completed every groove (killed, stopped or failed), newest first: what
    /// a restart offers to resume.
    pub fn interrupted_runs(&self) -> Result<Vec<RunInfo>, JournalError> {
        let ids = self
            .conn
            .prepare("SELECT id FROM runs WHERE finished_unix_s IS NULL ORDER BY id DESC")
            .and_then(|mut s| {
                s.query_map([], |r| r.get(0))?
                    .collect::<Result<Vec<_>, _>>()
            });
        let ids: Vec<RunId> = self.check("find interrupted runs", ids)?;
        ids.into_iter().map(|id| self.run(id)).collect()
    }

    /// Mark the run complete: every groove has an outcome.
    pub fn finish_run(&mut self, id: RunId) -> Result<(), JournalError> {
        let r = self.conn.execute(
            "UPDATE runs SET finished_unix_s = ?2 WHERE id = ?1",
            params![id, unix_now_s()],
        );
        self.check("finish a run", r).map(|_| ())
    }

    /// Enter the survivors counted the next day (seed 001 N_sur, eq. 13 and 15).
    pub fn set_survivors(&mut self, id: RunId, n_sur: u32, by: &str) -> Result<(), JournalError> {
        let r = self.conn.execute(
            "UPDATE runs SET n_sur = ?2, n_sur_entered_by = ?3 WHERE id = ?1",
            params![id, n_sur, by],
        );
        match self.check("enter survivors", r)? {
            0 => Err(JournalError::NoSuchRun {
                file: self.file.display().to_string(),
                run: id,
            }),
            _ => Ok(()),
        }
    }

    /// Store a pixel → stage calibration for an objective/zoom (row-major 2 × 2, µm per px), with
    /// its audit row (the calibration it replaces and the new one).
    pub fn save_calibration(
        &mut self,
        objective: &str,
        operator: &str,
        stage_from_pixel: [[f64; 2]; 2],
    ) -> Result<(), JournalError> {
        let json = serde_json::json!(stage_from_pixel).to_string();
        let old = self
            .latest_calibration(objective)?
            .map(|m| serde_json::json!(m).to_string());
        let mut event = AuditEvent::new(
            operator,
            AuditKind::Calibration,
            format!("stage from pixel (µm/px), objective {objective}"),
        )
        .new_value(json.clone());
        event.old = old;
        let conn = &mut self.conn;
        let r = (|| {
            let tx = conn.transaction()?;
            let now = unix_now_s();
            tx.execute(
                "INSERT INTO calibrations (objective, created_unix_s, operator, stage_from_pixel) \
                 VALUES (?1, ?2, ?3, ?4)",
                params![objective, now, operator, json],
            )?;
            super::audit::insert(&tx, &event, now)?;
            tx.commit()
        })();
        self.check("save a calibration", r)
    }

    /// The newest calibration stored for `objective`, if any.
    pub fn latest_calibration(
        &self,
        objective: &str,
    ) -> Result<Option<[[f64; 2]; 2]>, JournalError> {
        let r = self
            .conn
            .query_row(
                "SELECT stage_from_pixel FROM calibrations WHERE objective = ?1 \
                 ORDER BY id DESC LIMIT 1",
                params![objective],
                |r| r.get::<_, String>(0),
            )
            .optional();
        let text = self.check("read a calibration", r)?;
        Ok(text.and_then(|t| serde_json::from_str(&t).ok()))
    }
}
