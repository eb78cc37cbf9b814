use super::*;

fn sighting(x: f64, y: f64) -> TipSighting {
    TipSighting {
        tip_px: [x, y],
        axis: [1.0, 0.0],
        blur_px: 1.0,
        coarse_px: [x, y],
    }
}

#[test]
fn the_stabiliser_averages_a_second_of_sightings_without_the_outliers() {
    let mut s = TipStabiliser::default();
    for i in 0..30 {
        let t = f64::from(i) / 15.0;
        let jitter = if i % 2 == 0 { 0.5 } else { -0.5 };
        let seen = if i % 7 == 3 {
            sighting(400.0, 90.0)
        } else {
            sighting(100.0 + jitter, 200.0 - jitter)
        };
        s.push(t, Some(&seen));
    }
    let tip = s.tip().expect("enough sightings");
    assert!((tip.tip_px[0] - 100.0).abs() < 0.2, "{tip:?}");
    assert!((tip.tip_px[1] - 200.0).abs() < 0.2, "{tip:?}");
    assert!(tip.outliers >= 2, "{tip:?}");
    assert_eq!(tip.inliers + tip.outliers, 16, "{tip:?}");
}

#[test]
fn slow_frames_stretch_the_window_to_the_minimum_sightings() {
    // 5 sightings needed in 0.5 s, but a loaded computer processes a frame every 0.15 s: the
    // window holds only 4 of them, so it stretches to the newest 5 (0.6 s) rather than never
    // giving a tip; sightings beyond three windows still expire.
    let mut s = TipStabiliser::new(0.5, 5);
    for i in 0..12 {
        s.push(f64::from(i) * 0.15, Some(&sighting(10.0, 20.0)));
    }
    let tip = s.tip().expect("the newest 5 sightings");
    assert_eq!(tip.inliers + tip.outliers, 5, "{tip:?}");
    s.push(1.65 + 1.6, None);
    assert!(s.tip().is_none());
}

#[test]
fn too_few_sightings_give_no_tip_and_old_ones_expire() {
    let mut s = TipStabiliser::new(1.0, 5);
    for i in 0..4 {
        s.push(f64::from(i) * 0.1, Some(&sighting(1.0, 1.0)));
    }
    assert!(s.tip().is_none());
    s.push(0.5, Some(&sighting(1.0, 1.0)));
    assert!(s.tip().is_some());
    s.push(5.0, None);
    assert!(s.tip().is_none());
}
