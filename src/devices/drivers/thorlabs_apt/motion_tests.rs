//! A motion in flight on the BBD103 against the scripted fake: start returns with the
//! MOVE_COMPLETED messages still owed, a position query keeps those that arrive with its reply,
//! Stop and halt send MOVE_STOP immediate (`65 04 01 01`), the deadline, the kinematics from
//! the velocity parameters (PROTOCOLS.md "Thorlabs APT protocol").

use super::messages::{Message, StatusBlock, VelParams};
use super::scripted_tests::{MLS203_PARAMS, X, Y, connect, connect_with, reply, sent};
use super::units;
use crate::devices::drivers::transport::scripted::Answer;
use crate::devices::{DeviceError, XyStage};
use crate::tasks::{Cancel, StopSignal};

const TARGET_UM: [f64; 2] = [10_000.0, 500.0];

fn bytes(messages: &[Message]) -> Answer {
    Answer::Reply(messages.iter().flat_map(Message::to_bytes).collect())
}

fn at(position: i32) -> StatusBlock {
    StatusBlock {
        position,
        ..StatusBlock::default()
    }
}

/// Answers to a start from (0, 0): both position counters, start updates ×2, then `moves`
/// for the two MOVE_ABSOLUTE.
fn start_script(moves: [Answer; 2], after: Vec<Answer>) -> Vec<Answer> {
    let mut s = vec![
        reply(Message::PosCounter {
            addr: X,
            position: 0,
        }),
        reply(Message::PosCounter {
            addr: Y,
            position: 0,
        }),
        Answer::Silence,
        Answer::Silence,
    ];
    s.extend(moves);
    s.extend(after);
    s
}

const STOP_X: [u8; 6] = [0x65, 0x04, 0x01, 0x01, 0x21, 0x01];
const STOP_Y: [u8; 6] = [0x65, 0x04, 0x01, 0x01, 0x22, 0x01];
const STOP_UPDATES_X: [u8; 6] = [0x12, 0x00, 0x00, 0x00, 0x21, 0x01];
const STOP_UPDATES_Y: [u8; 6] = [0x12, 0x00, 0x00, 0x00, 0x22, 0x01];

/// Answers to MOVE_STOP on both bays: MOVE_STOPPED from each.
fn stopped() -> Vec<Answer> {
    [X, Y]
        .map(|addr| {
            reply(Message::MoveStopped {
                addr,
                status: at(1000),
            })
        })
        .to_vec()
}

#[test]
fn start_returns_at_once_and_a_position_query_keeps_the_completions_arriving_meanwhile() {
    let query = vec![
        bytes(&[
            Message::StatusUpdate {
                addr: X,
                status: at(100_000),
            },
            Message::MoveCompleted {
                addr: X,
                status: at(200_000),
            },
            Message::PosCounter {
                addr: X,
                position: 200_000,
            },
        ]),
        bytes(&[
            Message::MoveCompleted {
                addr: Y,
                status: at(10_000),
            },
            Message::PosCounter {
                addr: Y,
                position: 10_000,
            },
        ]),
    ];
    let script = start_script([Answer::Silence, Answer::Silence], query);
    let (mut d, log) = connect(script);
    d.start_move_to_um(TARGET_UM).unwrap();
    let after_start = sent(&log);
    assert_eq!(
        after_start.last().unwrap()[..2],
        [0x53u8, 0x04],
        "MOVE_ABSOLUTE"
    );
    assert_eq!(d.position_um().unwrap(), TARGET_UM);
    assert_eq!(d.last_status()[0].map(|s| s.position), Some(100_000));
    d.wait_for_move(&Cancel::never()).unwrap();
    let all = sent(&log);
    assert_eq!(
        all.len(),
        after_start.len() + 4,
        "2 queries, stop updates ×2"
    );
    assert_eq!(all[all.len() - 2..], [STOP_UPDATES_X, STOP_UPDATES_Y]);
}

#[test]
fn stop_mid_move_sends_move_stop_immediate_and_returns_cancelled() {
    let script = start_script([Answer::Silence, Answer::Silence], stopped());
    let (mut d, log) = connect(script);
    d.start_move_to_um(TARGET_UM).unwrap();
    let stop = StopSignal::new();
    let token = stop.token();
    stop.raise();
    let e = d.wait_for_move(&token).unwrap_err();
    assert!(
        matches!(
            e,
            DeviceError::Cancelled {
                operation: "absolute move",
                ..
            }
        ),
        "{e}"
    );
    let all = sent(&log);
    assert_eq!(
        all[all.len() - 4..],
        [STOP_X, STOP_Y, STOP_UPDATES_X, STOP_UPDATES_Y]
    );
    d.wait_for_move(&Cancel::never()).unwrap();
}

#[test]
fn halt_during_a_pending_move_stops_at_once_and_ends_it() {
    let script = start_script([Answer::Silence, Answer::Silence], stopped());
    let (mut d, log) = connect(script);
    d.start_move_to_um(TARGET_UM).unwrap();
    let before = sent(&log).len();
    let e = d.start_move_to_um([0.0, 0.0]).unwrap_err();
    assert!(
        matches!(
            e,
            DeviceError::Busy {
                operation: "absolute move",
                ..
            }
        ),
        "{e}"
    );
    assert_eq!(sent(&log).len(), before, "nothing sent for a refused start");
    d.halt().unwrap();
    let all = sent(&log);
    assert_eq!(
        all[before..],
        [STOP_X, STOP_Y, STOP_UPDATES_X, STOP_UPDATES_Y]
    );
    d.wait_for_move(&Cancel::never()).unwrap();
    assert_eq!(sent(&log).len(), all.len(), "nothing pending after halt");
}

#[test]
fn a_move_past_its_deadline_is_a_timeout_naming_the_move() {
    let script = start_script([Answer::Silence, Answer::Silence], Vec::new());
    let (mut d, log) = connect(script);
    d.start_move_to_um([10.0, 0.0]).unwrap();
    let e = d.wait_for_move(&Cancel::never()).unwrap_err();
    assert!(
        matches!(
            e,
            DeviceError::Timeout {
                operation: "absolute move",
                ..
            }
        ),
        "{e}"
    );
    let all = sent(&log);
    assert_eq!(all[all.len() - 2..], [STOP_UPDATES_X, STOP_UPDATES_Y]);
}

#[test]
fn an_unasked_move_stopped_fails_the_move() {
    let moves = [
        reply(Message::MoveStopped {
            addr: X,
            status: at(1),
        }),
        reply(Message::MoveCompleted {
            addr: Y,
            status: at(10_000),
        }),
    ];
    let (mut d, _) = connect(start_script(moves, Vec::new()));
    let e = d.move_to_um(TARGET_UM, &Cancel::never()).unwrap_err();
    assert!(matches!(e, DeviceError::Failed { .. }), "{e}");
}

#[test]
fn kinematics_are_the_lower_of_the_two_bays_velocity_parameters() {
    let slow_y = VelParams {
        max_velocity: units::velocity_from_mm_s(50.0),
        ..MLS203_PARAMS
    };
    let slow_x = VelParams {
        acceleration: units::accel_from_mm_s2(500.0),
        ..MLS203_PARAMS
    };
    let (d, _) = connect_with([slow_x, slow_y], Vec::new());
    let k = d.kinematics();
    assert!((k.vmax_um_s - 50_000.0).abs() < 1.0, "{k:?}");
    assert!((k.accel_um_s2 - 500_000.0).abs() < 100.0, "{k:?}");
    let (d, _) = connect_with([VelParams::default(); 2], Vec::new());
    let k = d.kinematics();
    assert_eq!((k.vmax_um_s, k.accel_um_s2), (250_000.0, 2_000_000.0));
}
