//! ArUco marker detection with sub-pixel corner refinement (seed 000 III-A "Sensing
//! configuration"; issue 6 item 2), on OpenCV 4.6's contrib `aruco` module.

use super::edge_refine::{GrayView, refine_corners};
use crate::vision::error::{CvContext, VisionError};
use nalgebra::Point2;
use opencv::core::{Mat, Ptr, Vector};
use opencv::prelude::*;
use opencv::{aruco, core, imgproc};

/// One detected marker: its id and four corners in px, in OpenCV's order (top-left, top-right,
/// bottom-right, bottom-left of the printed marker).
#[derive(Clone, Debug, PartialEq)]
pub struct MarkerObservation {
    /// ArUco id.
    pub id: i32,
    /// Corner pixels, sub-pixel refined.
    pub corners_px: [Point2<f64>; 4],
}

impl MarkerObservation {
    /// The mean of the four corners in px.
    pub fn centre_px(&self) -> Point2<f64> {
        let sum = self
            .corners_px
            .iter()
            .fold(nalgebra::Vector2::zeros(), |s, p| s + p.coords);
        Point2::from(sum / 4.0)
    }
}

use aruco::PREDEFINED_DICTIONARY_NAME as Dict;

const NAMES: [(&str, Dict); 8] = [
    ("DICT_4X4_50", Dict::DICT_4X4_50),
    ("DICT_4X4_100", Dict::DICT_4X4_100),
    ("DICT_4X4_250", Dict::DICT_4X4_250),
    ("DICT_5X5_50", Dict::DICT_5X5_50),
    ("DICT_5X5_100", Dict::DICT_5X5_100),
    ("DICT_6X6_50", Dict::DICT_6X6_50),
    ("DICT_6X6_250", Dict::DICT_6X6_250),
    ("DICT_ARUCO_ORIGINAL", Dict::DICT_ARUCO_ORIGINAL),
];

/// OpenCV's predefined dictionary called `name` (`DICT_4X4_50`, …).
pub fn dictionary_by_name(name: &str) -> Result<Ptr<aruco::Dictionary>, VisionError> {
    let Some((_, which)) = NAMES.iter().find(|(n, _)| *n == name) else {
        let known: Vec<&str> = NAMES.iter().map(|(n, _)| *n).collect();
        return Err(VisionError::InvalidParams {
            op: "ArUco dictionary",
            reason: format!("unknown dictionary {name:?}; known: {}", known.join(", ")),
        });
    };
    aruco::get_predefined_dictionary(*which).op("ArUco dictionary")
}

/// An ArUco detector: the dictionary and detector parameters with sub-pixel corner refinement.
pub struct MarkerDetector {
    dictionary: Ptr<aruco::Dictionary>,
    parameters: Ptr<aruco::DetectorParameters>,
}

impl MarkerDetector {
    /// A detector for the dictionary called `dictionary`. OpenCV finds the markers (no corner
    /// refinement of its own); the corners are then refined to sub-pixel on the markers' outer
    /// edges ([`super::edge_refine`]), which stays accurate on small markers where a corner
    /// window would reach the inner bits.
    pub fn new(dictionary: &str) -> Result<Self, VisionError> {
        const OP: &str = "ArUco detector parameters";
        let dictionary = dictionary_by_name(dictionary)?;
        let mut parameters = aruco::DetectorParameters::create().op(OP)?;
        parameters
            .set_corner_refinement_method(aruco::CornerRefineMethod::CORNER_REFINE_NONE as i32);
        Ok(Self {
            dictionary,
            parameters,
        })
    }

    /// The markers found in `image` (8-bit gray or BGR), sorted by id.
    pub fn detect(&self, image: &Mat) -> Result<Vec<MarkerObservation>, VisionError> {
        const OP: &str = "ArUco detection";
        if image.empty() {
            return Err(VisionError::InvalidImage {
                op: OP,
                reason: "empty image".into(),
            });
        }
        let gray = if image.channels() == 3 {
            let mut gray = Mat::default();
            imgproc::cvt_color_def(image, &mut gray, imgproc::COLOR_BGR2GRAY).op(OP)?;
            gray
        } else {
            image.clone()
        };
        let mut corners: Vector<Vector<core::Point2f>> = Vector::new();
        let mut ids: Vector<i32> = Vector::new();
        let mut rejected: Vector<Vector<core::Point2f>> = Vector::new();
        aruco::detect_markers(
            &gray,
            &self.dictionary,
            &mut corners,
            &mut ids,
            &self.parameters,
            &mut rejected,
        )
        .op(OP)?;
        let gray = if gray.is_continuous() {
            gray
        } else {
            gray.try_clone().op(OP)?
        };
        let view = GrayView {
            data: gray.data_bytes().op(OP)?,
            width: gray.cols() as usize,
            height: gray.rows() as usize,
        };
        let mut found: Vec<MarkerObservation> = ids
            .iter()
            .zip(corners.iter())
            .filter(|(_, c)| c.len() == 4)
            .map(|(id, c)| MarkerObservation {
                id,
                corners_px: refine_corners(
                    &view,
                    std::array::from_fn(|k| {
                        let p = c.get(k).unwrap_or_default();
                        Point2::new(f64::from(p.x), f64::from(p.y))
                    }),
                ),
            })
            .collect();
        found.sort_by_key(|m| m.id);
        found.dedup_by_key(|m| m.id);
        Ok(found)
    }

    /// The marker image of `id`, `side_px` wide, with its one-bit black border (as
    /// `aruco::drawMarker` draws it; 8-bit gray, white bits on black).
    pub fn marker_image(&self, id: i32, side_px: i32) -> Result<Mat, VisionError> {
        let mut img = Mat::default();
        aruco::draw_marker(&self.dictionary, id, side_px, &mut img, 1).op("ArUco marker image")?;
        Ok(img)
    }
}
