//! Unit tests of marker-aided centering (seed 000 III-C): the template's invariants, eq. 9 and
//! 10 on exact data, Algorithm 1 on a drawn marker, and the registration against the second
//! generator's true tile positions.

use super::cavity::{CavitySighting, centre_with_cavity};
use super::centre::{OrthogonalLine, locate_centre};
use super::markers::hu_distance;
use super::*;
use crate::sim::holder_synth::{SynthLook, synth_scan};

#[test]
fn the_template_keeps_the_invariants_that_survive_its_rotations() {
    let t = MarkerTemplate::new(&HolderParams::default()).unwrap();
    assert_eq!(t.angles_deg.len(), 180);
    assert_eq!(t.angles_deg[179], 179.0);
    // φ7 vanishes on the mirror-symmetric marker and is left out; φ1 always survives.
    assert!(t.used[0] && !t.used[6], "{:?}", t.used);
    assert_eq!(hu_distance(&t.hu[0], &t.hu[0], &t.used), 0.0);
    // Every rotation passes against the others at τ (a rotated marker is accepted).
    let worst =
        t.hu.iter()
            .map(|h| t.dissimilarity(h).0)
            .fold(0.0, f64::max);
    assert!(worst < 1e-12, "{worst}");
    let spread =
        t.hu.iter()
            .map(|h| hu_distance(h, &t.hu[0], &t.used))
            .fold(0.0, f64::max);
    assert!(
        spread < 0.1 * t.used.iter().filter(|&&u| u).count() as f64,
        "{spread}"
    );
}

fn line_through(p: [f64; 2], towards: [f64; 2]) -> FoundMarker {
    let d = [towards[0] - p[0], towards[1] - p[1]];
    let n = d[0].hypot(d[1]);
    let inward = [d[0] / n, d[1] / n];
    let normal = [-inward[1], inward[0]];
    FoundMarker {
        contour: Vec::new(),
        centroid_px: p,
        dissimilarity: 0.0,
        template_deg: 0.0,
        line: OrthogonalLine {
            normal,
            c0_mm: -(normal[0] * p[0] + normal[1] * p[1]),
            through_mm: p,
            inward,
            chord_deg: 0.0,
        },
    }
}

/// Markers at four places around the holder whose lines all pass through `c`.
fn four_markers_towards(c: [f64; 2]) -> Vec<FoundMarker> {
    [[14.0, -2.0], [1.5, 11.0], [-8.0, 7.0], [10.0, 8.0]]
        .into_iter()
        .map(|p| line_through(p, c))
        .collect()
}

#[test]
fn eq_10_meets_exact_lines_and_drops_a_wrong_one() {
    let params = HolderParams::default();
    let c = [1.5, -2.0];
    let mut markers = four_markers_towards(c);
    let found = locate_centre(&markers, &params).unwrap();
    assert!((found.centre_mm[0] - c[0]).abs() < 1e-9 && (found.centre_mm[1] - c[1]).abs() < 1e-9);
    assert_eq!(found.markers_used, 4);
    // A marker pointing 2 mm past the centre is dropped; the others still meet at it.
    markers.push(line_through([-9.0, -9.0], [c[0] + 2.0, c[1]]));
    let found = locate_centre(&markers, &params).unwrap();
    assert_eq!(found.markers_used, 4);
    assert!((found.centre_mm[0] - c[0]).hypot(found.centre_mm[1] - c[1]) < 1e-9);
    // Parallel lines give no centre.
    let parallel = [
        line_through([0.0, 0.0], [1.0, 0.0]),
        line_through([0.0, 1.0], [1.0, 1.0]),
    ];
    let params = HolderParams {
        min_markers: 2,
        ..params
    };
    assert!(
        locate_centre(&parallel, &params)
            .unwrap_err()
            .contains("parallel")
    );
}

#[test]
fn one_misread_marker_among_agreeing_ones_is_dropped_and_disagreeing_lines_are_refused() {
    let params = HolderParams::default();
    let c = [1.5, -2.0];
    let mut markers = four_markers_towards(c);
    // A line 150 µm off: within `max_line_residual_um`, but it alone spoils the RMS.
    markers.push(line_through([-9.0, -9.0], [c[0] + 0.15, c[1] - 0.15]));
    let found = locate_centre(&markers, &params).unwrap();
    assert_eq!(found.markers_used, 4);
    assert!((found.centre_mm[0] - c[0]).hypot(found.centre_mm[1] - c[1]) < 1e-9);
    // Three lines that miss one another by ~100 µm: no line to drop, refused with the reason.
    let apart = [
        line_through([14.0, -2.0], [c[0], c[1] + 0.1]),
        line_through([1.5, 11.0], [c[0] + 0.1, c[1]]),
        line_through([-8.0, 7.0], [c[0] - 0.1, c[1] - 0.1]),
    ];
    let reason = locate_centre(&apart, &params).unwrap_err();
    assert!(reason.contains("markers disagree"), "{reason}");
}

#[test]
fn the_cavity_is_the_centre_where_the_markers_lines_pass_it() {
    let params = HolderParams::default();
    let c = [1.5, -2.0];
    let cavity = CavitySighting {
        centre_mm: [c[0] + 0.01, c[1]],
        radius_um: 3_500.0,
        rms_um: 5.0,
        arc_fraction: 0.7,
    };
    let two: Vec<FoundMarker> = [[14.0, -2.0], [1.5, 11.0]]
        .into_iter()
        .map(|p| line_through(p, c))
        .collect();
    let lines = |m: &[FoundMarker]| m.iter().map(|m| m.line.clone()).collect::<Vec<_>>();
    fn refs(l: &[OrthogonalLine]) -> Vec<&OrthogonalLine> {
        l.iter().collect()
    }
    let two_lines = lines(&two);
    let by_markers = locate_centre(&two, &params);
    assert!(
        by_markers.is_err(),
        "2 markers are too few for eq. 10 alone"
    );
    let found = centre_with_cavity(&refs(&two_lines), by_markers, Some(&cavity), &params).unwrap();
    assert!(found.from_cavity);
    assert_eq!((found.centre_mm, found.markers_used), (cavity.centre_mm, 2));
    // Lines that miss the cavity by 400 µm do not corroborate it.
    let far = CavitySighting {
        centre_mm: [c[0] + 0.4, c[1] + 0.4],
        ..cavity.clone()
    };
    let none = centre_with_cavity(
        &refs(&two_lines),
        locate_centre(&two, &params),
        Some(&far),
        &params,
    );
    assert!(none.is_err(), "{none:?}");
    // Where the markers alone give a centre 400 µm from the cavity's, theirs is kept.
    let four = four_markers_towards([c[0] + 0.4, c[1] + 0.4]);
    let four_lines = lines(&four);
    let kept = centre_with_cavity(
        &refs(&four_lines),
        locate_centre(&four, &params),
        Some(&cavity),
        &params,
    )
    .unwrap();
    assert!(!kept.from_cavity);
    assert_eq!(kept.markers_used, 4);
}

#[test]
fn registration_recovers_the_true_tile_positions_and_markers_point_inward() {
    let look = SynthLook::random(3);
    let scan = synth_scan(&look, 3).unwrap();
    let result = locate_holder(&scan.tiles, scan.um_per_px, &HolderParams::default()).unwrap();
    let at = |rc: [usize; 2]| {
        let i = scan
            .tiles
            .iter()
            .position(|t| [t.row, t.col] == rc)
            .unwrap();
        (scan.tiles[i].center_mm, scan.true_centers_mm[i])
    };
    let mut errors = Vec::new();
    for p in result.mosaic.pairs.iter().filter(|p| p.registered) {
        let ((ca, ta), (cb, tb)) = (at(p.from), at(p.to));
        for i in 0..2 {
            let truth_um = ((tb[i] - ta[i]) - (cb[i] - ca[i])) * 1e3;
            let err = p.correction_um[i] - truth_um;
            // Under an analysis pixel (20 µm); before the even DFT sizes, overlaps padded to
            // an odd size were off by half a pixel each.
            assert!(
                err.abs() < 16.0,
                "pair {p:?}: true correction {truth_um:.1} µm"
            );
            errors.push(err.abs());
        }
    }
    errors.sort_by(f64::total_cmp);
    println!(
        "registration error per axis: median {:.1} µm, max {:.1} µm",
        errors[errors.len() / 2],
        errors[errors.len() - 1]
    );
    assert!(
        errors.len() >= 40,
        "{} of 24 pairs registered",
        errors.len() / 2
    );
    assert!(
        result.markers.len() >= 3,
        "{} markers",
        result.markers.len()
    );
    let truth = scan.holder_center_mm;
    for m in &result.markers {
        let l = &m.line;
        let to = [truth[0] - l.through_mm[0], truth[1] - l.through_mm[1]];
        let cos = (to[0] * l.inward[0] + to[1] * l.inward[1]) / to[0].hypot(to[1]);
        assert!(
            cos > 0.999,
            "marker at {:?} points {:?}",
            l.through_mm,
            l.inward
        );
    }
}

#[test]
fn bad_tiles_and_parameters_are_named_errors() {
    let params = HolderParams::default();
    assert!(matches!(
        locate_holder(&[], 8.0, &params),
        Err(VisionError::InvalidParams { .. })
    ));
    let mut scan = synth_scan(&SynthLook::random(1), 1).unwrap();
    let bad = HolderParams {
        tau: -1.0,
        ..params.clone()
    };
    assert!(locate_holder(&scan.tiles, 8.0, &bad).is_err());
    assert!(locate_holder(&scan.tiles, f64::NAN, &params).is_err());
    scan.tiles[3].image = opencv::core::Mat::default();
    let err = locate_holder(&scan.tiles, scan.um_per_px, &params).unwrap_err();
    assert!(err.to_string().contains("tile (0, 3)"), "{err}");
}

#[test]
fn a_rough_cavity_fit_is_not_trusted() {
    let s = synth_scan(&SynthLook::random(4), 4).unwrap();
    let params = HolderParams::default();
    let found = locate_holder(&s.tiles, s.um_per_px, &params).unwrap();
    let cavity = found.cavity.expect("the cavity is in view on this scan");
    assert!(cavity.rms_um <= params.max_cavity_rms_um, "{cavity:?}");
    let strict = HolderParams {
        max_cavity_rms_um: 0.5 * cavity.rms_um,
        ..params
    };
    let refused = locate_holder(&s.tiles, s.um_per_px, &strict).unwrap();
    assert!(refused.cavity.is_none(), "{:?}", refused.cavity);
    assert!(
        refused
            .centre
            .as_ref()
            .is_err_and(|e| e.contains("markers"))
            || refused.centre.as_ref().is_ok_and(|c| !c.from_cavity)
    );
}
