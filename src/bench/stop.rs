//! `microinject bench stop`: how fast Stop halts the real drivers (issue 10 item 2). The Sutter
//! MPC-200 and Thorlabs BBD103 drivers run against the pty simulators (PROTOCOLS.md: interrupt
//! `03`; MOVE_STOP immediate); each trial starts a move of a few mm, raises Stop from another
//! thread at a random moment of it, and times `StopSignal::raise()` → `wait_for_move` returned
//! `Cancelled` with the device at rest as the driver reads it (two position reads that agree),
//! as on a lab's rig: the bench does not look at the simulator's world. Wall-clock figures of
//! the machine at hand.

use crate::devices::drivers::sutter_mpc200::{Mpc200, Mpc200Config};
use crate::devices::drivers::thorlabs_apt::{Bbd103, Bbd103Config};
use crate::devices::kinematics::Profile;
use crate::devices::{AxisLimits, DeviceError, Manipulator, MoveSpeed, XyStage};
use crate::sim::devices::SimRigConfig;
use crate::sim::pty::SimDevices;
use crate::tasks::{Cancel, StopSignal};
use anyhow::Context;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::{Duration, Instant};

/// The Stop → halted latency the drivers aim for, ms.
pub const TARGET_MS: f64 = 50.0;

/// Longest wait for the device to come to rest after the driver returned.
const REST_TIMEOUT: Duration = Duration::from_secs(1);

/// Two position reads this close, µm on every axis, say the device is at rest.
const AT_REST_UM: f64 = 0.1;

/// A driver under test.
trait Subject {
    /// "MPC-200 (fast move)".
    fn label(&self) -> &'static str;
    /// Start a move of 2–5 mm per axis from where the device is; its expected duration.
    fn start_random(&mut self, rng: &mut ChaCha8Rng) -> anyhow::Result<Duration>;
    /// The driver's wait for the started move.
    fn wait(&mut self, cancel: &Cancel) -> Result<(), DeviceError>;
    /// The position the driver reads, µm per axis.
    fn read_um(&mut self) -> Result<Vec<f64>, DeviceError>;
    /// Where the started move began and where it was going, µm per axis.
    fn started_move(&self) -> (&[f64], &[f64]);
    /// `halted` (as read) is short of the started move's target.
    fn halted_short(&self, halted: &[f64]) -> bool {
        let (start, target) = self.started_move();
        halted.len() == start.len() && short_of(start, halted, target)
    }
}

/// A target 2–5 mm from `from` on each axis, the direction random but kept 1 mm inside `limits`.
fn random_target<const N: usize>(
    rng: &mut ChaCha8Rng,
    from: [f64; N],
    limits: [AxisLimits; N],
) -> [f64; N] {
    std::array::from_fn(|i| {
        let d = rng.random_range(2000.0..5000.0);
        let (lo, hi) = (limits[i].min_um + 1000.0, limits[i].max_um - 1000.0);
        let up = rng.random_bool(0.5);
        let t = if up { from[i] + d } else { from[i] - d };
        if (lo..=hi).contains(&t) {
            t
        } else if up {
            from[i] - d
        } else {
            from[i] + d
        }
    })
}

/// True when `halted` is short of `target`: on the way on every axis (an axis moves on its
/// own and may already be there) and more than 1 µm short on at least one.
fn short_of(start: &[f64], halted: &[f64], target: &[f64]) -> bool {
    let axes = || start.iter().zip(halted).zip(target);
    let on_the_way = axes().all(|((&s, &h), &t)| (s.min(t) - 0.1..=s.max(t) + 0.1).contains(&h));
    on_the_way && axes().any(|((_, &h), &t)| (t - h).abs() > 1.0)
}

struct Needle {
    driver: Mpc200,
    start: [f64; 3],
    target: [f64; 3],
}

impl Subject for Needle {
    fn label(&self) -> &'static str {
        "MPC-200 (fast move, interrupt 03)"
    }
    fn start_random(&mut self, rng: &mut ChaCha8Rng) -> anyhow::Result<Duration> {
        self.start = self.driver.position_um()?;
        self.target = random_target(rng, self.start, self.driver.limits_um());
        self.driver.start_move_to_um(self.target, MoveSpeed::Fast)?;
        let longest = (0..3)
            .map(|i| (self.target[i] - self.start[i]).abs())
            .fold(0.0, f64::max);
        Ok(Duration::from_secs_f64(
            longest / self.driver.kinematics().vmax_um_s,
        ))
    }
    fn wait(&mut self, cancel: &Cancel) -> Result<(), DeviceError> {
        self.driver.wait_for_move(cancel)
    }
    fn read_um(&mut self) -> Result<Vec<f64>, DeviceError> {
        Ok(self.driver.position_um()?.to_vec())
    }
    fn started_move(&self) -> (&[f64], &[f64]) {
        (&self.start, &self.target)
    }
}

struct Stage {
    driver: Bbd103,
    start: [f64; 2],
    target: [f64; 2],
}

impl Subject for Stage {
    fn label(&self) -> &'static str {
        "BBD103 (absolute move, MOVE_STOP immediate)"
    }
    fn start_random(&mut self, rng: &mut ChaCha8Rng) -> anyhow::Result<Duration> {
        self.start = self.driver.position_um()?;
        self.target = random_target(rng, self.start, self.driver.limits_um());
        self.driver.start_move_to_um(self.target)?;
        let k = self.driver.kinematics();
        let longest = (0..2)
            .map(|i| Profile::new(self.start[i], self.target[i], k.vmax_um_s, k.accel_um_s2))
            .map(|p| p.duration())
            .fold(0.0, f64::max);
        Ok(Duration::from_secs_f64(longest))
    }
    fn wait(&mut self, cancel: &Cancel) -> Result<(), DeviceError> {
        self.driver.wait_for_move(cancel)
    }
    fn read_um(&mut self) -> Result<Vec<f64>, DeviceError> {
        Ok(self.driver.position_um()?.to_vec())
    }
    fn started_move(&self) -> (&[f64], &[f64]) {
        (&self.start, &self.target)
    }
}

/// One driver's figures.
#[derive(Default)]
struct Figures {
    latencies: Vec<Duration>,
    short: usize,
    missed: usize,
}

/// One trial: start, Stop at a random 10–90 % of the expected duration, time until the driver
/// reads the device at rest. A move that ended before Stop (the wait returned `Ok`) is not
/// counted.
fn trial(
    subject: &mut dyn Subject,
    rng: &mut ChaCha8Rng,
    figures: &mut Figures,
) -> anyhow::Result<()> {
    let expected = subject.start_random(rng)?;
    let delay = expected.mul_f64(rng.random_range(0.1..0.9));
    let stop = StopSignal::new();
    let token = stop.token();
    let (outcome, returned, raiser) = std::thread::scope(|scope| {
        let raiser = scope.spawn(|| {
            std::thread::sleep(delay);
            let raised = Instant::now();
            stop.raise();
            raised
        });
        let outcome = subject.wait(&token);
        let returned = Instant::now();
        (outcome, returned, raiser.join())
    });
    let raised = raiser.map_err(|_| anyhow::anyhow!("the Stop thread panicked (a bug)"))?;
    match outcome {
        Err(DeviceError::Cancelled { .. }) => {}
        Ok(()) => {
            figures.missed += 1;
            return Ok(());
        }
        Err(e) => return Err(e).context(subject.label()),
    }
    let (mut halted, mut last) = (returned, subject.read_um()?);
    loop {
        std::thread::sleep(Duration::from_millis(1));
        let read = subject.read_um()?;
        let at = Instant::now();
        if read
            .iter()
            .zip(&last)
            .all(|(a, b)| (a - b).abs() <= AT_REST_UM)
        {
            break;
        }
        anyhow::ensure!(
            at < returned + REST_TIMEOUT,
            "{}: still moving {REST_TIMEOUT:?} after Stop",
            subject.label()
        );
        (halted, last) = (at, read);
    }
    figures
        .latencies
        .push(halted.saturating_duration_since(raised));
    figures.short += usize::from(subject.halted_short(&last));
    Ok(())
}

fn report(label: &str, figures: &mut Figures) {
    let n = figures.latencies.len();
    let max = figures.latencies.iter().max().copied().unwrap_or_default();
    let (median, p90) = super::median_p90_ms(&mut figures.latencies);
    let max = max.as_secs_f64() * 1e3;
    let verdict = if max <= TARGET_MS { "within" } else { "OVER" };
    println!(
        "{label}: median {median:.1} ms, p90 {p90:.1} ms, max {max:.1} ms over {n} trials ({verdict} the {TARGET_MS:.0} ms target); halted short of the target: {}/{n}",
        figures.short
    );
    if figures.missed > 0 {
        println!(
            "  {} more trials not counted: the move had ended before Stop was raised",
            figures.missed
        );
    }
}

/// Run `trials` Stop trials per driver on fresh pty simulators (seed for the moves and the
/// moments of Stop) and print median / p90 / max latency per driver.
pub fn run(trials: usize, seed: u64) -> anyhow::Result<()> {
    let sims = SimDevices::start(SimRigConfig::default())?;
    let path = |p: &std::path::Path| p.to_string_lossy().into_owned();
    let mut needle = Needle {
        driver: Mpc200::open(&path(sims.mpc200.path()), Mpc200Config::default())?,
        start: [0.0; 3],
        target: [0.0; 3],
    };
    let mut stage = Stage {
        driver: Bbd103::open(&path(sims.bbd103.path()), Bbd103Config::default())?,
        start: [0.0; 2],
        target: [0.0; 2],
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    println!(
        "Stop → halted (StopSignal::raise() until wait_for_move returned Cancelled and two position reads through the driver agree), real drivers against the pty simulators, moves of 2–5 mm per axis, Stop at a random 10–90 % of each move (seed {seed})"
    );
    let subjects: [&mut dyn Subject; 2] = [&mut needle, &mut stage];
    for subject in subjects {
        let mut figures = Figures::default();
        while figures.latencies.len() < trials {
            anyhow::ensure!(
                figures.missed <= trials,
                "{}: too many moves ended before Stop",
                subject.label()
            );
            trial(subject, &mut rng, &mut figures)?;
        }
        report(subject.label(), &mut figures);
    }
    Ok(())
}
