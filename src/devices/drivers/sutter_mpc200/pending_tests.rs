//! A move in flight against the scripted fake (STYLE.md "probe-rs"), with completions that
//! arrive only when the test says the move ended: start returns before the 0x0D, wait reads
//! it, Stop and halt interrupt (`03`), the < 16 microstep quirk, position during a move
//! (PROTOCOLS.md "Sutter MPC-200").

use super::codec::STRAY_AFTER_INTERRUPT;
use super::{Mpc200, Mpc200Config};
use crate::devices::drivers::transport::Transport;
use crate::devices::drivers::transport::scripted::{Answer, ScriptedTransport};
use crate::devices::{DeviceError, Manipulator, MoveSpeed};
use crate::tasks::{Cancel, StopSignal};
use std::collections::VecDeque;
use std::io;
use std::sync::{Arc, Mutex};
use std::time::Duration;

type Log = Arc<Mutex<Vec<Vec<u8>>>>;
type Later = Arc<Mutex<VecDeque<u8>>>;

/// The scripted fake, plus bytes that arrive only once the test pushes them (a move ends).
struct LateFake {
    inner: ScriptedTransport,
    later: Later,
}

impl Transport for LateFake {
    fn write_all(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.inner.write_all(bytes)
    }
    fn read_some(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        let n = self.inner.read_some(buf, timeout)?;
        if n > 0 {
            return Ok(n);
        }
        match self.later.lock().unwrap().pop_front() {
            Some(b) => {
                buf[0] = b;
                Ok(1)
            }
            None => Ok(0),
        }
    }
    fn purge_input(&mut self) -> io::Result<()> {
        self.inner.purge_input()
    }
    fn pause(&mut self, d: Duration) {
        self.inner.pause(d);
    }
}

const TARGET_UM: [f64; 3] = [5000.0, 10_000.0, 15_000.0];
const GOLDEN_MOVE: [u8; 13] = [
    0x4D, 0x80, 0x38, 0x01, 0x00, 0x00, 0x71, 0x02, 0x00, 0x80, 0xA9, 0x03, 0x00,
];

fn position_reply(um: [f64; 3]) -> Vec<u8> {
    let mut r = vec![1u8];
    for x in um {
        r.extend(((x * 16.0) as u32).to_le_bytes());
    }
    r.push(0x0D);
    r
}

/// A driver after change drive, with `script` answering the writes that follow.
fn connected(script: Vec<Answer>, config: Mpc200Config) -> (Mpc200<LateFake>, Log, Later) {
    let mut full = vec![Answer::Reply(vec![1, 0x0D])];
    full.extend(script);
    let inner = ScriptedTransport::new(full);
    let log = Arc::clone(&inner.sent);
    let later = Later::default();
    let link = LateFake {
        inner,
        later: Arc::clone(&later),
    };
    let d = Mpc200::connect(link, "MPC-200 fake".into(), config).unwrap();
    (d, log, later)
}

/// Started from the origin towards [`TARGET_UM`] with a fast move whose 0x0D has not come.
fn started(after: Vec<Answer>) -> (Mpc200<LateFake>, Log, Later) {
    let mut script = vec![Answer::Reply(position_reply([0.0; 3])), Answer::Silence];
    script.extend(after);
    let (mut d, log, later) = connected(script, Mpc200Config::default());
    d.start_move_to_um(TARGET_UM, MoveSpeed::Fast).unwrap();
    assert_eq!(log.lock().unwrap().last().unwrap(), &GOLDEN_MOVE);
    (d, log, later)
}

fn sent(log: &Log) -> Vec<Vec<u8>> {
    log.lock().unwrap().clone()
}

#[test]
fn start_returns_before_the_completion_and_wait_reads_it() {
    let (mut d, log, later) = started(vec![Answer::Reply(position_reply(TARGET_UM))]);
    assert!(d.is_moving().unwrap(), "the 0x0D has not arrived");
    later.lock().unwrap().push_back(0x0D);
    d.wait_for_move(&Cancel::never()).unwrap();
    assert!(!d.is_moving().unwrap());
    d.wait_for_move(&Cancel::never()).unwrap();
    assert_eq!(d.position_um().unwrap(), TARGET_UM);
    let sent = sent(&log);
    assert_eq!(sent.len(), 4, "change drive, C, move, C: {sent:x?}");
    assert_eq!(sent[3], [0x43]);
}

#[test]
fn straight_line_start_sends_both_chunks_and_returns() {
    let script = vec![
        Answer::Reply(position_reply([0.0; 3])),
        Answer::Silence,
        Answer::Silence,
    ];
    let (mut d, log, later) = connected(script, Mpc200Config::default());
    d.start_move_to_um(TARGET_UM, MoveSpeed::StraightLine { v: 15 })
        .unwrap();
    assert_eq!(sent(&log)[2..], [vec![0x53, 15], GOLDEN_MOVE[1..].to_vec()]);
    later.lock().unwrap().push_back(0x0D);
    d.wait_for_move(&Cancel::never()).unwrap();
}

#[test]
fn position_during_a_move_sends_nothing_until_its_completion_came() {
    let (mut d, log, later) = started(vec![Answer::Reply(position_reply(TARGET_UM))]);
    let e = d.position_um().unwrap_err();
    assert!(
        matches!(
            e,
            DeviceError::Busy {
                operation: "get position",
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("fast move"), "{e}");
    let e = d
        .start_move_to_um([1.0, 2.0, 3.0], MoveSpeed::Fast)
        .unwrap_err();
    assert!(matches!(e, DeviceError::Busy { .. }), "{e}");
    assert_eq!(sent(&log).len(), 3, "no byte sent while the move runs");
    later.lock().unwrap().push_back(0x0D);
    assert_eq!(d.position_um().unwrap(), TARGET_UM);
    assert!(!d.is_moving().unwrap());
}

#[test]
fn stop_mid_move_interrupts_and_the_next_position_skips_the_stray_i() {
    let mut stray = vec![STRAY_AFTER_INTERRUPT];
    stray.extend(position_reply([1000.0, 2000.0, 3000.0]));
    let (mut d, log, _) = started(vec![Answer::Reply(vec![0x0D]), Answer::Reply(stray)]);
    let stop = StopSignal::new();
    let token = stop.token();
    stop.raise();
    let e = d.wait_for_move(&token).unwrap_err();
    assert!(
        matches!(
            e,
            DeviceError::Cancelled {
                operation: "fast move",
                ..
            }
        ),
        "{e}"
    );
    assert_eq!(sent(&log).last().unwrap(), &[0x03]);
    assert!(!d.is_moving().unwrap());
    d.wait_for_move(&Cancel::never()).unwrap();
    assert_eq!(d.position_um().unwrap(), [1000.0, 2000.0, 3000.0]);
}

#[test]
fn halt_during_a_pending_move_interrupts_and_ends_it() {
    let (mut d, log, _) = started(vec![Answer::Reply(vec![0x0D])]);
    d.halt().unwrap();
    assert_eq!(sent(&log).last().unwrap(), &[0x03]);
    assert!(!d.is_moving().unwrap());
    d.wait_for_move(&Cancel::never()).unwrap();
    assert_eq!(sent(&log).len(), 4, "wait after halt sends nothing");
}

#[test]
fn a_move_below_16_microsteps_puts_nothing_in_flight() {
    let script = vec![Answer::Reply(position_reply([0.0; 3]))];
    let (mut d, log, _) = connected(script, Mpc200Config::default());
    d.start_move_to_um([0.5, 0.9, 0.0], MoveSpeed::Fast)
        .unwrap();
    assert_eq!(sent(&log), [vec![0x49, 0x01], vec![0x43]]);
    assert!(!d.is_moving().unwrap());
    d.wait_for_move(&Cancel::never()).unwrap();
    let k = d.kinematics();
    assert_eq!((k.vmax_um_s, k.accel_um_s2), (4650.0, f64::INFINITY));
}

#[test]
fn a_move_past_its_deadline_is_a_timeout_naming_the_move() {
    let config = Mpc200Config {
        reply_timeout: Duration::from_millis(30),
        ..Mpc200Config::default()
    };
    let script = vec![Answer::Reply(position_reply([0.0; 3])), Answer::Silence];
    let (mut d, _, _) = connected(script, config);
    d.start_move_to_um([10.0, 0.0, 0.0], MoveSpeed::Fast)
        .unwrap();
    let e = d.wait_for_move(&Cancel::never()).unwrap_err();
    assert!(
        matches!(
            e,
            DeviceError::Timeout {
                operation: "fast move",
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().starts_with("MPC-200 fake: "), "{e}");
    assert!(!d.is_moving().unwrap());
}
