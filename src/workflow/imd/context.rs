//! The three context cameras as one time-ordered stream of frames, each camera at its own rate
//! (seed 000 III-A: the HD camera at ~10 Hz, the USB cameras at ~30 Hz), on the rig clock.

use crate::devices::DeviceError;
use crate::tasks::Cancel;
use crate::vision::pose::PoseRig;
use opencv::core::Mat;

/// One context camera frame.
#[derive(Clone, Debug)]
pub struct ContextFrame {
    /// Index of the camera in the pose rig's camera list.
    pub camera: usize,
    /// Capture time on the rig clock, s.
    pub t_s: f64,
    /// The 8-bit BGR image.
    pub image: Mat,
}

/// The context cameras of an IMD rig.
pub trait ContextCameras: Send {
    /// What the pose pipeline is told about these cameras and the markers.
    fn pose_rig(&self) -> &PoseRig;
    /// The next frame from whichever camera delivers next; waits on the rig clock for it.
    /// `Cancelled` when `cancel` trips first.
    fn next_frame(&mut self, cancel: &Cancel) -> Result<ContextFrame, DeviceError>;
}

/// When each camera's next frame is due: camera `i` delivers at (phase_i + k)/fps_i.
#[derive(Clone, Debug)]
pub struct FrameSchedule {
    period_s: Vec<f64>,
    next_s: Vec<f64>,
}

impl FrameSchedule {
    /// A schedule for cameras at `fps` with first frames at `phase[i]` periods after `start_s`.
    pub fn new(fps: &[f64], phase: &[f64], start_s: f64) -> Self {
        let period_s: Vec<f64> = fps.iter().map(|f| 1.0 / f).collect();
        let next_s = period_s
            .iter()
            .zip(phase)
            .map(|(p, ph)| start_s + p * ph)
            .collect();
        Self { period_s, next_s }
    }

    /// The camera due next and its frame time; advances that camera past `now_s` (a camera
    /// that fell behind drops the frames it missed, as a live camera does).
    pub fn pop(&mut self, now_s: f64) -> (usize, f64) {
        let cam = (0..self.next_s.len())
            .min_by(|&a, &b| self.next_s[a].total_cmp(&self.next_s[b]))
            .unwrap_or(0);
        let period = self.period_s[cam];
        while self.next_s[cam] + period < now_s {
            self.next_s[cam] += period;
        }
        let t = self.next_s[cam];
        self.next_s[cam] += period;
        (cam, t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cameras_deliver_at_their_own_rates_in_time_order() {
        let mut s = FrameSchedule::new(&[10.0, 30.0, 30.0], &[0.0, 0.3, 0.6], 0.0);
        let mut count = [0; 3];
        let mut last = -1.0;
        loop {
            let (cam, t) = s.pop(0.0);
            if t >= 1.0 {
                break;
            }
            assert!(t >= last);
            last = t;
            count[cam] += 1;
        }
        assert_eq!(count, [10, 30, 30]);
    }

    #[test]
    fn a_late_reader_drops_missed_frames() {
        let mut s = FrameSchedule::new(&[10.0], &[0.0], 0.0);
        let (_, t) = s.pop(0.55);
        assert!((t - 0.5).abs() < 1e-9, "{t}");
    }
}
