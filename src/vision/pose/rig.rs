//! The pose rig file (issue 6 item 6): what the pose pipeline knows about a rig before it sees a
//! frame. Per context camera its name, frame rate and OpenCV intrinsics (extrinsics are unknown
//! and found by bundle adjustment, seed 000 eq. 2–3); the ArUco dictionary; the static markers
//! lying flat on the table (z = 0, facing up) with centre and yaw; the stage markers with their
//! centres relative to the stage origin. Lengths in mm, angles in degrees.

use nalgebra::{Matrix3, Point3, Vector3};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One context camera's intrinsics in OpenCV's terms (pinhole `fx, fy, cx, cy` in px and the
/// distortion `k1, k2, p1, p2, k3`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraIntrinsics {
    /// Camera name; also the name of its frame folder in a recording.
    pub name: String,
    /// Nominal frame rate in frames per second.
    pub fps: f64,
    /// Image width in px.
    pub width: u32,
    /// Image height in px.
    pub height: u32,
    /// Focal length along x in px.
    pub fx: f64,
    /// Focal length along y in px.
    pub fy: f64,
    /// Principal point x in px.
    pub cx: f64,
    /// Principal point y in px.
    pub cy: f64,
    /// Radial distortion k1.
    #[serde(default)]
    pub k1: f64,
    /// Radial distortion k2.
    #[serde(default)]
    pub k2: f64,
    /// Tangential distortion p1.
    #[serde(default)]
    pub p1: f64,
    /// Tangential distortion p2.
    #[serde(default)]
    pub p2: f64,
    /// Radial distortion k3.
    #[serde(default)]
    pub k3: f64,
}

impl CameraIntrinsics {
    /// The 3×3 camera matrix K.
    pub fn camera_matrix(&self) -> Matrix3<f64> {
        Matrix3::new(self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0)
    }

    /// The distortion vector in OpenCV's order `(k1, k2, p1, p2, k3)`.
    pub fn distortion(&self) -> [f64; 5] {
        [self.k1, self.k2, self.p1, self.p2, self.k3]
    }
}

/// A marker fixed flat on the optical table (seed 000 III-A: three 5 × 5 cm markers with known
/// coordinates).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StaticMarker {
    /// ArUco id in the rig's dictionary.
    pub id: i32,
    /// Side length of the black square in mm.
    pub side_mm: f64,
    /// Centre on the table plane in mm.
    pub centre_mm: [f64; 2],
    /// Rotation about the table's z axis in degrees (0: the marker's top edge faces +y).
    #[serde(default)]
    pub yaw_deg: f64,
}

/// A marker on the moving stage, flat and facing up, translating with it (seed 000 III-A: two
/// dynamic markers on the stage).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StageMarker {
    /// ArUco id in the rig's dictionary.
    pub id: i32,
    /// Side length of the black square in mm.
    pub side_mm: f64,
    /// Centre relative to the stage origin, in table axes, mm.
    pub offset_mm: [f64; 3],
    /// Rotation about the z axis in degrees.
    #[serde(default)]
    pub yaw_deg: f64,
}

/// The pose rig file: everything the pose pipeline is told; the rest it estimates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseRig {
    /// OpenCV predefined ArUco dictionary name, e.g. `DICT_4X4_50`.
    pub dictionary: String,
    /// The context cameras.
    #[serde(rename = "camera")]
    pub cameras: Vec<CameraIntrinsics>,
    /// Markers fixed on the table; they define the table frame.
    #[serde(rename = "static_marker")]
    pub static_markers: Vec<StaticMarker>,
    /// Markers on the stage; the pipeline reports the stage origin.
    #[serde(rename = "stage_marker")]
    pub stage_markers: Vec<StageMarker>,
}

/// A pose rig file could not be read or is inconsistent.
#[derive(Debug, thiserror::Error)]
pub enum PoseRigError {
    /// The file could not be read.
    #[error("pose rig file {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The TOML is malformed or a field is missing.
    #[error("pose rig file {path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// The parser's message, with line and column.
        message: String,
    },
    /// The content is inconsistent.
    #[error("pose rig file {path}: {reason}")]
    Invalid {
        /// The file.
        path: String,
        /// What is wrong.
        reason: String,
    },
}

/// Corner order of an ArUco marker as OpenCV reports it: top-left, top-right, bottom-right,
/// bottom-left, in the marker's own frame (x right, y up, z out of the printed face).
pub fn marker_corners_local_mm(side_mm: f64) -> [Vector3<f64>; 4] {
    let h = side_mm / 2.0;
    [
        Vector3::new(-h, h, 0.0),
        Vector3::new(h, h, 0.0),
        Vector3::new(h, -h, 0.0),
        Vector3::new(-h, -h, 0.0),
    ]
}

fn flat_corners(centre: Vector3<f64>, side_mm: f64, yaw_deg: f64) -> [Point3<f64>; 4] {
    let (s, c) = yaw_deg.to_radians().sin_cos();
    marker_corners_local_mm(side_mm)
        .map(|p| Point3::from(centre + Vector3::new(c * p.x - s * p.y, s * p.x + c * p.y, 0.0)))
}

impl StaticMarker {
    /// The four corners in the table frame (mm), in OpenCV's corner order.
    pub fn corners_table_mm(&self) -> [Point3<f64>; 4] {
        let [x, y] = self.centre_mm;
        flat_corners(Vector3::new(x, y, 0.0), self.side_mm, self.yaw_deg)
    }
}

impl StageMarker {
    /// The four corners in the table frame (mm) with the stage origin at `stage_origin_mm`.
    pub fn corners_table_mm(&self, stage_origin_mm: &Vector3<f64>) -> [Point3<f64>; 4] {
        let centre = stage_origin_mm + Vector3::from(self.offset_mm);
        flat_corners(centre, self.side_mm, self.yaw_deg)
    }
}

impl PoseRig {
    /// Reads and checks a pose rig file.
    pub fn load(path: &Path) -> Result<Self, PoseRigError> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| PoseRigError::Read {
            path: shown.clone(),
            source,
        })?;
        let rig: PoseRig = toml::from_str(&text).map_err(|e| PoseRigError::Parse {
            path: shown.clone(),
            message: e.to_string(),
        })?;
        rig.check().map_err(|reason| PoseRigError::Invalid {
            path: shown,
            reason,
        })?;
        Ok(rig)
    }

    /// Writes the rig as TOML (the simulator writes one beside each recording).
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("a PoseRig always serialises (bug otherwise)")
    }

    /// Checks what the pipeline relies on: a known dictionary, ≥ 1 camera with positive
    /// intrinsics, ≥ 2 static markers, ≥ 1 stage marker, no id used twice.
    pub fn check(&self) -> Result<(), String> {
        crate::vision::pose::aruco::dictionary_by_name(&self.dictionary)
            .map_err(|e| e.to_string())?;
        if self.cameras.is_empty() {
            return Err("no [[camera]]".into());
        }
        for c in &self.cameras {
            let ok = c.fps > 0.0 && c.fx > 0.0 && c.fy > 0.0 && c.width > 0 && c.height > 0;
            if !ok {
                return Err(format!(
                    "camera {:?}: fps, fx, fy, width and height must be positive",
                    c.name
                ));
            }
            let numbers = [c.fps, c.fx, c.fy, c.cx, c.cy, c.k1, c.k2, c.p1, c.p2, c.k3];
            if !numbers.iter().all(|v| v.is_finite()) || c.fps > 10_000.0 {
                return Err(format!(
                    "camera {:?}: intrinsics must be finite numbers and fps at most 10000",
                    c.name
                ));
            }
            if c.width > 100_000 || c.height > 100_000 {
                return Err(format!(
                    "camera {:?}: width and height must be at most 100000 px",
                    c.name
                ));
            }
        }
        let mut names: Vec<&str> = self.cameras.iter().map(|c| c.name.as_str()).collect();
        names.sort_unstable();
        if names.windows(2).any(|w| w[0] == w[1]) {
            return Err("two cameras share a name".into());
        }
        if self.static_markers.len() < 2 {
            return Err("at least two [[static_marker]] are needed to fix the table frame".into());
        }
        if self.stage_markers.is_empty() {
            return Err("no [[stage_marker]]".into());
        }
        let mut ids: Vec<i32> = self.static_markers.iter().map(|m| m.id).collect();
        ids.extend(self.stage_markers.iter().map(|m| m.id));
        let statics = self.static_markers.iter();
        let placements = statics
            .flat_map(|m| [m.side_mm, m.centre_mm[0], m.centre_mm[1], m.yaw_deg])
            .chain(self.stage_markers.iter().flat_map(|m| {
                let [x, y, z] = m.offset_mm;
                [m.side_mm, x, y, z, m.yaw_deg]
            }));
        if !placements.into_iter().all(f64::is_finite) {
            return Err("every marker's side_mm, centre, offset and yaw must be finite".into());
        }
        let sides = self.static_markers.iter().map(|m| m.side_mm);
        if sides
            .chain(self.stage_markers.iter().map(|m| m.side_mm))
            .any(|s| s <= 0.0)
        {
            return Err("every marker side_mm must be positive".into());
        }
        ids.sort_unstable();
        if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
            return Err(format!("marker id {} is used twice", w[0]));
        }
        Ok(())
    }

    /// The static marker with ArUco id `id`.
    pub fn static_marker(&self, id: i32) -> Option<&StaticMarker> {
        self.static_markers.iter().find(|m| m.id == id)
    }

    /// The stage marker with ArUco id `id`.
    pub fn stage_marker(&self, id: i32) -> Option<&StageMarker> {
        self.stage_markers.iter().find(|m| m.id == id)
    }

    /// The camera named `name`.
    pub fn camera(&self, name: &str) -> Option<&CameraIntrinsics> {
        self.cameras.iter().find(|c| c.name == name)
    }
}
