//! Device roles (DESIGN.md "Devices"): one trait per role, errors that name the device and the
//! operation. Workflows see only these traits, never a vendor. Positions are in µm in the
//! device's own axes; every motion target is checked against soft limits before anything moves.

pub mod cameras;
pub mod clock;
pub mod context_cameras;
pub mod drivers;
pub mod error;
pub mod kinematics;
pub mod limits;
pub mod telemetry;

pub use clock::{Clock, RealClock, VirtualClock};
pub use error::DeviceError;
pub use limits::AxisLimits;
pub use telemetry::{DeviceReports, Telemetry};

use crate::tasks::Cancel;
use opencv::core::Mat;

/// Top speed and acceleration of a motion device's axes, as the device (its data sheet or its
/// own velocity parameters) gives them: the kinematic lower bound of a run is computed from
/// these (seed 001 Table 3's T_total against first principles).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisKinematics {
    /// Highest speed of one axis, µm/s.
    pub vmax_um_s: f64,
    /// Acceleration of one axis, µm/s² (`f64::INFINITY` when the ramps are not modelled).
    pub accel_um_s2: f64,
}

/// The motorized XY stage that carries the dish (seed 001 Table 1: Thorlabs MLS203 on a BBD103).
pub trait XyStage: Send {
    /// The name used in logs and errors, e.g. "MLS203 (sim)".
    fn name(&self) -> &str;
    /// Current position in µm.
    fn position_um(&mut self) -> Result<[f64; 2], DeviceError>;
    /// Soft limits of the X and Y axes in µm.
    fn limits_um(&self) -> [AxisLimits; 2];
    /// Top speed and acceleration of each axis.
    fn kinematics(&self) -> AxisKinematics;
    /// Move to an absolute position and return when there (or when `cancel` trips, after
    /// halting): [`XyStage::start_move_to_um`] then [`XyStage::wait_for_move`].
    fn move_to_um(&mut self, target_um: [f64; 2], cancel: &Cancel) -> Result<(), DeviceError> {
        self.start_move_to_um(target_um)?;
        self.wait_for_move(cancel)
    }
    /// Start a move and return at once, so another device can move meanwhile from the same
    /// thread (seed 001 Fig. 6 with overlap: the stage pre-positions while the needle rises).
    /// Soft limits are checked before anything moves.
    fn start_move_to_um(&mut self, target_um: [f64; 2]) -> Result<(), DeviceError>;
    /// Wait until the move begun by [`XyStage::start_move_to_um`] has ended; on `cancel`, halt
    /// at once and return `Cancelled`. Returns at once when no move is in progress.
    fn wait_for_move(&mut self, cancel: &Cancel) -> Result<(), DeviceError>;
    /// Halt all motion at once, also in the middle of a move begun by
    /// [`XyStage::start_move_to_um`].
    fn halt(&mut self) -> Result<(), DeviceError>;
}

/// How a manipulator move is driven (Sutter MPC-200: fast move, or straight-line move at
/// velocity V, (V+1)·81.25 µm/s on the longest axis).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum MoveSpeed {
    /// The controller's fast move (each axis at full speed).
    Fast,
    /// A straight-line move at velocity step `v` in 0..=15.
    StraightLine { v: u8 },
}

/// The XYZ micromanipulator that carries the injector and needle (Sutter MPC-385 on an MPC-200).
pub trait Manipulator: Send {
    /// The name used in logs and errors.
    fn name(&self) -> &str;
    /// Current position in µm (x, y, z).
    fn position_um(&mut self) -> Result<[f64; 3], DeviceError>;
    /// Soft limits of the X, Y and Z axes in µm.
    fn limits_um(&self) -> [AxisLimits; 3];
    /// Top speed of each axis in a fast move and its acceleration.
    fn kinematics(&self) -> AxisKinematics;
    /// Move to an absolute position and return when there (or when `cancel` trips, after
    /// halting): [`Manipulator::start_move_to_um`] then [`Manipulator::wait_for_move`].
    fn move_to_um(
        &mut self,
        target_um: [f64; 3],
        speed: MoveSpeed,
        cancel: &Cancel,
    ) -> Result<(), DeviceError> {
        self.start_move_to_um(target_um, speed)?;
        self.wait_for_move(cancel)
    }
    /// Start a move and return at once (the needle retracts to standby A while the stage
    /// carries the next groove into view, seed 001 Fig. 6). Soft limits are checked before
    /// anything moves.
    fn start_move_to_um(
        &mut self,
        target_um: [f64; 3],
        speed: MoveSpeed,
    ) -> Result<(), DeviceError>;
    /// Wait until the move begun by [`Manipulator::start_move_to_um`] has ended; on `cancel`,
    /// halt at once and return `Cancelled`. Returns at once when no move is in progress.
    fn wait_for_move(&mut self, cancel: &Cancel) -> Result<(), DeviceError>;
    /// True while a move begun by [`Manipulator::start_move_to_um`] is still running, so a
    /// caller can watch the cameras during the move (seed 000 III-A).
    fn is_moving(&mut self) -> Result<bool, DeviceError>;
    /// Halt all motion at once, also in the middle of a move begun by
    /// [`Manipulator::start_move_to_um`].
    fn halt(&mut self) -> Result<(), DeviceError>;
}

/// Volume and rate programmed on an injector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InjectorSettings {
    /// Volume per injection in nL.
    pub volume_nl: f64,
    /// Injection rate in nL/s.
    pub rate_nl_per_s: f64,
}

/// The microinjector (seed 001 Table 1: Drummond Nanoject III).
pub trait Injector: Send {
    /// The name used in logs and errors.
    fn name(&self) -> &str;
    /// The programmed volume and rate.
    fn settings(&self) -> InjectorSettings;
    /// Change the programmed volume and rate (validated: both > 0 and within the device's range).
    fn set_settings(&mut self, settings: InjectorSettings) -> Result<(), DeviceError>;
    /// Deliver one injection with the programmed settings; returns the delivered volume in nL
    /// once the device confirmed it. An interrupted injection is an error.
    fn inject(&mut self, cancel: &Cancel) -> Result<f64, DeviceError>;
}

/// How the dish is lit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Illumination {
    /// Transmitted light from below: specimens darker than the bright agarose (seed 001 Fig. 1a-i).
    #[default]
    BrightField,
    /// Oblique or dark-field light: specimens brighter than a dark background.
    DarkBackground,
}

/// The microscope's own controls where a driver can set them: the simulated microscope's
/// focus knob and illumination. On a real rig these are set by hand and the role is absent.
pub trait Microscope: Send + Sync {
    /// Move the focal plane to `focus_um` above the agarose surface.
    fn set_focus_um(&self, focus_um: f64);
    /// Light the dish this way from the next frame on.
    fn set_illumination(&self, illumination: Illumination);
}

/// One camera frame: BGR 8-bit image and its capture time on the rig clock.
#[derive(Clone, Debug)]
pub struct Frame {
    /// The image, `CV_8UC3` in BGR order.
    pub image: Mat,
    /// Capture time in ms on the rig clock.
    pub timestamp_ms: f64,
}

/// A camera: the microscope camera or a context camera.
pub trait Camera: Send {
    /// The name used in logs and errors.
    fn name(&self) -> &str;
    /// Width and height in pixels.
    fn resolution(&self) -> (u32, u32);
    /// Grab the newest frame.
    fn grab(&mut self) -> Result<Frame, DeviceError>;
}
