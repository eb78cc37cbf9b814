//! Lock file tests: the count survives a new process, the lock-out ends with time given as an
//! argument, a corrupt file is reported and rewritten, parallel attempts are serialised.

use super::*;
use crate::auth::login::{LOCKOUT, MAX_FAILED_ATTEMPTS};
use crate::auth::role::Role;

const PASSWORD: &str = "microinjection-3";

/// A fixed wall-clock time: the tests never read the clock.
fn noon() -> SystemTime {
    SystemTime::UNIX_EPOCH + Duration::from_secs(1_750_000_000)
}

/// A users file with the operator "ada" in a fresh folder.
fn users_file() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("temp dir");
    let users = dir.path().join("users.toml");
    let mut store = UserStore::load(&users).expect("missing is empty");
    store
        .add("ada", PASSWORD, Role::Operator)
        .expect("valid user");
    store.save().expect("saved");
    (dir, users)
}

fn refusal(result: Result<LoggedIn, LoginFailed>) -> LoginError {
    match result {
        Err(LoginFailed::Refused { reason, .. }) => reason,
        other => panic!("expected a refusal, got {other:?}"),
    }
}

#[test]
fn the_lock_file_sits_beside_the_users_file() {
    let lock = LockFile::beside(Path::new("/etc/mi/users.toml"));
    assert_eq!(lock.path(), Path::new("/etc/mi/users.lock.toml"));
    assert_eq!(
        lock.mutex_path(),
        Path::new("/etc/mi/.users.lock.toml.mutex")
    );
    assert_eq!(lock_path(Path::new("users")), Path::new("users.lock.toml"));
}

#[test]
fn five_failures_lock_and_a_new_process_still_sees_the_lock() {
    let (_dir, users) = users_file();
    let now = noon();
    for left in (0..MAX_FAILED_ATTEMPTS).rev() {
        let wrong = refusal(log_in(&users, "ada", "wrong-password", now));
        assert_eq!(
            wrong,
            LoginError::WrongCredentials {
                attempts_left: left
            }
        );
    }
    // What a restarted app or the next `microinject calibrate` does: a new guard from the file.
    let (reloaded, corrupt) = LockFile::beside(&users).load().expect("readable");
    assert!(corrupt.is_none());
    assert_eq!(reloaded.failures, MAX_FAILED_ATTEMPTS);
    let later = now + Duration::from_secs(10);
    assert_eq!(reloaded.locked_for(later), Some(Duration::from_secs(20)));

    let refused = log_in(&users, "ada", PASSWORD, later);
    let words = format!("{}", refused.as_ref().expect_err("locked"));
    assert_eq!(
        words,
        "ada: Login is locked after 5 wrong attempts. Try again in 20 s."
    );
    assert_eq!(
        refusal(refused),
        LoginError::LockedOut {
            remaining: Duration::from_secs(20)
        }
    );
}

#[test]
fn the_lock_out_ends_after_30_s_and_a_success_clears_the_file() {
    let (_dir, users) = users_file();
    let lock = LockFile::beside(&users);
    let locked = LoginGuard {
        failures: MAX_FAILED_ATTEMPTS,
        locked_until: Some(noon() + LOCKOUT),
    };
    lock.save(&locked).expect("saved");
    let text = fs::read_to_string(lock.path()).expect("written");
    assert!(
        text.contains("failures = 5") && text.contains("locked_until_unix_ms = 1750000030000"),
        "{text}"
    );
    let during = refusal(log_in(&users, "ada", PASSWORD, noon() + LOCKOUT / 2));
    assert!(matches!(during, LoginError::LockedOut { .. }), "{during:?}");

    let after = noon() + LOCKOUT;
    let session = log_in(&users, "ada", PASSWORD, after).expect("unlocked");
    assert_eq!(session.session.role, Role::Operator);
    assert!(session.corrupt_lock_file.is_none());
    let (cleared, _) = lock.load().expect("readable");
    assert_eq!(cleared, LoginGuard::new(), "count and lock-out cleared");
}

#[test]
fn a_corrupt_lock_file_is_reported_counts_as_no_failures_and_is_rewritten() {
    let (_dir, users) = users_file();
    let lock = LockFile::beside(&users);
    fs::write(
        lock.path(),
        "failures = 5\nlocked_until_unix_ms = \"soon\"\n",
    )
    .expect("corrupt");
    let (guard, corrupt) = lock.load().expect("a corrupt file is not an I/O error");
    assert_eq!(guard, LoginGuard::new());
    let words = corrupt.expect("reported").to_string();
    assert!(
        words.contains("users.lock.toml, line 2") && words.contains("rewritten"),
        "{words}"
    );

    let wrong = log_in(&users, "ada", "wrong-password", noon());
    let words = wrong.as_ref().expect_err("wrong password").to_string();
    assert!(
        words.contains("4 attempts left") && words.contains("treated as no wrong attempts"),
        "{words}"
    );
    let (rewritten, corrupt) = lock.load().expect("readable");
    assert!(corrupt.is_none(), "rewritten valid");
    assert_eq!(rewritten.failures, 1);

    fs::write(lock.path(), [0xff, 0xfe, b'\n']).expect("not even text");
    let session = log_in(&users, "ada", PASSWORD, noon()).expect("not locked out");
    assert!(
        session.corrupt_lock_file.is_some(),
        "reported on success too"
    );
    assert!(
        lock.load().expect("readable").1.is_none(),
        "rewritten valid"
    );
}

#[test]
fn an_unreadable_lock_file_refuses_login() {
    let (_dir, users) = users_file();
    // A folder where the lock file should be: it can be neither read nor replaced.
    fs::create_dir(lock_path(&users)).expect("folder in the way");
    let refused = log_in(&users, "ada", PASSWORD, noon()).expect_err("fails closed");
    assert!(matches!(
        refused,
        LoginFailed::LockFile(LockFileError::Io { .. })
    ));
    assert!(refused.to_string().contains("login refused"), "{refused}");
}

#[test]
fn parallel_attempts_are_counted_one_after_another() {
    let (_dir, users) = users_file();
    let attempts = MAX_FAILED_ATTEMPTS as usize + 3;
    let refusals: Vec<LoginError> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..attempts)
            .map(|_| scope.spawn(|| refusal(log_in(&users, "ada", "wrong-password", noon()))))
            .collect();
        workers
            .into_iter()
            .map(|w| w.join().expect("no panic"))
            .collect()
    });
    let locked = refusals
        .iter()
        .filter(|r| matches!(r, LoginError::LockedOut { .. }))
        .count();
    assert_eq!(locked, 3, "{refusals:?}");
    let (stored, _) = LockFile::beside(&users).load().expect("readable");
    assert_eq!(stored.failures, MAX_FAILED_ATTEMPTS);
}
