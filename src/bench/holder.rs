//! `microinject bench holder` (issue 12 item 4): marker-aided centering of seed 000 III-C on
//! scans from both generators, the stereoscope renderer and the independent one
//! (`sim::holder_synth`), judged against their truth after the pipeline ran; `--record DIR`
//! also writes every scan as a folder for `replay --pipeline holder`, with `truth.json`.

use crate::replay::holder::write_scan;
use crate::sim::holder_synth::{SynthLook, synth_scan};
use crate::sim::imd::stereoscope::{SampleHolder, StereoscopeModel};
use crate::vision::holder::{HolderParams, Tile, locate_holder};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;
use std::time::Instant;

/// A random scan of the stereoscope renderer: the middle 5–10 mm from the holder centre in
/// any direction, the holder centre anywhere within ±20 mm of the stage origin.
pub fn renderer_scan(seed: u64) -> anyhow::Result<(Vec<Tile>, f64, [f64; 2])> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (r, phi) = (
        rng.random_range(5.0..10.0),
        rng.random_range(0.0..std::f64::consts::TAU),
    );
    let centre = [rng.random_range(-20.0..20.0), rng.random_range(-20.0..20.0)];
    let middle = [centre[0] + r * f64::cos(phi), centre[1] + r * f64::sin(phi)];
    let model = StereoscopeModel::default();
    let tiles = SampleHolder::default().grid_scan(&model, middle, centre, seed)?;
    Ok((tiles, model.um_per_px, centre))
}

/// Run `scans` scans of each generator, print the errors against the truth.
pub fn run(scans: usize, seed: u64, record: Option<&Path>) -> anyhow::Result<()> {
    let params = HolderParams::default();
    println!(
        "| generator | scans | found | within 100 µm | error median / p90 / max (µm) | median ms |"
    );
    println!("|---|---|---|---|---|---|");
    for generator in ["renderer", "synth"] {
        let (mut errors, mut ms) = (Vec::new(), Vec::new());
        for i in 0..scans {
            let s = seed.wrapping_add(i as u64);
            let (tiles, um_per_px, truth) = if generator == "renderer" {
                renderer_scan(s)?
            } else {
                let scan = synth_scan(&SynthLook::random(s), s)?;
                (scan.tiles, scan.um_per_px, scan.holder_center_mm)
            };
            if let Some(dir) = record {
                let folder = dir.join(format!("{generator}_{i:03}"));
                write_scan(&folder, &tiles, um_per_px)?;
                let text = serde_json::json!({ "holder_center_mm": truth, "generator": generator });
                std::fs::write(folder.join("truth.json"), text.to_string())?;
            }
            let started = Instant::now();
            let found = locate_holder(&tiles, um_per_px, &params)?;
            ms.push(started.elapsed().as_secs_f64() * 1e3);
            match found.centre {
                Ok(c) => {
                    errors.push((c.centre_mm[0] - truth[0]).hypot(c.centre_mm[1] - truth[1]) * 1e3)
                }
                Err(reason) => println!("{generator} scan {i} (seed {s}): no centre: {reason}"),
            }
        }
        errors.sort_by(f64::total_cmp);
        ms.sort_by(f64::total_cmp);
        let q = |v: &[f64], p: f64| {
            v.get(((v.len() as f64 - 1.0) * p).round() as usize)
                .copied()
        };
        let f = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.0}"));
        println!(
            "| {generator} | {scans} | {} | {} | {} / {} / {} | {} |",
            errors.len(),
            errors.iter().filter(|&&e| e <= 100.0).count(),
            f(q(&errors, 0.5)),
            f(q(&errors, 0.9)),
            f(errors.last().copied()),
            f(q(&ms, 0.5)),
        );
    }
    Ok(())
}
