//! Login with lock-out, sans-IO (time is an argument): seed 001's login button, which keeps the
//! essential buttons disabled until a user has logged in. Times are wall-clock
//! ([`SystemTime`]) so that [`crate::auth::lockout`] can keep the lock-out across processes and
//! restarts.

use std::time::{Duration, SystemTime};

use crate::auth::role::Role;
use crate::auth::users::UserStore;

/// Consecutive wrong attempts that lock login.
pub const MAX_FAILED_ATTEMPTS: u32 = 5;

/// How long login stays locked, counted from the last wrong attempt.
pub const LOCKOUT: Duration = Duration::from_secs(30);

/// A logged-in user: the UI enables the essential buttons while it holds one.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Session {
    /// Login name.
    pub user: String,
    /// What the user may do.
    pub role: Role,
}

/// Why login was refused, in words for the person at the microscope.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum LoginError {
    /// The users file has no users yet.
    #[error(
        "No users are set up yet. An administrator can add one with \
         `microinject user add <name> --role admin`."
    )]
    NoUsers,
    /// Wrong name or password; at 0 attempts left, login is now locked for [`LOCKOUT`].
    #[error("{}", wrong_credentials(*attempts_left))]
    WrongCredentials {
        /// Attempts before lock-out.
        attempts_left: u32,
    },
    /// Too many wrong attempts; the password was not checked.
    #[error(
        "Login is locked after {MAX_FAILED_ATTEMPTS} wrong attempts. Try again in {} s.",
        whole_seconds(*remaining)
    )]
    LockedOut {
        /// Time until login is possible again.
        remaining: Duration,
    },
}

fn wrong_credentials(attempts_left: u32) -> String {
    let lock = LOCKOUT.as_secs();
    match attempts_left {
        0 => format!("Wrong user name or password. Login is now locked for {lock} s."),
        1 => format!(
            "Wrong user name or password. 1 attempt left before login is locked for {lock} s."
        ),
        n => format!(
            "Wrong user name or password. {n} attempts left before login is locked for {lock} s."
        ),
    }
}

/// Seconds shown to the user, rounded up so "0 s" never appears while still locked.
fn whole_seconds(remaining: Duration) -> u64 {
    remaining.as_secs() + u64::from(remaining.subsec_nanos() > 0)
}

/// Counts consecutive failures and locks login for [`LOCKOUT`] after
/// [`MAX_FAILED_ATTEMPTS`]; a success resets the count, and so does the end of a lock-out.
/// The count is shared by all users (a guessing attacker cannot switch names to go on).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct LoginGuard {
    /// Consecutive wrong attempts since the last success or the end of the last lock-out.
    pub(crate) failures: u32,
    /// Wall-clock end of the lock-out, if one was started.
    pub(crate) locked_until: Option<SystemTime>,
}

impl LoginGuard {
    /// A guard with no failures recorded.
    pub fn new() -> Self {
        Self::default()
    }

    /// Time left in the current lock-out at `now`, if any, never more than [`LOCKOUT`] (for
    /// greying out the login button).
    pub fn locked_for(&self, now: SystemTime) -> Option<Duration> {
        self.locked_until
            .and_then(|until| until.duration_since(now).ok())
            .filter(|left| !left.is_zero())
            .map(|left| left.min(LOCKOUT))
    }

    /// Try to log in at `now`. During a lock-out the password is not checked at all. A lock-out
    /// ending more than [`LOCKOUT`] after `now` (the wall clock was set back, or the lock file
    /// was edited) is first cut to end [`LOCKOUT`] after `now`, so no one is locked out longer.
    pub fn attempt(
        &mut self,
        store: &UserStore,
        name: &str,
        password: &str,
        now: SystemTime,
    ) -> Result<Session, LoginError> {
        let latest_end = now + LOCKOUT;
        if self.locked_until.is_some_and(|until| until > latest_end) {
            self.locked_until = Some(latest_end);
        }
        if let Some(remaining) = self.locked_for(now) {
            return Err(LoginError::LockedOut { remaining });
        }
        if self.locked_until.take().is_some() {
            self.failures = 0;
        }
        if store.is_empty() {
            return Err(LoginError::NoUsers);
        }
        if let Some(role) = store.verify(name, password) {
            self.failures = 0;
            return Ok(Session {
                user: name.to_owned(),
                role,
            });
        }
        self.failures = self.failures.saturating_add(1);
        if self.failures >= MAX_FAILED_ATTEMPTS {
            self.locked_until = Some(now + LOCKOUT);
        }
        let attempts_left = MAX_FAILED_ATTEMPTS.saturating_sub(self.failures);
        Err(LoginError::WrongCredentials { attempts_left })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PASSWORD: &str = "tricaine-168";

    /// A fixed wall-clock time: the tests never read the clock.
    fn noon() -> SystemTime {
        SystemTime::UNIX_EPOCH + Duration::from_secs(1_750_000_000)
    }

    fn store() -> UserStore {
        let mut store = UserStore::load("/nonexistent/users.toml").expect("missing is empty");
        store.add("ada", PASSWORD, Role::Admin).expect("valid user");
        store
    }

    #[test]
    fn empty_store_refuses_with_no_users() {
        let empty = UserStore::load("/nonexistent/users.toml").expect("missing is empty");
        let refused = LoginGuard::new().attempt(&empty, "ada", PASSWORD, noon());
        assert_eq!(refused, Err(LoginError::NoUsers));
    }

    #[test]
    fn wrong_then_right_password_and_unknown_user() {
        let (store, mut guard, now) = (store(), LoginGuard::new(), noon());
        let wrong = guard.attempt(&store, "ada", "tricaine-169", now);
        assert_eq!(
            wrong,
            Err(LoginError::WrongCredentials { attempts_left: 4 })
        );
        let unknown = guard.attempt(&store, "bob", PASSWORD, now);
        assert_eq!(
            unknown,
            Err(LoginError::WrongCredentials { attempts_left: 3 })
        );
        let text = unknown.expect_err("refused").to_string();
        assert_eq!(
            text,
            "Wrong user name or password. 3 attempts left before login is locked for 30 s."
        );
        let session = guard.attempt(&store, "ada", PASSWORD, now);
        assert_eq!(
            session,
            Ok(Session {
                user: "ada".into(),
                role: Role::Admin
            })
        );
        let after_reset = guard.attempt(&store, "ada", "nope-nope", now);
        assert_eq!(
            after_reset,
            Err(LoginError::WrongCredentials { attempts_left: 4 })
        );
    }

    #[test]
    fn five_failures_lock_for_30_s_even_for_the_right_password() {
        let (store, mut guard, start) = (store(), LoginGuard::new(), noon());
        for left in (0..MAX_FAILED_ATTEMPTS).rev() {
            let wrong = guard.attempt(&store, "ada", "wrong-password", start);
            assert_eq!(
                wrong,
                Err(LoginError::WrongCredentials {
                    attempts_left: left
                })
            );
        }
        let during = start + Duration::from_millis(29_500);
        let refused = guard.attempt(&store, "ada", PASSWORD, during);
        assert_eq!(
            refused,
            Err(LoginError::LockedOut {
                remaining: Duration::from_millis(500)
            })
        );
        let text = refused.expect_err("locked").to_string();
        assert_eq!(
            text,
            "Login is locked after 5 wrong attempts. Try again in 1 s."
        );
        assert_eq!(guard.locked_for(during), Some(Duration::from_millis(500)));

        let after = start + LOCKOUT;
        assert_eq!(guard.locked_for(after), None);
        let wrong = guard.attempt(&store, "ada", "wrong-password", after);
        assert_eq!(
            wrong,
            Err(LoginError::WrongCredentials { attempts_left: 4 }),
            "count restarts"
        );
        let session = guard.attempt(&store, "ada", PASSWORD, after);
        assert_eq!(session.map(|s| s.role), Ok(Role::Admin));
    }

    #[test]
    fn a_lock_out_far_in_the_future_is_cut_to_30_s() {
        let (store, now) = (store(), noon());
        let mut guard = LoginGuard {
            failures: MAX_FAILED_ATTEMPTS,
            locked_until: Some(now + Duration::from_secs(365 * 24 * 3600)),
        };
        assert_eq!(guard.locked_for(now), Some(LOCKOUT));
        let refused = guard.attempt(&store, "ada", PASSWORD, now);
        assert_eq!(refused, Err(LoginError::LockedOut { remaining: LOCKOUT }));
        assert_eq!(guard.locked_until, Some(now + LOCKOUT), "stored cut");
        let session = guard.attempt(&store, "ada", PASSWORD, now + LOCKOUT);
        assert_eq!(session.map(|s| s.role), Ok(Role::Admin));
    }
}
