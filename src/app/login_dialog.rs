//! The Login window of seed 001's system buttons: a wrong user name or password keeps the
//! essential buttons disabled and says why; five failures lock login for 30 s, counted in the
//! lock file beside the users file (shared with the headless commands, kept across restarts).
//! With no users file yet, it offers to create the first administrator. The argon2 work (checking
//! a password, hashing the first one) runs on a worker thread while the window says so.

use crate::auth::{AuthError, LoggedIn, LoginFailed, Role, Session, UserStore};
use crossbeam_channel::{Receiver, TryRecvError};
use egui::Ui;
use std::path::PathBuf;
use std::time::SystemTime;

/// Argon2 work running on a worker thread; its result arrives on the channel.
enum Pending {
    /// A login attempt ([`crate::auth::log_in`]), and why its audit row was not written.
    Checking(Receiver<(Result<LoggedIn, LoginFailed>, Option<String>)>),
    /// The first administrator `name` being hashed and saved; the users file as saved.
    Creating {
        name: String,
        rx: Receiver<Result<UserStore, AuthError>>,
    },
}

/// State of the login window.
#[derive(Default)]
pub struct LoginDialog {
    /// Whether the window is shown.
    pub open: bool,
    /// The user name typed.
    pub name: String,
    password: String,
    repeat: String,
    /// The last message (why a login failed, or that it worked).
    pub message: Option<String>,
    pending: Option<Pending>,
    /// Warnings for the running status (a malformed lock file that was rewritten).
    notes: Vec<String>,
    /// The journal whose audit trail records every attempt (the main window's; none in a test
    /// of the window alone).
    journal: Option<PathBuf>,
}

impl LoginDialog {
    /// A closed Login window whose attempts are recorded in the audit trail of `journal`.
    pub fn recording_in(journal: PathBuf) -> Self {
        Self {
            journal: Some(journal),
            ..Self::default()
        }
    }

    /// Draw the window and take the worker's answer if it came; returns a session when a login
    /// succeeded.
    pub fn show(
        &mut self,
        ctx: &egui::Context,
        mut store: Result<&mut UserStore, &str>,
    ) -> Option<Session> {
        let session = self.receive(store.as_deref_mut().ok());
        let mut open = self.open;
        egui::Window::new("Login")
            .open(&mut open)
            .collapsible(false)
            .resizable(false)
            .anchor(egui::Align2::CENTER_CENTER, egui::Vec2::ZERO)
            .show(ctx, |ui| match store {
                Err(e) => {
                    ui.colored_label(ui.visuals().error_fg_color, e);
                    ui.label("Fix or remove the users file, then restart. Nothing was changed.");
                }
                Ok(store) if store.is_empty() => self.first_user_ui(ui, store),
                Ok(store) => self.login_ui(ui, store),
            });
        if session.is_some() {
            self.password.clear();
        }
        self.open = open && session.is_none();
        session
    }

    /// Warnings for the running status since the last call.
    pub fn take_notes(&mut self) -> Vec<String> {
        std::mem::take(&mut self.notes)
    }

    /// True while a password is being checked or the first account hashed.
    pub fn busy(&self) -> bool {
        self.pending.is_some()
    }

    /// Take the worker's answer, if it came.
    fn receive(&mut self, store: Option<&mut UserStore>) -> Option<Session> {
        let gone = || Some("The login worker stopped without an answer. Try again.".to_owned());
        match self.pending.as_ref()? {
            Pending::Checking(rx) => match rx.try_recv() {
                Err(TryRecvError::Empty) => return None,
                Err(TryRecvError::Disconnected) => self.message = gone(),
                Ok((outcome, unrecorded)) => {
                    self.notes.extend(unrecorded);
                    return self.checked(outcome);
                }
            },
            Pending::Creating { name, rx } => match rx.try_recv() {
                Err(TryRecvError::Empty) => return None,
                Err(TryRecvError::Disconnected) => self.message = gone(),
                Ok(Ok(saved)) => {
                    self.message = Some(format!("Account {name} created. Log in now."));
                    if let Some(store) = store {
                        *store = saved;
                    }
                }
                Ok(Err(e)) => self.message = Some(e.to_string()),
            },
        }
        self.pending = None;
        None
    }

    /// The answer of a login attempt: the session, or why it was refused in the window.
    fn checked(&mut self, outcome: Result<LoggedIn, LoginFailed>) -> Option<Session> {
        self.pending = None;
        match outcome {
            Ok(logged_in) => {
                self.message = None;
                self.notes
                    .extend(logged_in.corrupt_lock_file.map(|e| e.to_string()));
                return Some(logged_in.session);
            }
            Err(LoginFailed::Refused {
                reason,
                corrupt_lock_file,
                ..
            }) => {
                self.notes.extend(corrupt_lock_file.map(|e| e.to_string()));
                self.message = Some(reason.to_string());
            }
            Err(e) => self.message = Some(e.to_string()),
        }
        None
    }

    fn login_ui(&mut self, ui: &mut Ui, store: &UserStore) {
        let mut submitted = false;
        egui::Grid::new("login_grid").num_columns(2).show(ui, |ui| {
            let label = ui.label("User name");
            ui.add(egui::TextEdit::singleline(&mut self.name).id_salt("login_name"))
                .labelled_by(label.id);
            ui.end_row();
            let label = ui.label("Password");
            let pw = ui
                .add(
                    egui::TextEdit::singleline(&mut self.password)
                        .password(true)
                        .id_salt("login_password"),
                )
                .labelled_by(label.id);
            submitted |= pw.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
            ui.end_row();
        });
        let checking = self.busy();
        ui.horizontal(|ui| {
            submitted |= ui
                .add_enabled(!checking, egui::Button::new("Log in"))
                .clicked();
            if checking {
                ui.spinner();
                ui.label("checking…");
            }
        });
        if submitted && !checking {
            self.start_check(ui.ctx(), store.path().to_owned());
        }
        if let Some(m) = &self.message {
            ui.colored_label(ui.visuals().error_fg_color, m);
        }
    }

    /// Check the typed name and password on a worker thread, counted in the lock file and
    /// recorded in the audit trail.
    fn start_check(&mut self, ctx: &egui::Context, users: PathBuf) {
        let (tx, rx) = crossbeam_channel::bounded(1);
        let name = self.name.clone();
        let password = std::mem::take(&mut self.password);
        let (ctx, journal) = (ctx.clone(), self.journal.clone());
        std::thread::spawn(move || {
            let outcome = crate::auth::log_in(&users, &name, &password, SystemTime::now());
            let event = crate::store::audit::login_event(&name, outcome.as_ref());
            let unrecorded = journal
                .and_then(|j| crate::store::audit::record_in(&j, &event).err())
                .map(|e| format!("login of {name} not in the audit trail: {e}"));
            let _ = tx.send((outcome, unrecorded));
            ctx.request_repaint();
        });
        self.message = None;
        self.pending = Some(Pending::Checking(rx));
    }

    fn first_user_ui(&mut self, ui: &mut Ui, store: &UserStore) {
        ui.label("No users yet. Create the first administrator account:");
        egui::Grid::new("first_user").num_columns(2).show(ui, |ui| {
            let label = ui.label("User name");
            ui.text_edit_singleline(&mut self.name)
                .labelled_by(label.id);
            ui.end_row();
            let label = ui.label("Password");
            ui.add(egui::TextEdit::singleline(&mut self.password).password(true))
                .labelled_by(label.id);
            ui.end_row();
            let label = ui.label("Repeat");
            ui.add(egui::TextEdit::singleline(&mut self.repeat).password(true))
                .labelled_by(label.id);
            ui.end_row();
        });
        let creating = self.busy();
        ui.horizontal(|ui| {
            if ui
                .add_enabled(!creating, egui::Button::new("Create account"))
                .clicked()
            {
                if self.password == self.repeat {
                    self.start_creating(ui.ctx(), store.path().to_owned());
                } else {
                    self.message = Some("The two passwords differ.".into());
                }
                self.password.clear();
                self.repeat.clear();
            }
            if creating {
                ui.spinner();
                ui.label("creating…");
            }
        });
        if let Some(m) = &self.message {
            ui.label(m);
        }
    }

    /// Hash and save the first administrator on a worker thread.
    fn start_creating(&mut self, ctx: &egui::Context, users: PathBuf) {
        let (tx, rx) = crossbeam_channel::bounded(1);
        let name = self.name.clone();
        let password = self.password.clone();
        let (ctx, journal) = (ctx.clone(), self.journal.clone());
        let admin = name.clone();
        std::thread::spawn(move || {
            let saved = UserStore::load(&users).and_then(|mut store| {
                store.add(&admin, &password, Role::Admin)?;
                store.save()?;
                Ok(store)
            });
            if let (Ok(_), Some(journal)) = (&saved, journal) {
                use crate::store::{AuditEvent, AuditKind};
                let event = AuditEvent::new(&admin, AuditKind::UserAdded, format!("user {admin}"))
                    .new_value("admin (the first account)");
                if let Err(e) = crate::store::audit::record_in(&journal, &event) {
                    tracing::warn!("first account {admin} not in the audit trail: {e}");
                }
            }
            let _ = tx.send(saved);
            ctx.request_repaint();
        });
        self.message = None;
        self.pending = Some(Pending::Creating { name, rx });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use egui::accesskit::Role as A11y;
    use egui_kittest::Harness;
    use egui_kittest::kittest::Queryable;
    use std::path::Path;
    use std::time::{Duration, Instant};

    const PASSWORD: &str = "holding-pipette-7";

    struct State {
        dialog: LoginDialog,
        users: Result<UserStore, String>,
        session: Option<Session>,
    }

    fn harness(users: &Path) -> Harness<'static, State> {
        let state = State {
            dialog: LoginDialog {
                open: true,
                ..LoginDialog::default()
            },
            users: UserStore::load(users).map_err(|e| e.to_string()),
            session: None,
        };
        Harness::new_ui_state(
            |ui, s: &mut State| {
                let store = s.users.as_mut().map_err(|e| e.as_str());
                if let Some(session) = s.dialog.show(ui.ctx(), store) {
                    s.session = Some(session);
                }
            },
            state,
        )
    }

    fn type_into(h: &mut Harness<'_, State>, role: A11y, label: &str, text: &str) {
        let field = h.get_by_role_and_label(role, label);
        field.focus();
        field.type_text(text);
        h.run_steps(2);
    }

    /// Step until the worker answered.
    fn wait_for_worker(h: &mut Harness<'_, State>) {
        let started = Instant::now();
        while h.state().dialog.busy() {
            assert!(started.elapsed() < Duration::from_secs(20), "worker hangs");
            std::thread::sleep(Duration::from_millis(20));
            h.step();
        }
        h.run_steps(2);
    }

    #[test]
    fn first_admin_then_a_check_on_a_worker_while_the_window_stays_live() {
        let dir = tempfile::tempdir().expect("temp dir");
        let users = dir.path().join("users.toml");
        let mut h = harness(&users);
        h.run_steps(2);
        type_into(&mut h, A11y::TextInput, "User name", "ada");
        type_into(&mut h, A11y::PasswordInput, "Password", PASSWORD);
        type_into(&mut h, A11y::PasswordInput, "Repeat", PASSWORD);
        h.get_by_label("Create account").click();
        h.run_steps(1);
        wait_for_worker(&mut h);
        h.get_by_label("Account ada created. Log in now.");
        let on_disk = UserStore::load(&users).expect("saved");
        assert_eq!(on_disk.verify("ada", PASSWORD), Some(Role::Admin));

        // Another process holds the lock file's mutex: the check waits, the window does not.
        let mutex =
            std::fs::File::create(dir.path().join(".users.lock.toml.mutex")).expect("mutex file");
        mutex.lock().expect("locked");
        type_into(&mut h, A11y::PasswordInput, "Password", "not-the-password");
        h.get_by_label("Log in").click();
        h.run_steps(5);
        h.get_by_label("checking…");
        assert!(h.state().dialog.busy() && h.state().session.is_none());
        drop(mutex);
        wait_for_worker(&mut h);
        h.get_by_label_contains("Wrong user name or password. 4 attempts left");

        type_into(&mut h, A11y::PasswordInput, "Password", PASSWORD);
        h.get_by_label("Log in").click();
        h.run_steps(1);
        wait_for_worker(&mut h);
        let session = h.state().session.clone().expect("logged in");
        assert_eq!((session.user.as_str(), session.role), ("ada", Role::Admin));
        assert!(!h.state().dialog.open, "the window closes");
    }
}
