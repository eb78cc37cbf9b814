//! The project's own drivers against the pty simulators: the scenarios of the conformance
//! tests (home, absolute move, position and status read-back, clean close), the world seeing a
//! pty-driven stage move while it runs, and the `sim-devices` command. The faults of issue 4
//! are in drivers_sim_faults.rs.

use microinject::devices::drivers::sutter_mpc200::{Mpc200, Mpc200Config};
use microinject::devices::drivers::thorlabs_apt::messages::{StopMode, status};
use microinject::devices::drivers::thorlabs_apt::{Bbd103, Bbd103Config};
use microinject::devices::{DeviceError, Manipulator, MoveSpeed, XyStage};
use microinject::tasks::{Cancel, StopSignal};
use std::io::BufRead;
use std::path::Path;
use std::time::{Duration, Instant};

#[path = "common/sim_ptys.rs"]
mod sim_ptys;
use sim_ptys::{bbd, mpc, sims};

#[test]
fn mpc200_driver_moves_the_simulated_manipulator() {
    let s = sims();
    let mut m = mpc(&s);
    let fw = m.firmware().unwrap();
    assert_eq!((fw.major, fw.minor), (3, 15));
    assert_eq!(m.position_um().unwrap(), s.world.manipulator_position_um());
    let c = Cancel::never();
    m.move_to_um([5000.0, 10_000.0, 15_000.0], MoveSpeed::Fast, &c)
        .unwrap();
    assert_eq!(m.position_um().unwrap(), [5000.0, 10_000.0, 15_000.0]);
    m.move_to_um(
        [5100.0, 10_050.0, 15_000.0],
        MoveSpeed::StraightLine { v: 15 },
        &c,
    )
    .unwrap();
    assert_eq!(
        s.world.manipulator_position_um(),
        [5100.0, 10_050.0, 15_000.0]
    );
    // Below 16 microsteps on every axis: the controller sends no 0x0D, the driver skips it.
    m.move_to_um([5100.5, 10_050.0, 15_000.0], MoveSpeed::Fast, &c)
        .unwrap();
    assert_eq!(m.position_um().unwrap()[0], 5100.0);
    let e = m
        .move_to_um([5100.0, 10_050.0, 30_000.0], MoveSpeed::Fast, &c)
        .unwrap_err();
    assert!(matches!(e, DeviceError::SoftLimit { axis: 'Z', .. }), "{e}");
    assert_eq!(m.drive_status().unwrap(), [1, 1, 0, 0, 0]);
}

#[test]
fn mpc200_stop_interrupts_and_the_next_position_skips_the_stray_i() {
    let s = sims();
    let mut m = mpc(&s);
    let stop = StopSignal::new();
    let token = stop.token();
    let raiser = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(150));
        stop.raise();
    });
    let e = m
        .move_to_um([20_000.0, 12_500.0, 12_000.0], MoveSpeed::Fast, &token)
        .unwrap_err();
    raiser.join().unwrap();
    assert!(matches!(e, DeviceError::Cancelled { .. }), "{e}");
    let x = m.position_um().unwrap()[0];
    assert!(x > 10_500.0 && x < 20_000.0, "{x}");
    assert!(!s.world.manipulator_is_moving());
}

#[test]
fn bbd103_driver_homes_moves_and_reads_back() {
    let s = sims();
    let mut st = bbd(&s);
    assert_eq!(st.hardware_info().unwrap().model, "BBD103");
    let c = Cancel::never();
    st.home(&c).unwrap();
    assert_eq!(st.position_um().unwrap(), [0.0, 0.0]);
    let bits = st.status_bits().unwrap();
    assert!(bits.iter().all(|b| b & status::HOMED != 0), "{bits:x?}");
    st.move_to_um([10_000.0, 5_000.0], &c).unwrap();
    assert_eq!(st.position_um().unwrap(), [10_000.0, 5_000.0]);
    assert_eq!(s.world.stage_position_um(), [10_000.0, 5_000.0]);
    let bits = st.status_bits().unwrap();
    for b in bits {
        assert_eq!(
            b & (status::ACTIVE | status::MOVING_FWD | status::MOVING_REV),
            0
        );
        assert_ne!(b & status::ENABLED, 0);
    }
    st.move_relative_um([1000.0, -1000.0], &c).unwrap();
    assert_eq!(st.position_um().unwrap(), [11_000.0, 4_000.0]);
    st.set_velocity(50.0, 500.0).unwrap();
    st.move_to_um([12_000.0, 4_000.0], &c).unwrap();
    assert!(st.last_status()[0].is_some());
    st.stop(StopMode::Profiled).unwrap();
    let e = st.move_to_um([120_000.0, 0.0], &c).unwrap_err();
    assert!(matches!(e, DeviceError::SoftLimit { axis: 'X', .. }), "{e}");
}

#[test]
fn a_pty_driven_stage_move_shows_in_the_world_while_it_runs() {
    let s = sims();
    let mut st = bbd(&s);
    st.set_velocity(50.0, 500.0).unwrap();
    let start = s.world.stage_position_um();
    let target = [start[0] + 30_000.0, start[1]];
    let mover = std::thread::spawn(move || st.move_to_um(target, &Cancel::never()));
    let deadline = Instant::now() + Duration::from_secs(5);
    let mut seen = None;
    while seen.is_none() && Instant::now() < deadline && !mover.is_finished() {
        if s.world.stage_is_moving() {
            seen = Some(s.world.stage_position_um());
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    mover.join().unwrap().unwrap();
    let mid = seen.expect("the world saw the stage moving");
    assert!(mid[0] > start[0] && mid[0] < target[0], "{mid:?}");
    assert_eq!(mid[1], start[1]);
    assert!(!s.world.stage_is_moving());
    assert_eq!(s.world.stage_position_um(), target);
}

#[test]
fn sim_devices_command_prints_and_links_two_serving_ptys() {
    let dir = tempfile::tempdir().unwrap();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_microinject"))
        .arg("sim-devices")
        .arg("--link-dir")
        .arg(dir.path())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stdout).lines().take(2) {
            let _ = tx.send(line.unwrap());
        }
    });
    let lines: Vec<String> = (0..2)
        .filter_map(|_| rx.recv_timeout(Duration::from_secs(60)).ok())
        .collect();
    let outcome = std::panic::catch_unwind(|| {
        assert_eq!(lines.len(), 2, "{lines:?}");
        for (line, (name, link)) in lines
            .iter()
            .zip([("MPC-200", "mpc200"), ("BBD103", "bbd103")])
        {
            let pty = line.strip_prefix(&format!("{name} ")).expect(line);
            assert!(
                pty.starts_with("/dev/pts/") && Path::new(pty).exists(),
                "{line}"
            );
            assert_eq!(
                std::fs::read_link(dir.path().join(link)).unwrap(),
                Path::new(pty)
            );
        }
        let port = dir.path().join("mpc200");
        let mut m = Mpc200::open(port.to_str().unwrap(), Mpc200Config::default()).unwrap();
        assert_eq!(m.firmware().unwrap().major, 3);
    });
    child.kill().unwrap();
    child.wait().unwrap();
    if let Err(p) = outcome {
        std::panic::resume_unwind(p);
    }
}

#[test]
fn sim_devices_takes_faults_from_its_command_line_and_its_standard_input() {
    let dir = tempfile::tempdir().unwrap();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_microinject"))
        .args(["sim-devices", "--fault", "bbd103 go-silent", "--link-dir"])
        .arg(dir.path())
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let stdout = child.stdout.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stdout).lines() {
            let _ = tx.send(line.unwrap());
        }
    });
    let next_line = || rx.recv_timeout(Duration::from_secs(60)).expect("a line");
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        next_line();
        next_line();
        let bbd_port = dir.path().join("bbd103");
        let e = Bbd103::open(bbd_port.to_str().unwrap(), Bbd103Config::default())
            .err()
            .expect("a silent BBD103 cannot be opened");
        assert!(matches!(e, DeviceError::Timeout { .. }), "{e}");
        assert!(e.to_string().contains("BBD103"), "{e}");
        let port = dir.path().join("mpc200");
        let mut m = Mpc200::open(port.to_str().unwrap(), Mpc200Config::default()).unwrap();
        m.position_um().expect("no fault queued on the MPC-200 yet");
        use std::io::Write;
        writeln!(stdin, "mpc200 melt").unwrap();
        writeln!(stdin, "mpc200 silence").unwrap();
        assert_eq!(
            next_line(),
            "ok mpc200 silence",
            "the bad request is refused"
        );
        let e = m.position_um().expect_err("the reply never comes");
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
        writeln!(stdin, "mpc200 garbage ff ff ff").unwrap();
        assert_eq!(next_line(), "ok mpc200 garbage ff ff ff");
        let e = m.position_um().expect_err("garbage is not a position");
        assert!(e.to_string().contains("MPC-200"), "{e}");
        m.position_um().expect("the fault acted once");
    }));
    child.kill().unwrap();
    child.wait().unwrap();
    if let Err(p) = outcome {
        std::panic::resume_unwind(p);
    }
}
