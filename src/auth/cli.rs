//! `microinject user add | remove | list`: manage the users file behind seed 001's login from
//! the command line. Passwords are read without echo (or from stdin) and never printed; each
//! change is recorded in the journal's audit trail.

use std::ffi::OsString;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};

use crate::auth::role::Role;
use crate::auth::users::UserStore;
use crate::store::{AuditEvent, AuditKind};

/// Where the users file lives: `$MICROINJECT_USERS`, else
/// `$XDG_CONFIG_HOME/microinject/users.toml`, else `$HOME/.config/microinject/users.toml`,
/// else `users.toml` in the working folder. Empty variables count as unset.
pub fn default_users_path() -> PathBuf {
    users_path_from(|key| std::env::var_os(key))
}

fn users_path_from(var: impl Fn(&str) -> Option<OsString>) -> PathBuf {
    let set = |key: &str| {
        var(key)
            .filter(|value| !value.is_empty())
            .map(PathBuf::from)
    };
    let in_config = |config: PathBuf| config.join("microinject").join("users.toml");
    set("MICROINJECT_USERS")
        .or_else(|| set("XDG_CONFIG_HOME").map(in_config))
        .or_else(|| set("HOME").map(|home| in_config(home.join(".config"))))
        .unwrap_or_else(|| PathBuf::from("users.toml"))
}

/// The `user` subcommands.
#[derive(Clone, Debug, PartialEq, Eq, clap::Subcommand)]
pub enum UserCommand {
    /// Add a user; asks for the password twice without echo.
    Add {
        /// Login name: 1 to 32 letters, digits, '.', '_' or '-'.
        name: String,
        /// "admin" or "operator".
        #[arg(long, default_value = "operator")]
        role: Role,
        /// Read the password from one line of standard input instead of asking.
        #[arg(long)]
        password_stdin: bool,
    },
    /// Remove a user.
    Remove {
        /// Login name.
        name: String,
    },
    /// List users and their roles (never their hashes).
    List,
}

/// Run one `user` subcommand against the users file at `path`, saving it after a change, and
/// record the change in the audit trail of `journal` (by the shell's `$USER`).
pub fn run_user_command(cmd: UserCommand, path: &Path, journal: &Path) -> anyhow::Result<()> {
    let stdin = std::io::stdin();
    let change = execute(
        cmd,
        path,
        &mut stdin.lock(),
        &mut std::io::stdout().lock(),
        &prompt_twice,
    )?;
    if let Some(event) = change {
        crate::store::audit::record_in(journal, &event).with_context(|| {
            format!(
                "{} was saved, but not recorded in the audit trail",
                path.display()
            )
        })?;
    }
    Ok(())
}

/// Who runs a `user` command: the shell's user.
fn shell_user() -> String {
    let name = std::env::var("USER").unwrap_or_else(|_| "unknown".into());
    format!("{name} (shell)")
}

/// Ask twice on the terminal, without echo; a mismatch is an error.
fn prompt_twice(name: &str) -> anyhow::Result<String> {
    let first = rpassword::prompt_password(format!("New password for {name}: "))
        .context("could not read the password from the terminal")?;
    let second = rpassword::prompt_password("Repeat the password: ")
        .context("could not read the password from the terminal")?;
    if first != second {
        bail!("the two passwords differ; user {name} was not added");
    }
    Ok(first)
}

fn execute(
    cmd: UserCommand,
    path: &Path,
    stdin: &mut dyn BufRead,
    out: &mut dyn Write,
    prompt: &dyn Fn(&str) -> anyhow::Result<String>,
) -> anyhow::Result<Option<AuditEvent>> {
    let mut store = UserStore::load(path)?;
    let what = |name: &str| format!("user {name}");
    let change = match cmd {
        UserCommand::Add {
            name,
            role,
            password_stdin,
        } => {
            let password = if password_stdin {
                let mut line = String::new();
                stdin
                    .read_line(&mut line)
                    .context("could not read the password from stdin")?;
                line.trim_end_matches(['\n', '\r']).to_owned()
            } else {
                prompt(&name)?
            };
            store.add(&name, &password, role)?;
            store.save()?;
            writeln!(out, "Added {role} {name} to {}.", path.display())?;
            Some(
                AuditEvent::new(&shell_user(), AuditKind::UserAdded, what(&name))
                    .new_value(role.as_str()),
            )
        }
        UserCommand::Remove { name } => {
            let role = store
                .list()
                .into_iter()
                .find(|u| u.name == name)
                .map(|u| u.role);
            store.remove(&name)?;
            store.save()?;
            writeln!(out, "Removed {name} from {}.", path.display())?;
            let mut event = AuditEvent::new(&shell_user(), AuditKind::UserRemoved, what(&name));
            event.old = role.map(|r| r.as_str().to_owned());
            Some(event)
        }
        UserCommand::List => {
            if store.is_empty() {
                writeln!(out, "No users in {}.", path.display())?;
            }
            for user in store.list() {
                writeln!(out, "{}\t{}", user.name, user.role)?;
            }
            None
        }
    };
    Ok(change)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, clap::Parser)]
    struct Cli {
        #[command(subcommand)]
        user: UserCommand,
    }

    fn run(cmd: UserCommand, path: &Path, stdin: &str) -> anyhow::Result<String> {
        let mut out = Vec::new();
        let no_terminal = |_: &str| -> anyhow::Result<String> { bail!("no terminal in tests") };
        execute(cmd, path, &mut stdin.as_bytes(), &mut out, &no_terminal)?;
        Ok(String::from_utf8(out)?)
    }

    #[test]
    fn users_path_prefers_override_then_xdg_then_home() {
        fn env(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<OsString> {
            move |key| {
                pairs
                    .iter()
                    .find(|(k, _)| *k == key)
                    .map(|(_, v)| OsString::from(v))
            }
        }
        let all = [
            ("MICROINJECT_USERS", "/etc/mi.toml"),
            ("XDG_CONFIG_HOME", "/x"),
            ("HOME", "/h"),
        ];
        assert_eq!(users_path_from(env(&all)), Path::new("/etc/mi.toml"));
        let xdg = [
            ("MICROINJECT_USERS", ""),
            ("XDG_CONFIG_HOME", "/x"),
            ("HOME", "/h"),
        ];
        assert_eq!(
            users_path_from(env(&xdg)),
            Path::new("/x/microinject/users.toml")
        );
        let home = [("HOME", "/h")];
        assert_eq!(
            users_path_from(env(&home)),
            Path::new("/h/.config/microinject/users.toml")
        );
        assert_eq!(users_path_from(env(&[])), Path::new("users.toml"));
    }

    #[test]
    fn add_list_remove_via_stdin_never_prints_secrets() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("users.toml");
        let add = Cli::try_parse_from(["user", "add", "ada", "--password-stdin"]).expect("parses");
        let added = run(add.user, &path, "stage-mls-203\n").expect("add works");
        assert!(added.contains("operator ada"), "{added}");
        let store = UserStore::load(&path).expect("saved");
        assert_eq!(
            store.verify("ada", "stage-mls-203"),
            Some(Role::Operator),
            "newline stripped"
        );

        let listed = run(UserCommand::List, &path, "").expect("list works");
        assert_eq!(listed, "ada\toperator\n");
        let removed = run(UserCommand::Remove { name: "ada".into() }, &path, "").expect("removes");
        assert!(!removed.contains("stage-mls-203") && !added.contains("argon2"));
        assert!(
            run(UserCommand::List, &path, "")
                .expect("list works")
                .starts_with("No users")
        );
    }

    #[test]
    fn add_without_stdin_uses_the_prompt_and_bad_role_is_refused() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("users.toml");
        let add = UserCommand::Add {
            name: "ada".into(),
            role: Role::Admin,
            password_stdin: false,
        };
        let refused = run(add, &path, "stage-mls-203\n").expect_err("prompt fails in tests");
        assert!(refused.to_string().contains("no terminal"));
        assert!(!path.exists(), "nothing saved");
        let bad = Cli::try_parse_from(["user", "add", "ada", "--role", "boss"]);
        assert!(bad.is_err());
    }
}
