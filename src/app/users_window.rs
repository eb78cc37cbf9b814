//! The Users window (issue 10 item 7): an administrator lists the users of the users file, adds
//! and removes them ([`Permission::ManageUsers`]). The change (argon2 hashing, the atomic save)
//! runs on a worker thread against the file as it is on disk, so users added at the shell are
//! kept; the window shows "saving…" meanwhile and never blocks.

use crate::auth::{AuthError, Permission, Role, Session, UserStore, may};
use crate::store::{AuditEvent, AuditKind};
use crossbeam_channel::{Receiver, TryRecvError};
use egui::Ui;
use std::path::{Path, PathBuf};

/// A change to the users file, made on a worker thread.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Change {
    Add {
        name: String,
        password: String,
        role: Role,
    },
    Remove {
        name: String,
    },
}

/// The users file as saved after a change, and the change in words.
type Changed = Result<(UserStore, String), AuthError>;

/// State of the Users window.
pub struct UsersWindow {
    /// Whether the window is shown.
    pub open: bool,
    name: String,
    role: Role,
    password: String,
    repeat: String,
    /// What the last change did, or why it failed.
    message: Option<String>,
    pending: Option<Receiver<Changed>>,
    /// The journal whose audit trail records each change (the main window's; none in a test of
    /// the window alone).
    journal: Option<PathBuf>,
}

impl Default for UsersWindow {
    fn default() -> Self {
        Self {
            open: false,
            name: String::new(),
            role: Role::Operator,
            password: String::new(),
            repeat: String::new(),
            message: None,
            pending: None,
            journal: None,
        }
    }
}

impl UsersWindow {
    /// A closed Users window whose changes are recorded in the audit trail of `journal`.
    pub fn recording_in(journal: PathBuf) -> Self {
        Self {
            journal: Some(journal),
            ..Self::default()
        }
    }

    /// The "Users" toggle for the top bar, shown only to a user who may manage users.
    pub fn toggle_ui(&mut self, ui: &mut Ui, session: Option<&Session>) {
        if may_manage(session) {
            ui.toggle_value(&mut self.open, "Users");
        }
    }

    /// Take a finished change into `users`, then draw the window if `session` may manage users
    /// (otherwise it closes).
    pub fn ui(
        &mut self,
        ctx: &egui::Context,
        session: Option<&Session>,
        users: &mut Result<UserStore, String>,
    ) {
        self.receive(users);
        if !may_manage(session) {
            self.open = false;
            return;
        }
        let me = session.map(|s| s.user.as_str()).unwrap_or_default();
        let mut open = self.open;
        egui::Window::new("Users")
            .open(&mut open)
            .resizable(false)
            .show(ctx, |ui| match users {
                Err(e) => {
                    ui.colored_label(ui.visuals().error_fg_color, e.as_str());
                }
                Ok(store) => self.users_ui(ui, store, me),
            });
        self.open = open;
    }

    fn receive(&mut self, users: &mut Result<UserStore, String>) {
        let Some(rx) = &self.pending else { return };
        self.message = Some(match rx.try_recv() {
            Err(TryRecvError::Empty) => return,
            Err(TryRecvError::Disconnected) => "The users worker stopped without an answer.".into(),
            Ok(Ok((saved, words))) => {
                *users = Ok(saved);
                words
            }
            Ok(Err(e)) => e.to_string(),
        });
        self.pending = None;
    }

    fn users_ui(&mut self, ui: &mut Ui, store: &UserStore, me: &str) {
        let busy = self.pending.is_some();
        let mut change = None;
        egui::Grid::new("users_list").num_columns(3).show(ui, |ui| {
            for user in store.list() {
                ui.label(&user.name);
                ui.label(user.role.as_str());
                let yourself = user.name == me;
                let remove = ui
                    .add_enabled(
                        !busy && !yourself,
                        egui::Button::new(format!("Remove {}", user.name)),
                    )
                    .on_disabled_hover_text("You cannot remove the account you are logged in with");
                if remove.clicked() {
                    change = Some(Change::Remove { name: user.name });
                }
                ui.end_row();
            }
        });
        ui.separator();
        ui.strong("Add a user");
        egui::Grid::new("users_add").num_columns(2).show(ui, |ui| {
            let label = ui.label("New user");
            ui.add(egui::TextEdit::singleline(&mut self.name).id_salt("users_new_name"))
                .labelled_by(label.id);
            ui.end_row();
            ui.label("Role");
            ui.horizontal(|ui| {
                ui.selectable_value(&mut self.role, Role::Operator, "operator");
                ui.selectable_value(&mut self.role, Role::Admin, "admin");
            });
            ui.end_row();
            let label = ui.label("New password");
            let password = egui::TextEdit::singleline(&mut self.password).password(true);
            ui.add(password.id_salt("users_new_password"))
                .labelled_by(label.id);
            ui.end_row();
            let label = ui.label("Repeat new password");
            let repeat = egui::TextEdit::singleline(&mut self.repeat).password(true);
            ui.add(repeat.id_salt("users_new_repeat"))
                .labelled_by(label.id);
            ui.end_row();
        });
        ui.horizontal(|ui| {
            if ui
                .add_enabled(!busy, egui::Button::new("Add user"))
                .clicked()
            {
                if self.password == self.repeat {
                    change = Some(Change::Add {
                        name: self.name.trim().to_owned(),
                        password: self.password.clone(),
                        role: self.role,
                    });
                } else {
                    self.message = Some("The two passwords differ.".into());
                }
                self.password.clear();
                self.repeat.clear();
            }
            if busy {
                ui.spinner();
                ui.label("saving…");
            }
        });
        if let Some(change) = change {
            self.start(ui.ctx(), store.path().to_owned(), change, me);
        }
        if let Some(m) = &self.message {
            ui.label(m);
        }
    }

    /// Apply `change` by `me` to the users file at `path` on a worker thread, and record it in
    /// the journal's audit trail.
    fn start(&mut self, ctx: &egui::Context, path: PathBuf, change: Change, me: &str) {
        let (tx, rx) = crossbeam_channel::bounded(1);
        let ctx = ctx.clone();
        let (journal, me) = (self.journal.clone(), me.to_owned());
        std::thread::spawn(move || {
            let _ = tx.send(apply(&path, change, journal.as_deref(), &me));
            ctx.request_repaint();
        });
        self.message = None;
        self.pending = Some(rx);
    }
}

fn may_manage(session: Option<&Session>) -> bool {
    session.is_some_and(|s| may(s.role, Permission::ManageUsers))
}

/// Load the users file as it is now, apply `change`, save it (argon2 hashing for an add), then
/// record it by `me` in the audit trail of `journal`.
fn apply(path: &Path, change: Change, journal: Option<&Path>, me: &str) -> Changed {
    let mut store = UserStore::load(path)?;
    let role_of = |store: &UserStore, name: &str| {
        let user = store.list().into_iter().find(|u| u.name == name);
        user.map(|u| u.role.as_str())
    };
    let (words, event) = match change {
        Change::Add {
            name,
            password,
            role,
        } => {
            store.add(&name, &password, role)?;
            let event = AuditEvent::new(me, AuditKind::UserAdded, format!("user {name}"))
                .new_value(role.as_str());
            (format!("Added {role} {name}."), event)
        }
        Change::Remove { name } => {
            let mut event = AuditEvent::new(me, AuditKind::UserRemoved, format!("user {name}"));
            event.old = role_of(&store, &name).map(str::to_owned);
            store.remove(&name)?;
            (format!("Removed {name}."), event)
        }
    };
    store.save()?;
    let recorded = journal.map(|j| crate::store::audit::record_in(j, &event));
    let words = match recorded {
        Some(Err(e)) => format!("{words} Not in the audit trail: {e}"),
        _ => words,
    };
    Ok((store, words))
}

#[cfg(test)]
mod tests {
    use super::*;
    use egui_kittest::Harness;
    use egui_kittest::kittest::{NodeT, Queryable};
    use std::time::{Duration, Instant};

    const PASSWORD: &str = "pipette-puller-9";

    struct State {
        window: UsersWindow,
        session: Option<Session>,
        users: Result<UserStore, String>,
    }

    fn harness(role: Role) -> (tempfile::TempDir, Harness<'static, State>) {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("users.toml");
        let mut store = UserStore::load(&path).expect("missing is empty");
        store.add("ada", PASSWORD, role).expect("valid user");
        store.save().expect("saved");
        let state = State {
            window: UsersWindow::default(),
            session: Some(Session {
                user: "ada".into(),
                role,
            }),
            users: Ok(store),
        };
        let harness = Harness::new_ui_state(
            |ui, s: &mut State| {
                s.window.toggle_ui(ui, s.session.as_ref());
                s.window.ui(ui.ctx(), s.session.as_ref(), &mut s.users);
            },
            state,
        );
        (dir, harness)
    }

    /// Step until the worker's change arrived.
    fn wait_for_worker(h: &mut Harness<'_, State>) {
        let started = Instant::now();
        h.run_steps(2);
        while h.state().window.pending.is_some() {
            assert!(started.elapsed() < Duration::from_secs(20), "worker hangs");
            std::thread::sleep(Duration::from_millis(20));
            h.step();
        }
        h.run_steps(2);
    }

    fn names(h: &Harness<'_, State>) -> Vec<String> {
        let store = h.state().users.as_ref().expect("users loaded");
        store.list().into_iter().map(|u| u.name).collect()
    }

    #[test]
    fn an_admin_adds_and_removes_an_operator_on_a_worker() {
        let (dir, mut h) = harness(Role::Admin);
        h.get_by_label("Users").click();
        h.run_steps(2);
        assert!(
            h.get_by_label("Remove ada").accesskit_node().is_disabled(),
            "no removing yourself"
        );
        let type_into = |h: &mut Harness<'_, State>, label: &str, text: &str| {
            h.get_by_label(label).focus();
            h.get_by_label(label).type_text(text);
            h.run_steps(2);
        };
        type_into(&mut h, "New user", "bob");
        type_into(&mut h, "New password", PASSWORD);
        type_into(&mut h, "Repeat new password", PASSWORD);
        h.get_by_label("Add user").click();
        h.run_steps(1);
        wait_for_worker(&mut h);
        h.get_by_label("Added operator bob.");
        assert_eq!(names(&h), ["ada", "bob"]);
        let on_disk = UserStore::load(dir.path().join("users.toml")).expect("saved");
        assert_eq!(on_disk.verify("bob", PASSWORD), Some(Role::Operator));

        h.get_by_label("Remove bob").click();
        h.run_steps(1);
        wait_for_worker(&mut h);
        h.get_by_label("Removed bob.");
        assert_eq!(names(&h), ["ada"]);
    }

    #[test]
    fn an_operator_sees_no_users_window() {
        let (_dir, mut h) = harness(Role::Operator);
        h.state_mut().window.open = true;
        h.run_steps(2);
        assert!(h.query_by_label("Users").is_none(), "no toggle");
        assert!(h.query_by_label("Add user").is_none(), "no window");
        assert!(!h.state().window.open);
    }
}
