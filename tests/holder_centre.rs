//! Marker-aided centering of seed 000 III-C (issue 12 items 2–4): the holder centre within
//! 100 µm on scans of the stereoscope renderer and of the independent generator
//! (`sim::holder_synth`: other contrast, vignetting, blur, noise, tiles ~10 µm off), and
//! `replay --pipeline holder` over a folder with good and broken scans.

use microinject::bench::holder::renderer_scan;
use microinject::replay::holder::{CentreRecord, MANIFEST, replay_holder, write_scan};
use microinject::sim::holder_synth::{SynthLook, synth_scan};
use microinject::vision::holder::{HolderParams, locate_holder};

fn error_um(found: [f64; 2], truth: [f64; 2]) -> f64 {
    (found[0] - truth[0]).hypot(found[1] - truth[1]) * 1e3
}

#[test]
fn the_centre_is_within_100_um_on_the_stereoscope_renderer() {
    let params = HolderParams::default();
    for seed in [1, 2, 3] {
        let (tiles, um_per_px, truth) = renderer_scan(seed).unwrap();
        let scan = locate_holder(&tiles, um_per_px, &params).unwrap();
        let c = scan.centre.unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        let e = error_um(c.centre_mm, truth);
        println!(
            "renderer seed {seed}: {e:.1} µm, {} markers",
            c.markers_used
        );
        assert!(e <= 100.0, "seed {seed}: {e:.1} µm off");
    }
}

#[test]
fn the_centre_is_within_100_um_on_the_other_generator() {
    let params = HolderParams::default();
    for seed in [10, 11, 12, 13] {
        let look = SynthLook::random(seed);
        let s = synth_scan(&look, seed).unwrap();
        let scan = locate_holder(&s.tiles, s.um_per_px, &params).unwrap();
        let c = scan
            .centre
            .unwrap_or_else(|e| panic!("seed {seed} {look:?}: {e}"));
        let e = error_um(c.centre_mm, s.holder_center_mm);
        println!("synth seed {seed}: {e:.1} µm, {} markers", c.markers_used);
        assert!(e <= 100.0, "seed {seed} {look:?}: {e:.1} µm off");
    }
}

/// Over 40 scans of the other generator, every one gives a centre within 100 µm: eq. 10 where
/// enough whole markers are in view, the cavity's circle the markers' lines pass elsewhere.
#[test]
fn every_one_of_40_scans_of_the_other_generator_gives_a_centre_within_100_um() {
    let (mut errors, mut from_cavity, mut missed) = (Vec::new(), 0, Vec::new());
    for seed in 0..40 {
        let s = synth_scan(&SynthLook::random(seed), seed).unwrap();
        let scan = locate_holder(&s.tiles, s.um_per_px, &HolderParams::default()).unwrap();
        match scan.centre {
            Ok(c) => {
                let e = error_um(c.centre_mm, s.holder_center_mm);
                assert!(e <= 100.0, "seed {seed}: {e:.1} µm off, trusted: {c:?}");
                errors.push(e);
                from_cavity += usize::from(c.from_cavity);
            }
            Err(reason) => missed.push(format!("seed {seed}: {reason}")),
        }
    }
    errors.sort_by(f64::total_cmp);
    println!(
        "{} of 40 centres ({from_cavity} from the cavity), median {:.1} µm, max {:.1} µm",
        errors.len(),
        errors[errors.len() / 2],
        errors[errors.len() - 1]
    );
    assert!(missed.is_empty(), "no centre:\n{}", missed.join("\n"));
}

#[test]
fn replay_reports_every_scan_and_goes_on_past_broken_ones() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let good = synth_scan(&SynthLook::random(20), 20).unwrap();
    write_scan(&root.join("scan00"), &good.tiles, good.um_per_px).unwrap();
    let (tiles, um_per_px, truth01) = renderer_scan(21).unwrap();
    write_scan(&root.join("scan01"), &tiles, um_per_px).unwrap();
    write_scan(&root.join("scan02"), &good.tiles, good.um_per_px).unwrap();
    std::fs::remove_file(root.join("scan02/tile_22.png")).unwrap();
    write_scan(&root.join("scan03"), &good.tiles, good.um_per_px).unwrap();
    std::fs::write(
        root.join("scan03").join(MANIFEST),
        "{\"um_per_px\": 8.0, \"tiles\": [",
    )
    .unwrap();
    std::fs::create_dir(root.join("scan04")).unwrap();
    let out = root.join("centers.jsonl");
    let records = replay_holder(root, &out, &HolderParams::default(), |_, _| {}).unwrap();
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(&out)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 5);
    assert_eq!(records.len(), 5);
    for (i, truth) in [(0, good.holder_center_mm), (1, truth01)] {
        let l = &lines[i];
        assert_eq!(l["scan"], format!("scan0{i}"));
        assert_eq!(l["found"], true, "{l}");
        let c = [
            l["holder_center_mm"][0].as_f64().unwrap(),
            l["holder_center_mm"][1].as_f64().unwrap(),
        ];
        assert!(error_um(c, truth) <= 100.0, "{l}");
        assert!(l["markers"].as_u64().unwrap() >= 2 && l["ms"].as_f64().unwrap() >= 0.0);
        assert!(
            ["markers", "cavity"].contains(&l["centre_from"].as_str().unwrap()),
            "{l}"
        );
    }
    let reason = |i: usize| {
        assert_eq!(lines[i]["found"], false, "{}", lines[i]);
        lines[i]["reason"].as_str().unwrap().to_string()
    };
    assert!(reason(2).contains("tile_22.png"), "{}", reason(2));
    assert!(reason(3).contains(MANIFEST), "{}", reason(3));
    assert!(reason(4).contains(MANIFEST), "{}", reason(4));
    // One scan folder as the input.
    let one = root.join("one.jsonl");
    let r = replay_holder(
        &root.join("scan00"),
        &one,
        &HolderParams::default(),
        |_, _| {},
    )
    .unwrap();
    assert!(matches!(&r[..], [CentreRecord::Found { scan, .. }] if scan == "scan00"));
}
