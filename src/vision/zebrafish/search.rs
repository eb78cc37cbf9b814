//! The image the circles are searched in (seed 001 Fig. 1a-vii), at the circle search's pixel
//! scale: a working-scale image shrunk once per frame by area averaging when the search is
//! coarser, each region's box mapped into it, and candidates mapped back (speed step: every
//! region is searched in the same frame-wide images, so overlapping regions are not
//! smoothed, shrunk and differentiated once each).

use opencv::core::{Mat, Rect, Size};
use opencv::imgproc;
use opencv::prelude::*;

use super::circles::{Candidate, smooth};
use crate::vision::error::{CvContext, VisionError};

/// A frame-sized image at the circle search's scale (seed 001 Fig. 1a-vii).
pub struct SearchImage {
    /// The image at the search scale.
    pub image: Mat,
    /// `image` after the Gaussian of [`smooth`], for HoughCircles and the blob search.
    pub smoothed: Mat,
    /// Frame px per `image` px along x and y (≥ 1).
    scale: [f64; 2],
}

impl SearchImage {
    /// `frame_image` resized by `1 / shrink` with `INTER_AREA` when `shrink > 1` (each search
    /// pixel the mean of the frame pixels it covers), else as it is, and smoothed once for
    /// every region's search.
    pub fn new(frame_image: Mat, shrink: f64) -> Result<Self, VisionError> {
        const OP: &str = "circle search image";
        let frame = frame_image.size().op(OP)?;
        let small_size = Size::new(
            ((f64::from(frame.width) / shrink).round() as i32).max(1),
            ((f64::from(frame.height) / shrink).round() as i32).max(1),
        );
        let image = if shrink > 1.0 && small_size != frame {
            let mut small = Mat::default();
            imgproc::resize(
                &frame_image,
                &mut small,
                small_size,
                0.0,
                0.0,
                imgproc::INTER_AREA,
            )
            .op(OP)?;
            small
        } else {
            frame_image
        };
        let scale = [
            f64::from(frame.width) / f64::from(image.cols().max(1)),
            f64::from(frame.height) / f64::from(image.rows().max(1)),
        ];
        Ok(Self {
            smoothed: smooth(&image, OP)?,
            image,
            scale,
        })
    }

    /// A region's box (frame px) in `image` px, grown to whole search pixels and clipped to
    /// the image.
    pub fn roi_of(&self, region: Rect) -> Rect {
        let [sx, sy] = self.scale;
        let (x0, y0) = (
            (f64::from(region.x) / sx).floor() as i32,
            (f64::from(region.y) / sy).floor() as i32,
        );
        let (x1, y1) = (
            (f64::from(region.x + region.width) / sx).ceil() as i32,
            (f64::from(region.y + region.height) / sy).ceil() as i32,
        );
        let inside = Rect::new(0, 0, self.image.cols(), self.image.rows());
        Rect::new(x0, y0, (x1 - x0).max(1), (y1 - y0).max(1)) & inside
    }

    /// Mean frame px per search px, for scaling radii.
    pub fn shrink(&self) -> f64 {
        0.5 * (self.scale[0] + self.scale[1])
    }

    /// A candidate found in `image` pixels, in frame pixels: pixel centres map to the centre
    /// of the frame pixels they average.
    pub fn to_frame(&self, c: Candidate) -> Candidate {
        let [x, y] = c.center_px;
        let [sx, sy] = self.scale;
        Candidate {
            center_px: [(x + 0.5) * sx - 0.5, (y + 0.5) * sy - 0.5],
            radius_px: c.radius_px * self.shrink(),
            ..c
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::zebrafish::circles::CandidateSource;
    use opencv::core::{CV_8UC1, Point, Scalar};

    #[test]
    fn a_shrunk_image_maps_boxes_in_and_centres_back_to_the_frame() {
        let mut image =
            Mat::new_rows_cols_with_default(400, 600, CV_8UC1, Scalar::all(0.0)).unwrap();
        let white = Scalar::all(255.0);
        imgproc::circle(
            &mut image,
            Point::new(301, 201),
            41,
            white,
            -1,
            imgproc::LINE_8,
            0,
        )
        .unwrap();
        let search = SearchImage::new(image.clone(), 2.0).unwrap();
        assert_eq!(search.image.size().unwrap(), Size::new(300, 200));
        assert_eq!(
            search.roi_of(Rect::new(251, 151, 99, 99)),
            Rect::new(125, 75, 50, 50)
        );
        assert_eq!(
            search.roi_of(Rect::new(-20, 350, 100, 100)),
            Rect::new(0, 175, 40, 25),
            "clipped to the image"
        );
        let moments = imgproc::moments(&search.image, false).unwrap();
        let centre = [moments.m10 / moments.m00, moments.m01 / moments.m00];
        let c = Candidate {
            center_px: centre,
            radius_px: 20.5,
            source: CandidateSource::Blob,
            contrast: None,
        };
        let back = search.to_frame(c);
        assert!((back.center_px[0] - 301.0).abs() < 0.1, "{back:?}");
        assert!((back.center_px[1] - 201.0).abs() < 0.1, "{back:?}");
        assert_eq!(back.radius_px, 41.0);
        let same = SearchImage::new(image, 1.0).unwrap();
        assert_eq!(same.image.size().unwrap(), Size::new(600, 400));
        assert_eq!(same.to_frame(c).center_px, centre);
    }
}
