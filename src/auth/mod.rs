//! Users and login (seed 001 "Software system development": until a user logs in, the essential
//! buttons stay disabled). Users live in a TOML file with argon2id hashes; [`LoginGuard`] locks
//! login after repeated failures; [`cli`] manages the file from the command line.

pub mod cli;
pub mod error;
mod hash;
pub mod headless;
pub mod login;
pub mod role;
pub mod users;

pub use cli::{UserCommand, default_users_path, run_user_command};
pub use error::AuthError;
pub use headless::{HeadlessLoginError, log_in_headless};
pub use login::{LoginError, LoginGuard, Session};
pub use role::Role;
pub use users::{UserInfo, UserStore};
