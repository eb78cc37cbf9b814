//! Users and login (seed 001 "Software system development": until a user logs in, the essential
//! buttons stay disabled). Users live in a TOML file with argon2id hashes; [`LoginGuard`] locks
//! login after repeated failures and [`lockout`] keeps its count beside the users file, shared by
//! every process; [`role::may`] says what each role may do; [`cli`] manages the file from the
//! command line.

pub mod cli;
pub mod error;
mod hash;
pub mod headless;
pub mod lockout;
pub mod login;
pub mod role;
pub mod users;

pub use cli::{UserCommand, default_users_path, run_user_command};
pub use error::AuthError;
pub use headless::{HeadlessLoginError, log_in_headless};
pub use lockout::{LockFile, LockFileError, LoggedIn, LoginFailed, log_in};
pub use login::{LoginError, LoginGuard, Session};
pub use role::{Permission, Role, may};
pub use users::{UserInfo, UserStore};
