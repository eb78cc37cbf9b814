//! The kinematic lower bound of a run's time, from first principles (issue 10 item 4; seed 001
//! Table 3's T_total): what no schedule of these moves on these devices can beat, computed from
//! the devices' own top speeds and accelerations, not from the run.
//!
//! - Stage: the serpentine path of Fig. 5 from groove to groove, each move from rest to rest
//!   at the stage's maximum speed and acceleration, each axis on its own (the move takes as long
//!   as its longer axis).
//! - Needle: A → B and B → A for every sample, each axis at the manipulator's top speed (the
//!   move takes as long as its longest axis).
//! - Injection: volume / rate for every sample.
//!
//! Nothing else is counted: no recognition, no settling, no frame waits, no centring moves.

use super::path::serpentine;
use crate::devices::AxisKinematics;
use crate::devices::kinematics::Segment;
use crate::layout::MamLayout;
use crate::workflow::InjectionPoints;
use std::time::Duration;

/// The bound's three parts, s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LowerBound {
    /// Stage travel along the serpentine path.
    pub stage_s: f64,
    /// Needle travel A → B → A for every sample.
    pub needle_s: f64,
    /// Injections.
    pub injection_s: f64,
}

impl LowerBound {
    /// The whole bound, s.
    pub fn total_s(&self) -> f64 {
        self.stage_s + self.needle_s + self.injection_s
    }
}

/// Time of a rest-to-rest move of every axis from `from` to `to` with kinematics `k`, s.
fn move_s<const N: usize>(from: [f64; N], to: [f64; N], k: AxisKinematics) -> f64 {
    Segment::independent(Duration::ZERO, from, to, k.vmax_um_s, k.accel_um_s2)
        .end()
        .as_secs_f64()
}

/// The lower bound for `samples` injections over `layout`'s grooves (visited in serpentine
/// order from groove (1, 1)), with the stage's and manipulator's kinematics, the points and the
/// injector's volume / rate in s per injection.
pub fn kinematic_lower_bound(
    layout: &MamLayout,
    samples: usize,
    stage: AxisKinematics,
    needle: AxisKinematics,
    points: InjectionPoints,
    injection_s: f64,
) -> LowerBound {
    let order = serpentine(layout);
    let stage_s = order
        .windows(2)
        .map(|w| {
            let from = layout.well_center_um(w[0].m, w[0].n);
            let to = layout.well_center_um(w[1].m, w[1].n);
            move_s(from, to, stage)
        })
        .sum();
    let (a, b) = (points.standby_point_um, points.injection_point_um);
    let n = samples as f64;
    LowerBound {
        stage_s,
        needle_s: n * (move_s(a, b, needle) + move_s(b, a, needle)),
        injection_s: n * injection_s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bound_adds_stage_needle_and_injection_time_from_the_kinematics() {
        let layout = MamLayout::load(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/layouts/mam-seed001.toml"
        )))
        .unwrap();
        let stage = AxisKinematics {
            vmax_um_s: 250_000.0,
            accel_um_s2: 2_000_000.0,
        };
        let needle = AxisKinematics {
            vmax_um_s: 4650.0,
            accel_um_s2: f64::INFINITY,
        };
        let points = InjectionPoints::from_injection_point([12_500.0, 12_500.0, 10_000.0]);
        let b = kinematic_lower_bound(&layout, 2, stage, needle, points, 0.4);
        assert!((b.needle_s - 2.0 * 2.0 * 2000.0 / 4650.0).abs() < 1e-9);
        assert!((b.injection_s - 0.8).abs() < 1e-12);
        assert_eq!(
            layout.pitch_x_um, layout.pitch_y_um,
            "fixture: a square grid"
        );
        // Rest to rest over one pitch with a triangular profile, in rig time (1 ns steps).
        let one_pitch =
            Duration::from_secs_f64(2.0 * (layout.pitch_x_um / 2_000_000.0).sqrt()).as_secs_f64();
        let moves = serpentine(&layout).len() - 1;
        assert!((b.stage_s - moves as f64 * one_pitch).abs() < 1e-9, "{b:?}");
        assert!((b.total_s() - (b.stage_s + b.needle_s + b.injection_s)).abs() < 1e-12);
    }
}
