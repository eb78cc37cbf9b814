//! The journal (DESIGN.md "Journal"): SQLite, embedded, WAL. Runs, sample attempts written
//! before and after each physical action, parameters, calibrations and who was logged in, so a
//! killed run resumes without injecting a sample twice; and the CSV export of a run with the
//! metrics of seed 001 eq. 12–15.
//!
//! | module | what |
//! |---|---|
//! | [`journal`] | opening, schema, runs, parameters, calibrations, N_sur entry |
//! | [`attempts`] | one row per groove: intent before the puncture, outcome after |
//! | [`audit`] | the audit trail: who changed what, when, old and new value; its CSV |
//! | [`audit_cli`] | `microinject audit`: the trail printed or exported as CSV |
//! | [`imd_trials`] | one row per one-click IMD run and per phase it went through |
//! | [`taught`] | injection point B taught per rig and objective |
//! | [`export`] | CSV of a run's attempts and its Table 3 rows |

pub mod attempts;
pub mod audit;
pub mod audit_cli;
pub mod export;
pub mod imd_trials;
pub mod journal;
pub mod taught;

pub use attempts::{Attempt, Completion, Outcome};
pub use audit::{AuditEvent, AuditKind, AuditRow};
pub use imd_trials::{TrialId, TrialOutcome, TrialRow};
pub use journal::{Journal, JournalError, NewRun, RunId, RunInfo};
pub use taught::{TaughtBy, TaughtPoint};
