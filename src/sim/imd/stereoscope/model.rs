//! The stereoscope camera of the simulated rig (seed 000 II-A) and its defocus blur (III-B):
//! frame size, pixel size, and the blur sigma that grows strictly with the defocus.

use super::OP;
use crate::vision::error::VisionError;

/// The stereoscope camera (seed 000 II-A: a stereoscope-mounted camera, magnification fixed by
/// hand) and its defocus (III-B: "defocus attenuates high spatial frequencies").
#[derive(Clone, Debug, PartialEq)]
pub struct StereoscopeModel {
    /// Frame width in px.
    pub width: u32,
    /// Frame height in px.
    pub height: u32,
    /// Object-side pixel size in µm.
    pub um_per_px: f64,
    /// Blur sigma in px with the holder's top face in the focal plane.
    pub focus_sigma_px: f64,
    /// Growth of the defocus blur in px per µm of defocus.
    pub blur_px_per_um: f64,
    /// Largest blur sigma rendered, px.
    pub max_sigma_px: f64,
    /// Sensor noise standard deviation in 8-bit gray levels.
    pub noise_sigma: f64,
}

impl Default for StereoscopeModel {
    /// 1280 × 1024 px at 6 µm/px (a 7.7 × 6.1 mm field of view), 0.7 px blur in focus growing by
    /// 0.02 px/µm of defocus up to 40 px, 2 gray levels of noise.
    fn default() -> Self {
        Self {
            width: 1280,
            height: 1024,
            um_per_px: 6.0,
            focus_sigma_px: 0.7,
            blur_px_per_um: 0.02,
            max_sigma_px: 40.0,
            noise_sigma: 2.0,
        }
    }
}

impl StereoscopeModel {
    /// The defocus blur sigma in px at `defocus_um`: `hypot(s0, c·|dz|)`, capped at
    /// `max_sigma_px`. Strictly increasing in |dz| below the cap, with no flat depth of field,
    /// so the focus score of seed 000 eq. 4 has a unique peak.
    pub fn blur_sigma_px(&self, defocus_um: f64) -> f64 {
        self.focus_sigma_px
            .hypot(self.blur_px_per_um * defocus_um.abs())
            .min(self.max_sigma_px)
    }

    /// The field of view in mm, width and height.
    pub fn field_of_view_mm(&self) -> [f64; 2] {
        let s = self.um_per_px * 1e-3;
        [f64::from(self.width) * s, f64::from(self.height) * s]
    }

    /// Image coordinates (px, pixel centres at integers) of the table point `xy_mm`.
    pub fn px_from_table_mm(&self, xy_mm: [f64; 2]) -> [f64; 2] {
        let k = 1e3 / self.um_per_px;
        [
            (f64::from(self.width) - 1.0) / 2.0 + xy_mm[0] * k,
            (f64::from(self.height) - 1.0) / 2.0 - xy_mm[1] * k,
        ]
    }

    pub(super) fn check(&self) -> Result<(), VisionError> {
        let ok = self.width > 0
            && self.height > 0
            && self.width <= 8192
            && self.height <= 8192
            && self.um_per_px > 0.0
            && self.focus_sigma_px > 0.0
            && self.blur_px_per_um >= 0.0
            && self.max_sigma_px >= self.focus_sigma_px
            && self.noise_sigma >= 0.0;
        if ok {
            return Ok(());
        }
        Err(VisionError::InvalidParams {
            op: OP,
            reason: format!("stereoscope model out of range: {self:?}"),
        })
    }
}
