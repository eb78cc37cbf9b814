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
