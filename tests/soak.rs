//! `microinject bench soak` from outside (issue 13 item 2), on a 2 × 3 plate so it takes
//! seconds: two whole plates one after the other in one process on one journal end with a
//! journal SQLite calls sound and an outcome for every groove of both runs. The memory figures
//! are the benchmark's to report, not this test's to judge (the machine is shared and noisy).

use std::path::PathBuf;
use std::process::Command;

fn shipped(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(name)
}

/// A plate of 2 × 3 embryo pits (the shipped 4 × 6 plate's pitch and pits).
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

#[test]
fn two_plates_on_one_journal_check_clean_with_every_outcome() {
    let dir = tempfile::tempdir().expect("temp dir");
    let layout = dir.path().join("plate-2x3.toml");
    std::fs::write(&layout, SMALL_PLATE).expect("layout written");
    let out = Command::new(env!("CARGO_BIN_EXE_microinject"))
        .args(["bench", "soak", "--mams", "2", "--layout"])
        .arg(&layout)
        .arg("--rig")
        .arg(shipped("layouts/rig-sim.toml"))
        .output()
        .expect("microinject runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    assert!(
        stdout.contains("2 MAMs x 6 grooves = 12 samples"),
        "{stdout}"
    );
    assert!(
        stdout.contains("integrity_check = ok; 12 grooves with an outcome; 2 of 2 runs complete"),
        "{stdout}"
    );
    assert!(stdout.contains("after sample    6 (MAM  1)"), "{stdout}");
    assert!(stdout.contains("growth from sample 6 to 12"), "{stdout}");
}
