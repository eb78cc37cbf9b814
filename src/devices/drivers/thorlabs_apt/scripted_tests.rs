//! The BBD103 driver against the scripted fake transport (STYLE.md "probe-rs": replies now or
//! never; tests assert on the bytes sent). Byte layouts from PROTOCOLS.md's APT table.

use super::driver::{Bbd103, Bbd103Config};
use super::messages::{Message, StatusBlock, VelParams};
use crate::devices::drivers::transport::scripted::{Answer, ScriptedTransport};
use crate::devices::{DeviceError, XyStage};
use crate::tasks::Cancel;
use std::sync::{Arc, Mutex};
use std::time::Duration;

pub(super) const X: u8 = 0x21;
pub(super) const Y: u8 = 0x22;

pub(super) fn reply(m: Message) -> Answer {
    Answer::Reply(m.to_bytes())
}

/// MLS203 velocity parameters: 250 mm/s, 2000 mm/s² in BBD10x units.
pub(super) const MLS203_PARAMS: VelParams = VelParams {
    min_velocity: 0,
    acceleration: 27_487,
    max_velocity: 33_554_432,
};

/// The answers to `connect`: stop updates ×2, then per bay: bay used, enable, velocity.
fn connect_script(params: [VelParams; 2]) -> Vec<Answer> {
    let mut s = vec![Answer::Silence, Answer::Silence];
    for ((bay, addr), params) in [(0, X), (1, Y)].into_iter().zip(params) {
        s.push(reply(Message::RackGetBayUsed { bay, state: 1 }));
        s.push(Answer::Silence);
        s.push(reply(Message::GetVelParams { addr, params }));
    }
    s
}

pub(super) type Sent = Arc<Mutex<Vec<Vec<u8>>>>;

/// A driver connected over the fake, with `extra` answers after the connect script.
pub(super) fn connect(extra: Vec<Answer>) -> (Bbd103<ScriptedTransport>, Sent) {
    connect_with([MLS203_PARAMS; 2], extra)
}

/// [`connect`] with the bays reporting `params`.
pub(super) fn connect_with(
    params: [VelParams; 2],
    extra: Vec<Answer>,
) -> (Bbd103<ScriptedTransport>, Sent) {
    let mut script = connect_script(params);
    script.extend(extra);
    let link = ScriptedTransport::new(script);
    let sent = Arc::clone(&link.sent);
    let config = Bbd103Config {
        reply_timeout: Duration::from_millis(100),
        ..Bbd103Config::default()
    };
    let d = Bbd103::connect(link, "BBD103 scripted".into(), config).unwrap();
    (d, sent)
}

pub(super) fn sent(log: &Sent) -> Vec<Vec<u8>> {
    log.lock().unwrap().clone()
}

#[test]
fn connect_sends_the_setup_messages_of_the_table() {
    let (d, log) = connect(Vec::new());
    let expected: Vec<Vec<u8>> = vec![
        vec![0x12, 0x00, 0x00, 0x00, 0x21, 0x01],
        vec![0x12, 0x00, 0x00, 0x00, 0x22, 0x01],
        vec![0x60, 0x00, 0x00, 0x00, 0x11, 0x01],
        vec![0x10, 0x02, 0x01, 0x01, 0x21, 0x01],
        vec![0x14, 0x04, 0x01, 0x00, 0x21, 0x01],
        vec![0x60, 0x00, 0x01, 0x00, 0x11, 0x01],
        vec![0x10, 0x02, 0x01, 0x01, 0x22, 0x01],
        vec![0x14, 0x04, 0x01, 0x00, 0x22, 0x01],
    ];
    assert_eq!(sent(&log), expected);
    assert_eq!(d.velocity()[1].max_velocity, 33_554_432);
}

#[test]
fn absolute_move_sends_move_absolute_to_both_bays_between_start_and_stop_updates() {
    let done = |addr| {
        let status = StatusBlock::default();
        reply(Message::MoveCompleted { addr, status })
    };
    let script = vec![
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
        done(X),
        done(Y),
    ];
    let (mut d, log) = connect(script);
    let before = sent(&log).len();
    let e = d
        .move_to_um([120_000.0, 0.0], &Cancel::never())
        .unwrap_err();
    assert!(matches!(e, DeviceError::SoftLimit { axis: 'X', .. }), "{e}");
    assert_eq!(
        sent(&log).len(),
        before,
        "nothing is sent for a refused move"
    );
    d.move_to_um([10_000.0, 500.0], &Cancel::never()).unwrap();
    let expected: Vec<Vec<u8>> = vec![
        vec![0x11, 0x04, 0x01, 0x00, 0x21, 0x01],
        vec![0x11, 0x04, 0x01, 0x00, 0x22, 0x01],
        vec![0x11, 0x00, 0x00, 0x00, 0x21, 0x01],
        vec![0x11, 0x00, 0x00, 0x00, 0x22, 0x01],
        vec![
            0x53, 0x04, 0x06, 0x00, 0xA1, 0x01, 0x01, 0x00, 0x40, 0x0D, 0x03, 0x00,
        ],
        vec![
            0x53, 0x04, 0x06, 0x00, 0xA2, 0x01, 0x01, 0x00, 0x10, 0x27, 0x00, 0x00,
        ],
        vec![0x12, 0x00, 0x00, 0x00, 0x21, 0x01],
        vec![0x12, 0x00, 0x00, 0x00, 0x22, 0x01],
    ];
    assert_eq!(sent(&log)[before..], expected[..]);
}

#[test]
fn silence_is_a_timeout_and_a_vanished_port_a_disconnect() {
    let (mut d, _) = connect(vec![Answer::Silence, Answer::Silence, Answer::Vanish]);
    let e = d.position_um().unwrap_err();
    assert!(
        matches!(
            e,
            DeviceError::Timeout {
                operation: "position counter",
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().starts_with("BBD103 scripted: "), "{e}");
    let e = d.status_bits().unwrap_err();
    assert!(matches!(e, DeviceError::Disconnected { .. }), "{e}");
}
