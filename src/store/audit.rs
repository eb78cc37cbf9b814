//! The audit trail (issue 13 item 4): who changed what on the rig, when, from which value to
//! which: parameters, calibrations, logins (and refusals, lock-outs), taught points, users, and
//! the start, resume, stop and end of runs. One row per event in the journal's `audit` table,
//! written by the journal itself where the journal is what changes (calibrations, points,
//! runs) and by the one place each other event happens; read back in order and exported as CSV
//! for a lab's records.

use super::journal::{Journal, JournalError, unix_now_s};
use rusqlite::params;
use std::path::Path;

/// The table, created on open; a journal written before it existed simply gains it.
pub(super) const AUDIT_SCHEMA: &str = "
CREATE TABLE IF NOT EXISTS audit (
    id INTEGER PRIMARY KEY, at_unix_s REAL NOT NULL, who TEXT NOT NULL, kind TEXT NOT NULL,
    what TEXT NOT NULL, old_value TEXT, new_value TEXT);
";

/// What kind of event a row records.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum AuditKind {
    /// A setting of the rig or the recognition changed.
    Parameter,
    /// A pixel → stage calibration was stored.
    Calibration,
    /// Injection point B (and with it standby point A) was taught.
    TaughtPoint,
    /// A user logged in.
    Login,
    /// A user logged out.
    Logout,
    /// A login was refused (wrong name or password).
    LoginFailed,
    /// A login was refused because login is locked after repeated failures.
    LockedOut,
    /// A user was added to the users file.
    UserAdded,
    /// A user was removed from the users file.
    UserRemoved,
    /// A batch run started.
    RunStarted,
    /// An interrupted run was resumed.
    RunResumed,
    /// A run stopped before every groove had an outcome (Stop, a device, the journal).
    RunStopped,
    /// A run gave every groove an outcome.
    RunFinished,
}

impl AuditKind {
    /// Every kind, in the order the audit window offers them.
    pub const ALL: [AuditKind; 13] = [
        AuditKind::Parameter,
        AuditKind::Calibration,
        AuditKind::TaughtPoint,
        AuditKind::Login,
        AuditKind::Logout,
        AuditKind::LoginFailed,
        AuditKind::LockedOut,
        AuditKind::UserAdded,
        AuditKind::UserRemoved,
        AuditKind::RunStarted,
        AuditKind::RunResumed,
        AuditKind::RunStopped,
        AuditKind::RunFinished,
    ];

    /// The word stored in the journal and the CSV.
    pub fn as_str(self) -> &'static str {
        match self {
            AuditKind::Parameter => "parameter",
            AuditKind::Calibration => "calibration",
            AuditKind::TaughtPoint => "taught point",
            AuditKind::Login => "login",
            AuditKind::Logout => "logout",
            AuditKind::LoginFailed => "login refused",
            AuditKind::LockedOut => "locked out",
            AuditKind::UserAdded => "user added",
            AuditKind::UserRemoved => "user removed",
            AuditKind::RunStarted => "run started",
            AuditKind::RunResumed => "run resumed",
            AuditKind::RunStopped => "run stopped",
            AuditKind::RunFinished => "run finished",
        }
    }
}

impl std::fmt::Display for AuditKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One event: who did what, and the value before and after where there is one.
#[derive(Clone, Debug, PartialEq)]
pub struct AuditEvent {
    /// The user (or the headless command's user; `auto` for the run's own decisions).
    pub who: String,
    /// What kind of event.
    pub kind: AuditKind,
    /// What it was about, in the lab's words ("injector volume", "run 3", "user ann").
    pub what: String,
    /// The value before, if there was one.
    pub old: Option<String>,
    /// The value after, if there is one.
    pub new: Option<String>,
}

impl AuditEvent {
    /// An event about `what` by `who`, without values.
    pub fn new(who: &str, kind: AuditKind, what: impl Into<String>) -> Self {
        Self {
            who: who.to_owned(),
            kind,
            what: what.into(),
            old: None,
            new: None,
        }
    }

    /// The same event with the value before.
    pub fn old(mut self, old: impl Into<String>) -> Self {
        self.old = Some(old.into());
        self
    }

    /// The same event with the value after.
    pub fn new_value(mut self, new: impl Into<String>) -> Self {
        self.new = Some(new.into());
        self
    }

    /// A parameter change from `old` to `new`, or `None` when nothing changed.
    pub fn parameter<T: std::fmt::Debug + PartialEq>(
        who: &str,
        what: &str,
        old: &T,
        new: &T,
    ) -> Option<Self> {
        (old != new).then(|| {
            AuditEvent::new(who, AuditKind::Parameter, what)
                .old(format!("{old:?}"))
                .new_value(format!("{new:?}"))
        })
    }
}

/// The audit row of a login attempt by `name`: who logged in with which role, or why they were
/// refused (a wrong password, the attempt that locks login, an attempt while locked, an
/// unreadable users or lock file). The one place every login of the app and of the headless
/// commands becomes an event.
pub fn login_event(
    name: &str,
    outcome: Result<&crate::auth::LoggedIn, &crate::auth::LoginFailed>,
) -> AuditEvent {
    use crate::auth::{LoginError, LoginFailed};
    let what = format!("user {name}");
    match outcome {
        Ok(logged_in) => {
            AuditEvent::new(name, AuditKind::Login, what).new_value(logged_in.session.role.as_str())
        }
        Err(LoginFailed::Refused { reason, .. }) => {
            let kind = match reason {
                LoginError::WrongCredentials { attempts_left: 0 }
                | LoginError::LockedOut { .. } => AuditKind::LockedOut,
                LoginError::WrongCredentials { .. } | LoginError::NoUsers => AuditKind::LoginFailed,
            };
            AuditEvent::new(name, kind, what).new_value(reason.to_string())
        }
        Err(e) => AuditEvent::new(name, AuditKind::LoginFailed, what).new_value(e.to_string()),
    }
}

/// The audit row of a headless command's login ([`crate::auth::log_in_headless`]): as
/// [`login_event`], and a right password whose role may not run the rig is a refusal.
pub fn headless_login_event(
    name: &str,
    outcome: &Result<crate::auth::LoggedIn, crate::auth::HeadlessLoginError>,
) -> AuditEvent {
    use crate::auth::HeadlessLoginError;
    match outcome {
        Ok(logged_in) => AuditEvent::new(name, AuditKind::Login, format!("user {name}"))
            .new_value(logged_in.session.role.as_str()),
        Err(HeadlessLoginError::Failed(failed)) => login_event(name, Err(failed)),
        Err(e @ HeadlessLoginError::NotAllowed { .. }) => {
            AuditEvent::new(name, AuditKind::LoginFailed, format!("user {name}"))
                .new_value(e.to_string())
        }
    }
}

/// A row of the trail as stored.
#[derive(Clone, Debug, PartialEq)]
pub struct AuditRow {
    /// Row id (the order events were recorded in).
    pub id: i64,
    /// Unix time, s.
    pub at_unix_s: f64,
    /// The same time in UTC, ISO 8601 (`2026-12-17T10:20:31.123Z`).
    pub at_utc: String,
    /// Kind as stored; a word this version does not know is kept as written.
    pub kind: String,
    /// The event's other fields.
    pub who: String,
    /// What it was about.
    pub what: String,
    /// The value before.
    pub old: Option<String>,
    /// The value after.
    pub new: Option<String>,
}

impl AuditRow {
    /// True when `text` (case-insensitive) appears in who, kind, what or either value; an empty
    /// text matches every row.
    pub fn matches(&self, text: &str) -> bool {
        let text = text.trim().to_lowercase();
        let fields = [
            Some(self.who.as_str()),
            Some(self.kind.as_str()),
            Some(self.what.as_str()),
            self.old.as_deref(),
            self.new.as_deref(),
        ];
        text.is_empty()
            || fields
                .into_iter()
                .flatten()
                .any(|f| f.to_lowercase().contains(&text))
    }
}

/// Insert `event` at `at_unix_s` on `conn` (a journal connection or one of its transactions).
pub(super) fn insert(
    conn: &rusqlite::Connection,
    event: &AuditEvent,
    at_unix_s: f64,
) -> rusqlite::Result<()> {
    conn.execute(
        "INSERT INTO audit (at_unix_s, who, kind, what, old_value, new_value) \
         VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
        params![
            at_unix_s,
            event.who,
            event.kind.as_str(),
            event.what,
            event.old,
            event.new
        ],
    )
    .map(|_| ())
}

impl Journal {
    /// Record `event` now.
    pub fn record(&mut self, event: &AuditEvent) -> Result<(), JournalError> {
        let r = insert(&self.conn, event, unix_now_s());
        self.check("record an audit event", r)
    }

    /// The whole trail, oldest first.
    pub fn audit_trail(&self) -> Result<Vec<AuditRow>, JournalError> {
        let rows = self
            .conn
            .prepare(
                "SELECT id, at_unix_s, strftime('%Y-%m-%dT%H:%M:%fZ', at_unix_s, 'unixepoch'), \
                 kind, who, what, old_value, new_value FROM audit ORDER BY id",
            )
            .and_then(|mut s| {
                s.query_map([], |r| {
                    Ok(AuditRow {
                        id: r.get(0)?,
                        at_unix_s: r.get(1)?,
                        at_utc: r.get(2)?,
                        kind: r.get(3)?,
                        who: r.get(4)?,
                        what: r.get(5)?,
                        old: r.get(6)?,
                        new: r.get(7)?,
                    })
                })?
                .collect::<Result<Vec<_>, _>>()
            });
        self.check("read the audit trail", rows)
    }
}

/// Record `event` in the journal at `journal` (opened for this one row): for the places that
/// hold no journal of their own (login, the users file). Returns the error in words for the
/// caller to show; the event itself has already happened.
pub fn record_in(journal: &Path, event: &AuditEvent) -> Result<(), JournalError> {
    Journal::open(journal)?.record(event)
}

/// The CSV text of `rows`: a header line, then one line per row; fields with a comma, quote or
/// line break are quoted (RFC 4180).
pub fn audit_csv(rows: &[AuditRow]) -> String {
    let mut text = String::from("id,time_utc,unix_s,who,kind,what,old,new\n");
    for r in rows {
        let fields = [
            r.id.to_string(),
            r.at_utc.clone(),
            format!("{:.3}", r.at_unix_s),
            r.who.clone(),
            r.kind.clone(),
            r.what.clone(),
            r.old.clone().unwrap_or_default(),
            r.new.clone().unwrap_or_default(),
        ];
        let line: Vec<String> = fields.iter().map(|f| super::export::field(f)).collect();
        text.push_str(&line.join(","));
        text.push('\n');
    }
    text
}

/// Write the CSV of `rows` to `path` atomically.
pub fn write_audit_csv(rows: &[AuditRow], path: &Path) -> Result<(), super::export::ExportError> {
    crate::atomic_file::write_atomic(path, audit_csv(rows).as_bytes()).map_err(|source| {
        super::export::ExportError::Write {
            file: path.display().to_string(),
            source,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_come_back_in_order_with_their_values_and_a_utc_time() {
        let dir = tempfile::tempdir().unwrap();
        let mut j = Journal::open(&dir.path().join("j.db")).unwrap();
        j.record(&AuditEvent::new("ann", AuditKind::Login, "user ann"))
            .unwrap();
        let change = AuditEvent::parameter("ann", "injector volume", &4.6, &9.2).unwrap();
        j.record(&change).unwrap();
        assert_eq!(AuditEvent::parameter("ann", "volume", &1, &1), None);
        let rows = j.audit_trail().unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(
            (rows[0].kind.as_str(), rows[0].old.as_deref()),
            ("login", None)
        );
        assert_eq!(rows[1].old.as_deref(), Some("4.6"));
        assert_eq!(rows[1].new.as_deref(), Some("9.2"));
        assert!(rows[1].at_utc.ends_with('Z') && rows[1].at_utc.starts_with("20"));
        assert!(rows[1].matches("VOLUME") && !rows[1].matches("bob"));
    }

    #[test]
    fn the_csv_quotes_commas_quotes_and_line_breaks() {
        let row = AuditRow {
            id: 1,
            at_unix_s: 0.0,
            at_utc: "1970-01-01T00:00:00.000Z".into(),
            kind: "parameter".into(),
            who: "ann".into(),
            what: "note, \"first\"".into(),
            old: Some("a\nb".into()),
            new: None,
        };
        let text = audit_csv(&[row]);
        let line = text.lines().nth(1).unwrap();
        assert_eq!(
            line,
            "1,1970-01-01T00:00:00.000Z,0.000,ann,parameter,\"note, \"\"first\"\"\",\"a"
        );
        assert!(text.ends_with("b\",\n"));
    }
}
