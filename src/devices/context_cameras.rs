//! The context-camera role of an IMD rig (seed 000 Fig. 1): the three context cameras as one
//! time-ordered stream of frames, each camera at its own rate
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

/// When each camera's next frame is due: camera `i` delivers at start + (phase_i + k)/fps_i,
/// computed from the frame count k (no drift from adding periods up).
#[derive(Clone, Debug)]
pub struct FrameSchedule {
    start_s: f64,
    period_s: Vec<f64>,
    phase: Vec<f64>,
    next_k: Vec<u64>,
}

impl FrameSchedule {
    /// A schedule for cameras at `fps` with first frames at `phase[i]` periods after `start_s`.
    pub fn new(fps: &[f64], phase: &[f64], start_s: f64) -> Self {
        Self {
            start_s,
            period_s: fps.iter().map(|f| 1.0 / f).collect(),
            phase: phase.to_vec(),
            next_k: vec![0; fps.len()],
        }
    }

    fn time_of(&self, cam: usize, k: u64) -> f64 {
        self.start_s + self.period_s[cam] * (self.phase[cam] + k as f64)
    }

    /// The camera due next and its frame time; advances that camera past `now_s` (a camera
    /// that fell behind drops the frames it missed, as a live camera does).
    pub fn pop(&mut self, now_s: f64) -> (usize, f64) {
        let due = |c: usize| self.time_of(c, self.next_k[c]);
        let cam = (0..self.next_k.len())
            .min_by(|&a, &b| due(a).total_cmp(&due(b)))
            .unwrap_or(0);
        while self.time_of(cam, self.next_k[cam] + 1) < now_s {
            self.next_k[cam] += 1;
        }
        let t = self.time_of(cam, self.next_k[cam]);
        self.next_k[cam] += 1;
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
