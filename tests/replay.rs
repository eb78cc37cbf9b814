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

/// A gray 268 × 224 picture like the KimmelNET ones (about 9 µm/px): a light background with
/// a little noise and, when `embryo` is given, a chorion ring (r = 63 px) around a yolk disc
/// (r = 35 px) with a dark rim, centred there.
fn embryo_picture(embryo: Option<(i32, i32)>, seed: u32) -> opencv::core::Mat {
    use opencv::core::{CV_8UC1, Mat, Point, Scalar, Size};
    use opencv::imgproc::{LINE_AA, circle, gaussian_blur_def};
    use opencv::prelude::*;
    let mut image = Mat::new_rows_cols_with_default(224, 268, CV_8UC1, Scalar::all(175.0)).unwrap();
    if let Some((x, y)) = embryo {
        let at = Point::new(x, y);
        circle(&mut image, at, 63, Scalar::all(120.0), 2, LINE_AA, 0).unwrap();
        circle(&mut image, at, 35, Scalar::all(115.0), -1, LINE_AA, 0).unwrap();
        circle(&mut image, at, 33, Scalar::all(55.0), 4, LINE_AA, 0).unwrap();
    }
    let mut noisy = image.clone();
    let mut state = seed.wrapping_mul(2_654_435_761).wrapping_add(1);
    for row in 0..224 {
        for col in 0..268 {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            let noise = (state >> 24) as i32 % 9 - 4;
            let v = *image.at_2d::<u8>(row, col).unwrap() as i32 + noise;
            *noisy.at_2d_mut::<u8>(row, col).unwrap() = v.clamp(0, 255) as u8;
        }
    }
    let mut blurred = Mat::default();
    gaussian_blur_def(&noisy, &mut blurred, Size::new(3, 3), 1.0).unwrap();
    blurred
}

fn report_of(out: &Path) -> serde_json::Value {
    let path = out.with_extension("report.json");
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

#[test]
fn replay_with_labels_reports_hits_refusals_and_misses_per_stage() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("lab-set");
    std::fs::create_dir(&input).unwrap();
    let pictures = [
        ("24hpf_hit.png", Some((130, 110))),
        ("26hpf_hit_ambiguous.png", Some((150, 120))),
        ("12hpf_wrong_label.png", Some((100, 100))),
        ("30hpf_empty.png", None),
        ("8hpf_empty_but_labelled.png", None),
        ("unlabelled.png", Some((120, 110))),
    ];
    for (i, (name, embryo)) in pictures.iter().enumerate() {
        let image = embryo_picture(*embryo, i as u32);
        assert!(opencv::imgcodecs::imwrite_def(input.join(name), &image).unwrap());
    }
    std::fs::write(input.join("corrupt.png"), b"not a png").unwrap();
    let labels = [
        r#"{"file": "24hpf_hit.png", "yolk": {"center_px": [130.0, 110.0], "radius_px": 35.0}}"#,
        r#"{"file": "26hpf_hit_ambiguous.png", "yolk": {"center_px": [150, 120], "radius_px": 35}, "ambiguous": true}"#,
        r#"{"file": "12hpf_wrong_label.png", "yolk": {"center_px": [200.0, 170.0], "radius_px": 30.0}}"#,
        r#"{"file": "30hpf_empty.png", "yolk": null, "reason": "empty well"}"#,
        r#"{"file": "8hpf_empty_but_labelled.png", "yolk": {"center_px": [134.0, 112.0], "radius_px": 38.0}}"#,
        r#"{"file": "corrupt.png", "yolk": {"center_px": [134.0, 112.0], "radius_px": 38.0}}"#,
        r#"{"file": "not-in-the-folder.png", "yolk": null, "reason": "gone"}"#,
    ];
    std::fs::write(input.join("labels.jsonl"), labels.join("\n")).unwrap();
    let config = dir.path().join("yolk.toml");
    std::fs::write(&config, "um_per_px = 9.0\n").unwrap();
    let out = dir.path().join("results.jsonl");
    let run = bin()
        .args(["replay", "--pipeline", "yolk", "--input"])
        .arg(&input)
        .arg("--out")
        .arg(&out)
        .arg("--config")
        .arg(&config)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    println!("{stdout}");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let records: Vec<serde_json::Value> = std::fs::read_to_string(&out)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(
        records.len(),
        7,
        "the per-line output is unchanged by labels"
    );
    for r in &records {
        let keys: Vec<&str> = r.as_object().unwrap().keys().map(|k| k.as_str()).collect();
        assert!(
            [
                vec!["center_px", "file", "found", "ms", "radius_px", "roi"],
                vec!["file", "found", "ms", "reason"],
                vec!["error", "file"],
            ]
            .contains(&keys),
            "{keys:?}"
        );
    }
    let record = |file: &str| records.iter().find(|r| r["file"] == file).unwrap();
    for empty in ["30hpf_empty.png", "8hpf_empty_but_labelled.png"] {
        assert_eq!(record(empty)["found"], false, "{empty}: nothing to find");
    }
    for (file, [x, y]) in [
        ("24hpf_hit.png", [130.0, 110.0]),
        ("26hpf_hit_ambiguous.png", [150.0, 120.0]),
    ] {
        let c = &record(file)["center_px"];
        let error = (c[0].as_f64().unwrap() - x).hypot(c[1].as_f64().unwrap() - y);
        assert!(
            error < 5.0,
            "{file}: the drawn yolk is found, {error:.1} px off"
        );
    }

    let report = report_of(&out);
    let total = &report["total"];
    let count = |t: &serde_json::Value, key: &str| t[key].as_u64().unwrap();
    assert_eq!(count(total, "images"), 6, "labelled images replayed");
    assert_eq!(count(total, "labelled_yolks"), 5);
    assert_eq!(count(total, "hits"), 2);
    assert_eq!(total["hit_rate"], 0.4);
    assert_eq!(count(total, "no_yolk"), 1);
    assert_eq!(
        count(total, "refusals"),
        1,
        "found nothing on the empty well: correct"
    );
    assert_eq!(count(total, "aimed_at_no_yolk"), 0);
    assert_eq!(count(total, "unreadable"), 1);
    let wrong_found = record("12hpf_wrong_label.png")["found"] == true;
    assert_eq!(
        count(total, "false_refusals"),
        if wrong_found { 1 } else { 2 }
    );
    let median_px = total["median_error_px"].as_f64().unwrap();
    let median_um = total["median_error_um"].as_f64().unwrap();
    assert!(
        (median_um - 9.0 * median_px).abs() < 1e-9,
        "µm from the config's scale"
    );
    let ambiguous = &report["ambiguous"];
    assert_eq!(
        (count(ambiguous, "images"), count(ambiguous, "hits")),
        (1, 1)
    );
    assert_eq!(count(&report["clear"], "images"), 5);
    let set = &report["sets"][0];
    assert_eq!(set["set"], "lab-set");
    assert!(
        set["labels"].as_str().unwrap().ends_with("labels.jsonl"),
        "found next to the images"
    );
    let stages: Vec<(String, u64, u64)> = set["stages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            (
                s["stage"].as_str().unwrap().to_string(),
                count(s, "images"),
                count(s, "hits"),
            )
        })
        .collect();
    let expected = [
        ("5-10", 1, 0),
        ("11-24", 2, 1),
        ("25-50", 2, 1),
        ("unknown", 1, 0),
    ];
    assert_eq!(stages, expected.map(|(s, n, h)| (s.to_string(), n, h)));
    assert_eq!(set["unlabelled"], serde_json::json!(["unlabelled.png"]));
    assert_eq!(
        set["labels_without_image"],
        serde_json::json!(["not-in-the-folder.png"])
    );
    let missed: Vec<&str> = report["misses"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["file"].as_str().unwrap())
        .collect();
    assert_eq!(
        missed,
        [
            "12hpf_wrong_label.png",
            "8hpf_empty_but_labelled.png",
            "corrupt.png"
        ]
    );
    assert!(stdout.contains("11-24 hpf"), "the table on stdout");
    assert!(stdout.contains("40.0 %"));
    assert!(stdout.contains("lab-set/corrupt.png (unknown hpf): unreadable"));

    // An explicit labels file wins; its bad line is named and left out, the rest still counts.
    let other = dir.path().join("other-labels.jsonl");
    std::fs::write(&other, format!("{}\n{{\"file\": oops\n", labels[3])).unwrap();
    let run = bin()
        .args(["replay", "--pipeline", "yolk", "--input"])
        .arg(&input)
        .arg("--out")
        .arg(&out)
        .arg("--labels")
        .arg(&other)
        .output()
        .unwrap();
    assert!(run.status.success());
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        stdout.contains("other-labels.jsonl line 2: not a label"),
        "{stdout}"
    );
    let report = report_of(&out);
    assert_eq!(count(&report["total"], "images"), 1);
    assert_eq!(
        report["total"]["median_error_um"],
        serde_json::Value::Null,
        "no --config: no scale"
    );
    let missing = bin()
        .args(["replay", "--pipeline", "yolk", "--input"])
        .arg(&input)
        .arg("--out")
        .arg(&out)
        .arg("--labels")
        .arg(dir.path().join("no-such-labels.jsonl"))
        .output()
        .unwrap();
    assert!(
        !missing.status.success(),
        "a labels file that cannot be read fails the run"
    );
    assert!(String::from_utf8_lossy(&missing.stderr).contains("no-such-labels.jsonl"));
}

#[test]
fn replay_without_labels_writes_no_report() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("frames");
    std::fs::create_dir(&input).unwrap();
    let image = embryo_picture(Some((130, 110)), 1);
    assert!(opencv::imgcodecs::imwrite_def(input.join("a.png"), &image).unwrap());
    let out = dir.path().join("results.jsonl");
    let status = bin()
        .args(["replay", "--pipeline", "yolk", "--input"])
        .arg(&input)
        .arg("--out")
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    assert!(out.exists());
    assert!(!out.with_extension("report.json").exists());
}

/// The report over the real KimmelNET development images (`../shared/real-images/kimmelnet`,
/// GPL-3.0, read in place) against our hand labels, at about 9 µm/px: at least the 39 of 43
/// yolks hit on 2026-12-25 (at the 10 µm/px working scale), so a change that loses a real
/// yolk fails here (where the images are; skipped elsewhere).
#[test]
fn replay_report_over_the_real_kimmelnet_set_when_present() {
    let images = root().join("../shared/real-images/kimmelnet");
    if !images.is_dir() {
        println!("skipped: {} is not here", images.display());
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("kimmelnet.toml");
    std::fs::write(&config, "um_per_px = 9.0\n").unwrap();
    let out = dir.path().join("kimmelnet.jsonl");
    let run = bin()
        .args(["replay", "--pipeline", "yolk", "--input"])
        .arg(&images)
        .arg("--out")
        .arg(&out)
        .arg("--config")
        .arg(&config)
        .arg("--labels")
        .arg(root().join("assets/real-labels/kimmelnet.jsonl"))
        .output()
        .unwrap();
    println!("{}", String::from_utf8_lossy(&run.stdout));
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let report = report_of(&out);
    assert_eq!(
        report["total"]["images"], 46,
        "every image has its label line"
    );
    assert_eq!(report["total"]["no_yolk"], 3);
    assert_eq!(report["ambiguous"]["images"], 13);
    let hits = report["total"]["hits"].as_u64().unwrap();
    assert!(hits >= 39, "{hits} of 43 real yolks hit, fewer than 39");
    assert_eq!(
        report["total"]["false_refusals"], 0,
        "no labelled yolk refused"
    );
}
