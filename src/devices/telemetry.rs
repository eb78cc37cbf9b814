//! What the devices last reported, for the data display (seed 001 Fig. 3a region 3): every
//! position a driver answers, every move it starts and ends, written by the thread that owns
//! the devices and read by the UI without touching a device. The same for real drivers and the
//! simulator: the display shows what the roles report, never the simulator's state.

use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Instant;

/// One motion device's last report.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisReport<const N: usize> {
    /// The position the device answered, µm (rig axes).
    pub position_um: [f64; N],
    /// The target of the move in progress, if one was started and has not ended.
    pub moving_to_um: Option<[f64; N]>,
    /// When the position was read.
    pub at: Instant,
}

/// Everything the devices reported so far.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DeviceReports {
    /// The XY stage.
    pub stage: Option<AxisReport<2>>,
    /// The manipulator (needle).
    pub needle: Option<AxisReport<3>>,
    /// Injections the injector confirmed since start.
    pub injections: u64,
    /// The newest device error, in the device's words.
    pub last_error: Option<String>,
}

/// The shared board the device owner writes and the UI reads; cloning shares it.
#[derive(Clone, Debug, Default)]
pub struct Telemetry(Arc<Mutex<DeviceReports>>);

impl Telemetry {
    /// A board with nothing reported yet.
    pub fn new() -> Self {
        Self::default()
    }

    fn lock(&self) -> MutexGuard<'_, DeviceReports> {
        self.0.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// A copy of everything reported so far.
    pub fn reports(&self) -> DeviceReports {
        self.lock().clone()
    }

    /// The stage answered `position_um`.
    pub fn stage_at(&self, position_um: [f64; 2]) {
        let mut r = self.lock();
        let moving_to_um = r.stage.and_then(|s| s.moving_to_um);
        r.stage = Some(AxisReport {
            position_um,
            moving_to_um,
            at: Instant::now(),
        });
    }

    /// The stage started a move to `target_um` (or ended one, with `None`).
    pub fn stage_moving_to(&self, target_um: Option<[f64; 2]>) {
        if let Some(s) = &mut self.lock().stage {
            s.moving_to_um = target_um;
        }
    }

    /// The stage's move ended at its target (the device reported it done).
    pub fn stage_arrived(&self) {
        if let Some(s) = &mut self.lock().stage
            && let Some(target) = s.moving_to_um.take()
        {
            s.position_um = target;
            s.at = Instant::now();
        }
    }

    /// The manipulator's move ended at its target (the device reported it done).
    pub fn needle_arrived(&self) {
        if let Some(s) = &mut self.lock().needle
            && let Some(target) = s.moving_to_um.take()
        {
            s.position_um = target;
            s.at = Instant::now();
        }
    }

    /// The manipulator answered `position_um`.
    pub fn needle_at(&self, position_um: [f64; 3]) {
        let mut r = self.lock();
        let moving_to_um = r.needle.and_then(|s| s.moving_to_um);
        r.needle = Some(AxisReport {
            position_um,
            moving_to_um,
            at: Instant::now(),
        });
    }

    /// The manipulator started a move to `target_um` (or ended one, with `None`).
    pub fn needle_moving_to(&self, target_um: Option<[f64; 3]>) {
        if let Some(s) = &mut self.lock().needle {
            s.moving_to_um = target_um;
        }
    }

    /// The injector confirmed one injection.
    pub fn injected(&self) {
        self.lock().injections += 1;
    }

    /// A device reported an error.
    pub fn error(&self, words: String) {
        self.lock().last_error = Some(words);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_move_target_is_kept_until_the_move_ends() {
        let t = Telemetry::new();
        t.stage_at([1.0, 2.0]);
        t.stage_moving_to(Some([5.0, 6.0]));
        t.stage_at([3.0, 4.0]);
        let s = t.reports().stage.unwrap();
        assert_eq!(s.position_um, [3.0, 4.0]);
        assert_eq!(s.moving_to_um, Some([5.0, 6.0]));
        t.stage_moving_to(None);
        assert_eq!(t.reports().stage.unwrap().moving_to_um, None);
        t.stage_moving_to(Some([7.0, 8.0]));
        t.stage_arrived();
        let s = t.reports().stage.unwrap();
        assert_eq!((s.position_um, s.moving_to_um), ([7.0, 8.0], None));
    }
}
