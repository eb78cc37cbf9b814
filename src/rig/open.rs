//! [`open_rig`]: the one place that turns a [`RigFile`] into device roles, real or simulated
//! (DESIGN.md "Layout"; issue 10 item 1). Each driver is opened and wrapped in [`Mapped`] (axis
//! mapping, rig soft limits, telemetry); a role given to `"sim"` is played by the simulator's
//! part ([`crate::sim::plugin`]), like any other driver.

use super::mapped::Mapped;
use crate::devices::cameras::aravis::AravisCamera;
use crate::devices::cameras::folder::FolderCamera;
use crate::devices::cameras::opencv::OpenCvCamera;
use crate::devices::drivers::nanoject::{NanojectIii, SerialLine, SerialTrigger};
use crate::devices::drivers::sutter_mpc200::{Mpc200, Mpc200Config};
use crate::devices::drivers::thorlabs_apt::{Bbd103, Bbd103Config};
use crate::devices::{
    Camera, Clock, DeviceError, Injector, Manipulator, Microscope, RealClock, Telemetry, XyStage,
};
use crate::layout::MamLayout;
use crate::rig::file::{
    CameraSpec, InjectorSpec, ManipulatorDriver, RigError, RigFile, StageDriver,
};
use crate::sim::plugin::{SimParts, SimSetup};
use crate::sim::referee::Referee;
use std::path::PathBuf;
use std::sync::Arc;

/// What plays each role, in words for the status region, e.g.
/// `BBD103 /dev/serial/by-id/usb-FTDI…-port0 (thorlabs-bbd103)`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RigNames {
    /// The stage's device and driver.
    pub stage: String,
    /// The manipulator's device and driver.
    pub manipulator: String,
    /// The injector's device and driver.
    pub injector: String,
    /// The camera's device and driver.
    pub camera: String,
}

/// The opened rig: one device per role, axis mapping and rig soft limits applied.
pub struct RigRoles {
    /// The XY stage, in rig coordinates.
    pub stage: Box<dyn XyStage>,
    /// The manipulator, in rig coordinates.
    pub manipulator: Box<dyn Manipulator>,
    /// The injector.
    pub injector: Box<dyn Injector>,
    /// The microscope camera.
    pub camera: Box<dyn Camera>,
    /// Focus and illumination, where a driver can set them (the simulated microscope).
    pub microscope: Option<Arc<dyn Microscope>>,
    /// The rig clock: virtual only when every role is simulated and a virtual clock was asked.
    pub clock: Arc<dyn Clock>,
    /// What the stage and manipulator last reported, for the data display.
    pub telemetry: Telemetry,
    /// The rig file's label for the journal (its path).
    pub label: String,
    /// Per-role descriptions.
    pub names: RigNames,
    /// Settings a device did not accept (e.g. a camera exposure), in its words.
    pub warnings: Vec<String>,
    /// Simulated controllers served on ptys for this rig; they stop when the rig is dropped.
    pub pty_simulators: Option<crate::sim::pty::SimDevices>,
}

/// How the simulated parts of a rig are set up, and where in-process pty simulators go.
#[derive(Clone, Debug)]
pub struct RigOptions {
    /// The simulated rig, used for every role given to `"sim"`.
    pub sim: SimSetup,
    /// Serve the MPC-200 and BBD103 simulators on ptys over the simulated world, linked into
    /// this folder (for `layouts/rig-sim-pty.toml`).
    pub pty_simulators: Option<PathBuf>,
}

impl RigOptions {
    /// The simulated parts on `layout` populated from `seed`: the default simulated rig, bright
    /// field, on a virtual clock, no pty simulators (headless runs, benches and tests).
    pub fn simulated(layout: MamLayout, seed: u64) -> Self {
        Self {
            sim: SimSetup {
                config: Default::default(),
                layout,
                seed,
                illumination: crate::devices::Illumination::BrightField,
                virtual_clock: true,
            },
            pty_simulators: None,
        }
    }
}

/// True when every role of the rig file is played by the simulator.
pub fn all_simulated(file: &RigFile) -> bool {
    matches!(file.stage.driver, StageDriver::Sim)
        && matches!(file.manipulator.driver, ManipulatorDriver::Sim)
        && matches!(file.injector, InjectorSpec::Sim { .. })
        && matches!(file.camera, CameraSpec::Sim)
}

/// Open every role of `file`. The [`Referee`] of the simulated parts comes back beside the
/// roles for the final judgement of a benchmark or test; the app drops it.
pub fn open_rig(
    file: &RigFile,
    options: &RigOptions,
) -> Result<(RigRoles, Option<Referee>), RigError> {
    let fail = |role: &'static str| {
        move |source: DeviceError| RigError::Device {
            file: file.path.display().to_string(),
            role,
            source,
        }
    };
    let simulated = all_simulated(file) && options.pty_simulators.is_none();
    let mut setup = options.sim.clone();
    setup.virtual_clock &= simulated;
    if let InjectorSpec::Sim {
        pulse_log: Some(log),
    } = &file.injector
    {
        setup.config.pulse_log = Some(log.clone());
    }
    let sim = SimParts::new(&setup);
    let clock: Arc<dyn Clock> = if setup.virtual_clock {
        Arc::clone(&sim.clock)
    } else {
        Arc::new(RealClock::default())
    };
    let pty_simulators = match &options.pty_simulators {
        Some(dir) => Some(sim.serve_ptys(dir).map_err(|e| RigError::Device {
            file: file.path.display().to_string(),
            role: "pty simulators",
            source: DeviceError::Failed {
                device: "MPC-200 / BBD103 simulators".into(),
                operation: "serve on ptys",
                reason: e.to_string(),
            },
        })?),
        None => None,
    };
    let SimParts {
        stage: sim_stage,
        manipulator: sim_manipulator,
        injector: sim_injector,
        camera: sim_camera,
        microscope,
        referee,
        ..
    } = sim;
    let (stage, stage_driver): (Box<dyn XyStage>, &str) = match &file.stage.driver {
        StageDriver::Sim => (Box::new(sim_stage), "sim"),
        StageDriver::ThorlabsBbd103 { port } => {
            let d = Bbd103::open(port, Bbd103Config::default()).map_err(fail("stage"))?;
            (Box::new(d), "thorlabs-bbd103")
        }
    };
    let (manipulator, manipulator_driver): (Box<dyn Manipulator>, &str) =
        match &file.manipulator.driver {
            ManipulatorDriver::Sim => (Box::new(sim_manipulator), "sim"),
            ManipulatorDriver::SutterMpc200 { port, drive } => {
                let config = Mpc200Config {
                    drive: *drive,
                    ..Mpc200Config::default()
                };
                let d = Mpc200::open(port, config).map_err(fail("manipulator"))?;
                (Box::new(d), "sutter-mpc200")
            }
        };
    let (injector, injector_driver) =
        open_injector(&file.injector, sim_injector).map_err(fail("injector"))?;
    let mut warnings = Vec::new();
    let (camera, camera_name, microscope): (Box<dyn Camera>, String, _) = match &file.camera {
        CameraSpec::Sim => (
            Box::new(sim_camera),
            "microscope camera (sim)".into(),
            Some(microscope),
        ),
        CameraSpec::OpenCv(settings) => {
            let c = OpenCvCamera::open(settings).map_err(fail("camera"))?;
            warnings.extend(c.report().warnings.iter().cloned());
            let name = format!("{} (opencv)", c.name());
            (Box::new(c), name, None)
        }
        CameraSpec::Aravis(settings) => {
            let c = AravisCamera::open(settings, Arc::clone(&clock)).map_err(fail("camera"))?;
            warnings.extend(c.warnings().iter().cloned());
            let name = format!("{} (aravis)", c.name());
            (Box::new(c), name, None)
        }
        CameraSpec::Folder { path, fps } => {
            let c = FolderCamera::open(path, *fps).map_err(fail("camera"))?;
            let name = format!("{} (folder)", c.name());
            (Box::new(c), name, None)
        }
    };
    let names = RigNames {
        stage: format!("{} ({stage_driver})", stage.name()),
        manipulator: format!("{} ({manipulator_driver})", manipulator.name()),
        injector: format!("{} ({injector_driver})", injector.name()),
        camera: camera_name,
    };
    let telemetry = Telemetry::new();
    let roles = RigRoles {
        stage: Box::new(Mapped::new(stage, file.stage.axes, telemetry.clone())),
        manipulator: Box::new(Mapped::new(
            manipulator,
            file.manipulator.axes,
            telemetry.clone(),
        )),
        injector,
        camera,
        microscope,
        clock,
        telemetry,
        label: file.path.display().to_string(),
        names,
        warnings,
        pty_simulators,
    };
    let referee = (simulated || matches!(file.camera, CameraSpec::Sim)).then_some(referee);
    Ok((roles, referee))
}

/// The injector role: the simulated Nanoject III, or the real one on its trigger line.
fn open_injector(
    spec: &InjectorSpec,
    sim: crate::sim::devices::SimInjector,
) -> Result<(Box<dyn Injector>, &'static str), DeviceError> {
    match spec {
        InjectorSpec::Sim { .. } => Ok((Box::new(sim), "sim")),
        InjectorSpec::Nanoject3Trigger {
            port,
            line,
            settings,
        } => {
            let name = match line {
                SerialLine::Rts => format!("Nanoject III {port} RTS"),
                SerialLine::Dtr => format!("Nanoject III {port} DTR"),
            };
            let trigger =
                SerialTrigger::open(port, *line).map_err(|e| DeviceError::Disconnected {
                    device: name.clone(),
                    command: "open",
                    reason: e.to_string(),
                })?;
            let d = NanojectIii::new(name, trigger, *settings)?;
            Ok((Box::new(d), "nanoject3-trigger"))
        }
    }
}
