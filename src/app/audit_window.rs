//! The Audit window (issue 13 item 4): the journal's audit trail, read-only: who changed which
//! parameter, calibrated, taught a point, logged in (or was refused), managed users, or
//! started, resumed and stopped a run, when, and from which value to which. A filter narrows
//! the rows; Export CSV writes the rows shown. The journal is read, and the CSV written, on a
//! worker thread: the window says so meanwhile and never blocks.

use crate::auth::Session;
use crate::store::{AuditKind, AuditRow, Journal};
use crossbeam_channel::{Receiver, TryRecvError};
use egui::Ui;
use std::path::{Path, PathBuf};

/// A worker's answer.
enum Answer {
    /// The trail as read from the journal.
    Read(Result<Vec<AuditRow>, String>),
    /// Where the CSV went (`None`: the dialog was cancelled).
    Exported(Result<Option<PathBuf>, String>),
}

/// State of the Audit window.
#[derive(Default)]
pub struct AuditWindow {
    /// Whether the window is shown.
    pub open: bool,
    /// Text every row shown contains (who, kind, what or a value); empty shows all.
    pub filter: String,
    /// Only rows of this kind, if chosen.
    pub kind: Option<AuditKind>,
    /// The trail as last read, oldest first.
    pub rows: Vec<AuditRow>,
    /// What the last read or export did, or why it failed.
    pub message: Option<String>,
    pending: Option<Receiver<Answer>>,
    was_open: bool,
}

impl AuditWindow {
    /// The "Audit" toggle for the top bar, shown to a logged-in user.
    pub fn toggle_ui(&mut self, ui: &mut Ui, session: Option<&Session>) {
        if session.is_some() {
            ui.toggle_value(&mut self.open, "Audit");
        }
    }

    /// The rows the filter lets through, oldest first.
    pub fn shown(&self) -> Vec<&AuditRow> {
        let kind = self.kind.map(AuditKind::as_str);
        self.rows
            .iter()
            .filter(|r| kind.is_none_or(|k| r.kind == k))
            .filter(|r| r.matches(&self.filter))
            .collect()
    }

    /// True while the journal is being read or the CSV written.
    pub fn busy(&self) -> bool {
        self.pending.is_some()
    }

    /// Take a worker's answer, then draw the window if `session` is logged in (otherwise it
    /// closes); opening it reads the trail of the journal at `journal` afresh.
    pub fn ui(&mut self, ctx: &egui::Context, session: Option<&Session>, journal: &Path) {
        self.receive();
        if session.is_none() {
            self.open = false;
        }
        if self.open && !self.was_open {
            self.read(ctx, journal);
        }
        self.was_open = self.open;
        let mut open = self.open;
        egui::Window::new("Audit trail")
            .open(&mut open)
            .default_size([900.0, 420.0])
            .show(ctx, |ui| self.trail_ui(ui, journal));
        self.open = open;
    }

    fn receive(&mut self) {
        let Some(rx) = &self.pending else { return };
        match rx.try_recv() {
            Err(TryRecvError::Empty) => return,
            Err(TryRecvError::Disconnected) => {
                self.message = Some("The audit worker stopped without an answer.".into())
            }
            Ok(Answer::Read(Ok(rows))) => {
                self.message = Some(format!("{} events in the journal", rows.len()));
                self.rows = rows;
            }
            Ok(Answer::Exported(Ok(Some(path)))) => {
                self.message = Some(format!("Exported to {}", path.display()))
            }
            Ok(Answer::Exported(Ok(None))) => self.message = None,
            Ok(Answer::Read(Err(e)) | Answer::Exported(Err(e))) => self.message = Some(e),
        }
        self.pending = None;
    }

    fn trail_ui(&mut self, ui: &mut Ui, journal: &Path) {
        let busy = self.busy();
        ui.horizontal(|ui| {
            let label = ui.label("Filter");
            ui.text_edit_singleline(&mut self.filter)
                .labelled_by(label.id);
            let kind = self.kind.map_or("every kind", AuditKind::as_str);
            egui::ComboBox::from_id_salt("audit_kind")
                .selected_text(kind)
                .show_ui(ui, |ui| {
                    ui.selectable_value(&mut self.kind, None, "every kind");
                    for k in AuditKind::ALL {
                        ui.selectable_value(&mut self.kind, Some(k), k.as_str());
                    }
                });
            if ui
                .add_enabled(!busy, egui::Button::new("Refresh"))
                .clicked()
            {
                self.read(ui.ctx(), journal);
            }
            if ui
                .add_enabled(!busy, egui::Button::new("Export CSV…"))
                .clicked()
            {
                self.export(ui.ctx(), journal);
            }
            if busy {
                ui.spinner();
            }
        });
        if let Some(m) = &self.message {
            ui.label(m);
        }
        let shown = self.shown();
        ui.label(format!(
            "{} of {} events shown",
            shown.len(),
            self.rows.len()
        ));
        egui::ScrollArea::both().show(ui, |ui| {
            egui::Grid::new("audit_rows")
                .num_columns(6)
                .striped(true)
                .show(ui, |ui| {
                    for head in ["time (UTC)", "who", "kind", "what", "old", "new"] {
                        ui.strong(head);
                    }
                    ui.end_row();
                    for r in shown {
                        ui.label(&r.at_utc);
                        ui.label(&r.who);
                        ui.label(&r.kind);
                        ui.label(&r.what);
                        ui.label(r.old.as_deref().unwrap_or(""));
                        ui.label(r.new.as_deref().unwrap_or(""));
                        ui.end_row();
                    }
                });
        });
    }

    /// Read the trail on a worker thread.
    fn read(&mut self, ctx: &egui::Context, journal: &Path) {
        let (tx, rx) = crossbeam_channel::bounded(1);
        let (ctx, journal) = (ctx.clone(), journal.to_path_buf());
        std::thread::spawn(move || {
            let rows = Journal::open(&journal)
                .and_then(|j| j.audit_trail())
                .map_err(|e| e.to_string());
            let _ = tx.send(Answer::Read(rows));
            ctx.request_repaint();
        });
        self.pending = Some(rx);
    }

    /// Ask where to save (a file dialog) and write the rows shown as CSV, on a worker thread.
    fn export(&mut self, ctx: &egui::Context, journal: &Path) {
        let rows: Vec<AuditRow> = self.shown().into_iter().cloned().collect();
        let (tx, rx) = crossbeam_channel::bounded(1);
        let ctx = ctx.clone();
        let folder = journal.parent().map(Path::to_path_buf).unwrap_or_default();
        std::thread::spawn(move || {
            let chosen = rfd::FileDialog::new()
                .set_directory(folder)
                .set_file_name("audit.csv")
                .add_filter("CSV", &["csv"])
                .save_file();
            let written = chosen
                .map(|path| {
                    crate::store::audit::write_audit_csv(&rows, &path)
                        .map(|()| path)
                        .map_err(|e| e.to_string())
                })
                .transpose();
            let _ = tx.send(Answer::Exported(written));
            ctx.request_repaint();
        });
        self.pending = Some(rx);
    }
}
