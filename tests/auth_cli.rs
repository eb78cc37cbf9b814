//! The headless login of the real binary (issue 10 item 7): `microinject calibrate` needs a user
//! whose password comes on stdin, and five wrong passwords lock login across processes, counted
//! in the lock file beside the users file. Only refusals run here; a calibration takes long.

use std::io::Write;
use std::path::Path;
use std::process::{Command, Output, Stdio};

const USER: &str = "ada";
const PASSWORD: &str = "yolk-sac-2dpf";

/// Run the binary with `home` as HOME (and no other config variables), `stdin` on its input.
fn microinject(home: &Path, args: &[&str], stdin: &str) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_microinject"))
        .args(args)
        .env("HOME", home)
        .env_remove("MICROINJECT_USERS")
        .env_remove("XDG_CONFIG_HOME")
        .env_remove("XDG_DATA_HOME")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary starts");
    child
        .stdin
        .take()
        .expect("piped stdin")
        .write_all(stdin.as_bytes())
        .expect("write the password");
    child.wait_with_output().expect("the binary ends")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn five_wrong_passwords_lock_calibrate_out_across_processes() {
    let home = tempfile::tempdir().expect("temp HOME");
    let added = microinject(
        home.path(),
        &[
            "user",
            "add",
            USER,
            "--role",
            "operator",
            "--password-stdin",
        ],
        &format!("{PASSWORD}\n"),
    );
    assert!(added.status.success(), "user add: {}", stderr(&added));
    let users = home.path().join(".config/microinject/users.toml");
    assert!(users.exists(), "user add wrote the default users file");
    let users = users.to_str().expect("UTF-8 temp path");
    let journal = home.path().join("j.db");
    let journal = journal.to_str().expect("UTF-8 temp path");
    let calibrate = |stdin: &str| {
        let args = [
            "calibrate",
            "--user",
            USER,
            "--users",
            users,
            "--journal",
            journal,
        ];
        microinject(home.path(), &args, stdin)
    };

    let no_password = calibrate("");
    assert!(!no_password.status.success());
    assert!(
        stderr(&no_password).contains("no password on standard input"),
        "{}",
        stderr(&no_password)
    );

    for left in (0..5).rev() {
        let wrong = calibrate("not-the-password\n");
        let said = stderr(&wrong);
        assert!(!wrong.status.success(), "a wrong password is refused");
        assert!(said.contains("ada: Wrong user name or password."), "{said}");
        let expected = match left {
            0 => "Login is now locked for 30 s.".to_owned(),
            1 => "1 attempt left".to_owned(),
            n => format!("{n} attempts left"),
        };
        assert!(said.contains(&expected), "{said}");
    }

    let right = calibrate(&format!("{PASSWORD}\n"));
    let said = stderr(&right);
    assert!(!right.status.success(), "still locked out");
    assert!(
        said.contains("ada: Login is locked after 5 wrong attempts. Try again in"),
        "{said}"
    );
    assert!(
        home.path()
            .join(".config/microinject/users.lock.toml")
            .exists(),
        "the count lives beside the users file"
    );
    let trail = microinject::store::Journal::open(Path::new(journal))
        .and_then(|j| j.audit_trail())
        .expect("the refusals are in the journal's audit trail");
    let kinds: Vec<&str> = trail.iter().map(|r| r.kind.as_str()).collect();
    let refusals = ["login refused"; 4].into_iter().chain(["locked out"; 2]);
    assert_eq!(
        kinds,
        refusals.collect::<Vec<_>>(),
        "nothing ran but the logins"
    );
}
