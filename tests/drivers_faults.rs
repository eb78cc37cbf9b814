//! The drivers against the pty simulators' fault injection (issue 13; the first faults of
//! issue 4 are in `drivers_sim_faults.rs`): a dropped byte, a garbled reply, a controller that
//! goes silent, a pulled cable, each at once or after N commands. Each fault must come back as a
//! typed [`DeviceError`] naming the device and the operation, within a loose bound of five times
//! the driver's deadline (CI machines are noisy), and leave no half-done state: the next command
//! after recovery works, an unplugged device stays reported disconnected, and a move that failed
//! is never reported as completed.

use microinject::devices::drivers::sutter_mpc200::{Mpc200, Mpc200Config};
use microinject::devices::{DeviceError, Manipulator, MoveSpeed, XyStage};
use microinject::sim::pty::{Fault, Trigger};
use microinject::tasks::Cancel;
use std::time::{Duration, Instant};

#[path = "common/sim_ptys.rs"]
mod sim_ptys;
use sim_ptys::{bbd, mpc, sims};

/// The drivers' reply deadline (both default to 500 ms).
const REPLY_DEADLINE: Duration = Duration::from_millis(500);

/// `f`'s error, checked to have come within five times `deadline`.
#[track_caller]
fn fails_within<T: std::fmt::Debug>(
    deadline: Duration,
    f: impl FnOnce() -> Result<T, DeviceError>,
) -> DeviceError {
    let t = Instant::now();
    let result = f();
    let took = t.elapsed();
    assert!(took < 5 * deadline, "took {took:?}, deadline {deadline:?}");
    match result {
        Ok(v) => panic!("expected an error, got {v:?}"),
        Err(e) => e,
    }
}

/// `e` names the device (`MPC-200 /dev/…`, `BBD103 /dev/…`) and `operation`.
#[track_caller]
fn names(e: &DeviceError, device: &str, operation: &str) {
    let text = e.to_string();
    assert!(text.starts_with(&format!("{device} /dev/")), "{text}");
    assert!(text.contains(&format!(": {operation}")), "{text}");
}

/// The simulator's serving thread ends soon after its pty closed.
#[track_caller]
fn stops_serving(sim: &microinject::sim::pty::SimDevice) {
    let t = Instant::now();
    while sim.is_serving() {
        assert!(t.elapsed() < Duration::from_secs(2), "still serving");
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[track_caller]
fn near(a: [f64; 3], b: [f64; 3]) {
    assert!((0..3).all(|i| (a[i] - b[i]).abs() < 0.1), "{a:?} vs {b:?}");
}

/// A fast move's deadline as the MPC-200 driver computes it for `distance_um`.
fn mpc_move_deadline(distance_um: f64) -> Duration {
    let fast = Mpc200Config::default().fast_um_s;
    Duration::from_secs_f64(2.0 * distance_um / fast) + REPLY_DEADLINE
}

#[test]
fn mpc200_dropped_or_garbled_reply_is_a_protocol_error_and_the_next_command_works() {
    let s = sims();
    let mut m = mpc(&s);
    let here = m.position_um().unwrap();
    s.mpc200.inject(Fault::DropByte(3));
    let e = fails_within(REPLY_DEADLINE, || m.position_um());
    assert!(matches!(e, DeviceError::Protocol { .. }), "{e}");
    assert!(e.to_string().contains("truncated"), "{e}");
    names(&e, "MPC-200", "get position");
    near(m.position_um().unwrap(), here);

    s.mpc200.inject(Fault::Garble { at: 0, mask: 0x40 });
    let e = fails_within(REPLY_DEADLINE, || m.position_um());
    assert!(e.to_string().contains("drive number"), "{e}");
    names(&e, "MPC-200", "get position");
    s.mpc200.inject(Fault::Garble { at: 13, mask: 0x01 });
    let e = fails_within(REPLY_DEADLINE, || m.position_um());
    assert!(e.to_string().contains("does not end in 0x0D"), "{e}");
    names(&e, "MPC-200", "get position");
    near(m.position_um().unwrap(), here);
}

#[test]
fn mpc200_fault_at_connect_fails_the_open_and_a_second_open_works() {
    let s = sims();
    let path = s.mpc200.path().to_str().unwrap().to_string();
    s.mpc200.inject(Fault::DropByte(0));
    let e = fails_within(REPLY_DEADLINE, || {
        Mpc200::open(&path, Mpc200Config::default()).map(|_| ())
    });
    assert!(matches!(e, DeviceError::Protocol { .. }), "{e}");
    names(&e, "MPC-200", "change drive");
    let mut m = Mpc200::open(&path, Mpc200Config::default()).unwrap();
    assert!(m.position_um().is_ok());
}

#[test]
fn mpc200_garbled_move_completion_fails_the_move_and_the_next_move_works() {
    let s = sims();
    let mut m = mpc(&s);
    let here = m.position_um().unwrap();
    let target = [here[0] + 1000.0, here[1], here[2]];
    // The move asks the position (1 command) and sends the fast move (2): its 0x0D is garbled.
    s.mpc200.inject_when(
        Fault::Garble { at: 0, mask: 0xFF },
        Trigger::AfterCommands(2),
    );
    let e = fails_within(mpc_move_deadline(1000.0), || {
        m.move_to_um(target, MoveSpeed::Fast, &Cancel::never())
    });
    assert!(matches!(e, DeviceError::Protocol { .. }), "{e}");
    names(&e, "MPC-200", "fast move");
    assert!(!m.is_moving().unwrap(), "a failed move is not left pending");
    near(m.position_um().unwrap(), target);
    let back = [here[0], here[1] + 500.0, here[2]];
    m.move_to_um(back, MoveSpeed::Fast, &Cancel::never())
        .unwrap();
    near(m.position_um().unwrap(), back);
}

#[test]
fn mpc200_silent_controller_times_out_until_it_recovers() {
    let s = sims();
    let mut m = mpc(&s);
    s.mpc200.inject(Fault::GoSilent);
    for _ in 0..2 {
        let e = fails_within(REPLY_DEADLINE, || m.position_um());
        assert!(matches!(e, DeviceError::Timeout { .. }), "{e}");
        names(&e, "MPC-200", "get position");
    }
    s.mpc200.recover();
    assert!(m.position_um().is_ok());
}

#[test]
fn mpc200_silent_mid_move_times_the_move_out_and_it_is_not_reported_complete() {
    let s = sims();
    let mut m = mpc(&s);
    let here = m.position_um().unwrap();
    let target = [here[0], here[1] - 1000.0, here[2]];
    s.mpc200
        .inject_when(Fault::GoSilent, Trigger::AfterCommands(2));
    let e = fails_within(mpc_move_deadline(1000.0), || {
        m.move_to_um(target, MoveSpeed::Fast, &Cancel::never())
    });
    assert!(matches!(e, DeviceError::Timeout { .. }), "{e}");
    names(&e, "MPC-200", "fast move");
    assert!(!m.is_moving().unwrap());
    s.mpc200.recover();
    near(m.position_um().unwrap(), target);
}

#[test]
fn mpc200_unplugged_after_n_commands_is_disconnected_and_stays_so() {
    let s = sims();
    let mut m = mpc(&s);
    s.mpc200
        .inject_when(Fault::Unplug, Trigger::AfterCommands(3));
    for _ in 0..3 {
        assert!(m.position_um().is_ok());
    }
    let e = fails_within(REPLY_DEADLINE, || m.position_um());
    assert!(matches!(e, DeviceError::Disconnected { .. }), "{e}");
    names(&e, "MPC-200", "get position");
    stops_serving(&s.mpc200);
    let e = fails_within(REPLY_DEADLINE, || m.position_um());
    assert!(matches!(e, DeviceError::Disconnected { .. }), "{e}");
    let here = s.world.manipulator_position_um();
    let e = fails_within(REPLY_DEADLINE, || {
        m.move_to_um(
            [here[0] + 100.0, here[1], here[2]],
            MoveSpeed::Fast,
            &Cancel::never(),
        )
    });
    assert!(matches!(e, DeviceError::Disconnected { .. }), "{e}");
    near(s.world.manipulator_position_um(), here);
}

#[test]
fn bbd103_dropped_or_garbled_reply_is_a_typed_error_and_the_next_command_works() {
    let s = sims();
    let mut st = bbd(&s);
    let bits = st.status_bits().unwrap();
    s.bbd103.inject(Fault::DropByte(7));
    let e = fails_within(REPLY_DEADLINE, || st.status_bits());
    assert!(
        matches!(
            e,
            DeviceError::Protocol { .. } | DeviceError::Timeout { .. }
        ),
        "{e}"
    );
    names(&e, "BBD103", "status bits");
    assert_eq!(st.status_bits().unwrap(), bits);

    s.bbd103.inject(Fault::Garble { at: 5, mask: 0xFF });
    let e = fails_within(REPLY_DEADLINE, || st.status_bits());
    assert!(matches!(e, DeviceError::Protocol { .. }), "{e}");
    names(&e, "BBD103", "status bits");
    assert_eq!(st.status_bits().unwrap(), bits);
}

#[test]
fn bbd103_silent_controller_times_out_until_it_recovers() {
    let s = sims();
    let mut st = bbd(&s);
    let here = st.position_um().unwrap();
    s.bbd103.inject(Fault::GoSilent);
    for _ in 0..2 {
        let e = fails_within(REPLY_DEADLINE, || st.position_um());
        assert!(matches!(e, DeviceError::Timeout { .. }), "{e}");
        names(&e, "BBD103", "position counter");
    }
    s.bbd103.recover();
    assert_eq!(st.position_um().unwrap(), here);
}

#[test]
fn bbd103_garbled_update_mid_move_fails_the_move_and_the_next_move_works() {
    let s = sims();
    let mut st = bbd(&s);
    st.set_velocity(50.0, 500.0).unwrap();
    let target = [60_000.0, 40_000.0];
    st.start_move_to_um(target).unwrap();
    s.bbd103.inject(Fault::Garble { at: 5, mask: 0xFF });
    let e = fails_within(Duration::from_secs(3), || {
        st.wait_for_move(&Cancel::never())
    });
    assert!(matches!(e, DeviceError::Protocol { .. }), "{e}");
    names(&e, "BBD103", "absolute move");
    let during = st.position_um().unwrap();
    assert_ne!(during, target, "the failed move was not waited out");
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(
        st.position_um().unwrap(),
        during,
        "the driver halted the stage when the move failed"
    );
    let next = [30_000.0, 20_000.0];
    st.move_to_um(next, &Cancel::never()).unwrap();
    assert_eq!(st.position_um().unwrap(), next);
}

#[test]
fn bbd103_unplugged_mid_move_is_disconnected_and_stays_so() {
    let s = sims();
    let mut st = bbd(&s);
    st.set_velocity(50.0, 500.0).unwrap();
    st.start_move_to_um([90_000.0, 60_000.0]).unwrap();
    // The next bytes the host sends (its keep-alive, within 0.5 s) find the cable pulled.
    s.bbd103.inject(Fault::Unplug);
    let e = fails_within(Duration::from_secs(3), || {
        st.wait_for_move(&Cancel::never())
    });
    assert!(matches!(e, DeviceError::Disconnected { .. }), "{e}");
    names(&e, "BBD103", "absolute move");
    stops_serving(&s.bbd103);
    let e = fails_within(REPLY_DEADLINE, || st.position_um());
    assert!(matches!(e, DeviceError::Disconnected { .. }), "{e}");
    names(&e, "BBD103", "position counter");
}

#[test]
fn bbd103_unplugged_after_n_commands_fails_the_next_command() {
    let s = sims();
    let mut st = bbd(&s);
    s.bbd103
        .inject_when(Fault::Unplug, Trigger::AfterCommands(2));
    assert!(st.status_bits().is_ok(), "two requests, both answered");
    let e = fails_within(REPLY_DEADLINE, || st.position_um());
    assert!(matches!(e, DeviceError::Disconnected { .. }), "{e}");
    names(&e, "BBD103", "position counter");
    let e = fails_within(REPLY_DEADLINE, || {
        st.move_to_um([1000.0, 1000.0], &Cancel::never())
    });
    assert!(matches!(e, DeviceError::Disconnected { .. }), "{e}");
}
