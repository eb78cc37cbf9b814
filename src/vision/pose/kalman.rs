//! Constant-velocity Kalman filter for the stage origin (seed 000 eq. 1), extended from the
//! paper's planar state `[x, y, ẋ, ẏ]` to 3-D `[x, y, z, ẋ, ẏ, ż]` because the stage also moves
//! in z (IV-A). Each context camera's measurement arrives at its own rate with its own
//! covariance R (from bundle adjustment), so the filter fuses them in time order.

use nalgebra::{Matrix3, Matrix3x6, Matrix6, Vector3, Vector6};

/// The filter's tuning: process noise as white acceleration, and the outlier gate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KalmanTuning {
    /// Spectral density of the white-noise acceleration, (mm/s²)² per Hz.
    pub accel_psd: f64,
    /// Initial position standard deviation, mm.
    pub initial_position_sd_mm: f64,
    /// Initial velocity standard deviation, mm/s.
    pub initial_velocity_sd_mm_s: f64,
    /// Mahalanobis distance² above which a measurement is rejected (χ², 3 dof).
    pub gate_chi2: f64,
}

impl Default for KalmanTuning {
    /// Tuned for a micromanipulator stage: accelerations of ~10 mm/s² that last a fraction of a
    /// second; the gate at χ²₃ = 25 (p ≈ 1.6 × 10⁻⁵).
    fn default() -> Self {
        Self {
            accel_psd: 4.0,
            initial_position_sd_mm: 50.0,
            initial_velocity_sd_mm_s: 5.0,
            gate_chi2: 25.0,
        }
    }
}

/// What became of one measurement.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Update {
    /// Fused into the estimate.
    Accepted,
    /// Rejected by the gate as an outlier.
    Rejected,
}

/// The stage-origin filter: state x = [p; v] in mm and mm/s, covariance P, time of the state.
#[derive(Clone, Debug)]
pub struct StageKalman {
    tuning: KalmanTuning,
    state: Option<(f64, Vector6<f64>, Matrix6<f64>)>,
}

/// Measurement matrix H = [I₃ 0]: the cameras see position only.
fn h() -> Matrix3x6<f64> {
    Matrix3x6::new(
        1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0,
    )
}

impl StageKalman {
    /// An empty filter; the first measurement initialises it.
    pub fn new(tuning: KalmanTuning) -> Self {
        Self {
            tuning,
            state: None,
        }
    }

    /// The prediction step of eq. 1 over `dt_s`: x ← F x, P ← F P Fᵀ + Q with the constant
    /// velocity F and the white-acceleration Q.
    fn predict(
        &self,
        x: &Vector6<f64>,
        p: &Matrix6<f64>,
        dt_s: f64,
    ) -> (Vector6<f64>, Matrix6<f64>) {
        let mut f = Matrix6::identity();
        for i in 0..3 {
            f[(i, i + 3)] = dt_s;
        }
        let q = self.tuning.accel_psd;
        let (dt2, dt3) = (dt_s * dt_s, dt_s * dt_s * dt_s);
        let mut qm = Matrix6::zeros();
        for i in 0..3 {
            qm[(i, i)] = q * dt3 / 3.0;
            qm[(i, i + 3)] = q * dt2 / 2.0;
            qm[(i + 3, i)] = q * dt2 / 2.0;
            qm[(i + 3, i + 3)] = q * dt_s;
        }
        (f * x, f * p * f.transpose() + qm)
    }

    /// Fuse a position measurement `z_mm` taken at time `t_s` with covariance `r`. A
    /// measurement older than the state is applied at the state's time.
    pub fn update(&mut self, t_s: f64, z_mm: Vector3<f64>, r: Matrix3<f64>) -> Update {
        let Some((t0, x, p)) = self.state else {
            let mut p = Matrix6::zeros();
            let sp = self.tuning.initial_velocity_sd_mm_s.powi(2);
            for i in 0..3 {
                p[(i, i)] = r[(i, i)].max(1e-12);
                p[(i + 3, i + 3)] = sp;
            }
            let mut x = Vector6::zeros();
            x.fixed_rows_mut::<3>(0).copy_from(&z_mm);
            self.state = Some((t_s, x, p));
            return Update::Accepted;
        };
        let t = t_s.max(t0);
        let (x, p) = self.predict(&x, &p, t - t0);
        let h = h();
        let innovation = z_mm - h * x;
        let s = h * p * h.transpose() + r;
        let Some(s_inv) = s.try_inverse() else {
            self.state = Some((t, x, p));
            return Update::Rejected;
        };
        let d2 = (innovation.transpose() * s_inv * innovation)[(0, 0)];
        if d2 > self.tuning.gate_chi2 {
            self.state = Some((t, x, p));
            return Update::Rejected;
        }
        let k = p * h.transpose() * s_inv;
        let x = x + k * innovation;
        let i_kh = Matrix6::identity() - k * h;
        let p = i_kh * p * i_kh.transpose() + k * r * k.transpose();
        self.state = Some((t, x, p));
        Update::Accepted
    }

    /// The position estimate predicted to time `t_s` (mm), with its covariance.
    pub fn position_at(&self, t_s: f64) -> Option<(Vector3<f64>, Matrix3<f64>)> {
        let (t0, x, p) = self.state?;
        let (x, p) = self.predict(&x, &p, (t_s - t0).max(0.0));
        Some((
            x.fixed_rows::<3>(0).into(),
            p.fixed_view::<3, 3>(0, 0).into(),
        ))
    }

    /// The velocity estimate in mm/s.
    pub fn velocity_mm_s(&self) -> Option<Vector3<f64>> {
        self.state.map(|(_, x, _)| x.fixed_rows::<3>(3).into())
    }

    /// Time of the last update, s.
    pub fn last_update_s(&self) -> Option<f64> {
        self.state.map(|(t, _, _)| t)
    }

    /// Forget everything (markers lost for too long).
    pub fn reset(&mut self) {
        self.state = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    #[test]
    fn tracks_constant_velocity_with_less_noise_than_the_measurements() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let noise = Normal::new(0.0, 0.2).unwrap();
        let mut kf = StageKalman::new(KalmanTuning {
            accel_psd: 0.05,
            ..KalmanTuning::default()
        });
        let r = Matrix3::identity() * 0.04;
        let (mut raw, mut filtered, mut n) = (0.0, 0.0, 0.0);
        for k in 0..600 {
            let t = k as f64 / 60.0;
            let truth = Vector3::new(1.0 * t, -0.5 * t, 0.2);
            let z = truth + Vector3::from_fn(|_, _| noise.sample(&mut rng));
            kf.update(t, z, r);
            if k > 100 {
                raw += (z - truth).norm_squared();
                filtered += (kf.position_at(t).unwrap().0 - truth).norm_squared();
                n += 1.0;
            }
        }
        let (raw, filtered) = ((raw / n).sqrt(), (filtered / n).sqrt());
        assert!(filtered < 0.4 * raw, "raw {raw} filtered {filtered}");
        let v = kf.velocity_mm_s().unwrap();
        assert!((v - Vector3::new(1.0, -0.5, 0.0)).norm() < 0.15, "{v}");
    }

    #[test]
    fn gate_rejects_a_wild_measurement_and_keeps_the_estimate() {
        let mut kf = StageKalman::new(KalmanTuning::default());
        let r = Matrix3::identity() * 0.01;
        for k in 0..30 {
            kf.update(k as f64 * 0.1, Vector3::new(5.0, 5.0, 0.0), r);
        }
        let wild = kf.update(3.1, Vector3::new(25.0, 5.0, 0.0), r);
        assert_eq!(wild, Update::Rejected);
        let (p, _) = kf.position_at(3.1).unwrap();
        assert!((p - Vector3::new(5.0, 5.0, 0.0)).norm() < 0.05, "{p}");
    }

    #[test]
    fn fuses_measurements_weighted_by_their_covariance() {
        let mut kf = StageKalman::new(KalmanTuning {
            accel_psd: 1e-9,
            ..KalmanTuning::default()
        });
        let precise = Matrix3::identity() * 1e-4;
        let coarse = Matrix3::identity() * 1.0;
        for k in 0..20 {
            let t = k as f64 * 0.01;
            kf.update(t, Vector3::new(1.0, 0.0, 0.0), precise);
            kf.update(t, Vector3::new(1.5, 0.0, 0.0), coarse);
        }
        let (p, _) = kf.position_at(0.2).unwrap();
        assert!((p.x - 1.0).abs() < 0.01, "{p}");
    }
}
