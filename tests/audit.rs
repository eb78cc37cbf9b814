//! The audit trail from outside (issue 13 item 4), each step a fresh process of the real binary
//! in a fresh HOME: a user added at the shell, a wrong then a right password, the rig set up
//! (calibration, B found in the image), a batch of a 2 × 3 plate; then `microinject audit
//! --export` writes every one of them with who, what, old and new value, and the CSV quotes
//! commas, quotes and line breaks. Five wrong passwords are recorded as the lock-out they
//! cause. A journal from before the audit table gains it on open and keeps its rows.

use microinject::store::{AuditEvent, AuditKind, Journal};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

const USER: &str = "ada";
const PASSWORD: &str = "yolk-sac-2dpf";

/// A plate of 2 × 3 embryo pits (the shipped 4 × 6 plate's pitch and pits), so a batch takes
/// seconds.
const SMALL_PLATE: &str = r#"
name = "Plate 2 x 3"
rows = 2
columns = 3
pitch_x_um = 4500.0
pitch_y_um = 4500.0

[[zones]]
kind = "embryo"
rows = [1, 2]
columns = [1, 3]
groove = { width_um = 1500.0, length_um = 1500.0 }
"#;

fn shipped(name: &str) -> String {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(name);
    path.to_str().expect("UTF-8 source path").to_owned()
}

/// Run the binary with `home` as HOME (and no other config variables), `stdin` on its input.
fn microinject(home: &Path, args: &[&str], stdin: &str) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_microinject"))
        .args(args)
        .env("HOME", home)
        .env("USER", "lab-admin")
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

fn succeeds(out: &Output, what: &str) -> String {
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{what}: {stdout}\n{stderr}");
    stdout
}

fn add_user(home: &Path) {
    let add = ["user", "add", USER, "--role", "admin", "--password-stdin"];
    succeeds(
        &microinject(home, &add, &format!("{PASSWORD}\n")),
        "user add",
    );
}

/// The default journal of a HOME.
fn journal_of(home: &Path) -> PathBuf {
    home.join(".local/share/microinject/journal.db")
}

/// `microinject audit --export` in a fresh process: the CSV's lines after the header.
fn exported(home: &Path) -> Vec<String> {
    let csv = home.join("audit.csv");
    let csv_arg = csv.to_str().expect("UTF-8 temp path");
    succeeds(
        &microinject(home, &["audit", "--export", csv_arg], ""),
        "audit --export",
    );
    let text = std::fs::read_to_string(&csv).expect("the CSV was written");
    let mut lines = text.lines().map(str::to_owned);
    assert_eq!(
        lines.next().as_deref(),
        Some("id,time_utc,unix_s,who,kind,what,old,new")
    );
    lines.collect()
}

/// The (who, kind) of each CSV line (fields 4 and 5; none of these lines is quoted there).
fn who_and_kind(lines: &[String]) -> Vec<(String, String)> {
    lines
        .iter()
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[3].to_owned(), f[4].to_owned())
        })
        .collect()
}

#[test]
fn a_lab_day_from_the_shell_is_in_the_trail_and_its_csv() {
    let home = tempfile::tempdir().expect("temp HOME");
    let home = home.path();
    add_user(home);
    let plate = home.join("plate-2x3.toml");
    std::fs::write(&plate, SMALL_PLATE).expect("layout written");
    let layout = plate.to_str().expect("UTF-8 temp path").to_owned();
    let rig = shipped("layouts/rig-sim.toml");
    let set_up = [
        "calibrate",
        "--layout",
        &layout,
        "--rig",
        &rig,
        "--user",
        USER,
    ];
    let refused = microinject(home, &set_up, "not-the-password\n");
    assert!(!refused.status.success(), "a wrong password is refused");
    succeeds(
        &microinject(home, &set_up, &format!("{PASSWORD}\n")),
        "calibrate",
    );
    let batch = ["batch", "--layout", &layout, "--rig", &rig, "--user", USER];
    succeeds(
        &microinject(home, &batch, &format!("{PASSWORD}\n")),
        "batch",
    );
    let lines = exported(home);
    let kinds = who_and_kind(&lines);
    let expected = [
        ("lab-admin (shell)", "user added"),
        (USER, "login refused"),
        (USER, "login"),
        (USER, "calibration"),
        (USER, "taught point"),
        (USER, "login"),
        (USER, "run started"),
        (USER, "run finished"),
    ];
    let expected: Vec<(String, String)> = expected
        .iter()
        .map(|(w, k)| (w.to_string(), k.to_string()))
        .collect();
    assert_eq!(kinds, expected, "{lines:#?}");
    assert!(lines[0].ends_with(",user ada,,admin"), "{}", lines[0]);
    assert!(lines[1].contains("Wrong user name or password. 4 attempts left"));
    let calibration = &lines[3];
    assert!(
        calibration.contains(",\"stage from pixel (µm/px), objective "),
        "the comma in what is quoted: {calibration}"
    );
    assert!(calibration.ends_with("]]\""), "new matrix: {calibration}");
    let run_started = &lines[6];
    assert!(run_started.contains(",run 1: Plate 2 x 3"), "{run_started}");
    assert!(
        run_started.contains("\"\"threshold\"\":\"\"kapur\"\""),
        "quotes in the run's parameters are doubled: {run_started}"
    );
    assert!(lines[7].ends_with(",run 1,,6 grooves with an outcome"));
}

#[test]
fn five_wrong_passwords_are_recorded_as_the_lock_out_they_cause() {
    let home = tempfile::tempdir().expect("temp HOME");
    let home = home.path();
    add_user(home);
    let batch = ["batch", "--user", USER];
    for _ in 0..6 {
        let out = microinject(home, &batch, "wrong-password\n");
        assert!(!out.status.success());
    }
    let kinds: Vec<String> = who_and_kind(&exported(home))
        .into_iter()
        .map(|(_, k)| k)
        .collect();
    let expected = [
        "user added",
        "login refused",
        "login refused",
        "login refused",
        "login refused",
        "locked out",
        "locked out",
    ];
    assert_eq!(kinds, expected);
}

#[test]
fn commas_quotes_and_line_breaks_survive_the_csv() {
    let home = tempfile::tempdir().expect("temp HOME");
    let home = home.path();
    let mut journal = Journal::open(&journal_of(home)).expect("journal");
    let event = AuditEvent::new(USER, AuditKind::Parameter, "note, \"first\"")
        .old("line one\nline two")
        .new_value("a,b");
    journal.record(&event).expect("recorded");
    drop(journal);
    let csv = std::fs::read_to_string({
        exported(home);
        home.join("audit.csv")
    })
    .expect("CSV");
    assert!(
        csv.ends_with(",ada,parameter,\"note, \"\"first\"\"\",\"line one\nline two\",\"a,b\"\n"),
        "{csv}"
    );
}

#[test]
fn a_journal_from_before_the_audit_table_gains_it_and_keeps_its_rows() {
    let home = tempfile::tempdir().expect("temp HOME");
    let path = journal_of(home.path());
    let mut journal = Journal::open(&path).expect("journal");
    journal
        .save_calibration("4x", USER, [[5.0, 0.0], [0.0, 5.0]])
        .expect("calibration");
    drop(journal);
    let old = rusqlite::Connection::open(&path).expect("sqlite");
    old.execute_batch("DROP TABLE audit")
        .expect("as before the audit trail");
    drop(old);
    assert!(
        exported(home.path()).is_empty(),
        "no events before the table"
    );
    let journal = Journal::open(&path).expect("reopened");
    assert_eq!(
        journal.latest_calibration("4x").expect("read"),
        Some([[5.0, 0.0], [0.0, 5.0]])
    );
    assert_eq!(journal.integrity_check().expect("checked"), "ok");
}
