//! One journal row per groove of a run (seed 001 Fig. 6, one pass of the cycle): an `intent`
//! row is committed before the needle goes down, and becomes `injected` only after the injector
//! confirmed. A row still at `intent` after a kill is resolved to `uncertain` on resume, never
//! re-injected and never dropped.

use super::journal::{Journal, JournalError, RunId, unix_now_s};
use rusqlite::params;

/// What became of one groove.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// The needle was about to go down (or went down); no confirmation yet.
    Intent,
    /// The injector confirmed the injection.
    Injected,
    /// Nothing was recognised (seed 001 Fig. 6 "if the recognition is unsuccessful"); the
    /// image is kept.
    Skipped,
    /// A device failed before the needle went down.
    Failed,
    /// The injection was started but never confirmed (killed or stopped): check by eye.
    Uncertain,
}

impl Outcome {
    /// The word stored in the journal and the CSV.
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Intent => "intent",
            Outcome::Injected => "injected",
            Outcome::Skipped => "skipped",
            Outcome::Failed => "failed",
            Outcome::Uncertain => "uncertain - check by eye",
        }
    }

    fn parse(s: &str) -> Outcome {
        match s {
            "intent" => Outcome::Intent,
            "injected" => Outcome::Injected,
            "skipped" => Outcome::Skipped,
            "failed" => Outcome::Failed,
            _ => Outcome::Uncertain,
        }
    }
}

/// One groove's row (seed 001 Fig. 6–7: target C in px, the stage position that put C on B).
#[derive(Clone, Debug, PartialEq)]
pub struct Attempt {
    /// Position in the serpentine order (0-based, seed 001 Fig. 5).
    pub seq: u32,
    /// Row M.
    pub m: u32,
    /// Column N.
    pub n: u32,
    /// What the groove holds (layout word).
    pub kind: String,
    /// What became of it.
    pub outcome: Outcome,
    /// Target point C in image px, when recognised.
    pub target_px: Option<[f64; 2]>,
    /// The recognition result or failure in words.
    pub detection: String,
    /// The frame kept for a skipped groove.
    pub image_path: Option<String>,
    /// Stage position in µm with C on injection point B.
    pub stage_um: Option<[f64; 2]>,
    /// Confirmed volume in nL.
    pub volume_nl: Option<f64>,
    /// Judged or operator-confirmed success (None until known).
    pub success: Option<bool>,
    /// Who judged it: `auto` (the run's own check) or the operator's name.
    pub success_by: Option<String>,
    /// How many times the groove was attempted (a groove that failed before the needle went
    /// down is tried once more on resume).
    pub tries: u32,
    /// Rig time of this groove's cycle, s (its share of seed 001 T_total).
    pub cycle_s: f64,
    /// Measured (real) recognition time in ms.
    pub detect_real_ms: Option<f64>,
    /// Free text: the device error, the stop.
    pub note: String,
}

/// How an intent row ends: confirmed, or uncertain with the reason.
#[derive(Clone, Debug, PartialEq)]
pub struct Completion {
    /// `Injected` once the injector confirmed, else `Uncertain`.
    pub outcome: Outcome,
    /// Confirmed volume in nL.
    pub volume_nl: Option<f64>,
    /// Judged success, if known.
    pub success: Option<bool>,
    /// Who judged it (`auto` for the run's own check).
    pub success_by: Option<String>,
    /// Rig time of the groove's cycle, s.
    pub cycle_s: f64,
    /// Why it is uncertain, or empty.
    pub note: String,
}

impl Journal {
    /// Commit `attempt` as the groove's row (an intent before the puncture, or a final
    /// skipped/failed). A groove whose row says `failed` is attempted again over that row
    /// (its `tries` count goes up); any other existing row is an error and stays as it was.
    pub fn insert_attempt(&mut self, run: RunId, a: &Attempt) -> Result<(), JournalError> {
        let r = self.conn.execute(
            "INSERT INTO attempts (run_id, seq, m, n, kind, outcome, target_u_px, target_v_px, \
             detection, image_path, stage_x_um, stage_y_um, volume_nl, success, cycle_s, \
             detect_real_ms, note, started_unix_s, success_by) VALUES \
             (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18, \
             ?19) ON CONFLICT (run_id, m, n) DO UPDATE SET outcome = excluded.outcome, \
             target_u_px = excluded.target_u_px, target_v_px = excluded.target_v_px, \
             detection = excluded.detection, image_path = excluded.image_path, \
             stage_x_um = excluded.stage_x_um, stage_y_um = excluded.stage_y_um, \
             volume_nl = excluded.volume_nl, success = excluded.success, \
             cycle_s = attempts.cycle_s + excluded.cycle_s, \
             detect_real_ms = excluded.detect_real_ms, note = excluded.note, \
             started_unix_s = excluded.started_unix_s, success_by = excluded.success_by, \
             finished_unix_s = NULL, tries = attempts.tries + 1 \
             WHERE attempts.outcome = 'failed'",
            params![
                run,
                a.seq,
                a.m,
                a.n,
                a.kind,
                a.outcome.as_str(),
                a.target_px.map(|p| p[0]),
                a.target_px.map(|p| p[1]),
                a.detection,
                a.image_path,
                a.stage_um.map(|p| p[0]),
                a.stage_um.map(|p| p[1]),
                a.volume_nl,
                a.success,
                a.cycle_s,
                a.detect_real_ms,
                a.note,
                unix_now_s(),
                a.success_by
            ],
        );
        match self.check("record an attempt", r)? {
            0 => Err(JournalError::AlreadyDone {
                file: self.file.display().to_string(),
                run,
                well: (a.m, a.n),
            }),
            _ => Ok(()),
        }
    }

    /// Complete groove (m, n) of `run` (its intent row) with `done`.
    pub fn complete_attempt(
        &mut self,
        run: RunId,
        (m, n): (u32, u32),
        done: &Completion,
    ) -> Result<(), JournalError> {
        let r = self.conn.execute(
            "UPDATE attempts SET outcome = ?4, volume_nl = ?5, success = ?6, \
             cycle_s = cycle_s + ?7, note = ?8, finished_unix_s = ?9, success_by = ?10 \
             WHERE run_id = ?1 AND m = ?2 AND n = ?3",
            params![
                run,
                m,
                n,
                done.outcome.as_str(),
                done.volume_nl,
                done.success,
                done.cycle_s,
                done.note,
                unix_now_s(),
                done.success_by
            ],
        );
        self.check("complete an attempt", r).map(|_| ())
    }

    /// The operator's inspection of an injected groove (seed 001 N_suc): injected or failed,
    /// recorded with who said so; it replaces an automatic judgement.
    pub fn set_success(
        &mut self,
        run: RunId,
        (m, n): (u32, u32),
        success: bool,
        by: &str,
    ) -> Result<(), JournalError> {
        let r = self.conn.execute(
            "UPDATE attempts SET success = ?4, success_by = ?5 WHERE run_id = ?1 AND m = ?2 \
             AND n = ?3 AND outcome IN ('injected', ?6)",
            params![run, m, n, success, by, Outcome::Uncertain.as_str()],
        );
        match self.check("confirm success", r)? {
            0 => Err(JournalError::NotInjected {
                file: self.file.display().to_string(),
                run,
                well: (m, n),
            }),
            _ => Ok(()),
        }
    }

    /// Resolve every `intent` row of `run` to `uncertain` (on resume after a kill: the needle
    /// may have injected; the sample is not injected again and is shown for a check by eye).
    /// Returns how many rows were resolved.
    pub fn resolve_intents(&mut self, run: RunId) -> Result<usize, JournalError> {
        let r = self.conn.execute(
            "UPDATE attempts SET outcome = ?2, note = 'interrupted after the injection intent; \
             not re-injected' WHERE run_id = ?1 AND outcome = 'intent'",
            params![run, Outcome::Uncertain.as_str()],
        );
        self.check("resolve intents", r)
    }

    /// Every row of `run` in serpentine order.
    pub fn attempts(&self, run: RunId) -> Result<Vec<Attempt>, JournalError> {
        let rows = self
            .conn
            .prepare(
                "SELECT seq, m, n, kind, outcome, target_u_px, target_v_px, detection, \
                 image_path, stage_x_um, stage_y_um, volume_nl, success, cycle_s, \
                 detect_real_ms, note, success_by, tries FROM attempts WHERE run_id = ?1 \
                 ORDER BY seq",
            )
            .and_then(|mut s| {
                s.query_map(params![run], |r| {
                    let pair = |a: Option<f64>, b: Option<f64>| a.zip(b).map(|(a, b)| [a, b]);
                    Ok(Attempt {
                        seq: r.get(0)?,
                        m: r.get(1)?,
                        n: r.get(2)?,
                        kind: r.get(3)?,
                        outcome: Outcome::parse(&r.get::<_, String>(4)?),
                        target_px: pair(r.get(5)?, r.get(6)?),
                        detection: r.get(7)?,
                        image_path: r.get(8)?,
                        stage_um: pair(r.get(9)?, r.get(10)?),
                        volume_nl: r.get(11)?,
                        success: r.get(12)?,
                        cycle_s: r.get(13)?,
                        detect_real_ms: r.get(14)?,
                        note: r.get(15)?,
                        success_by: r.get(16)?,
                        tries: r.get(17)?,
                    })
                })?
                .collect::<Result<Vec<_>, _>>()
            });
        self.check("read attempts", rows)
    }
}
