//! Marker-aided centering of seed 000 III-C on the simulated IMD rig (issue 12 item 5), through
//! the device roles: from random placements of the stage, stage alignment and autofocus, then
//! the grid search, the holder centre from its markers, the move that puts it on the
//! stereoscope's axis and the last correction from the cavity's rim. The referee (the
//! simulator's truth, read after the run) holds the holder centre to within 10 µm of the axis
//! (the issue asks for 50 µm; the markers alone left it up to 32 µm off here).

use microinject::bench::imd::random_scene;
use microinject::sim::imd::rig::SimImdRig;
use microinject::sim::imd::stereoscope::{SampleHolder, StereoscopeModel};
use microinject::sim::referee::imd::ImdReferee;
use microinject::tasks::Cancel;
use microinject::workflow::imd::autofocus::{AutofocusSettings, autofocus};
use microinject::workflow::imd::centering::{CenteringSettings, centre_holder};
use microinject::workflow::imd::fine_alignment::{StageAlignmentSettings, align_and_centre};

#[test]
fn the_holder_centre_ends_within_50_um_of_the_axis_from_random_placements() {
    for seed in [101, 102, 103, 104] {
        let mut rig = SimImdRig::virtual_time(random_scene(seed), seed).expect("rig");
        let referee = ImdReferee::new(
            rig.world.clone(),
            SampleHolder::default(),
            StereoscopeModel::default(),
        );
        let never = Cancel::never();
        let SimImdRig {
            stage,
            context,
            stereoscope,
            ..
        } = &mut rig;
        let aligned = align_and_centre(
            stage,
            context,
            stereoscope,
            &StageAlignmentSettings::default(),
            &never,
            &mut |_, _| {},
            &mut |_, _| {},
        )
        .unwrap_or_else(|e| panic!("seed {seed}: stage alignment: {e}"));
        autofocus(
            stage,
            stereoscope,
            &AutofocusSettings::default(),
            &never,
            &mut |_, _| {},
        )
        .unwrap_or_else(|e| panic!("seed {seed}: autofocus: {e}"));
        let mut tiles = 0;
        let c = centre_holder(
            stage,
            stereoscope,
            aligned.coarse.table_mm_per_stage_um,
            &CenteringSettings::default(),
            &never,
            &mut |_, _, _| tiles += 1,
            &mut |_| {},
        )
        .unwrap_or_else(|e| panic!("seed {seed}: centering: {e}"));
        let v = referee.holder([0.0, 0.0]);
        let used = c.search.centre().map_or(0, |h| h.markers_used);
        let cavity = c
            .cavity_correction
            .expect("the cavity's rim in the centred view");
        println!(
            "seed {seed}: holder centre {:.1} µm off the axis; {tiles} tiles, {used} markers, scan fit rms {:.1} µm; the cavity's rim moved it ({:.1}, {:.1}) µm; centering {:.1} s rig time",
            v.off_axis_um, c.fit.rms_um, cavity.offset_um[0], cavity.offset_um[1], c.rig_time_s
        );
        assert_eq!(tiles, 25, "a 5 × 5 grid search");
        assert!(referee.at_rest(), "seed {seed}: the stage still moves");
        assert!(cavity.applied, "seed {seed}: {cavity:?}");
        assert!(
            v.off_axis_um <= 10.0,
            "seed {seed}: the holder centre is {:.1} µm off the axis",
            v.off_axis_um
        );
    }
}
