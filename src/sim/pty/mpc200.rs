//! The MPC-200 simulator: the controller side of PROTOCOLS.md's MPC-200 table, backed by the
//! shared [`SimWorld`] kinematics (fast move: each axis at the configured fast speed; straight
//! line: (V+1)·81.25 µm/s on the longest axis). Quirks reproduced: a move whose every axis
//! differs by < 16 microsteps is ignored with NO 0x0D; the first get-position reply after an
//! interrupted move starts with a stray 'I'; commands are parsed by byte count.
//!
//! Where PROTOCOLS.md is silent the simulator chooses, and says so: drive status answers
//! N = number of connected drives and n1..n4 = 1 for a connected drive, 0 otherwise (the
//! document gives only the reply's shape); home goes to (0, 0, 0) and work position to the
//! rig's start position (the document does not say where they are); calibrate only answers
//! 0x0D; a command other than interrupt during a move is ignored; only drive 1 is connected.

use super::Controller;
use crate::devices::drivers::sutter_mpc200::codec::{COMPLETION, Microsteps, NOT_CONNECTED};
use crate::devices::drivers::sutter_mpc200::host_decoder::{HostCommand, HostDecoder};
use crate::devices::drivers::sutter_mpc200::kinematics::straight_line_speed_um_s;
use crate::devices::kinematics::Segment;
use crate::sim::devices::SimWorld;
use std::sync::Arc;
use std::time::Duration;

/// The simulated MPC-200 with the world's MPC-385 on drive 1.
pub struct Mpc200Sim {
    world: Arc<SimWorld>,
    decoder: HostDecoder,
    active: u8,
    connected: [bool; 4],
    move_end: Option<Duration>,
    stray_i: bool,
    commands: u64,
}

impl Mpc200Sim {
    /// A controller on `world` with drive 1 connected and active.
    pub fn new(world: Arc<SimWorld>) -> Self {
        Self {
            world,
            decoder: HostDecoder::new(),
            active: 1,
            connected: [true, false, false, false],
            move_end: None,
            stray_i: false,
            commands: 0,
        }
    }

    fn microsteps_now(&self) -> [u32; 3] {
        self.world
            .manipulator_position_um()
            .map(|x| Microsteps::from_um(x).map_or(0, |m| m.0))
    }

    fn start_move(&mut self, target: [Microsteps; 3], straight_v: Option<u8>, now: Duration) {
        let here = self.microsteps_now();
        if (0..3).all(|i| here[i].abs_diff(target[i].0) < 16) {
            return;
        }
        let start_um = self.world.manipulator_position_um();
        let target_um = target.map(Microsteps::um);
        let segment = match straight_v {
            None => Segment::independent(
                now,
                start_um,
                target_um,
                self.world.config().manipulator_fast_um_s,
                f64::INFINITY,
            ),
            Some(v) => Segment::straight_line(
                now,
                start_um,
                target_um,
                straight_line_speed_um_s(v),
                f64::INFINITY,
            ),
        };
        self.world.set_manipulator_segment(segment);
        self.move_end = Some(segment.end());
    }

    fn handle(&mut self, cmd: HostCommand, now: Duration) -> Vec<u8> {
        if self.move_end.is_some() && cmd != HostCommand::Interrupt {
            tracing::debug!("MPC-200 sim: {cmd:?} during a move ignored");
            return Vec::new();
        }
        let drive_ok = |d: u8| (1..=4).contains(&d) && self.connected[usize::from(d - 1)];
        match cmd {
            HostCommand::ChangeDrive(d) if drive_ok(d) => {
                self.active = d;
                vec![d, COMPLETION]
            }
            HostCommand::ChangeDrive(_) => vec![NOT_CONNECTED, COMPLETION],
            HostCommand::GetPosition => {
                let mut out = Vec::with_capacity(15);
                if std::mem::take(&mut self.stray_i) {
                    out.push(b'I');
                }
                out.push(self.active);
                out.extend(self.microsteps_now().iter().flat_map(|m| m.to_le_bytes()));
                out.push(COMPLETION);
                out
            }
            HostCommand::DriveStatus if !self.connected.contains(&true) => Vec::new(),
            HostCommand::DriveStatus => {
                let flags = self.connected.map(u8::from);
                let n = flags.iter().sum();
                vec![n, flags[0], flags[1], flags[2], flags[3], COMPLETION]
            }
            HostCommand::Firmware => vec![self.active, 0x15, 0x03, COMPLETION],
            HostCommand::FastMove(t) => {
                self.start_move(t, None, now);
                Vec::new()
            }
            HostCommand::StraightLine { v, target } if v <= 15 => {
                self.start_move(target, Some(v), now);
                Vec::new()
            }
            HostCommand::Home => {
                self.start_move([Microsteps(0); 3], None, now);
                self.completion_if_idle()
            }
            HostCommand::WorkPosition => {
                let w = self.world.config().manipulator_start_um;
                let w = w.map(|x| Microsteps::from_um(x).unwrap_or(Microsteps(0)));
                self.start_move(w, None, now);
                self.completion_if_idle()
            }
            HostCommand::Interrupt => {
                if self.move_end.take().is_some() {
                    let stopped = self.world.manipulator_segment().stopped_at(now);
                    self.world.set_manipulator_segment(stopped);
                    self.stray_i = true;
                }
                vec![COMPLETION]
            }
            HostCommand::Calibrate => vec![COMPLETION],
            HostCommand::StraightLine { .. } | HostCommand::Unknown(_) => Vec::new(),
        }
    }

    /// Home or work position already reached: answer at once.
    fn completion_if_idle(&self) -> Vec<u8> {
        if self.move_end.is_none() {
            vec![COMPLETION]
        } else {
            Vec::new()
        }
    }
}

impl Controller for Mpc200Sim {
    fn on_bytes(&mut self, bytes: &[u8], now: Duration) -> Vec<u8> {
        let commands = self.decoder.feed(bytes);
        self.commands += commands.len() as u64;
        commands
            .into_iter()
            .flat_map(|c| self.handle(c, now))
            .collect()
    }

    fn tick(&mut self, now: Duration) -> Vec<u8> {
        match self.move_end {
            Some(end) if now >= end => {
                self.move_end = None;
                vec![COMPLETION]
            }
            _ => Vec::new(),
        }
    }

    fn is_moving(&self) -> bool {
        self.move_end.is_some()
    }

    fn unplug_drive(&mut self) {
        self.connected = [false; 4];
    }

    fn commands_received(&self) -> u64 {
        self.commands
    }
}
