//! Injection point B found in the image (`workflow::calibration::find_injection_point`) holds
//! whatever the sensor noise of the frames it sees: on the simulated rig, started after 0 to 11
//! frames already grabbed (each frame's noise differs), it finds B within 15 µm of the
//! simulator's needle mounting on every axis, every time. Judged with the simulator's truth.

use microinject::layout::MamLayout;
use microinject::runtime::headless::{open_headless_rig, teach_b_between_grooves};
use microinject::sim::devices::SimRigConfig;
use microinject::tasks::Cancel;
use microinject::workflow::InjectionPoints;
use microinject::workflow::calibration::StageFromPixel;
use microinject::workflow::frames::FrameSource;
use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn b_is_found_within_15_um_whatever_the_noise() {
    let _ = tracing_subscriber::fmt()
        .with_env_filter("microinject=debug")
        .with_test_writer()
        .try_init();
    let layout = MamLayout::load(root().join("layouts/mam-seed001.toml")).unwrap();
    let truth = SimRigConfig::default().needle_tip_at_axis_um;
    let mut errors = Vec::new();
    for already_grabbed in 0..12 {
        let start = InjectionPoints::from_injection_point([0.0; 3]);
        let rig_file = root().join("layouts/rig-sim.toml");
        let mut opened = open_headless_rig(&rig_file, &layout, 1, start).unwrap();
        let here = opened.rig.needle_um().unwrap();
        opened.rig.set_points(InjectionPoints::holding(here));
        for _ in 0..already_grabbed {
            let t = opened.rig.clock().now();
            opened.frames.frame_after(t, &Cancel::never()).unwrap();
        }
        let scale = StageFromPixel::isotropic(3.0);
        let found = teach_b_between_grooves(&mut opened, &layout, &scale, &Cancel::never());
        let b = found.unwrap_or_else(|e| panic!("after {already_grabbed} frames: {e}"));
        let error = [b[0] - truth[0], b[1] - truth[1], b[2] - truth[2]];
        println!("after {already_grabbed:2} frames: B off by {error:.1?} µm");
        errors.push(error);
    }
    for e in &errors {
        assert!(e.iter().all(|d| d.abs() <= 15.0), "{errors:.1?}");
    }
}
