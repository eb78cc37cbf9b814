//! The faults of issue 4 against the pty simulators (port vanishes mid-move, no reply,
//! garbage, truncated reply, drive not connected), and simulator quirks seen on the raw wire.

use microinject::devices::drivers::sutter_mpc200::{Mpc200, Mpc200Config};
use microinject::devices::{DeviceError, Manipulator, MoveSpeed, XyStage};
use microinject::sim::pty::Fault;
use microinject::sim::pty::bbd103::KEEPALIVE_LIMIT;
use microinject::tasks::Cancel;
use std::io::{Read, Write};
use std::time::{Duration, Instant};

#[path = "common/sim_ptys.rs"]
mod sim_ptys;
use sim_ptys::{bbd, mpc, sims};

#[track_caller]
fn within_2_s<T>(f: impl FnOnce() -> Result<T, DeviceError>) -> DeviceError {
    let t = Instant::now();
    let Err(e) = f() else {
        panic!("expected an error");
    };
    assert!(
        t.elapsed() < Duration::from_secs(2),
        "took {:?}",
        t.elapsed()
    );
    e
}

#[test]
fn mpc200_faults_give_typed_errors_naming_device_and_command() {
    let s = sims();
    let mut m = mpc(&s);
    s.mpc200.inject(Fault::Silence);
    let e = within_2_s(|| m.position_um());
    assert!(
        matches!(
            e,
            DeviceError::Timeout {
                operation: "get position",
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("MPC-200 /dev/"), "{e}");
    s.mpc200.inject(Fault::Garbage(vec![0xFF; 14]));
    let e = within_2_s(|| m.position_um());
    assert!(
        matches!(
            e,
            DeviceError::Protocol {
                command: "get position",
                ..
            }
        ),
        "{e}"
    );
    s.mpc200.inject(Fault::Truncate(5));
    let e = within_2_s(|| m.position_um());
    assert!(e.to_string().contains("truncated"), "{e}");
    assert!(m.position_um().is_ok());
    drop(m);
    s.mpc200.inject(Fault::UnplugDrive);
    let path = s.mpc200.path().to_str().unwrap();
    let e = within_2_s(|| Mpc200::open(path, Mpc200Config::default()));
    assert!(
        matches!(
            e,
            DeviceError::DriveNotConnected {
                command: "change drive",
                drive: 1,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn mpc200_port_vanishing_mid_move_is_a_disconnect() {
    let s = sims();
    let mut m = mpc(&s);
    s.mpc200
        .inject(Fault::VanishMidMove(Duration::from_millis(100)));
    let e = within_2_s(|| {
        m.move_to_um(
            [20_000.0, 12_500.0, 12_000.0],
            MoveSpeed::Fast,
            &Cancel::never(),
        )
    });
    assert!(
        matches!(
            e,
            DeviceError::Disconnected {
                command: "fast move",
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn bbd103_faults_give_typed_errors_naming_device_and_command() {
    let s = sims();
    let mut st = bbd(&s);
    s.bbd103.inject(Fault::Silence);
    let e = within_2_s(|| st.status_bits());
    assert!(
        matches!(
            e,
            DeviceError::Timeout {
                operation: "status bits",
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("BBD103 /dev/"), "{e}");
    s.bbd103.inject(Fault::Garbage(vec![
        0x12, 0x04, 0x06, 0x00, 0x81, 0x77, 0, 0,
    ]));
    let e = within_2_s(|| st.position_um());
    assert!(
        matches!(
            e,
            DeviceError::Protocol {
                command: "position counter",
                ..
            }
        ),
        "{e}"
    );
    std::thread::sleep(Duration::from_millis(100));
    s.bbd103.inject(Fault::Truncate(7));
    let e = within_2_s(|| st.status_bits());
    assert!(
        matches!(
            e,
            DeviceError::Protocol {
                command: "status bits",
                ..
            }
        ),
        "{e}"
    );
    s.bbd103
        .inject(Fault::VanishMidMove(Duration::from_millis(50)));
    let e = within_2_s(|| st.move_to_um([100_000.0, 70_000.0], &Cancel::never()));
    assert!(matches!(e, DeviceError::Disconnected { .. }), "{e}");
}

fn raw(path: &std::path::Path) -> Box<dyn serialport::SerialPort> {
    serialport::new(path.to_str().unwrap(), 115_200)
        .timeout(Duration::from_millis(300))
        .open()
        .unwrap()
}

/// Everything that arrives within `for_` (reads until a read times out past it).
fn read_for(port: &mut Box<dyn serialport::SerialPort>, for_: Duration) -> Vec<u8> {
    let end = Instant::now() + for_;
    let mut out = Vec::new();
    let mut buf = [0u8; 256];
    while Instant::now() < end {
        if let Ok(n) = port.read(&mut buf) {
            out.extend_from_slice(&buf[..n]);
        }
    }
    out
}

#[test]
fn simulated_mpc200_sends_no_completion_for_a_move_under_16_microsteps() {
    let s = sims();
    let mut p = raw(s.mpc200.path());
    let here = s.world.manipulator_position_um().map(|x| (x * 16.0) as u32);
    let mut cmd = vec![0x4D];
    for (i, h) in here.iter().enumerate() {
        cmd.extend((h + if i == 0 { 15 } else { 0 }).to_le_bytes());
    }
    p.write_all(&cmd).unwrap();
    assert!(read_for(&mut p, Duration::from_millis(300)).is_empty());
    cmd[1..5].copy_from_slice(&(here[0] + 16).to_le_bytes());
    p.write_all(&cmd).unwrap();
    assert_eq!(read_for(&mut p, Duration::from_millis(300)), [0x0D]);
}

#[test]
fn simulated_bbd103_status_updates_stop_without_keep_alive() {
    let s = sims();
    let mut p = raw(s.bbd103.path());
    p.write_all(&[0x11, 0x00, 0x00, 0x00, 0x21, 0x01]).unwrap();
    let first = read_for(&mut p, Duration::from_millis(500));
    assert!(first.len() >= 20 && first[..6] == [0x91, 0x04, 0x0E, 0x00, 0x81, 0x21]);
    std::thread::sleep(KEEPALIVE_LIMIT + Duration::from_millis(500));
    p.clear(serialport::ClearBuffer::Input).unwrap();
    assert!(read_for(&mut p, Duration::from_millis(400)).is_empty());
}
