//! `microinject bench camera`: the camera role of a rig file, opened by [`open_rig`] as the app
//! opens it, grabbed back to back: frames per second and the interval between frames on the rig
//! clock (median, p90), and the time one grab call takes (issue 13 item 3). For the fake GigE
//! camera: `arv-fake-gv-camera-0.8 -i 127.0.0.1 &` then `--rig layouts/rig-aravis-fake.toml`.

use crate::bench::median_p90_ms;
use crate::layout::MamLayout;
use crate::rig::file::RigFile;
use crate::rig::{RigOptions, open_rig};
use opencv::prelude::MatTraitConst;
use std::path::Path;
use std::time::{Duration, Instant};

/// Grab `frames` frames (≥ 2) from the camera of `rig` and print the figures.
pub fn run(rig: &Path, layout: &Path, frames: usize) -> anyhow::Result<()> {
    anyhow::ensure!(frames >= 2, "--frames {frames}: at least 2");
    let file = RigFile::load(rig)?;
    let options = RigOptions::simulated(MamLayout::load(layout)?, 1);
    let (mut roles, _referee) = open_rig(&file, &options)?;
    for w in &roles.warnings {
        println!("warning: {w}");
    }
    let mut stamps = Vec::with_capacity(frames);
    let mut calls = Vec::with_capacity(frames);
    let (mut w, mut h) = (0, 0);
    for _ in 0..frames {
        let t = Instant::now();
        let frame = roles.camera.grab()?;
        calls.push(t.elapsed());
        (w, h) = (frame.image.cols(), frame.image.rows());
        stamps.push(frame.timestamp_ms);
    }
    let mut intervals: Vec<Duration> = stamps
        .windows(2)
        .map(|p| Duration::from_secs_f64((p[1] - p[0]).max(0.0) / 1e3))
        .collect();
    let span_s = (stamps[frames - 1] - stamps[0]) / 1e3;
    let (i50, i90) = median_p90_ms(&mut intervals);
    let (c50, c90) = median_p90_ms(&mut calls);
    println!("{}: {frames} frames of {w}x{h}", roles.names.camera);
    println!(
        "rate on the rig clock: {:.1} frames/s; interval median {i50:.2} ms, p90 {i90:.2} ms",
        (frames - 1) as f64 / span_s
    );
    println!("grab call (wait, conversion to BGR): median {c50:.2} ms, p90 {c90:.2} ms");
    Ok(())
}
