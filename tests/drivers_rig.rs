//! Rig files (issue 4 item 9): the shipped `layouts/rig-*.toml` parse (malformed files: the
//! unit tests in `src/rig/tests.rs`); a rig built from `rig-sim-pty.toml` drives the pty
//! simulators through the real drivers; the rig's soft limits refuse a move up front; the
//! simulated rig is opened by the same [`open_rig`] as any other.

use microinject::devices::drivers::nanoject::SerialLine;
use microinject::devices::{AxisLimits, DeviceError, MoveSpeed};
use microinject::layout::MamLayout;
use microinject::rig::file::{
    CameraSpec, InjectorSpec, ManipulatorDriver, RigError, RigFile, StageDriver,
};
use microinject::rig::{RigOptions, RigRoles, open_rig};
use microinject::sim::devices::SimRigConfig;
use microinject::sim::pty::SimDevices;
use microinject::tasks::Cancel;
use std::path::{Path, PathBuf};

fn layout(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("layouts")
        .join(name)
}

/// The simulated parts on the shipped MAM (virtual clock where every role is simulated), no
/// pty simulators served by the rig itself.
fn sim_options() -> RigOptions {
    RigOptions::simulated(MamLayout::load(layout("mam-seed001.toml")).unwrap(), 1)
}

/// Open `file` with [`sim_options`]; the referee is not needed here.
fn open(file: &RigFile) -> Result<RigRoles, RigError> {
    open_rig(file, &sim_options()).map(|(roles, _referee)| roles)
}

#[test]
fn shipped_rig_files_parse() {
    let sim = RigFile::load(&layout("rig-sim.toml")).unwrap();
    assert_eq!(sim.stage.driver, StageDriver::Sim);
    assert_eq!(sim.manipulator.driver, ManipulatorDriver::Sim);
    assert_eq!(
        (&sim.injector, &sim.camera),
        (&InjectorSpec::Sim { pulse_log: None }, &CameraSpec::Sim)
    );
    assert_eq!(sim.stage.axes[1].limits_um, AxisLimits::new(0.0, 75_000.0));

    let pty = RigFile::load(&layout("rig-sim-pty.toml")).unwrap();
    let StageDriver::ThorlabsBbd103 { port } = &pty.stage.driver else {
        panic!("{:?}", pty.stage.driver)
    };
    assert_eq!(port, "/tmp/microinject-sim/bbd103");
    let ManipulatorDriver::SutterMpc200 { port, drive: 1 } = &pty.manipulator.driver else {
        panic!("{:?}", pty.manipulator.driver)
    };
    assert_eq!(port, "/tmp/microinject-sim/mpc200");
    assert_eq!(pty.injector, InjectorSpec::Sim { pulse_log: None });
    assert_eq!(
        [pty.stage.axes[0].device_axis, pty.stage.axes[1].device_axis],
        [0, 1]
    );

    let lab = RigFile::load(&layout("rig-lab-example.toml")).unwrap();
    let ManipulatorDriver::SutterMpc200 { port, .. } = &lab.manipulator.driver else {
        panic!("{:?}", lab.manipulator.driver)
    };
    assert!(port.starts_with("/dev/serial/by-id/usb-Sutter_Sutter_Instrument_ROE-200_"));
    let InjectorSpec::Nanoject3Trigger { line, settings, .. } = &lab.injector else {
        panic!("{:?}", lab.injector)
    };
    assert_eq!((*line, settings.volume_nl), (SerialLine::Dtr, 2.3));
    assert!(matches!(&lab.camera, CameraSpec::OpenCv(s) if s.width == Some(1280)));
    assert_eq!(lab.manipulator.axes[2].limits_um.min_um, 2000.0);
}

/// `rig-sim-pty.toml` with its ports in a temp dir linked to running simulators.
fn pty_rig(sims: &SimDevices, dir: &Path, edit: impl Fn(String) -> String) -> RigFile {
    std::os::unix::fs::symlink(sims.mpc200.path(), dir.join("mpc200")).unwrap();
    std::os::unix::fs::symlink(sims.bbd103.path(), dir.join("bbd103")).unwrap();
    let text = std::fs::read_to_string(layout("rig-sim-pty.toml")).unwrap();
    let text = edit(text.replace("/tmp/microinject-sim", dir.to_str().unwrap()));
    RigFile::parse(&layout("rig-sim-pty.toml"), &text).unwrap()
}

#[test]
fn rig_from_pty_file_moves_stage_and_needle_through_the_real_drivers() {
    let sims = SimDevices::start(SimRigConfig::default()).expect("ptys available");
    let dir = tempfile::tempdir().unwrap();
    let file = pty_rig(&sims, dir.path(), |t| t);
    let mut rig = open(&file).unwrap();
    assert!(
        rig.names.stage.starts_with("BBD103 ") && rig.names.stage.ends_with("(thorlabs-bbd103)")
    );
    assert!(
        rig.names.manipulator.ends_with("(sutter-mpc200)"),
        "{}",
        rig.names.manipulator
    );
    // The camera role is played by the simulator (`driver = "sim"`), as every rig has a camera.
    assert_eq!(rig.names.camera, "microscope camera (sim)");
    assert_eq!(rig.camera.resolution(), (1280, 1024));
    assert!(rig.warnings.is_empty(), "{:?}", rig.warnings);
    let c = Cancel::never();
    rig.stage.move_to_um([30_000.0, 20_000.0], &c).unwrap();
    assert_eq!(rig.stage.position_um().unwrap(), [30_000.0, 20_000.0]);
    assert_eq!(sims.world.stage_position_um(), [30_000.0, 20_000.0]);
    let target = [11_000.0, 12_500.0, 11_000.0];
    rig.manipulator
        .move_to_um(target, MoveSpeed::Fast, &c)
        .unwrap();
    assert_eq!(sims.world.manipulator_position_um(), target);
    assert_eq!(rig.manipulator.position_um().unwrap(), target);
    assert_eq!(rig.injector.inject(&c).unwrap(), 2.0);
}

#[test]
fn swapped_and_flipped_axes_reach_the_device_axes_they_name() {
    let sims = SimDevices::start(SimRigConfig::default()).expect("ptys available");
    let dir = tempfile::tempdir().unwrap();
    let file = pty_rig(&sims, dir.path(), |t| {
        t.replacen(
            "axis = 1\nsign = 1\nmin_um = 0.0\nmax_um = 110000.0",
            "axis = 2\nsign = -1\nmin_um = -75000.0\nmax_um = 0.0",
            1,
        )
        .replacen(
            "axis = 2\nsign = 1\nmin_um = 0.0\nmax_um = 75000.0",
            "axis = 1\nsign = 1\nmin_um = 0.0\nmax_um = 110000.0",
            1,
        )
    });
    assert_eq!(file.stage.axes[0].sign, -1.0);
    let mut rig = open(&file).unwrap();
    rig.stage
        .move_to_um([-10_000.0, 40_000.0], &Cancel::never())
        .unwrap();
    assert_eq!(sims.world.stage_position_um(), [40_000.0, 10_000.0]);
    assert_eq!(rig.stage.position_um().unwrap(), [-10_000.0, 40_000.0]);
}

#[test]
fn rig_soft_limits_refuse_a_move_before_the_driver_sees_it() {
    let sims = SimDevices::start(SimRigConfig::default()).expect("ptys available");
    let dir = tempfile::tempdir().unwrap();
    let file = pty_rig(&sims, dir.path(), |t| {
        t.replacen("max_um = 110000.0", "max_um = 50000.0", 1)
    });
    let mut rig = open(&file).unwrap();
    let before = sims.world.stage_position_um();
    let e = rig
        .stage
        .move_to_um([60_000.0, 20_000.0], &Cancel::never())
        .unwrap_err();
    // The driver's own limit is 110 mm: only the rig's 50 mm limit refuses 60 mm.
    assert!(
        matches!(
            e,
            DeviceError::SoftLimit {
                axis: 'X',
                max_um: 50_000.0,
                ..
            }
        ),
        "{e}"
    );
    assert!(!sims.world.stage_is_moving());
    assert_eq!(sims.world.stage_position_um(), before);
    let e = rig
        .manipulator
        .move_to_um([0.0, 0.0, 26_000.0], MoveSpeed::Fast, &Cancel::never());
    assert!(
        matches!(e, Err(DeviceError::SoftLimit { axis: 'Z', .. })),
        "{e:?}"
    );
}

#[test]
fn a_port_that_is_not_there_names_the_file_and_role() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(layout("rig-sim-pty.toml")).unwrap();
    let text = text.replace("/tmp/microinject-sim", dir.path().to_str().unwrap());
    let file = RigFile::parse(Path::new("layouts/rig-sim-pty.toml"), &text).unwrap();
    let Err(e) = open(&file) else {
        panic!("opened a missing port")
    };
    assert!(matches!(&e, RigError::Device { role: "stage", .. }), "{e}");
    assert!(
        e.to_string()
            .starts_with("layouts/rig-sim-pty.toml: stage: BBD103 "),
        "{e}"
    );
}

#[test]
fn sim_rig_file_opens_the_in_process_rig() {
    let file = RigFile::load(&layout("rig-sim.toml")).unwrap();
    // Served on ptys as well, the simulated rig shows its world to the test (the pty
    // simulators move the same world the in-process roles do).
    let links = tempfile::tempdir().unwrap();
    let options = RigOptions {
        pty_simulators: Some(links.path().to_path_buf()),
        ..sim_options()
    };
    let (mut rig, referee) = open_rig(&file, &options).unwrap();
    let referee = referee.expect("a simulated camera has a referee");
    let world = std::sync::Arc::clone(&rig.pty_simulators.as_ref().unwrap().world);
    assert_eq!(rig.names.stage, "MLS203 (simulated) (sim)");
    assert_eq!(rig.label, file.path.display().to_string());
    rig.stage
        .move_to_um([25_000.0, 16_000.0], &Cancel::never())
        .unwrap();
    assert_eq!(world.stage_position_um(), [25_000.0, 16_000.0]);
    assert_eq!(rig.injector.inject(&Cancel::never()).unwrap(), 2.0);
    assert_eq!(world.injections().len(), 1);
    assert_eq!(
        referee.injections().len(),
        1,
        "the referee sees the same world"
    );
}

#[test]
fn an_all_sim_rig_runs_on_the_virtual_clock_and_reports_its_moves() {
    let file = RigFile::load(&layout("rig-sim.toml")).unwrap();
    let mut rig = open(&file).unwrap();
    assert!(
        rig.clock.is_virtual(),
        "every role simulated: virtual rig time"
    );
    let t0 = rig.clock.now();
    rig.stage
        .move_to_um([30_000.0, 15_000.0], &Cancel::never())
        .unwrap();
    assert!(rig.clock.now() > t0, "the move took rig time");
    let here = rig.stage.position_um().unwrap();
    assert_eq!(here, [30_000.0, 15_000.0]);
    let reported = rig.telemetry.reports().stage.expect("the stage reported");
    assert_eq!(
        reported.position_um, here,
        "the data display sees what the stage answered"
    );
    assert_eq!(reported.moving_to_um, None, "the move ended");
}
