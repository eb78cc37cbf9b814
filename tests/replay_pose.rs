//! `microinject replay --pipeline pose` (issue 6 item 6) on frames recorded from the simulated
//! IMD rig: the replayed estimates follow the true stage origin as the live pipeline did, and
//! bad input (a missing camera folder, an unreadable frame, a badly named file, a marker id not
//! in the rig file) is reported and skipped.

use microinject::replay::pose::replay_pose;
use microinject::sim::imd::experiment::simulated_trajectory;
use microinject::tasks::Cancel;
use std::process::Command;

fn read_lines(path: &std::path::Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(path)
        .expect("output")
        .lines()
        .map(|l| serde_json::from_str(l).expect("json line"))
        .collect()
}

#[test]
fn replay_of_a_recorded_trajectory_tracks_the_truth() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("rec");
    let record = simulated_trajectory(400, 2, Some(&rec), &Cancel::never(), &mut |_, _| {})
        .expect("recorded");
    let out = dir.path().join("poses.jsonl");
    let status = Command::new(env!("CARGO_BIN_EXE_microinject"))
        .args(["replay", "--pipeline", "pose", "--rig"])
        .arg(rec.join("rig.toml"))
        .arg("--input")
        .arg(&rec)
        .arg("--out")
        .arg(&out)
        .status()
        .expect("runs");
    assert!(status.success());
    let lines = read_lines(&out);
    assert!(
        lines.len() + 5 >= record.samples.len(),
        "{} lines for {} live estimates",
        lines.len(),
        record.samples.len()
    );
    let mut worst: f64 = 0.0;
    for line in &lines {
        let t_ms = line["t_ms"].as_u64().expect("t_ms");
        let stage: Vec<f64> = line["stage_mm"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert!(
            line["pnp_mm"].is_null() || line["pnp_mm"].as_array().is_some_and(|a| a.len() == 3)
        );
        let truth = record
            .samples
            .iter()
            .min_by_key(|s| ((s.t_s * 1e3).round() as i64 - t_ms as i64).abs())
            .expect("sample")
            .truth_mm;
        let err = ((stage[0] - truth.x).powi(2) + (stage[1] - truth.y).powi(2)).sqrt();
        worst = worst.max(err);
    }
    assert!(worst < 0.5, "worst x/y error {worst} mm");
}

#[test]
fn bad_input_is_reported_and_skipped() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("rec");
    simulated_trajectory(50, 3, Some(&rec), &Cancel::never(), &mut |_, _| {}).expect("recorded");
    std::fs::remove_dir_all(rec.join("usb_right")).unwrap();
    std::fs::write(rec.join("hd").join("000001.png"), b"not a png").unwrap();
    std::fs::write(rec.join("hd").join("snapshot.png"), b"").unwrap();
    let rig_text = std::fs::read_to_string(rec.join("rig.toml")).unwrap();
    let without_id_11 = rig_text.replace("id = 11", "id = 12");
    std::fs::write(rec.join("rig-edited.toml"), without_id_11).unwrap();
    let out = dir.path().join("poses.jsonl");
    let summary =
        replay_pose(&rec.join("rig-edited.toml"), &rec, &out, |_, _| {}).expect("run goes on");
    let text = summary.to_string();
    println!("{text}");
    assert!(text.contains("usb_right"), "{text}");
    assert!(text.contains("000001.png: unreadable"), "{text}");
    assert!(
        text.contains("snapshot.png: name is not a timestamp"),
        "{text}"
    );
    assert!(
        text.contains("marker id 11 is not in the rig file"),
        "{text}"
    );
    assert!(summary.estimates > 10, "{text}");
    let missing = replay_pose(&rec.join("nope.toml"), &rec, &out, |_, _| {});
    assert!(
        missing
            .expect_err("no rig")
            .to_string()
            .contains("nope.toml")
    );
}
