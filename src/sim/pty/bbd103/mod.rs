//! The BBD103 simulator: the controller side of PROTOCOLS.md's APT table for an MLS203 on
//! bays 0x21 (X) and 0x22 (Y), bay 0x23 empty. Each bay runs its own trapezoidal profile
//! ([`Segment`], the in-process stage's kinematics) at its VELPARAMS; each start, stop and
//! completion installs both bays' motions in the shared [`SimWorld`] as one segment with
//! per-axis starts, so the world sees the stage move. Requests are handled in [`handle`]. Quirks reproduced: status bits clear
//! (active, moving) when idle; 10 Hz status updates stop when the keep-alive stops.
//!
//! Choices where PROTOCOLS.md is silent: homing runs to 0 at the bay's max velocity and clears
//! the homed bit until MOVE_HOMED (pylablib waits for that bit after MOVE_HOME); a bay
//! starts enabled and not homed; HW_GET_INFO carries serial 73000001, model "BBD103" and zeros
//! elsewhere; the status block's velocity field is 0; updates stop after 3 s without a
//! keep-alive (the document says "at least once a second"; the slack absorbs host jitter:
//! thorlabs-apt-device sends one every 0.9 s from its event loop, and on a loaded 2-core
//! machine a 1.5 s limit may have cut its updates off mid-test, see tests/drivers_conformance);
//! messages outside the table (e.g. GENMOVEPARAMS, HW_DISCONNECT) get no answer.

mod handle;

use super::Controller;
use crate::devices::drivers::thorlabs_apt::frame::{BAYS, FrameParser, Side};
use crate::devices::drivers::thorlabs_apt::messages::{Message, StatusBlock, VelParams, status};
use crate::devices::drivers::thorlabs_apt::units::{self, Counts};
use crate::devices::kinematics::{Profile, Segment};
use crate::sim::devices::SimWorld;
use std::sync::Arc;
use std::time::Duration;

/// Keep-alive limit of the simulator's status updates (see the module doc).
pub const KEEPALIVE_LIMIT: Duration = Duration::from_millis(3000);
/// Status update period: a fixed 10 Hz (PROTOCOLS.md).
pub const UPDATE_PERIOD: Duration = Duration::from_millis(100);

#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Move,
    Home,
    Stop,
}

struct Bay {
    motion: Option<(Segment<1>, Kind, f64)>,
    homed: bool,
    enabled: bool,
    vel: VelParams,
    updates: bool,
    last_ack: Duration,
}

/// The simulated BBD103.
pub struct Bbd103Sim {
    world: Arc<SimWorld>,
    parser: FrameParser,
    bays: [Bay; 2],
    last_update: Duration,
    commands: u64,
}

impl Bbd103Sim {
    /// A controller on `world` whose velocity parameters start at the rig's configured MLS203
    /// maximum velocity and acceleration.
    pub fn new(world: Arc<SimWorld>) -> Self {
        let cfg = world.config();
        let vel = VelParams {
            min_velocity: 0,
            acceleration: units::accel_from_mm_s2(cfg.stage_accel_mm_s2),
            max_velocity: units::velocity_from_mm_s(cfg.stage_vmax_mm_s),
        };
        let bay = || Bay {
            motion: None,
            homed: false,
            enabled: true,
            vel,
            updates: false,
            last_ack: Duration::ZERO,
        };
        Self {
            world,
            parser: FrameParser::at(Side::Controller),
            bays: [bay(), bay()],
            last_update: Duration::ZERO,
            commands: 0,
        }
    }

    fn position_um(&self, i: usize, now: Duration) -> f64 {
        match &self.bays[i].motion {
            Some((seg, ..)) => seg.position_at(now)[0],
            None => self.world.stage_position_um()[i],
        }
    }

    fn status(&self, i: usize, now: Duration) -> StatusBlock {
        let b = &self.bays[i];
        let mut bits = status::MOTOR_CONNECTED;
        bits |= if b.enabled { status::ENABLED } else { 0 };
        bits |= if b.homed { status::HOMED } else { 0 };
        match &b.motion {
            Some((_, kind, dir)) => {
                bits |= status::ACTIVE;
                bits |= if *dir >= 0.0 {
                    status::MOVING_FWD
                } else {
                    status::MOVING_REV
                };
                bits |= if *kind == Kind::Home {
                    status::HOMING
                } else {
                    0
                };
            }
            None => bits |= status::SETTLED,
        }
        let position = Counts::from_um(self.position_um(i, now)).map_or(0, |c| c.0);
        StatusBlock {
            position,
            velocity: 0,
            bits,
        }
    }

    fn start(&mut self, i: usize, target_um: f64, kind: Kind, now: Duration) {
        let start = self.position_um(i, now);
        let cfg = self.world.config();
        let v = units::mm_s_from_velocity(self.bays[i].vel.max_velocity);
        let a = units::mm_s2_from_accel(self.bays[i].vel.acceleration);
        let v = if v > 0.0 { v } else { cfg.stage_vmax_mm_s };
        let a = if a > 0.0 { a } else { cfg.stage_accel_mm_s2 };
        let seg = Segment::independent(now, [start], [target_um], v * 1000.0, a * 1000.0);
        self.bays[i].motion = Some((seg, kind, target_um - start));
        self.publish(now);
    }

    /// Install the bays' motions in the world as one stage segment with per-axis starts, so
    /// the world (the sim camera, `stage_is_moving`) sees the moves as they run.
    fn publish(&self, now: Duration) {
        let rest = self.world.stage_position_um();
        let axis = |i: usize| match &self.bays[i].motion {
            Some((seg, ..)) => seg.profiles()[0],
            None => (now, Profile::at_rest(rest[i])),
        };
        let [(tx, px), (ty, py)] = [axis(0), axis(1)];
        self.world
            .set_stage_segment(Segment::from_profiles([tx, ty], [px, py]));
    }

    /// Finished motions, as MOVE_COMPLETED / MOVE_HOMED / MOVE_STOPPED.
    fn finish_motions(&mut self, now: Duration) -> Vec<Message> {
        let mut out = Vec::new();
        for (i, &addr) in BAYS[..2].iter().enumerate() {
            let Some((seg, kind, _)) = self.bays[i].motion else {
                continue;
            };
            if seg.is_moving_at(now) {
                continue;
            }
            self.bays[i].motion = None;
            self.publish(now);
            let status = self.status(i, now);
            out.push(match kind {
                Kind::Move => Message::MoveCompleted { addr, status },
                Kind::Home => {
                    self.bays[i].homed = true;
                    Message::MoveHomed { addr }
                }
                Kind::Stop => Message::MoveStopped { addr, status },
            });
        }
        out
    }
}

impl Controller for Bbd103Sim {
    fn on_bytes(&mut self, bytes: &[u8], now: Duration) -> Vec<u8> {
        self.parser.feed(bytes);
        let mut out = Vec::new();
        while let Some(frame) = self.parser.next_frame() {
            let Ok(Some(m)) = frame.and_then(|f| Message::from_frame(&f)) else {
                continue;
            };
            self.commands += 1;
            for reply in self.handle(m, now) {
                out.extend(reply.to_bytes());
            }
        }
        out
    }

    fn tick(&mut self, now: Duration) -> Vec<u8> {
        let mut out: Vec<u8> = self
            .finish_motions(now)
            .iter()
            .flat_map(Message::to_bytes)
            .collect();
        if now.saturating_sub(self.last_update) >= UPDATE_PERIOD {
            self.last_update = now;
            for b in &mut self.bays {
                if b.updates && now.saturating_sub(b.last_ack) > KEEPALIVE_LIMIT {
                    b.updates = false;
                }
            }
            for (i, &addr) in BAYS[..2].iter().enumerate() {
                if self.bays[i].updates {
                    let status = self.status(i, now);
                    out.extend(Message::StatusUpdate { addr, status }.to_bytes());
                }
            }
        }
        out
    }

    fn is_moving(&self) -> bool {
        self.bays.iter().any(|b| b.motion.is_some())
    }

    fn unplug_drive(&mut self) {}

    fn commands_received(&self) -> u64 {
        self.commands
    }
}
