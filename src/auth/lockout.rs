//! The login lock-out kept on disk (issue 10 item 7): the count of wrong attempts and the
//! wall-clock end of a lock-out live in a lock file beside the users file (`users.toml` →
//! `users.lock.toml`), so five wrong passwords lock login for 30 s in every process that logs in
//! — the app's Login window and `microinject batch | calibrate` — and across restarts. A thin
//! I/O layer over the sans-IO [`LoginGuard`].
//!
//! Attempts are serialised across processes by an exclusive lock on a mutex file beside the lock
//! file (`.users.lock.toml.mutex`), held from reading the count to saving it, so attempts made in
//! parallel cannot each see the old count.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

use serde::{Deserialize, Serialize};

use crate::auth::error::AuthError;
use crate::auth::login::{LoginError, LoginGuard, Session};
use crate::auth::users::UserStore;

/// The lock file of a users file: the same name with the extension `.lock.toml`.
pub fn lock_path(users: &Path) -> PathBuf {
    users.with_extension("lock.toml")
}

/// What can go wrong with the lock file; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum LockFileError {
    /// The lock file or its mutex could not be opened, locked, read or saved. Login is refused:
    /// a lock-out that cannot be recorded would not hold.
    #[error("could not {action} the login lock file {}: {source}; login refused", path.display())]
    Io {
        /// The file involved (the lock file or its mutex).
        path: PathBuf,
        /// What was being done: "lock", "read" or "save".
        action: &'static str,
        /// What the OS said.
        #[source]
        source: io::Error,
    },
    /// The lock file is not valid. It is treated as no wrong attempts and rewritten on this
    /// attempt, so a damaged file can neither crash login nor lock anyone out for good.
    #[error(
        "login lock file {}, line {line}: {message}; treated as no wrong attempts and rewritten",
        path.display()
    )]
    Malformed {
        /// The lock file.
        path: PathBuf,
        /// 1-based line of the problem.
        line: usize,
        /// What is wrong there.
        message: String,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileIn {
    #[serde(default)]
    failures: u32,
    locked_until_unix_ms: Option<u64>,
}

#[derive(Serialize)]
struct FileOut {
    failures: u32,
    #[serde(skip_serializing_if = "Option::is_none")]
    locked_until_unix_ms: Option<u64>,
}

/// The lock file beside one users file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LockFile {
    path: PathBuf,
}

/// One attempt as recorded in the lock file.
#[derive(Debug)]
pub struct Recorded {
    /// The session, or why login was refused.
    pub result: Result<Session, LoginError>,
    /// The lock file was malformed ([`LockFileError::Malformed`]) and has been rewritten.
    pub corrupt: Option<LockFileError>,
}

impl LockFile {
    /// The lock file of the users file at `users` (see [`lock_path`]).
    pub fn beside(users: &Path) -> LockFile {
        LockFile {
            path: lock_path(users),
        }
    }

    /// Where the count is kept.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn mutex_path(&self) -> PathBuf {
        let name = self.path.file_name().unwrap_or_default().to_string_lossy();
        self.path.with_file_name(format!(".{name}.mutex"))
    }

    /// The guard as stored: a missing file is no wrong attempts; a malformed one is no wrong
    /// attempts plus the [`LockFileError::Malformed`] saying why.
    pub fn load(&self) -> Result<(LoginGuard, Option<LockFileError>), LockFileError> {
        match fs::read(&self.path) {
            Ok(bytes) => Ok(match self.parse(&bytes) {
                Ok(guard) => (guard, None),
                Err(corrupt) => (LoginGuard::new(), Some(corrupt)),
            }),
            Err(e) if e.kind() == io::ErrorKind::NotFound => Ok((LoginGuard::new(), None)),
            Err(source) => Err(io_error("read", self.path.clone(), source)),
        }
    }

    fn parse(&self, bytes: &[u8]) -> Result<LoginGuard, LockFileError> {
        let malformed = |offset: usize, message: String| LockFileError::Malformed {
            path: self.path.clone(),
            line: 1 + bytes[..offset.min(bytes.len())]
                .iter()
                .filter(|&&b| b == b'\n')
                .count(),
            message,
        };
        let text = std::str::from_utf8(bytes)
            .map_err(|e| malformed(e.valid_up_to(), "not UTF-8 text".into()))?;
        let file: FileIn = toml::from_str(text).map_err(|e| {
            let at = e.span().map_or(0, |span| span.start);
            malformed(at, e.message().to_owned())
        })?;
        let locked_until = match file.locked_until_unix_ms {
            None => None,
            Some(ms) => Some(
                SystemTime::UNIX_EPOCH
                    .checked_add(Duration::from_millis(ms))
                    .ok_or_else(|| malformed(0, format!("locked_until_unix_ms {ms} is too far")))?,
            ),
        };
        Ok(LoginGuard {
            failures: file.failures,
            locked_until,
        })
    }

    /// Write the guard atomically (owner-only, parent folders created).
    pub fn save(&self, guard: &LoginGuard) -> Result<(), LockFileError> {
        let unix_ms = |t: SystemTime| {
            let since = t.duration_since(SystemTime::UNIX_EPOCH).unwrap_or_default();
            u64::try_from(since.as_millis()).unwrap_or(u64::MAX)
        };
        let out = FileOut {
            failures: guard.failures,
            locked_until_unix_ms: guard.locked_until.map(unix_ms),
        };
        let to_error = |source| io_error("save", self.path.clone(), source);
        let body = toml::to_string(&out).map_err(|e| to_error(io::Error::other(e)))?;
        let text = format!(
            "# microinject login lock-out: wrong attempts in a row, shared by the app and the\n\
             # headless commands. Written by microinject; deleting it clears the count.\n\n{body}"
        );
        crate::atomic_file::write_atomic(&self.path, text.as_bytes()).map_err(to_error)
    }

    /// One login attempt at `now` against `store`, counted in the lock file: take the mutex,
    /// load the count, check (see [`LoginGuard::attempt`]), save the count if it changed (or
    /// the file was malformed), release the mutex. Blocks while another process is attempting,
    /// and for one argon2 check: call it off the UI thread.
    pub fn attempt(
        &self,
        store: &UserStore,
        name: &str,
        password: &str,
        now: SystemTime,
    ) -> Result<Recorded, LockFileError> {
        // Closing the file (at the end of this function) releases the lock.
        let _mutex = self.lock_mutex()?;
        let (mut guard, corrupt) = self.load()?;
        let before = guard.clone();
        let result = guard.attempt(store, name, password, now);
        if guard != before || corrupt.is_some() {
            self.save(&guard)?;
        }
        Ok(Recorded { result, corrupt })
    }

    fn lock_mutex(&self) -> Result<fs::File, LockFileError> {
        let path = self.mutex_path();
        let to_error = |source| io_error("lock", path.clone(), source);
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            fs::create_dir_all(dir).map_err(to_error)?;
        }
        let mut options = fs::OpenOptions::new();
        options.read(true).write(true).create(true).truncate(false);
        #[cfg(unix)]
        std::os::unix::fs::OpenOptionsExt::mode(&mut options, 0o600);
        let file = options.open(&path).map_err(to_error)?;
        file.lock().map_err(to_error)?;
        Ok(file)
    }
}

fn io_error(action: &'static str, path: PathBuf, source: io::Error) -> LockFileError {
    LockFileError::Io {
        path,
        action,
        source,
    }
}

/// A successful login recorded in the lock file.
#[derive(Debug)]
pub struct LoggedIn {
    /// Who logged in.
    pub session: Session,
    /// The lock file was malformed and has been rewritten (worth a warning).
    pub corrupt_lock_file: Option<LockFileError>,
}

/// Why [`log_in`] refused.
#[derive(Debug, thiserror::Error)]
pub enum LoginFailed {
    /// The users file could not be read.
    #[error(transparent)]
    Users(#[from] AuthError),
    /// The lock file could not be used; no password was accepted.
    #[error(transparent)]
    LockFile(#[from] LockFileError),
    /// The name or password was refused, or login is locked out. The message includes the
    /// reason's words, so the reason is not also given as the error's source.
    #[error("{user}: {reason}{}", corrupt_note(corrupt_lock_file.as_ref()))]
    Refused {
        /// The user name given.
        user: String,
        /// Why, in the words the Login window shows.
        reason: LoginError,
        /// The lock file was malformed and has been rewritten.
        corrupt_lock_file: Option<LockFileError>,
    },
}

fn corrupt_note(corrupt: Option<&LockFileError>) -> String {
    corrupt.map(|e| format!(" ({e})")).unwrap_or_default()
}

/// Log `name` in at `now` against the users file at `users`, read afresh (users added or removed
/// at the shell count at once), counting the attempt in its lock file. The one login of the app's
/// Login window (on a worker thread) and of the headless commands.
pub fn log_in(
    users: &Path,
    name: &str,
    password: &str,
    now: SystemTime,
) -> Result<LoggedIn, LoginFailed> {
    let store = UserStore::load(users)?;
    let Recorded { result, corrupt } =
        LockFile::beside(users).attempt(&store, name, password, now)?;
    match result {
        Ok(session) => Ok(LoggedIn {
            session,
            corrupt_lock_file: corrupt,
        }),
        Err(reason) => Err(LoginFailed::Refused {
            user: name.to_owned(),
            reason,
            corrupt_lock_file: corrupt,
        }),
    }
}

#[cfg(test)]
mod tests;
