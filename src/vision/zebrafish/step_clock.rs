//! Where one frame's time goes (issue 13, hot paths): the wall time of each step of seed 001
//! Fig. 1a as the pipeline ran it, recorded on every frame (a clock read per step).

use std::time::Instant;

/// The duration of each step of one frame, in the order they ran.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepTimes {
    /// `(step name, ms)`.
    pub steps: Vec<(&'static str, f64)>,
}

impl StepTimes {
    /// Total of the steps, ms.
    pub fn total_ms(&self) -> f64 {
        self.steps.iter().map(|(_, ms)| ms).sum()
    }
}

/// A running clock: [`StepClock::lap`] closes the current step under its name.
pub struct StepClock {
    last: Instant,
    times: StepTimes,
}

impl StepClock {
    /// Starts the first step now.
    pub fn start() -> Self {
        Self {
            last: Instant::now(),
            times: StepTimes::default(),
        }
    }

    /// Records the time since the last lap as `step`, added to it when `step` already ran on
    /// this frame (a step inside a loop over search windows sums over them).
    pub fn lap(&mut self, step: &'static str) {
        let now = Instant::now();
        let ms = (now - self.last).as_secs_f64() * 1e3;
        match self.times.steps.iter_mut().find(|(name, _)| *name == step) {
            Some((_, total)) => *total += ms,
            None => self.times.steps.push((step, ms)),
        }
        self.last = now;
    }

    /// The steps recorded so far.
    pub fn finish(self) -> StepTimes {
        self.times
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn laps_are_recorded_in_order_and_sum_to_the_total() {
        let mut clock = StepClock::start();
        clock.lap("a");
        std::thread::sleep(std::time::Duration::from_millis(2));
        clock.lap("b");
        clock.lap("a");
        let times = clock.finish();
        let names: Vec<_> = times.steps.iter().map(|(n, _)| *n).collect();
        assert_eq!(names, ["a", "b"], "a repeated step adds to its first entry");
        assert!(times.steps[1].1 >= 2.0, "{times:?}");
        let sum: f64 = times.steps.iter().map(|(_, ms)| ms).sum();
        assert_eq!(times.total_ms(), sum);
    }
}
