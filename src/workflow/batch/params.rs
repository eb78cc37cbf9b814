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
/// See [`INJECTION_POINT`].
pub const YOLK: &str = "yolk";
/// See [`INJECTION_POINT`].
pub const PUNCTURE_SPEED_NAME: &str = "puncture_speed";
/// See [`INJECTION_POINT`].
pub const CLEAR_SPEED: &str = "clear_speed";

/// `value` as JSON for the journal (these types always serialise).
fn json(value: &impl serde::Serialize) -> String {
    serde_json::to_string(value).unwrap_or_else(|e| format!("unserialisable: {e}"))
}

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

    /// These parameters with the points, calibration, recognition parameters and needle speeds
    /// a run was started with, read back from its journal `parameters` (a resumed run goes on
    /// as it began); values that are missing or unreadable (a run of an older version) leave
    /// these as they are.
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
        if let Some(y) = get(YOLK).and_then(|v| serde_json::from_str(v).ok()) {
            params.yolk = y;
        }
        if let Some(s) = get(PUNCTURE_SPEED_NAME).and_then(|v| serde_json::from_str(v).ok()) {
            params.puncture_speed = s;
        }
        if let Some(s) = get(CLEAR_SPEED).and_then(|v| serde_json::from_str(v).ok()) {
            params.clear_speed = s;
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
            (YOLK.into(), json(&self.yolk)),
            (PUNCTURE_SPEED_NAME.into(), json(&self.puncture_speed)),
            (CLEAR_SPEED.into(), json(&self.clear_speed)),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_resumed_run_reads_back_every_stored_parameter() {
        let points = InjectionPoints::from_injection_point([12_000.0, 12_500.0, 10_000.0]);
        let yolk = YolkParams {
            um_per_px: 4.2,
            ..YolkParams::default()
        };
        let mut first = BatchParams::new(points, StageFromPixel::isotropic(3.1), yolk, "i".into());
        first.clear_speed = MoveSpeed::StraightLine { v: 9 };
        let stored = first.as_pairs();
        let later = BatchParams::new(
            InjectionPoints::from_injection_point([1.0, 2.0, 3.0]),
            StageFromPixel::isotropic(9.0),
            YolkParams::default(),
            "i".into(),
        );
        let resumed = later.with_stored(&stored);
        assert_eq!(resumed.points, first.points);
        assert_eq!(resumed.stage_from_pixel, first.stage_from_pixel);
        assert_eq!(resumed.yolk, first.yolk);
        assert_eq!(resumed.puncture_speed, first.puncture_speed);
        assert_eq!(resumed.clear_speed, first.clear_speed);
        let garbled = vec![(YOLK.to_string(), "YolkParams { .. }".to_string())];
        assert_eq!(later.with_stored(&garbled).yolk, later.yolk);
    }
}
