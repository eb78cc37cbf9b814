//! Login without a window (issue 10 item 7): the headless commands that move the rig need a
//! user from the users file, checked like the Login window checks one.

use crate::auth::login::{LoginError, LoginGuard, Session};
use crate::auth::users::UserStore;
use crate::auth::AuthError;
use std::path::Path;
use std::time::Instant;

/// Why a headless login failed.
#[derive(Debug, thiserror::Error)]
pub enum HeadlessLoginError {
    /// The users file could not be read.
    #[error(transparent)]
    Users(#[from] AuthError),
    /// The name or password was refused.
    #[error("{user}: {source}")]
    Refused {
        /// The user name given.
        user: String,
        /// Why.
        #[source]
        source: LoginError,
    },
}

/// Log `user` in with `password` against the users file at `users`.
pub fn log_in_headless(
    users: &Path,
    user: &str,
    password: &str,
) -> Result<Session, HeadlessLoginError> {
    let store = UserStore::load(users)?;
    LoginGuard::new()
        .attempt(&store, user, password, Instant::now())
        .map_err(|source| HeadlessLoginError::Refused {
            user: user.to_string(),
            source,
        })
}
