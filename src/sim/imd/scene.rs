//! The simulated IMD rig's optical table (seed 000 Fig. 2, III-A; issue 6 item 1): three static
//! 5 × 5 cm ArUco markers, two on the moving stage, three context cameras (one high-definition
//! camera near the stereoscope axis at 10 Hz that jitters while the stage moves, two USB cameras
//! at 30 Hz), the stage's unknown placement on the table, and the stereoscope above the target.
//! Table frame: mm, z up, origin at the foot of the stereoscope's optical axis (seed 000: "the
//! world origin is set at the base of the optical axis of the central camera").

use crate::vision::pose::rig::{CameraIntrinsics, PoseRig, StageMarker, StaticMarker};
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// Low-frequency rotation jitter of a camera's mount while the stage moves (seed 000 III-A: the
/// HD camera "exhibits low-frequency jitter under manipulator motion").
#[derive(Clone, Debug, PartialEq)]
pub struct CameraJitter {
    /// Peak rotation in mrad per mm/s of stage speed.
    pub mrad_per_mm_s: f64,
    /// Oscillation frequency in Hz.
    pub frequency_hz: f64,
}

/// One simulated context camera: intrinsics (what the rig file says), where it really is, and
/// how its image degrades.
#[derive(Clone, Debug, PartialEq)]
pub struct ContextCameraTruth {
    /// Intrinsics, exactly as written to the pose rig file.
    pub intrinsics: CameraIntrinsics,
    /// Optical centre in the table frame, mm.
    pub position_mm: [f64; 3],
    /// The table point on the optical axis, mm. Image "up" points towards table +y.
    pub look_at_mm: [f64; 3],
    /// Sensor noise standard deviation in 8-bit gray levels.
    pub noise_sigma: f64,
    /// Lens blur as a Gaussian sigma in px.
    pub blur_sigma_px: f64,
    /// Mount jitter under stage motion, if any.
    pub jitter: Option<CameraJitter>,
    /// Phase of the first frame after rig time 0, in frame periods (0..1).
    pub phase: f64,
}

impl ContextCameraTruth {
    /// The true camera pose, `camera_from_table` (OpenCV convention: x right, y down, z along
    /// the optical axis), without jitter.
    pub fn camera_from_table(&self) -> Isometry3<f64> {
        let eye = Vector3::from(self.position_mm);
        let z = (Vector3::from(self.look_at_mm) - eye).normalize();
        let x = z.cross(&Vector3::y()).normalize();
        let y = z.cross(&x);
        let table_from_camera_rot = Matrix3::from_columns(&[x, y, z]);
        let rot = Rotation3::from_matrix_unchecked(table_from_camera_rot.transpose());
        let rotation = UnitQuaternion::from_rotation_matrix(&rot);
        Isometry3::from_parts(Translation3::from(-(rot * eye)), rotation)
    }

    /// The camera pose at rig time `t_s` with the stage moving at `stage_speed_mm_s`: the true
    /// pose turned by the jitter rotation about the camera's x and y axes.
    pub fn camera_from_table_at(&self, t_s: f64, stage_speed_mm_s: f64) -> Isometry3<f64> {
        let base = self.camera_from_table();
        let Some(j) = &self.jitter else {
            return base;
        };
        let amp = 1e-3 * j.mrad_per_mm_s * stage_speed_mm_s;
        let w = std::f64::consts::TAU * j.frequency_hz * t_s;
        let shake = UnitQuaternion::from_euler_angles(amp * w.sin(), amp * (0.7 * w).cos(), 0.0);
        Isometry3::from_parts(
            Translation3::from(shake * base.translation.vector),
            shake * base.rotation,
        )
    }

    /// Frame period in seconds.
    pub fn period_s(&self) -> f64 {
        1.0 / self.intrinsics.fps
    }
}

/// Where the stage really sits on the table: unknown to the pipeline, which must find it.
#[derive(Clone, Debug, PartialEq)]
pub struct StagePlacement {
    /// The stage origin (centre of the sample holder's top face) in the table frame, mm, when
    /// the stage's own coordinates are zero.
    pub origin_mm: [f64; 3],
    /// Rotation of the stage's x/y axes against the table's, degrees.
    pub yaw_deg: f64,
    /// True travel per commanded µm on each axis (1.0 = exact step size).
    pub step_scale: [f64; 3],
}

impl StagePlacement {
    /// The stage origin in the table frame (mm) at stage coordinates `stage_um`.
    pub fn table_from_stage_mm(&self, stage_um: [f64; 3]) -> Vector3<f64> {
        let scaled = Vector3::from(std::array::from_fn::<f64, 3, _>(|i| {
            stage_um[i] * self.step_scale[i] * 1e-3
        }));
        let yaw = Rotation3::from_axis_angle(&Vector3::z_axis(), self.yaw_deg.to_radians());
        Vector3::from(self.origin_mm) + yaw * scaled
    }
}

/// The whole simulated IMD table.
#[derive(Clone, Debug, PartialEq)]
pub struct ImdScene {
    /// What the pipeline is told (written out as the pose rig file).
    pub rig: PoseRig,
    /// The context cameras, in the rig file's order.
    pub cameras: Vec<ContextCameraTruth>,
    /// The stage's true placement.
    pub stage: StagePlacement,
    /// Table z of the stereoscope's focal plane, mm.
    pub focal_plane_z_mm: f64,
}

/// Names of the three context cameras of the default scene.
pub const HD_CAMERA: &str = "hd";
/// The left USB context camera.
pub const USB_LEFT: &str = "usb_left";
/// The right USB context camera.
pub const USB_RIGHT: &str = "usb_right";

fn intrinsics(name: &str, fps: f64, width: u32, height: u32, f: f64, k1: f64) -> CameraIntrinsics {
    CameraIntrinsics {
        name: name.to_string(),
        fps,
        width,
        height,
        fx: f,
        fy: f,
        cx: f64::from(width) / 2.0 - 0.5,
        cy: f64::from(height) / 2.0 - 0.5,
        k1,
        k2: 0.0,
        p1: 0.0,
        p2: 0.0,
        k3: 0.0,
    }
}

impl Default for ImdScene {
    /// The seed 000 table: 5 cm static markers around the stereoscope, 3 cm stage markers either
    /// side of the holder, the HD camera (1920 × 1080, 10 Hz) 600 mm above and slightly in front
    /// of the stereoscope axis, two USB cameras (640 × 480, 30 Hz) to the left and right; the
    /// stage placed with the holder out of the stereoscope's view (its centre 21 mm to the
    /// left of the optical axis), its axes turned 2° to the table's.
    fn default() -> Self {
        let rig = PoseRig {
            dictionary: "DICT_4X4_50".into(),
            cameras: vec![
                intrinsics(HD_CAMERA, 10.0, 1920, 1080, 1450.0, -0.05),
                intrinsics(USB_LEFT, 30.0, 640, 480, 560.0, -0.12),
                intrinsics(USB_RIGHT, 30.0, 640, 480, 560.0, -0.12),
            ],
            static_markers: vec![
                StaticMarker {
                    id: 0,
                    side_mm: 50.0,
                    centre_mm: [-190.0, 150.0],
                    yaw_deg: 0.0,
                },
                StaticMarker {
                    id: 1,
                    side_mm: 50.0,
                    centre_mm: [190.0, 160.0],
                    yaw_deg: 90.0,
                },
                StaticMarker {
                    id: 2,
                    side_mm: 50.0,
                    centre_mm: [20.0, -170.0],
                    yaw_deg: 180.0,
                },
            ],
            stage_markers: vec![
                StageMarker {
                    id: 10,
                    side_mm: 30.0,
                    offset_mm: [-50.0, -25.0, 0.0],
                    yaw_deg: 0.0,
                },
                StageMarker {
                    id: 11,
                    side_mm: 30.0,
                    offset_mm: [50.0, -25.0, 0.0],
                    yaw_deg: 0.0,
                },
            ],
        };
        let camera = |intrinsics, position_mm, jitter, noise_sigma, blur_sigma_px, phase| {
            ContextCameraTruth {
                intrinsics,
                position_mm,
                look_at_mm: [0.0, 0.0, 40.0],
                noise_sigma,
                blur_sigma_px,
                jitter,
                phase,
            }
        };
        let hd_jitter = CameraJitter {
            mrad_per_mm_s: 0.6,
            frequency_hz: 1.7,
        };
        let [hd, left, right] = [
            rig.cameras[0].clone(),
            rig.cameras[1].clone(),
            rig.cameras[2].clone(),
        ];
        Self {
            cameras: vec![
                camera(hd, [25.0, -120.0, 620.0], Some(hd_jitter), 2.0, 0.7, 0.0),
                camera(left, [-380.0, -330.0, 380.0], None, 3.5, 0.9, 0.31),
                camera(right, [390.0, -310.0, 370.0], None, 3.5, 0.9, 0.67),
            ],
            rig,
            stage: StagePlacement {
                origin_mm: [-21.0, 0.0, 79.2],
                yaw_deg: 2.0,
                step_scale: [1.004, 0.997, 1.0],
            },
            focal_plane_z_mm: 80.0,
        }
    }
}
