//! One journal row per one-click IMD run (seed 000 IV-B: "30 automated injection trials"), and
//! one per phase it went through (Table I's stages and the pipette's): the trial is committed
//! when it starts, each phase when it ends (done, stopped or failed) with its rig time, an
//! `intent` before the nano injector fires and `injected` only once it confirmed, like the
//! batch journal's grooves. A trial still at `intent` after a kill is for a check by eye.

use super::audit::{AuditEvent, AuditKind};
use super::journal::{Journal, JournalError, unix_now_s};
use rusqlite::params;

/// Row id of an IMD trial.
pub type TrialId = i64;

/// The tables, created on open.
pub(super) const IMD_SCHEMA: &str = "
CREATE TABLE IF NOT EXISTS imd_trials (
    id INTEGER PRIMARY KEY, rig TEXT NOT NULL, operator TEXT NOT NULL, seed INTEGER NOT NULL,
    started_unix_s REAL NOT NULL, finished_unix_s REAL, outcome TEXT NOT NULL,
    holder_x_um REAL, holder_y_um REAL, target_u_px REAL, target_v_px REAL,
    delivered_x_um REAL, delivered_y_um REAL, delivered_z_um REAL, volume_nl REAL,
    note TEXT NOT NULL DEFAULT '');
CREATE TABLE IF NOT EXISTS imd_phases (
    trial_id INTEGER NOT NULL REFERENCES imd_trials(id), seq INTEGER NOT NULL,
    phase TEXT NOT NULL, ended TEXT NOT NULL, rig_s REAL NOT NULL, note TEXT NOT NULL,
    PRIMARY KEY (trial_id, seq));
";

/// Where a trial is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TrialOutcome {
    /// Running (or killed before the injection intent).
    Running,
    /// The nano injector was about to fire (or fired); no confirmation yet.
    Intent,
    /// The injector confirmed the delivery and the run ended.
    Injected,
    /// Stop ended the run before the injector was asked to fire.
    Stopped,
    /// A device or a vision step failed before the injector was asked to fire.
    Failed,
    /// The injector was asked to fire but did not confirm (Stop or a failure): check by eye.
    Uncertain,
}

impl TrialOutcome {
    /// The word stored in the journal.
    pub fn as_str(self) -> &'static str {
        match self {
            TrialOutcome::Running => "running",
            TrialOutcome::Intent => "intent",
            TrialOutcome::Injected => "injected",
            TrialOutcome::Stopped => "stopped",
            TrialOutcome::Failed => "failed",
            TrialOutcome::Uncertain => "uncertain - check by eye",
        }
    }

    fn parse(s: &str) -> Self {
        match s {
            "running" => TrialOutcome::Running,
            "intent" => TrialOutcome::Intent,
            "injected" => TrialOutcome::Injected,
            "stopped" => TrialOutcome::Stopped,
            "failed" => TrialOutcome::Failed,
            _ => TrialOutcome::Uncertain,
        }
    }
}

/// One phase of a trial as recorded.
#[derive(Clone, Debug, PartialEq)]
pub struct PhaseRow {
    /// The phase's name.
    pub phase: String,
    /// `done`, `stopped` or `failed`.
    pub ended: String,
    /// Its rig time, s.
    pub rig_s: f64,
    /// What it found, or why it ended.
    pub note: String,
}

/// A trial as stored.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialRow {
    /// Row id.
    pub id: TrialId,
    /// The rig.
    pub rig: String,
    /// Who ran it.
    pub operator: String,
    /// Seed of the simulated rig (0 on a real one).
    pub seed: u64,
    /// Where it is.
    pub outcome: TrialOutcome,
    /// Stage µm that put the holder centre on the axis, once centred.
    pub holder_stage_um: Option<[f64; 2]>,
    /// The injection target in the stereoscope image, px, once aligned.
    pub target_px: Option<[f64; 2]>,
    /// The pipette manipulator's position when the injector fired, µm.
    pub delivered_um: Option<[f64; 3]>,
    /// The volume the injector confirmed, nL.
    pub volume_nl: Option<f64>,
    /// Why it ended early, or empty.
    pub note: String,
    /// Its phases in order.
    pub phases: Vec<PhaseRow>,
    /// Whether the trial has ended.
    pub finished: bool,
}

impl Journal {
    /// Record a new IMD trial (with its audit row); returns its id.
    pub fn start_imd_trial(
        &mut self,
        rig: &str,
        operator: &str,
        seed: u64,
    ) -> Result<TrialId, JournalError> {
        let conn = &mut self.conn;
        let r = (|| {
            let tx = conn.transaction()?;
            let now = unix_now_s();
            tx.execute(
                "INSERT INTO imd_trials (rig, operator, seed, started_unix_s, outcome) \
                 VALUES (?1, ?2, ?3, ?4, ?5)",
                params![
                    rig,
                    operator,
                    seed as i64,
                    now,
                    TrialOutcome::Running.as_str()
                ],
            )?;
            let id = tx.last_insert_rowid();
            let what = format!("IMD trial {id} on {rig} (seed {seed})");
            super::audit::insert(
                &tx,
                &AuditEvent::new(operator, AuditKind::RunStarted, what),
                now,
            )?;
            tx.commit().map(|()| id)
        })();
        self.check("start an IMD trial", r)
    }

    /// Record that `phase` of trial `id` ended (`done`, `stopped` or `failed`) after `rig_s`.
    pub fn end_imd_phase(
        &mut self,
        id: TrialId,
        phase: &str,
        ended: &str,
        rig_s: f64,
        note: &str,
    ) -> Result<(), JournalError> {
        let r = self.conn.execute(
            "INSERT INTO imd_phases (trial_id, seq, phase, ended, rig_s, note) VALUES (?1, \
             (SELECT COUNT(*) FROM imd_phases WHERE trial_id = ?1), ?2, ?3, ?4, ?5)",
            params![id, phase, ended, rig_s, note],
        );
        self.check("record an IMD phase", r).map(|_| ())
    }

    /// Record where centering put the holder (stage µm) and where alignment put the target.
    pub fn set_imd_positions(
        &mut self,
        id: TrialId,
        holder_stage_um: Option<[f64; 2]>,
        target_px: Option<[f64; 2]>,
    ) -> Result<(), JournalError> {
        let r = self.conn.execute(
            "UPDATE imd_trials SET holder_x_um = COALESCE(?2, holder_x_um), \
             holder_y_um = COALESCE(?3, holder_y_um), target_u_px = COALESCE(?4, target_u_px), \
             target_v_px = COALESCE(?5, target_v_px) WHERE id = ?1",
            params![
                id,
                holder_stage_um.map(|p| p[0]),
                holder_stage_um.map(|p| p[1]),
                target_px.map(|p| p[0]),
                target_px.map(|p| p[1])
            ],
        );
        self.check("record IMD positions", r).map(|_| ())
    }

    /// Commit the intent to fire with the pipette at `at_um`, before the injector is asked.
    pub fn imd_intent(&mut self, id: TrialId, at_um: [f64; 3]) -> Result<(), JournalError> {
        let r = self.conn.execute(
            "UPDATE imd_trials SET outcome = ?2, delivered_x_um = ?3, delivered_y_um = ?4, \
             delivered_z_um = ?5 WHERE id = ?1",
            params![
                id,
                TrialOutcome::Intent.as_str(),
                at_um[0],
                at_um[1],
                at_um[2]
            ],
        );
        self.check("record an IMD injection intent", r).map(|_| ())
    }

    /// The injector confirmed `volume_nl`: the trial has injected (the retract may follow).
    pub fn imd_injected(&mut self, id: TrialId, volume_nl: f64) -> Result<(), JournalError> {
        let r = self.conn.execute(
            "UPDATE imd_trials SET outcome = ?2, volume_nl = ?3 WHERE id = ?1",
            params![id, TrialOutcome::Injected.as_str(), volume_nl],
        );
        self.check("record an IMD delivery", r).map(|_| ())
    }

    /// End trial `id`: a trial that injected stays injected; one still at `intent` becomes
    /// uncertain; any other becomes `otherwise` (stopped or failed). An audit row says how it
    /// ended.
    pub fn finish_imd_trial(
        &mut self,
        id: TrialId,
        otherwise: TrialOutcome,
        note: &str,
    ) -> Result<TrialOutcome, JournalError> {
        let conn = &mut self.conn;
        let r = (|| {
            let tx = conn.transaction()?;
            let (now_outcome, operator, rig): (String, String, String) = tx.query_row(
                "SELECT outcome, operator, rig FROM imd_trials WHERE id = ?1",
                params![id],
                |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)),
            )?;
            let outcome = match TrialOutcome::parse(&now_outcome) {
                TrialOutcome::Injected => TrialOutcome::Injected,
                TrialOutcome::Intent => TrialOutcome::Uncertain,
                _ => otherwise,
            };
            let now = unix_now_s();
            tx.execute(
                "UPDATE imd_trials SET outcome = ?2, note = ?3, finished_unix_s = ?4 WHERE id = ?1",
                params![id, outcome.as_str(), note, now],
            )?;
            let kind = match outcome {
                TrialOutcome::Injected => AuditKind::RunFinished,
                _ => AuditKind::RunStopped,
            };
            let what = format!("IMD trial {id} on {rig}: {}", outcome.as_str());
            let mut event = AuditEvent::new(&operator, kind, what);
            if !note.is_empty() {
                event = event.new_value(note.to_string());
            }
            super::audit::insert(&tx, &event, now)?;
            tx.commit().map(|()| outcome)
        })();
        self.check("finish an IMD trial", r)
    }

    /// The trial with id `id` and its phases.
    pub fn imd_trial(&self, id: TrialId) -> Result<TrialRow, JournalError> {
        let row = self.conn.query_row(
            "SELECT rig, operator, seed, outcome, holder_x_um, holder_y_um, target_u_px, \
             target_v_px, delivered_x_um, delivered_y_um, delivered_z_um, volume_nl, note, \
             finished_unix_s FROM imd_trials WHERE id = ?1",
            params![id],
            |r| {
                let pair = |a: Option<f64>, b: Option<f64>| a.zip(b).map(|(a, b)| [a, b]);
                let delivered = match (r.get(8)?, r.get(9)?, r.get(10)?) {
                    (Some(x), Some(y), Some(z)) => Some([x, y, z]),
                    _ => None,
                };
                Ok(TrialRow {
                    id,
                    rig: r.get(0)?,
                    operator: r.get(1)?,
                    seed: r.get::<_, i64>(2)? as u64,
                    outcome: TrialOutcome::parse(&r.get::<_, String>(3)?),
                    holder_stage_um: pair(r.get(4)?, r.get(5)?),
                    target_px: pair(r.get(6)?, r.get(7)?),
                    delivered_um: delivered,
                    volume_nl: r.get(11)?,
                    note: r.get(12)?,
                    phases: Vec::new(),
                    finished: r.get::<_, Option<f64>>(13)?.is_some(),
                })
            },
        );
        let mut trial = self.check("read an IMD trial", row)?;
        let phases = self
            .conn
            .prepare(
                "SELECT phase, ended, rig_s, note FROM imd_phases WHERE trial_id = ?1 \
                 ORDER BY seq",
            )
            .and_then(|mut s| {
                s.query_map(params![id], |r| {
                    Ok(PhaseRow {
                        phase: r.get(0)?,
                        ended: r.get(1)?,
                        rig_s: r.get(2)?,
                        note: r.get(3)?,
                    })
                })?
                .collect::<Result<Vec<_>, _>>()
            });
        trial.phases = self.check("read IMD phases", phases)?;
        Ok(trial)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_trial_records_its_phases_and_an_unconfirmed_intent_becomes_uncertain() {
        let dir = tempfile::tempdir().unwrap();
        let mut j = Journal::open(&dir.path().join("j.sqlite")).unwrap();
        let id = j.start_imd_trial("sim", "ann", 7).unwrap();
        j.end_imd_phase(id, "stage alignment", "done", 10.5, "")
            .unwrap();
        j.set_imd_positions(id, Some([1.0, 2.0]), None).unwrap();
        j.set_imd_positions(id, None, Some([300.0, 400.0])).unwrap();
        j.imd_intent(id, [1.0, 2.0, 3.0]).unwrap();
        j.end_imd_phase(id, "injection", "stopped", 0.4, "Stop")
            .unwrap();
        let ended = j
            .finish_imd_trial(id, TrialOutcome::Stopped, "Stop")
            .unwrap();
        assert_eq!(ended, TrialOutcome::Uncertain);
        let t = j.imd_trial(id).unwrap();
        assert_eq!(t.outcome, TrialOutcome::Uncertain);
        assert_eq!(t.holder_stage_um, Some([1.0, 2.0]));
        assert_eq!(t.target_px, Some([300.0, 400.0]));
        assert_eq!(t.delivered_um, Some([1.0, 2.0, 3.0]));
        assert!(t.finished);
        let names: Vec<_> = t
            .phases
            .iter()
            .map(|p| (p.phase.as_str(), p.ended.as_str()))
            .collect();
        assert_eq!(
            names,
            [("stage alignment", "done"), ("injection", "stopped")]
        );

        let id2 = j.start_imd_trial("sim", "ann", 8).unwrap();
        j.imd_intent(id2, [0.0; 3]).unwrap();
        j.imd_injected(id2, 50.0).unwrap();
        let ended = j.finish_imd_trial(id2, TrialOutcome::Stopped, "").unwrap();
        assert_eq!(
            ended,
            TrialOutcome::Injected,
            "a confirmed delivery stays injected"
        );
        let id3 = j.start_imd_trial("sim", "ann", 9).unwrap();
        let ended = j
            .finish_imd_trial(id3, TrialOutcome::Failed, "no gel")
            .unwrap();
        assert_eq!(ended, TrialOutcome::Failed);
        assert_eq!(j.imd_trial(id3).unwrap().note, "no gel");
    }
}
