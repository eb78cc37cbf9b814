//! The centering's stitched scan as the IMD window shows it (issue 12 item 2; seed 000 eq. 5–7
//! and Fig. 4): the mosaic scaled down to at most 640 px wide, each accepted marker's centroid,
//! the cavity's circle where its rim is in view, the holder centre (eq. 10, or the cavity's)
//! when there is one, and each consecutive pair's registration residual.

use super::shown::shrink;
use crate::runtime::grabber::mat_to_color_image;
use crate::vision::holder::{HolderScan, PairResidual};
use std::sync::Arc;

/// One scan, ready to draw: positions are in the shown image's px.
#[derive(Clone, Debug)]
pub struct MosaicView {
    /// The blended mosaic (8-bit gray), scaled down to fit.
    pub image: Arc<egui::ColorImage>,
    /// Stage µm per shown px.
    pub um_per_px: f64,
    /// Centroid of each accepted marker (eq. 8).
    pub markers: Vec<[f32; 2]>,
    /// The holder centre (eq. 10), or why there is none.
    pub centre: Result<[f32; 2], String>,
    /// Markers whose lines entered the centre's fit, and their RMS distance from it, µm.
    pub fit: Option<(usize, f64)>,
    /// The centre is the cavity's, which those markers' lines corroborate.
    pub centre_from_cavity: bool,
    /// The cavity's circle (centre, radius), when its rim is in view.
    pub cavity: Option<([f32; 2], f32)>,
    /// Each consecutive pair's registration, in scan order (eq. 5).
    pub pairs: Vec<PairResidual>,
}

impl MosaicView {
    /// The view of `scan`; an error when the mosaic cannot be converted for display.
    pub fn of(scan: &HolderScan) -> Result<Self, String> {
        let mosaic = &scan.mosaic;
        let gray = mosaic.to_gray8().map_err(|e| e.to_string())?;
        let (small, scale) = shrink(&gray)?;
        let image = mat_to_color_image(&small)?;
        let px = |p: [f64; 2]| [(p[0] * scale) as f32, (p[1] * scale) as f32];
        Ok(Self {
            image: Arc::new(image),
            um_per_px: mosaic.um_per_px / scale,
            markers: scan.markers.iter().map(|m| px(m.centroid_px)).collect(),
            centre: scan
                .centre
                .as_ref()
                .map(|c| px(mosaic.px_from_stage_mm(c.centre_mm)))
                .map_err(Clone::clone),
            fit: scan
                .centre
                .as_ref()
                .ok()
                .map(|c| (c.markers_used, c.rms_um)),
            centre_from_cavity: scan.centre.as_ref().is_ok_and(|c| c.from_cavity),
            cavity: scan.cavity.as_ref().map(|c| {
                let r = c.radius_um / mosaic.um_per_px * scale;
                (px(mosaic.px_from_stage_mm(c.centre_mm)), r as f32)
            }),
            pairs: mosaic.pairs.clone(),
        })
    }

    /// Pairs whose registration was trusted, of all pairs.
    pub fn registered(&self) -> (usize, usize) {
        let n = self.pairs.iter().filter(|p| p.registered).count();
        (n, self.pairs.len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::holder::{HolderCentre, Mosaic};
    use opencv::core::{CV_8U, CV_32F, Mat, Scalar};

    fn scan(cols: i32, centre: Result<HolderCentre, String>) -> HolderScan {
        let image = Mat::new_rows_cols_with_default(cols / 2, cols, CV_32F, Scalar::all(128.0));
        let valid = Mat::new_rows_cols_with_default(cols / 2, cols, CV_8U, Scalar::all(255.0));
        HolderScan {
            mosaic: Mosaic {
                image: image.unwrap(),
                valid: valid.unwrap(),
                origin_mm: [-10.0, -5.0],
                um_per_px: 20.0,
                pairs: Vec::new(),
                placements: Vec::new(),
            },
            markers: Vec::new(),
            cavity: None,
            centre,
        }
    }

    #[test]
    fn a_wide_mosaic_is_scaled_to_640_px_and_the_centre_follows() {
        let centre = HolderCentre {
            centre_mm: [0.0, 0.0],
            markers_used: 7,
            rms_um: 12.5,
            from_cavity: false,
        };
        let view = MosaicView::of(&scan(1280, Ok(centre))).unwrap();
        assert_eq!(view.image.size, [640, 320]);
        assert_eq!(view.um_per_px, 40.0);
        // (0, 0) mm is 10 mm right of and 5 mm below the origin: (500, 250) mosaic px.
        assert_eq!(view.centre, Ok([250.0, 125.0]));
        assert_eq!(view.fit, Some((7, 12.5)));
    }

    #[test]
    fn a_scan_without_centre_keeps_the_reason() {
        let view = MosaicView::of(&scan(400, Err("2 markers".into()))).unwrap();
        assert_eq!(view.image.size, [400, 200]);
        assert_eq!(view.centre, Err("2 markers".into()));
        assert_eq!(view.fit, None);
        assert_eq!(view.registered(), (0, 0));
    }
}
