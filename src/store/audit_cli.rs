//! `microinject audit`: the journal's audit trail without a window, for a lab's scripts and
//! records: printed one event a line, or written as CSV (`--export FILE.csv`), optionally
//! narrowed to one kind or to rows containing a text, as the app's Audit window does.

use super::audit::{AuditKind, write_audit_csv};
use super::journal::Journal;
use std::path::{Path, PathBuf};

/// Options of `audit`.
#[derive(clap::Args, Debug, Clone)]
pub struct AuditArgs {
    /// Journal (SQLite); default $XDG_DATA_HOME/microinject/journal.db.
    #[arg(long)]
    pub journal: Option<PathBuf>,
    /// Write the events as CSV to this file instead of printing them.
    #[arg(long)]
    pub export: Option<PathBuf>,
    /// Only events of this kind (`login`, `parameter`, `run started`, ...).
    #[arg(long, value_parser = parse_kind)]
    pub kind: Option<AuditKind>,
    /// Only events whose who, kind, what or values contain this text (any case).
    #[arg(long, default_value = "")]
    pub filter: String,
}

fn parse_kind(word: &str) -> Result<AuditKind, String> {
    AuditKind::ALL
        .into_iter()
        .find(|k| k.as_str() == word)
        .ok_or_else(|| {
            let words: Vec<_> = AuditKind::ALL.iter().map(|k| k.as_str()).collect();
            format!("unknown kind \"{word}\": one of {}", words.join(", "))
        })
}

/// Run `audit` on the journal `args` name, else on `default_journal`.
pub fn run(args: &AuditArgs, default_journal: &Path) -> anyhow::Result<()> {
    let path = args.journal.as_deref().unwrap_or(default_journal);
    anyhow::ensure!(
        path.is_file(),
        "journal {}: no such file; nothing to audit",
        path.display()
    );
    let kind = args.kind.map(AuditKind::as_str);
    let rows: Vec<_> = Journal::open(path)?
        .audit_trail()?
        .into_iter()
        .filter(|r| kind.is_none_or(|k| r.kind == k))
        .filter(|r| r.matches(&args.filter))
        .collect();
    match &args.export {
        Some(csv) => {
            write_audit_csv(&rows, csv)?;
            println!("{} events written to {}", rows.len(), csv.display());
        }
        None => {
            for r in &rows {
                let old = r.old.as_deref().unwrap_or("");
                let new = r.new.as_deref().unwrap_or("");
                println!(
                    "{}  {}  {}  {}: {old} -> {new}",
                    r.at_utc, r.who, r.kind, r.what
                );
            }
        }
    }
    Ok(())
}
