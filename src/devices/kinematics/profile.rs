//! One axis's trapezoidal (or triangular) velocity profile: the move the Thorlabs BBD103 servo
//! runs with its VELPARAMS (PROTOCOLS.md "Thorlabs APT"); with infinite acceleration, the
//! constant-speed move of the Sutter MPC-200. Pure kinematics: time is an argument.

/// One axis moving from rest at `start_um` to rest at `target_um`: accelerate at `accel` to the
/// peak speed, cruise, decelerate at `accel`. Times are seconds since the profile's start,
/// speeds µm/s, accelerations µm/s² (`f64::INFINITY` for an instant change of speed).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Profile {
    start_um: f64,
    target_um: f64,
    /// +1, −1, or 0 for no motion.
    dir: f64,
    accel_um_s2: f64,
    /// Peak speed, reached at `t_accel_s` and held until `t_cruise_end_s`.
    peak_um_s: f64,
    t_accel_s: f64,
    t_cruise_end_s: f64,
    t_end_s: f64,
}

impl Profile {
    /// An axis at rest at `x_um`.
    pub fn at_rest(x_um: f64) -> Self {
        Self {
            start_um: x_um,
            target_um: x_um,
            dir: 0.0,
            accel_um_s2: f64::INFINITY,
            peak_um_s: 0.0,
            t_accel_s: 0.0,
            t_cruise_end_s: 0.0,
            t_end_s: 0.0,
        }
    }

    /// A move from rest to rest. Trapezoidal when the distance allows reaching `vmax_um_s`
    /// (distance ≥ vmax²/accel), triangular otherwise with peak sqrt(distance·accel).
    /// `vmax_um_s` and `accel_um_s2` must be > 0 (`accel_um_s2` may be infinite).
    pub fn new(start_um: f64, target_um: f64, vmax_um_s: f64, accel_um_s2: f64) -> Self {
        let distance = (target_um - start_um).abs();
        if distance == 0.0 {
            return Self::at_rest(target_um);
        }
        let ramp_um = vmax_um_s * vmax_um_s / accel_um_s2;
        let (peak, t_accel, cruise_s) = if distance >= ramp_um {
            (
                vmax_um_s,
                vmax_um_s / accel_um_s2,
                (distance - ramp_um) / vmax_um_s,
            )
        } else {
            let peak = (distance * accel_um_s2).sqrt();
            (peak, peak / accel_um_s2, 0.0)
        };
        Self {
            start_um,
            target_um,
            dir: (target_um - start_um).signum(),
            accel_um_s2,
            peak_um_s: peak,
            t_accel_s: t_accel,
            t_cruise_end_s: t_accel + cruise_s,
            t_end_s: 2.0 * t_accel + cruise_s,
        }
    }

    /// Time from start to rest at the target, in s.
    pub fn duration(&self) -> f64 {
        self.t_end_s
    }

    /// Where the move ends, in µm.
    pub fn target_um(&self) -> f64 {
        self.target_um
    }

    /// Distance covered along the direction of motion at `t_s` (before the end).
    fn distance_at(&self, t_s: f64) -> f64 {
        let t_s = t_s.max(0.0);
        let s_accel = 0.5 * self.peak_um_s * self.t_accel_s;
        let s_cruise_end = s_accel + self.peak_um_s * (self.t_cruise_end_s - self.t_accel_s);
        if t_s < self.t_accel_s {
            0.5 * self.accel_um_s2 * t_s * t_s
        } else if t_s < self.t_cruise_end_s {
            s_accel + self.peak_um_s * (t_s - self.t_accel_s)
        } else {
            let tau = t_s - self.t_cruise_end_s;
            s_cruise_end + self.peak_um_s * tau - 0.5 * self.accel_um_s2 * tau * tau
        }
    }

    /// Position in µm at `t_s` seconds after the start; exactly the target from the end on.
    pub fn position_at(&self, t_s: f64) -> f64 {
        if t_s >= self.t_end_s {
            self.target_um
        } else {
            self.start_um + self.dir * self.distance_at(t_s)
        }
    }

    /// Signed velocity in µm/s at `t_s` seconds after the start.
    pub fn velocity_at(&self, t_s: f64) -> f64 {
        let t_s = t_s.max(0.0);
        let speed = if t_s >= self.t_end_s {
            0.0
        } else if t_s < self.t_accel_s {
            self.accel_um_s2 * t_s
        } else if t_s < self.t_cruise_end_s {
            self.peak_um_s
        } else {
            self.peak_um_s - self.accel_um_s2 * (t_s - self.t_cruise_end_s)
        };
        self.dir * speed
    }

    /// A profiled stop (BBD103 MOVE_STOP, profiled): from the state at `t_s`, decelerate at this
    /// profile's acceleration to rest. With infinite acceleration the axis stops where it is.
    pub fn halted_at(&self, t_s: f64) -> Self {
        let x = self.position_at(t_s);
        let speed = self.velocity_at(t_s).abs();
        if speed == 0.0 {
            return Self::at_rest(x);
        }
        let t_stop = speed / self.accel_um_s2;
        Self {
            start_um: x,
            target_um: x + self.dir * 0.5 * speed * t_stop,
            peak_um_s: speed,
            t_accel_s: 0.0,
            t_cruise_end_s: 0.0,
            t_end_s: t_stop,
            ..*self
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MLS_VMAX: f64 = 250_000.0;
    const MLS_ACCEL: f64 = 2_000_000.0;

    #[test]
    fn short_stage_move_is_triangular() {
        let p = Profile::new(0.0, 10_000.0, MLS_VMAX, MLS_ACCEL);
        let expected = 2.0 * (10.0_f64 / 2000.0).sqrt();
        assert!((p.duration() - expected).abs() < 1e-12);
        assert!((p.duration() - 0.1414).abs() < 1e-4);
        assert!((p.position_at(p.duration() / 2.0) - 5_000.0).abs() < 1e-6);
        assert!(p.velocity_at(p.duration() / 2.0) < MLS_VMAX);
        assert_eq!(p.position_at(p.duration()), 10_000.0);
    }

    #[test]
    fn long_stage_move_is_trapezoidal() {
        let p = Profile::new(60_000.0, 10_000.0, MLS_VMAX, MLS_ACCEL);
        assert!((p.duration() - 0.325).abs() < 1e-12);
        assert_eq!(p.velocity_at(0.15), -MLS_VMAX);
        assert!((p.velocity_at(0.1) + 200_000.0).abs() < 1e-6);
        let accel_end_um = 60_000.0 - 15_625.0;
        assert!((p.position_at(0.125) - accel_end_um).abs() < 1e-6);
        assert_eq!(p.position_at(1.0), 10_000.0);
        assert_eq!(p.position_at(-1.0), 60_000.0);
    }

    #[test]
    fn profiled_halt_decelerates_to_rest() {
        let p = Profile::new(0.0, 50_000.0, MLS_VMAX, MLS_ACCEL);
        let h = p.halted_at(0.2);
        let stop_um = MLS_VMAX * MLS_VMAX / (2.0 * MLS_ACCEL);
        assert!((h.duration() - 0.125).abs() < 1e-12);
        assert_eq!(h.position_at(0.0), p.position_at(0.2));
        assert!((h.target_um() - (p.position_at(0.2) + stop_um)).abs() < 1e-6);
        assert_eq!(h.velocity_at(0.0), MLS_VMAX);
        assert_eq!(h.velocity_at(h.duration()), 0.0);
        assert_eq!(h.halted_at(0.0), h);
    }

    #[test]
    fn infinite_accel_runs_at_constant_speed_and_stops_at_once() {
        let p = Profile::new(0.0, 1000.0, 4650.0, f64::INFINITY);
        assert!((p.duration() - 1000.0 / 4650.0).abs() < 1e-12);
        assert!((p.position_at(0.1) - 465.0).abs() < 1e-9);
        let h = p.halted_at(0.1);
        assert_eq!(h.duration(), 0.0);
        assert!((h.target_um() - 465.0).abs() < 1e-9);
    }
}
