//! Login without a window (issue 10 item 7): the headless commands that move the rig need a
//! user from the users file, checked like the Login window checks one and counted in the same
//! lock file, so the lock-out holds across processes.

use std::path::Path;
use std::time::SystemTime;

use crate::auth::lockout::{LoggedIn, LoginFailed, log_in};
use crate::auth::role::{Permission, Role, may};

/// Why a headless login failed.
#[derive(Debug, thiserror::Error)]
pub enum HeadlessLoginError {
    /// The users or lock file was unusable, the password was wrong, or login is locked out.
    #[error(transparent)]
    Failed(#[from] LoginFailed),
    /// The user logged in but their role may not move the rig.
    #[error("{user} ({role}) may not run the rig")]
    NotAllowed {
        /// The user name given.
        user: String,
        /// Their role.
        role: Role,
    },
}

/// Log `user` in with `password` against the users file at `users`, now, for a command that moves
/// the rig ([`Permission::RunRig`]).
pub fn log_in_headless(
    users: &Path,
    user: &str,
    password: &str,
) -> Result<LoggedIn, HeadlessLoginError> {
    let logged_in = log_in(users, user, password, SystemTime::now())?;
    let role = logged_in.session.role;
    if !may(role, Permission::RunRig) {
        return Err(HeadlessLoginError::NotAllowed {
            user: user.to_owned(),
            role,
        });
    }
    Ok(logged_in)
}
