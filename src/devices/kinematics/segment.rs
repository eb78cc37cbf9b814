//! Pure kinematics of the simulated rig (sans-IO, STYLE.md "quinn-proto"): no clock reads, time
//! is an argument. A [`Profile`] is one axis's trapezoidal (or triangular) velocity profile, the
//! move the Thorlabs BBD103 servo runs with its VELPARAMS (max velocity, acceleration; PROTOCOLS.md
//! "Thorlabs APT"); with infinite acceleration it is the constant-speed move of the Sutter MPC-200.
//! A [`Segment`] is a multi-axis move, each axis started at its rig time `t0`.

use super::profile::Profile;
use std::time::Duration;

/// A move of `N` axes, one [`Profile`] per axis, each started at its own rig time (all the
/// same for a move commanded at once; per axis for the BBD103's independent bays).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment<const N: usize> {
    t0: [Duration; N],
    axes: [Profile; N],
}

impl<const N: usize> Segment<N> {
    /// All axes at rest at `position_um` from `t0` on.
    pub fn at_rest(t0: Duration, position_um: [f64; N]) -> Self {
        Self {
            t0: [t0; N],
            axes: position_um.map(Profile::at_rest),
        }
    }

    /// Every axis runs its own profile at `vmax_um_s` and `accel_um_s2` and arrives when it
    /// arrives (the BBD103's independent bays; the MPC-200 fast move).
    pub fn independent(
        t0: Duration,
        start_um: [f64; N],
        target_um: [f64; N],
        vmax_um_s: f64,
        accel_um_s2: f64,
    ) -> Self {
        Self {
            t0: [t0; N],
            axes: std::array::from_fn(|i| {
                Profile::new(start_um[i], target_um[i], vmax_um_s, accel_um_s2)
            }),
        }
    }

    /// A straight line: the longest axis runs at `vmax_um_s` and `accel_um_s2`, every other axis
    /// at both scaled by its share of the longest distance, so all axes arrive together (the
    /// MPC-200 straight-line move, PROTOCOLS.md).
    pub fn straight_line(
        t0: Duration,
        start_um: [f64; N],
        target_um: [f64; N],
        vmax_um_s: f64,
        accel_um_s2: f64,
    ) -> Self {
        let longest = (0..N)
            .map(|i| (target_um[i] - start_um[i]).abs())
            .fold(0.0, f64::max);
        Self {
            t0: [t0; N],
            axes: std::array::from_fn(|i| {
                let share = if longest > 0.0 {
                    (target_um[i] - start_um[i]).abs() / longest
                } else {
                    0.0
                };
                Profile::new(
                    start_um[i],
                    target_um[i],
                    vmax_um_s * share,
                    accel_um_s2 * share,
                )
            }),
        }
    }

    /// Axis `i` runs `profiles[i]` from rig time `starts[i]` on (the BBD103 simulator's bays,
    /// each commanded on its own).
    pub fn from_profiles(starts: [Duration; N], profiles: [Profile; N]) -> Self {
        Self {
            t0: starts,
            axes: profiles,
        }
    }

    /// Each axis's start time and profile, the inverse of [`Self::from_profiles`].
    pub fn profiles(&self) -> [(Duration, Profile); N] {
        std::array::from_fn(|i| (self.t0[i], self.axes[i]))
    }

    /// Rig time at which the last axis comes to rest.
    pub fn end(&self) -> Duration {
        let end_of = |i: usize| {
            let d = Duration::try_from_secs_f64(self.axes[i].duration()).unwrap_or(Duration::MAX);
            self.t0[i].saturating_add(d)
        };
        (0..N).map(end_of).max().unwrap_or_default()
    }

    /// Where the move ends, in µm.
    pub fn target_um(&self) -> [f64; N] {
        self.axes.map(|p| p.target_um())
    }

    /// True while any axis is in motion at rig time `t`.
    pub fn is_moving_at(&self, t: Duration) -> bool {
        t < self.end()
    }

    /// Positions in µm at rig time `t` (the start before `t0`, the target from the end on).
    pub fn position_at(&self, t: Duration) -> [f64; N] {
        if t >= self.end() {
            return self.target_um();
        }
        std::array::from_fn(|i| self.axes[i].position_at(self.since_start_s(i, t)))
    }

    /// Velocities in µm/s at rig time `t` (0 before an axis starts and after it ends).
    pub fn velocity_at(&self, t: Duration) -> [f64; N] {
        std::array::from_fn(|i| {
            if t < self.t0[i] {
                0.0
            } else {
                self.axes[i].velocity_at(self.since_start_s(i, t))
            }
        })
    }

    /// Seconds from axis `i`'s start to rig time `t` (0 before the start).
    fn since_start_s(&self, i: usize, t: Duration) -> f64 {
        t.saturating_sub(self.t0[i]).as_secs_f64()
    }

    /// Every axis decelerates to rest from its state at rig time `t` ([`Profile::halted_at`]).
    pub fn halted_at(&self, t: Duration) -> Self {
        Self {
            t0: [t; N],
            axes: std::array::from_fn(|i| self.axes[i].halted_at(self.since_start_s(i, t))),
        }
    }

    /// Every axis stops at once where it is at rig time `t` (an immediate stop).
    pub fn stopped_at(&self, t: Duration) -> Self {
        Self::at_rest(t, self.position_at(t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MLS_VMAX: f64 = 250_000.0;
    const MLS_ACCEL: f64 = 2_000_000.0;

    #[test]
    fn straight_line_axes_arrive_together() {
        let t0 = Duration::from_secs(1);
        let s = Segment::straight_line(t0, [0.0, 0.0, 0.0], [1000.0, -500.0, 0.0], 1300.0, 1e6);
        let mid = s.position_at(t0 + (s.end() - t0) / 2);
        assert!((mid[0] - 500.0).abs() < 1e-6 && (mid[1] + 250.0).abs() < 1e-6);
        assert_eq!(mid[2], 0.0);
        assert_eq!(s.position_at(s.end()), [1000.0, -500.0, 0.0]);
        assert!(s.is_moving_at(s.end() - Duration::from_nanos(1)));
        assert!(!s.is_moving_at(s.end()));
    }

    #[test]
    fn per_axis_starts_move_each_axis_from_its_own_time() {
        let (t0, t1) = (Duration::from_millis(100), Duration::from_millis(150));
        let x = Profile::new(0.0, 10_000.0, MLS_VMAX, MLS_ACCEL);
        let y = Profile::new(500.0, 500.0, MLS_VMAX, MLS_ACCEL);
        let s = Segment::from_profiles([t0, t1], [x, y]);
        assert_eq!(s.profiles(), [(t0, x), (t1, y)]);
        assert_eq!(s.position_at(t0), [0.0, 500.0]);
        let mid = t0 + Duration::from_secs_f64(x.duration() / 2.0);
        assert!((s.position_at(mid)[0] - 5_000.0).abs() < 1e-3);
        assert!(s.is_moving_at(mid));
        let e1 = s.end();
        assert_eq!(e1, t0 + Duration::from_secs_f64(x.duration()));
        let late = Profile::new(0.0, 1_000.0, MLS_VMAX, MLS_ACCEL);
        let s = Segment::from_profiles([t0, e1], [x, late]);
        assert_eq!(s.end(), e1 + Duration::from_secs_f64(late.duration()));
        let after = e1 + Duration::from_millis(1);
        let p = s.position_at(after);
        assert!(
            s.is_moving_at(after) && p[0] == 10_000.0 && p[1] > 0.0,
            "{p:?}"
        );
        let h = s.halted_at(s.end());
        assert_eq!(h.position_at(h.end()), [10_000.0, 1_000.0]);
    }
}
