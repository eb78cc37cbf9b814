//! Taught injection points (seed 001 "Preparation for the experimental study": injection point
//! B, the needle tip on the agarose surface at the image centre), stored per rig and objective
//! so that a later run, in the app or headless, starts from the point the operator taught and
//! never from a guess. Standby point A follows from B ([`crate::workflow::InjectionPoints`]).

use super::audit::{AuditEvent, AuditKind};
use super::journal::{Journal, JournalError, unix_now_s};
use rusqlite::{OptionalExtension, params};

/// How a point was taught.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TaughtBy {
    /// The operator jogged the tip onto the crosshair and pressed Teach B.
    Hand,
    /// The needle tip was found in the camera image and brought onto the crosshair.
    Vision,
}

impl TaughtBy {
    fn as_str(self) -> &'static str {
        match self {
            TaughtBy::Hand => "hand",
            TaughtBy::Vision => "vision",
        }
    }

    fn parse(s: &str) -> Self {
        if s == "vision" {
            TaughtBy::Vision
        } else {
            TaughtBy::Hand
        }
    }
}

/// Injection point B as stored.
#[derive(Clone, Debug, PartialEq)]
pub struct TaughtPoint {
    /// Manipulator position of B, µm.
    pub injection_point_um: [f64; 3],
    /// Who taught it.
    pub operator: String,
    /// How.
    pub how: TaughtBy,
    /// Unix time, s.
    pub created_unix_s: f64,
}

impl Journal {
    /// Store injection point B for `rig` and `objective`, with its audit row (the point it
    /// replaces and the new one).
    pub fn save_injection_point(
        &mut self,
        rig: &str,
        objective: &str,
        operator: &str,
        how: TaughtBy,
        b_um: [f64; 3],
    ) -> Result<(), JournalError> {
        let um = |p: [f64; 3]| format!("({:.1}, {:.1}, {:.1}) µm", p[0], p[1], p[2]);
        let mut event = AuditEvent::new(
            operator,
            AuditKind::TaughtPoint,
            format!(
                "injection point B by {}, rig {rig}, objective {objective}",
                how.as_str()
            ),
        )
        .new_value(um(b_um));
        event.old = self
            .injection_point(rig, objective)?
            .map(|p| um(p.injection_point_um));
        let conn = &mut self.conn;
        let r = (|| {
            let tx = conn.transaction()?;
            let now = unix_now_s();
            tx.execute(
                "INSERT INTO taught_points (rig, objective, created_unix_s, operator, how, \
                 b_x_um, b_y_um, b_z_um) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)",
                params![
                    rig,
                    objective,
                    now,
                    operator,
                    how.as_str(),
                    b_um[0],
                    b_um[1],
                    b_um[2]
                ],
            )?;
            super::audit::insert(&tx, &event, now)?;
            tx.commit()
        })();
        self.check("store injection point B", r)
    }

    /// The newest injection point B taught for `rig` and `objective`, if any.
    pub fn injection_point(
        &self,
        rig: &str,
        objective: &str,
    ) -> Result<Option<TaughtPoint>, JournalError> {
        let r = self
            .conn
            .query_row(
                "SELECT b_x_um, b_y_um, b_z_um, operator, how, created_unix_s FROM taught_points \
                 WHERE rig = ?1 AND objective = ?2 ORDER BY id DESC LIMIT 1",
                params![rig, objective],
                |r| {
                    Ok(TaughtPoint {
                        injection_point_um: [r.get(0)?, r.get(1)?, r.get(2)?],
                        operator: r.get(3)?,
                        how: TaughtBy::parse(&r.get::<_, String>(4)?),
                        created_unix_s: r.get(5)?,
                    })
                },
            )
            .optional();
        self.check("read injection point B", r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_newest_point_of_the_rig_and_objective_is_returned() {
        let dir = tempfile::tempdir().unwrap();
        let mut j = Journal::open(&dir.path().join("fresh/j.db")).unwrap();
        assert_eq!(j.injection_point("rig-a", "4x").unwrap(), None);
        j.save_injection_point("rig-a", "4x", "ann", TaughtBy::Hand, [1.0, 2.0, 3.0])
            .unwrap();
        j.save_injection_point("rig-a", "4x", "bob", TaughtBy::Vision, [4.0, 5.0, 6.0])
            .unwrap();
        j.save_injection_point("rig-b", "4x", "bob", TaughtBy::Hand, [7.0, 8.0, 9.0])
            .unwrap();
        let p = j.injection_point("rig-a", "4x").unwrap().unwrap();
        assert_eq!(p.injection_point_um, [4.0, 5.0, 6.0]);
        assert_eq!((p.operator.as_str(), p.how), ("bob", TaughtBy::Vision));
        assert_eq!(j.injection_point("rig-a", "10x").unwrap(), None);
    }
}
