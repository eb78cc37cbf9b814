//! The simulated microscope camera's optics and what it looks at: camera model, view and
//! illumination (seed 001 "Hardware system development": one sample per field of view).

pub use crate::devices::Illumination;

/// A stereo-microscope camera (Olympus SZ61 class, seed 001 Table 1) on the dish: sensor size,
/// scale and the optics that blur, shade and add noise to the image.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraModel {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Dish µm per pixel.
    pub um_per_px: f64,
    /// Depth of field in µm: within ±half of it the image is sharp.
    pub depth_of_field_um: f64,
    /// Gaussian blur sigma in px per µm of defocus beyond the depth of field.
    pub blur_px_per_um: f64,
    /// Sensor noise standard deviation in 8-bit gray levels.
    pub noise_sigma: f64,
    /// Relative brightness loss at the image corners (0 = even illumination).
    pub vignetting: f64,
}

impl Default for CameraModel {
    /// 1280 × 1024 at 3 µm/px: a 3.84 × 3.07 mm field of view, one MAM sample per view.
    fn default() -> Self {
        Self {
            width: 1280,
            height: 1024,
            um_per_px: 3.0,
            depth_of_field_um: 150.0,
            blur_px_per_um: 0.015,
            noise_sigma: 3.0,
            vignetting: 0.22,
        }
    }
}

impl CameraModel {
    /// Sharpness of the optics at best focus, as a Gaussian sigma in px.
    pub const FOCUSED_SIGMA_PX: f64 = 0.6;
    /// Largest defocus blur that is modelled, in px (beyond it the image is a smooth wash).
    pub const MAX_SIGMA_PX: f64 = 40.0;

    /// Gaussian blur sigma in px for a point `defocus_um` above or below the focal plane.
    pub fn blur_sigma_px(&self, defocus_um: f64) -> f64 {
        let beyond = (defocus_um.abs() - self.depth_of_field_um / 2.0).max(0.0);
        let defocus = self.blur_px_per_um * beyond;
        Self::FOCUSED_SIGMA_PX
            .hypot(defocus)
            .min(Self::MAX_SIGMA_PX)
    }
}

/// Where the camera looks and how: the dish point on the optical axis, focus, needle and light
/// (seed 001 Fig. 7: one sample in view, the needle at standby point A or injection point B).
#[derive(Clone, Debug, PartialEq)]
pub struct View {
    /// Dish point in µm on the optical axis, which is the image centre.
    pub axis_dish_um: [f64; 2],
    /// Focal plane height minus the specimen plane (agarose surface) in µm.
    pub focus_error_um: f64,
    /// Needle tip relative to the optical axis in µm: x, y in dish axes, z the height above the
    /// agarose surface; `None` when no needle is mounted.
    pub needle_tip_rel_axis_um: Option<[f64; 3]>,
    /// How the dish is lit.
    pub illumination: Illumination,
    /// Seed of the sensor noise, so a frame is reproducible.
    pub noise_seed: u64,
}

/// The mapping between dish µm and image pixels for one view (the image frame of seed 001
/// Fig. 7): dish = axis_dish_um + (u − w/2, v − h/2)·um_per_px.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PixelMap {
    axis_dish_um: [f64; 2],
    half_px: [f64; 2],
    um_per_px: f64,
}

impl PixelMap {
    /// The mapping of `camera` looking at `view`.
    pub fn new(view: &View, camera: &CameraModel) -> Self {
        Self {
            axis_dish_um: view.axis_dish_um,
            half_px: [
                f64::from(camera.width) / 2.0,
                f64::from(camera.height) / 2.0,
            ],
            um_per_px: camera.um_per_px,
        }
    }

    /// Pixel (u, v) of a dish point in µm.
    pub fn px_from_dish(&self, p_um: [f64; 2]) -> [f64; 2] {
        [
            (p_um[0] - self.axis_dish_um[0]) / self.um_per_px + self.half_px[0],
            (p_um[1] - self.axis_dish_um[1]) / self.um_per_px + self.half_px[1],
        ]
    }

    /// Dish point in µm of pixel (u, v).
    pub fn dish_from_px(&self, p_px: [f64; 2]) -> [f64; 2] {
        [
            self.axis_dish_um[0] + (p_px[0] - self.half_px[0]) * self.um_per_px,
            self.axis_dish_um[1] + (p_px[1] - self.half_px[1]) * self.um_per_px,
        ]
    }

    /// A length in µm as pixels.
    pub fn px(&self, length_um: f64) -> f64 {
        length_um / self.um_per_px
    }

    /// Bounding box `[u_min, v_min, u_max, v_max]` in px of a dish box in µm.
    pub fn bbox_px(&self, bbox_um: [f64; 4]) -> [f64; 4] {
        let a = self.px_from_dish([bbox_um[0], bbox_um[1]]);
        let b = self.px_from_dish([bbox_um[2], bbox_um[3]]);
        [a[0], a[1], b[0], b[1]]
    }

    /// True when the dish box (µm), grown by `margin_px`, overlaps the image.
    pub fn sees(&self, bbox_um: [f64; 4], margin_px: f64) -> bool {
        let [u0, v0, u1, v1] = self.bbox_px(bbox_um);
        u1 + margin_px >= 0.0
            && v1 + margin_px >= 0.0
            && u0 - margin_px <= 2.0 * self.half_px[0]
            && v0 - margin_px <= 2.0 * self.half_px[1]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pixel_map_round_trips_and_centres_the_axis() {
        let view = View {
            axis_dish_um: [4000.0, 8000.0],
            focus_error_um: 0.0,
            needle_tip_rel_axis_um: None,
            illumination: Illumination::BrightField,
            noise_seed: 0,
        };
        let map = PixelMap::new(&view, &CameraModel::default());
        assert_eq!(map.px_from_dish([4000.0, 8000.0]), [640.0, 512.0]);
        assert_eq!(map.px_from_dish([4003.0, 7997.0]), [641.0, 511.0]);
        assert_eq!(
            map.dish_from_px(map.px_from_dish([123.0, 456.0])),
            [123.0, 456.0]
        );
        assert!(map.sees([4000.0, 8000.0, 4001.0, 8001.0], 0.0));
        assert!(!map.sees([0.0, 0.0, 1000.0, 1000.0], 10.0));
    }

    #[test]
    fn blur_grows_beyond_the_depth_of_field() {
        let cam = CameraModel::default();
        let focused = cam.blur_sigma_px(0.0);
        assert_eq!(focused, cam.blur_sigma_px(cam.depth_of_field_um / 2.0));
        assert!(cam.blur_sigma_px(100.0) > focused);
        assert!(cam.blur_sigma_px(-300.0) > cam.blur_sigma_px(100.0));
        assert_eq!(cam.blur_sigma_px(1e6), CameraModel::MAX_SIGMA_PX);
    }
}
