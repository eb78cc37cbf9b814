//! Simulated controllers serving their real wire protocols on pseudo-terminals (DESIGN.md "The
//! simulated rig"), backed by the same [`SimWorld`] kinematics as the in-process rig, so the
//! real drivers (and independent clients) run end to end against them. Each simulator has its
//! own fault queue ([`SimDevice::inject`], [`SimDevice::inject_when`]) for the fault tests.
//!
//! | module | what |
//! |---|---|
//! | [`faults`] | the faults (drop a byte, garble, go silent, unplug, …) and their triggers |
//! | [`fault_spec`] | faults asked for in words, by `sim-devices --fault` or on its standard input |
//! | [`terminal`] | the pseudo-terminal |
//! | [`mpc200`] | Sutter MPC-200 simulator |
//! | [`bbd103`] | Thorlabs BBD103 simulator |

pub mod bbd103;
pub mod fault_spec;
pub mod faults;
pub mod mpc200;
pub mod terminal;

pub use fault_spec::{FaultAction, FaultRequest, SimController};
pub use faults::{Fault, Trigger};

use crate::devices::{Clock, RealClock};
use crate::sim::devices::{SimRigConfig, SimWorld};
use faults::FaultQueue;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

/// The controller side of a protocol, sans-IO: bytes and time in, bytes out.
pub trait Controller: Send {
    /// Host bytes arrived at rig time `now`; returns the reply bytes.
    fn on_bytes(&mut self, bytes: &[u8], now: Duration) -> Vec<u8>;
    /// Time passed; returns unsolicited bytes (completions, status updates).
    fn tick(&mut self, now: Duration) -> Vec<u8>;
    /// True while a move runs.
    fn is_moving(&self) -> bool;
    /// Make every drive report "not connected" (MPC-200 'E'); no-op where not applicable.
    fn unplug_drive(&mut self);
    /// Host commands received so far (what [`Trigger::AfterCommands`] counts).
    fn commands_received(&self) -> u64;
}

struct Shared {
    faults: Mutex<FaultQueue>,
    stop: AtomicBool,
}

impl Shared {
    fn faults(&self) -> std::sync::MutexGuard<'_, FaultQueue> {
        self.faults.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// A simulator serving on its own pty; dropping it stops the simulator and removes the pty.
pub struct SimDevice {
    name: &'static str,
    path: PathBuf,
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
}

impl SimDevice {
    /// Serve `controller` on a new pty, reading time from `world`'s clock.
    pub fn start(
        name: &'static str,
        controller: Box<dyn Controller>,
        world: Arc<SimWorld>,
    ) -> std::io::Result<SimDevice> {
        let pty = terminal::Pty::open()?;
        let path = pty.path().clone();
        let shared = Arc::new(Shared {
            faults: Mutex::new(FaultQueue::default()),
            stop: AtomicBool::new(false),
        });
        let s = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name(format!("sim {name}"))
            .spawn(move || serve(pty, controller, world, &s))?;
        Ok(SimDevice {
            name,
            path,
            shared,
            thread: Some(thread),
        })
    }

    /// The controller's name, e.g. "MPC-200".
    pub fn name(&self) -> &'static str {
        self.name
    }

    /// The pty path clients open.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Queue a fault that acts from now on; each fault acts once, reply faults in order.
    pub fn inject(&self, fault: Fault) {
        self.inject_when(fault, Trigger::Now);
    }

    /// Queue a fault that acts once `trigger` fires (e.g. after the next N commands).
    pub fn inject_when(&self, fault: Fault, trigger: Trigger) {
        self.shared.faults().push(fault, trigger);
    }

    /// Drop the queued faults and end [`Fault::GoSilent`]: the controller answers again.
    pub fn recover(&self) {
        self.shared.faults().recover();
    }

    /// Host commands the simulator has received so far.
    pub fn commands_received(&self) -> u64 {
        self.shared.faults().commands()
    }

    /// True while the simulator still serves (false once a port fault closed its pty).
    pub fn is_serving(&self) -> bool {
        self.thread.as_ref().is_some_and(|t| !t.is_finished())
    }
}

impl Drop for SimDevice {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Serve `ctrl` on `pty` until stopped or a port fault ends it; the fault queue sees every
/// command count, host chunk and outgoing byte.
fn serve(
    mut pty: terminal::Pty,
    mut ctrl: Box<dyn Controller>,
    world: Arc<SimWorld>,
    shared: &Shared,
) {
    let mut buf = [0u8; 512];
    let mut vanish_at: Option<Duration> = None;
    while !shared.stop.load(Ordering::SeqCst) {
        let n = match pty.read_some(&mut buf, Duration::from_millis(2)) {
            Ok(n) => n,
            Err(e) => {
                tracing::warn!("simulator pty read failed: {e}");
                return;
            }
        };
        let now = world.clock().now();
        let mut out = Vec::new();
        if n > 0 {
            let mut q = shared.faults();
            if q.take_unplug() {
                return;
            }
            if q.take_unplug_drive() {
                ctrl.unplug_drive();
            }
            out = ctrl.on_bytes(&buf[..n], now);
            q.set_commands(ctrl.commands_received());
        }
        out.extend(ctrl.tick(now));
        let out = {
            let mut q = shared.faults();
            if ctrl.is_moving() && vanish_at.is_none() {
                vanish_at = q.take_vanish().map(|after| now + after);
            }
            q.outgoing(out)
        };
        if !out.is_empty() && pty.write(&out).is_err() {
            return;
        }
        if vanish_at.is_some_and(|t| now >= t) {
            return;
        }
    }
}

/// The MPC-200 and BBD103 simulators on one shared world.
pub struct SimDevices {
    /// The shared rig state (real clock).
    pub world: Arc<SimWorld>,
    /// The MPC-200 simulator.
    pub mpc200: SimDevice,
    /// The BBD103 simulator.
    pub bbd103: SimDevice,
}

impl SimDevices {
    /// Start both simulators on a fresh real-time world with `config`.
    pub fn start(config: SimRigConfig) -> std::io::Result<SimDevices> {
        let clock: Arc<dyn Clock> = Arc::new(RealClock::default());
        let world = SimWorld::new(clock, config);
        Self::on_world(world)
    }

    /// Start both simulators on `world` (which must run on a real clock for real clients).
    pub fn on_world(world: Arc<SimWorld>) -> std::io::Result<SimDevices> {
        let mpc = Box::new(mpc200::Mpc200Sim::new(Arc::clone(&world)));
        let bbd = Box::new(bbd103::Bbd103Sim::new(Arc::clone(&world)));
        Ok(SimDevices {
            mpc200: SimDevice::start("MPC-200", mpc, Arc::clone(&world))?,
            bbd103: SimDevice::start("BBD103", bbd, Arc::clone(&world))?,
            world,
        })
    }

    /// Carry out one fault request on the simulator it names.
    pub fn apply(&self, request: &FaultRequest) {
        let device = match request.controller {
            SimController::Mpc200 => &self.mpc200,
            SimController::Bbd103 => &self.bbd103,
        };
        match &request.action {
            FaultAction::Inject(fault, trigger) => device.inject_when(fault.clone(), *trigger),
            FaultAction::Recover => device.recover(),
        }
    }

    /// Link `dir/mpc200` and `dir/bbd103` to the ptys (the ports `layouts/rig-sim-pty.toml`
    /// names under /tmp/microinject-sim), replacing old links.
    pub fn link_into(&self, dir: &Path) -> std::io::Result<()> {
        std::fs::create_dir_all(dir)?;
        for d in [&self.mpc200, &self.bbd103] {
            let link = dir.join(d.name().to_lowercase().replace('-', ""));
            let _ = std::fs::remove_file(&link);
            std::os::unix::fs::symlink(d.path(), &link)?;
        }
        Ok(())
    }
}

/// `microinject sim-devices`: start both simulators, print `NAME PATH` per simulator, link
/// `link_dir/mpc200` and `link_dir/bbd103` to the ptys when given, queue `faults`, then serve
/// until killed, taking one more fault request per line of standard input ([`fault_spec`]).
pub fn run_sim_devices(link_dir: Option<&Path>, faults: &[FaultRequest]) -> anyhow::Result<()> {
    let devices = Arc::new(SimDevices::start(SimRigConfig::default())?);
    if let Some(dir) = link_dir {
        devices.link_into(dir)?;
    }
    for request in faults {
        devices.apply(request);
    }
    for d in [&devices.mpc200, &devices.bbd103] {
        println!("{} {}", d.name(), d.path().display());
    }
    let from_stdin = Arc::clone(&devices);
    std::thread::spawn(move || {
        for line in std::io::stdin().lines().map_while(Result::ok) {
            if line.trim().is_empty() {
                continue;
            }
            match fault_spec::parse_fault_request(&line) {
                Ok(request) => {
                    from_stdin.apply(&request);
                    println!("ok {}", line.trim());
                }
                Err(e) => eprintln!("sim-devices: {e}"),
            }
        }
    });
    while devices.mpc200.is_serving() && devices.bbd103.is_serving() {
        std::thread::sleep(Duration::from_millis(200));
    }
    anyhow::bail!("a simulator stopped serving")
}
