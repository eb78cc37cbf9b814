//! The BBD103 simulator's answers to each request of PROTOCOLS.md's APT table (rack, bays,
//! moves, stops, status, velocity parameters).

use super::{Bbd103Sim, Kind};
use crate::devices::drivers::thorlabs_apt::frame::{BAYS, RACK};
use crate::devices::drivers::thorlabs_apt::messages::{HwInfo, Message, StopMode};
use crate::devices::drivers::thorlabs_apt::units::Counts;
use crate::devices::kinematics::Segment;
use std::time::Duration;

impl Bbd103Sim {
    /// Bay indices a message to `addr` concerns (the rack means every bay).
    fn bays_of(addr: u8) -> Vec<usize> {
        if addr == RACK {
            vec![0, 1]
        } else {
            BAYS[..2]
                .iter()
                .position(|&b| b == addr)
                .into_iter()
                .collect()
        }
    }

    pub(super) fn handle(&mut self, m: Message, now: Duration) -> Vec<Message> {
        use Message::*;
        let bay = |addr: u8| BAYS[..2].iter().position(|&b| b == addr);
        match m {
            HwReqInfo { addr } => vec![HwGetInfo {
                addr,
                info: HwInfo {
                    serial: 73_000_001,
                    model: "BBD103".into(),
                    hw_type: 0,
                    firmware: [0; 4],
                },
            }],
            RackReqBayUsed { bay } => vec![RackGetBayUsed {
                bay,
                state: if bay < 2 { 1 } else { 2 },
            }],
            StartUpdates { addr } | StopUpdates { addr } => {
                let on = matches!(m, StartUpdates { .. });
                for i in Self::bays_of(addr) {
                    self.bays[i].updates = on;
                    self.bays[i].last_ack = now;
                }
                Vec::new()
            }
            AckStatus { addr } => {
                for i in Self::bays_of(addr) {
                    self.bays[i].last_ack = now;
                }
                Vec::new()
            }
            other => {
                let Some(i) = bay(other_addr(&other)) else {
                    return Vec::new();
                };
                self.handle_bay(i, other, now)
            }
        }
    }

    fn handle_bay(&mut self, i: usize, m: Message, now: Duration) -> Vec<Message> {
        use Message::*;
        let addr = BAYS[i];
        match m {
            SetChanEnable { enable, .. } => self.bays[i].enabled = enable,
            ReqChanEnable { .. } => {
                let enabled = self.bays[i].enabled;
                return vec![GetChanEnable { addr, enabled }];
            }
            MoveHome { .. } => {
                self.bays[i].homed = false;
                self.start(i, 0.0, Kind::Home, now);
            }
            MoveAbsolute { position, .. } => self.start(i, Counts(position).um(), Kind::Move, now),
            MoveRelative { distance, .. } => {
                let target = self.position_um(i, now) + Counts(distance).um();
                self.start(i, target, Kind::Move, now);
            }
            MoveStop { mode, .. } => match (self.bays[i].motion.take(), mode) {
                (Some((seg, _, dir)), StopMode::Profiled) => {
                    self.bays[i].motion = Some((seg.halted_at(now), Kind::Stop, dir));
                    self.publish(now);
                }
                (Some((seg, ..)), StopMode::Immediate) => {
                    let x = seg.position_at(now);
                    self.bays[i].motion = Some((Segment::at_rest(now, x), Kind::Stop, 0.0));
                    self.publish(now);
                }
                (None, _) => {
                    return vec![MoveStopped {
                        addr,
                        status: self.status(i, now),
                    }];
                }
            },
            ReqStatusUpdate { .. } => {
                return vec![StatusUpdate {
                    addr,
                    status: self.status(i, now),
                }];
            }
            ReqStatusBits { .. } => {
                return vec![StatusBits {
                    addr,
                    bits: self.status(i, now).bits,
                }];
            }
            ReqPosCounter { .. } => {
                return vec![PosCounter {
                    addr,
                    position: self.status(i, now).position,
                }];
            }
            SetVelParams { params, .. } => self.bays[i].vel = params,
            ReqVelParams { .. } => {
                return vec![GetVelParams {
                    addr,
                    params: self.bays[i].vel,
                }];
            }
            _ => {}
        }
        Vec::new()
    }
}

/// The controller-side address a request is for.
fn other_addr(m: &Message) -> u8 {
    use Message::*;
    match m {
        SetChanEnable { addr, .. }
        | ReqChanEnable { addr }
        | MoveHome { addr }
        | MoveAbsolute { addr, .. }
        | MoveRelative { addr, .. }
        | MoveStop { addr, .. }
        | ReqStatusUpdate { addr }
        | ReqStatusBits { addr }
        | ReqPosCounter { addr }
        | SetVelParams { addr, .. }
        | ReqVelParams { addr } => *addr,
        _ => 0,
    }
}
