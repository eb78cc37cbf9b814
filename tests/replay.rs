//! `microinject replay --pipeline yolk` end to end, as a lab would run it on a folder: the JSON
//! lines schema, a corrupt file reported and skipped, the exit code, and the overlay picture the
//! README shows.

use std::path::Path;
use std::process::Command;

#[path = "common/screenshots.rs"]
mod screenshots;
use screenshots::screenshot_dir;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_microinject"))
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn replay_over_the_shipped_samples_writes_one_record_per_image() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("frames");
    std::fs::create_dir(&input).unwrap();
    for entry in std::fs::read_dir(root().join("assets/sample-frames")).unwrap() {
        let p = entry.unwrap().path();
        std::fs::copy(&p, input.join(p.file_name().unwrap())).unwrap();
    }
    std::fs::write(input.join("corrupt.png"), b"not a png").unwrap();
    let out = dir.path().join("results.jsonl");
    let overlays = dir.path().join("overlays");
    let status = bin()
        .args(["replay", "--pipeline", "yolk", "--input"])
        .arg(&input)
        .arg("--out")
        .arg(&out)
        .arg("--overlays")
        .arg(&overlays)
        .arg("--config")
        .arg(root().join("assets/yolk-sim.toml"))
        .status()
        .unwrap();
    assert!(status.success(), "a corrupt file does not fail the run");
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(&out)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(
        lines.len(),
        11,
        "10 sample frames + the corrupt file; truth.jsonl is not an image"
    );
    let corrupt = lines.iter().find(|l| l["file"] == "corrupt.png").unwrap();
    assert!(
        corrupt["error"]
            .as_str()
            .unwrap()
            .contains("not a readable image")
    );
    let found: Vec<_> = lines.iter().filter(|l| l["found"] == true).collect();
    for l in &found {
        assert_eq!(l["center_px"].as_array().unwrap().len(), 2);
        assert!(l["radius_px"].as_f64().unwrap() > 0.0);
        assert_eq!(l["roi"].as_array().unwrap().len(), 4);
        assert!(l["ms"].as_f64().unwrap() > 0.0);
    }
    for l in lines.iter().filter(|l| l["found"] == false) {
        assert!(!l["reason"].as_str().unwrap().is_empty());
    }
    let truth: Vec<serde_json::Value> =
        std::fs::read_to_string(root().join("assets/sample-frames/truth.jsonl"))
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
    let mut hits = 0;
    for t in &truth {
        let r = lines.iter().find(|l| l["file"] == t["file"]).unwrap();
        if r["found"] == true {
            let (c, g) = (&r["center_px"], &t["target_px"]);
            let err = (c[0].as_f64().unwrap() - g[0].as_f64().unwrap())
                .hypot(c[1].as_f64().unwrap() - g[1].as_f64().unwrap());
            if err <= t["yolk_radius_px"].as_f64().unwrap() / 2.0 {
                hits += 1;
            }
        }
    }
    assert!(hits >= 9, "{hits}/10 sample frames hit");
    let overlay = overlays.join("frame-006.png");
    assert!(overlay.exists(), "one overlay per image");
    std::fs::copy(&overlay, screenshot_dir().join("replay-overlay.png")).unwrap();
}

#[test]
fn replay_fails_only_when_the_run_itself_cannot_go() {
    let dir = tempfile::tempdir().unwrap();
    let missing = bin()
        .args(["replay", "--pipeline", "yolk", "--input"])
        .arg(dir.path().join("no-such-folder"))
        .arg("--out")
        .arg(dir.path().join("r.jsonl"))
        .output()
        .unwrap();
    assert!(!missing.status.success());
    assert!(String::from_utf8_lossy(&missing.stderr).contains("no-such-folder"));
    let unwritable = bin()
        .args(["replay", "--pipeline", "yolk", "--input"])
        .arg(root().join("assets/sample-frames"))
        .arg("--out")
        .arg(dir.path().join("no-dir/r.jsonl"))
        .output()
        .unwrap();
    assert!(!unwritable.status.success());
    assert!(String::from_utf8_lossy(&unwritable.stderr).contains("r.jsonl"));
}
