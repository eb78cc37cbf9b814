//! The rig description (`layouts/rig-*.toml`, issue 4 item 9): which driver plays each role
//! (DESIGN.md "Devices": roles, never vendors), the ports (by-id paths), the axis mapping and
//! the rig's soft limits. Errors name the file, the 1-based line and the field, e.g.
//! `layouts/rig-x.toml line 7: stage.port: required by driver "thorlabs-bbd103"`.
//! The raw TOML shapes and their checks live in [`super::raw`]; the builder in
//! [`super::open_rig`].

use crate::devices::InjectorSettings;
use crate::devices::cameras::aravis::AravisSettings;
use crate::devices::cameras::opencv::OpenCvSettings;
use crate::devices::drivers::nanoject::SerialLine;
use crate::devices::{AxisLimits, DeviceError};
use std::path::{Path, PathBuf};

/// A parsed and checked rig file.
#[derive(Clone, Debug, PartialEq)]
pub struct RigFile {
    /// The file as given, for messages.
    pub path: PathBuf,
    /// The XY stage that carries the dish.
    pub stage: StageSpec,
    /// The micromanipulator that carries the needle.
    pub manipulator: ManipulatorSpec,
    /// The microinjector.
    pub injector: InjectorSpec,
    /// The microscope camera.
    pub camera: CameraSpec,
}

/// One rig axis: which device axis it is, its sign and the rig's soft limits (in rig µm:
/// `rig = sign · device[axis]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigAxis {
    /// 0-based device axis (BBD103: bay 0x21 + axis; MPC-200: 0 = X, 1 = Y, 2 = Z).
    pub device_axis: usize,
    /// +1 or −1.
    pub sign: f64,
    /// Soft limits in rig µm, checked before any byte is sent.
    pub limits_um: AxisLimits,
}

/// The stage role.
#[derive(Clone, Debug, PartialEq)]
pub struct StageSpec {
    /// The driver.
    pub driver: StageDriver,
    /// Rig X and Y.
    pub axes: [RigAxis; 2],
}

/// Drivers that can play the stage.
#[derive(Clone, Debug, PartialEq)]
pub enum StageDriver {
    /// The in-process simulated MLS203 (`driver = "sim"`).
    Sim,
    /// A Thorlabs BBD103 with an MLS203 (`driver = "thorlabs-bbd103"`).
    ThorlabsBbd103 {
        /// Serial port path.
        port: String,
    },
}

/// The manipulator role.
#[derive(Clone, Debug, PartialEq)]
pub struct ManipulatorSpec {
    /// The driver.
    pub driver: ManipulatorDriver,
    /// Rig X, Y and Z.
    pub axes: [RigAxis; 3],
}

/// Drivers that can play the manipulator.
#[derive(Clone, Debug, PartialEq)]
pub enum ManipulatorDriver {
    /// The in-process simulated MPC-385 (`driver = "sim"`).
    Sim,
    /// A Sutter MPC-200 drive (`driver = "sutter-mpc200"`).
    SutterMpc200 {
        /// Serial port path.
        port: String,
        /// The drive 1..=4 that carries the needle.
        drive: u8,
    },
}

/// The injector role.
#[derive(Clone, Debug, PartialEq)]
pub enum InjectorSpec {
    /// The in-process simulated Nanoject III (`driver = "sim"`); with `pulse_log`, it appends
    /// every trigger pulse to that file ([`crate::sim::devices::pulse_log`]).
    Sim {
        /// The pulse file (relative paths are resolved from the rig file's folder).
        pulse_log: Option<PathBuf>,
    },
    /// A Nanoject III on a serial port's trigger line (`driver = "nanoject3-trigger"`).
    Nanoject3Trigger {
        /// Serial port path.
        port: String,
        /// RTS or DTR.
        line: SerialLine,
        /// Volume and rate as programmed on the device (the trigger cannot set them).
        settings: InjectorSettings,
    },
}

/// The camera role.
#[derive(Clone, Debug, PartialEq)]
pub enum CameraSpec {
    /// The simulated microscope camera (`driver = "sim"`), built by the app on its scene.
    Sim,
    /// An OpenCV capture (`driver = "opencv"`): V4L2 index, device path or video file.
    OpenCv(OpenCvSettings),
    /// A GenICam camera through Aravis (`driver = "aravis"`).
    Aravis(AravisSettings),
    /// An image folder played as a stream (`driver = "folder"`).
    Folder {
        /// The folder (relative paths are resolved from the rig file's folder).
        path: PathBuf,
        /// Frames per second.
        fps: f64,
    },
}

/// Why a rig file could not be read, or its rig not be built.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    /// The file could not be read.
    #[error("{file}: cannot read the rig file: {reason}")]
    Read {
        /// The path as given.
        file: String,
        /// The I/O error.
        reason: String,
    },
    /// Bad TOML, an unknown driver, a missing or bad field.
    #[error("{file} line {line}: {field}: {reason}")]
    Field {
        /// The path as given.
        file: String,
        /// 1-based line.
        line: usize,
        /// Dotted field, e.g. `stage.x.max_um`.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// A driver of the rig could not be opened.
    #[error("{file}: {role}: {source}")]
    Device {
        /// The rig file.
        file: String,
        /// The role: stage, manipulator, injector or camera.
        role: &'static str,
        /// The device's error.
        #[source]
        source: DeviceError,
    },
}

impl RigFile {
    /// Read and check the rig file at `path`.
    pub fn load(path: &Path) -> Result<RigFile, RigError> {
        let text = std::fs::read_to_string(path).map_err(|e| RigError::Read {
            file: path.display().to_string(),
            reason: e.to_string(),
        })?;
        Self::parse(path, &text)
    }

    /// Parse `text`; `path` names it in errors and anchors relative camera folders.
    pub fn parse(path: &Path, text: &str) -> Result<RigFile, RigError> {
        super::raw::parse(path, text)
    }
}
