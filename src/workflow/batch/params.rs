//! What a batch run needs (seed 001 Fig. 6–7): standby point A and injection point B, the
//! pixel → stage calibration, the needle speeds, the recognition parameters, and for tests the
//! pacing that stretches a virtual-time run over real time. On a virtual clock each
//! recognition is charged to the rig clock at its measured time.

use crate::devices::MoveSpeed;
use crate::vision::zebrafish::YolkParams;
use crate::workflow::InjectionPoints;
use crate::workflow::calibration::StageFromPixel;
use crate::workflow::manual::PUNCTURE_SPEED;
use std::path::PathBuf;
use std::time::Duration;

/// Journal parameter names of the values a resumed run takes from its start.
pub const INJECTION_POINT: &str = "injection_point_um";
/// See [`INJECTION_POINT`].
pub const STANDBY_POINT: &str = "standby_point_um";
/// See [`INJECTION_POINT`].
pub const STAGE_FROM_PIXEL: &str = "stage_from_pixel";

/// Parameters of one batch run.
#[derive(Clone, Debug)]
pub struct BatchParams {
    /// Standby point A and injection point B (seed 001 Fig. 7a-i).
    pub points: InjectionPoints,
    /// Target C's pixel offset → stage µm (seed 001 Fig. 7a-iii).
    pub stage_from_pixel: StageFromPixel,
    /// Recognition parameters (seed 001 eq. 1–11).
    pub yolk: YolkParams,
    /// Needle speed below the safe height, along the 45° diagonal (the puncture itself): the
    /// fast move when A → B has equal x and z travel (every axis at the same top speed then
    /// keeps the tip on the straight diagonal), else the MPC-200's straight-line move at
    /// its top velocity step ([`PUNCTURE_SPEED`]), which follows any line.
    pub puncture_speed: MoveSpeed,
    /// Needle speed above the safe height, between standby A and the diagonal's safe point.
    pub clear_speed: MoveSpeed,
    /// Real time slept after each physical step (0 normally; tests stretch runs with it).
    pub pace: Duration,
    /// Folder for the frames of grooves where nothing was recognised.
    pub image_dir: PathBuf,
}

impl BatchParams {
    /// Parameters with the defaults above for `points`, `stage_from_pixel` and `yolk`.
    pub fn new(
        points: InjectionPoints,
        stage_from_pixel: StageFromPixel,
        yolk: YolkParams,
        image_dir: PathBuf,
    ) -> Self {
        Self {
            points,
            stage_from_pixel,
            yolk,
            puncture_speed: if points.is_equal_axis_diagonal() {
                MoveSpeed::Fast
            } else {
                PUNCTURE_SPEED
            },
            clear_speed: MoveSpeed::Fast,
            pace: Duration::ZERO,
            image_dir,
        }
    }

    /// These parameters with the points and calibration a run was started with, read back
    /// from its journal `parameters` (a resumed run goes on as it began); values that are
    /// missing or unreadable (a run of an older version) leave these as they are.
    pub fn with_stored(&self, stored: &[(String, String)]) -> Self {
        let get = |name: &str| stored.iter().find(|(n, _)| n == name).map(|(_, v)| v);
        let point = |name: &str| get(name).and_then(|v| serde_json::from_str::<[f64; 3]>(v).ok());
        let mut params = self.clone();
        if let (Some(b), Some(a)) = (point(INJECTION_POINT), point(STANDBY_POINT)) {
            params.points = InjectionPoints {
                injection_point_um: b,
                standby_point_um: a,
            };
        }
        if let Some(m) = get(STAGE_FROM_PIXEL).and_then(|v| serde_json::from_str(v).ok()) {
            params.stage_from_pixel = StageFromPixel(m);
        }
        params
    }

    /// The parameters as (name, value) pairs for the journal's `parameters` table.
    pub fn as_pairs(&self) -> Vec<(String, String)> {
        let p = self.points;
        vec![
            (
                INJECTION_POINT.into(),
                serde_json::json!(p.injection_point_um).to_string(),
            ),
            (
                STANDBY_POINT.into(),
                serde_json::json!(p.standby_point_um).to_string(),
            ),
            (
                STAGE_FROM_PIXEL.into(),
                serde_json::json!(self.stage_from_pixel.0).to_string(),
            ),
            ("yolk".into(), format!("{:?}", self.yolk)),
            (
                "puncture_speed".into(),
                format!("{:?}", self.puncture_speed),
            ),
            ("clear_speed".into(), format!("{:?}", self.clear_speed)),
        ]
    }
}
