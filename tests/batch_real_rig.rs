//! The headless batch on a rig file that names real drivers (issue 5 item 8, issue 10 items 4
//! and 7): the MPC-200 and APT drivers against the pty simulators of `microinject sim-devices`,
//! an image-folder camera, run by a logged-in user (password on stdin) on a rig whose
//! calibration and injection point B are in the journal, each injection judged by the run.

use microinject::store::{Journal, Outcome, TaughtBy};
use microinject::workflow::DEFAULT_OBJECTIVE;
use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::{Command, Output, Stdio};

const USER: &str = "carol";
const PASSWORD: &str = "zebrafish-4dpf";

/// Run the binary with `args` and `stdin` on its standard input.
fn run(args: &[&std::ffi::OsStr], stdin: &str) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_microinject"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(stdin.as_bytes())
        .unwrap();
    child.wait_with_output().unwrap()
}

#[test]
fn batch_runs_a_plate_through_the_real_drivers_and_journals_every_groove() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let bin = env!("CARGO_BIN_EXE_microinject");
    let dir = tempfile::tempdir().unwrap();
    let links = dir.path().join("links");
    let mut sims = Command::new(bin)
        .args(["sim-devices", "--link-dir"])
        .arg(&links)
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(sims.stdout.take().unwrap()).lines();
    for _ in 0..2 {
        lines.next().unwrap().unwrap();
    }
    let rig = std::fs::read_to_string(root.join("layouts/rig-sim-pty.toml"))
        .unwrap()
        .replace("/tmp/microinject-sim", &links.to_string_lossy())
        .replace(
            "[camera]\ndriver = \"sim\"",
            &format!(
                "[camera]\ndriver = \"folder\"\npath = \"{}\"\nfps = 30.0",
                root.join("assets/sample-frames").display()
            ),
        );
    let rig_file = dir.path().join("rig.toml");
    std::fs::write(&rig_file, rig).unwrap();
    let journal = dir.path().join("journal.db");
    let users = dir.path().join("users.toml");
    let added = run(
        &[
            "user".as_ref(),
            "--users".as_ref(),
            users.as_os_str(),
            "add".as_ref(),
            USER.as_ref(),
            "--password-stdin".as_ref(),
        ],
        &format!("{PASSWORD}\n"),
    );
    assert!(
        added.status.success(),
        "user add: {}",
        String::from_utf8_lossy(&added.stderr)
    );
    // The rig was set up earlier by hand (a still folder of frames cannot be calibrated by
    // moving the stage): the shipped frames' 3 µm/px, and B where the simulated MPC-385's tip
    // touches the agarose on the optical axis.
    {
        let mut j = Journal::open(&journal).unwrap();
        let um_per_px = microinject::sim::CameraModel::default().um_per_px;
        j.save_calibration(
            DEFAULT_OBJECTIVE,
            USER,
            [[um_per_px, 0.0], [0.0, um_per_px]],
        )
        .unwrap();
        let b = microinject::sim::devices::SimRigConfig::default().needle_tip_at_axis_um;
        let label = rig_file.display().to_string();
        j.save_injection_point(&label, DEFAULT_OBJECTIVE, USER, TaughtBy::Hand, b)
            .unwrap();
    }
    let layout = root.join("layouts/plate-4x6.toml");
    let out = run(
        &[
            "batch".as_ref(),
            "--layout".as_ref(),
            layout.as_os_str(),
            "--rig".as_ref(),
            rig_file.as_os_str(),
            "--journal".as_ref(),
            journal.as_os_str(),
            "--user".as_ref(),
            USER.as_ref(),
            "--users".as_ref(),
            users.as_os_str(),
        ],
        &format!("{PASSWORD}\n"),
    );
    let _ = sims.kill();
    let _ = sims.wait();
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j = Journal::open(&journal).unwrap();
    assert!(j.interrupted_runs().unwrap().is_empty(), "the run finished");
    let attempts = j.attempts(1).unwrap();
    assert_eq!(
        attempts.len(),
        24,
        "one journal row per groove of the 4 x 6 plate"
    );
    assert_eq!(
        j.run(1).unwrap().run.operator,
        USER,
        "the run names its operator"
    );
    assert!(
        attempts
            .iter()
            .filter(|a| a.outcome == Outcome::Injected)
            .all(|a| a.success.is_some() && a.success_by.as_deref() == Some("auto")),
        "each injection is judged by the run, and the journal says so: {attempts:?}"
    );
}
