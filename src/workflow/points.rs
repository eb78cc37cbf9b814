//! Standby point A and injection point B of seed 001 ("Preparation for the experimental study",
//! Fig. 7): B is where the needle tip touches the agarose surface at the image centre; A is B moved
//! back 2000 µm in x and z, so A → B is a 45° diagonal puncture.

use serde::{Deserialize, Serialize};

/// How far standby point A lies back from injection point B in x and in z (seed 001: 2000 µm).
pub const STANDBY_BACKOFF_UM: f64 = 2000.0;

/// The manipulator positions of standby point A and injection point B, in µm.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct InjectionPoints {
    /// Injection point B: needle tip on the agarose surface at the image centre.
    pub injection_point_um: [f64; 3],
    /// Standby point A: clear of the sample and out of the camera's way.
    pub standby_point_um: [f64; 3],
}

impl InjectionPoints {
    /// Points derived as in seed 001: A = B − 2000 µm in x, + 2000 µm in z.
    pub fn from_injection_point(injection_point_um: [f64; 3]) -> Self {
        let [x, y, z] = injection_point_um;
        Self {
            injection_point_um,
            standby_point_um: [x - STANDBY_BACKOFF_UM, y, z + STANDBY_BACKOFF_UM],
        }
    }

    /// Points for a rig where B was never taught: both at the needle's position `needle_um`,
    /// so the safe height is where the needle is now (the stage may move under it as it is,
    /// and the needle cannot be sent lower while the stage moves).
    pub fn holding(needle_um: [f64; 3]) -> Self {
        Self {
            injection_point_um: needle_um,
            standby_point_um: needle_um,
        }
    }

    /// True when A → B is the seed's 45° diagonal with equal x and z travel and no y travel
    /// (within 1 µm): then a fast move, every axis at the same top speed for the same time,
    /// runs along the straight diagonal itself.
    pub fn is_equal_axis_diagonal(&self) -> bool {
        let (a, b) = (self.standby_point_um, self.injection_point_um);
        let (dx, dy, dz) = (
            (b[0] - a[0]).abs(),
            (b[1] - a[1]).abs(),
            (b[2] - a[2]).abs(),
        );
        (dx - dz).abs() <= 1.0 && dy <= 1.0 && dx > 0.0
    }

    /// The lowest needle height (µm, manipulator z) at which the XY stage may move: halfway
    /// between the agarose surface at B and standby height A.
    pub fn safe_height_um(&self) -> f64 {
        (self.injection_point_um[2] + self.standby_point_um[2]) / 2.0
    }

    /// The point of the A → B diagonal at the safe height (seed 001 Fig. 7a-iv/v): above it the
    /// needle is clear of the sample and the stage may move; below it the needle only moves
    /// along the diagonal at the puncture speed.
    pub fn safe_waypoint_um(&self) -> [f64; 3] {
        let (a, b) = (self.standby_point_um, self.injection_point_um);
        let dz = a[2] - b[2];
        let f = if dz > 0.0 {
            (a[2] - self.safe_height_um()) / dz
        } else {
            0.0
        };
        std::array::from_fn(|i| a[i] + f * (b[i] - a[i]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standby_is_2000_um_back_in_x_and_z() {
        let p = InjectionPoints::from_injection_point([12500.0, 12500.0, 10000.0]);
        assert_eq!(p.standby_point_um, [10500.0, 12500.0, 12000.0]);
        assert_eq!(p.safe_height_um(), 11000.0);
        assert_eq!(p.safe_waypoint_um(), [11500.0, 12500.0, 11000.0]);
        assert!(p.is_equal_axis_diagonal());
        let edited = InjectionPoints {
            standby_point_um: [10_000.0, 12_500.0, 12_000.0],
            ..p
        };
        assert!(!edited.is_equal_axis_diagonal());
        assert!(!InjectionPoints::holding([1.0, 2.0, 3.0]).is_equal_axis_diagonal());
    }
}
