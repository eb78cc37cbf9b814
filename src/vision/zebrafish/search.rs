//! The window in which the circles of one region are searched (seed 001 Fig. 1a-vii), at a
//! reduced pixel scale (speed step): the region's box plus the yolk test's surround, shrunk by
//! area averaging, with the mapping of candidates back to frame pixels.

use opencv::core::{Mat, Rect, Size};
use opencv::imgproc;
use opencv::prelude::*;

use super::circles::Candidate;
use crate::vision::error::{CvContext, VisionError};

/// A crop of a frame-sized image around a region, shrunk by a factor (seed 001 Fig. 1a-vii).
pub struct SearchWindow {
    /// The crop at the search scale.
    pub image: Mat,
    /// The region's box in `image` pixels.
    pub roi: Rect,
    /// Where the crop lies in the frame, frame px.
    window: Rect,
    /// Frame px per `image` px along x and y (≥ 1).
    scale: [f64; 2],
}

impl SearchWindow {
    /// The window of `roi` grown by `margin_px` on every side (clipped to `frame`): `crop`
    /// gives the image inside it, which is resized by `1 / shrink` with `INTER_AREA` when
    /// `shrink > 1` (each search pixel the mean of the frame pixels it covers).
    pub fn new(
        frame: Size,
        roi: Rect,
        margin_px: i32,
        shrink: f64,
        crop: impl FnOnce(Rect) -> Result<Mat, VisionError>,
    ) -> Result<Self, VisionError> {
        const OP: &str = "circle search window";
        let frame = Rect::new(0, 0, frame.width, frame.height);
        let grown = Rect::new(
            roi.x - margin_px,
            roi.y - margin_px,
            roi.width + 2 * margin_px,
            roi.height + 2 * margin_px,
        );
        let window = grown & frame;
        let crop = crop(window)?;
        let small_size = Size::new(
            ((f64::from(window.width) / shrink).round() as i32).max(1),
            ((f64::from(window.height) / shrink).round() as i32).max(1),
        );
        let mut small = Mat::default();
        if shrink > 1.0 && small_size != window.size() {
            imgproc::resize(&crop, &mut small, small_size, 0.0, 0.0, imgproc::INTER_AREA).op(OP)?;
        } else {
            small = crop;
        }
        let scale = [
            f64::from(window.width) / f64::from(small.cols()),
            f64::from(window.height) / f64::from(small.rows()),
        ];
        let to_small = |from: i32, origin: i32, s: f64| f64::from(from - origin) / s;
        let (x0, y0) = (
            to_small(roi.x, window.x, scale[0]).floor() as i32,
            to_small(roi.y, window.y, scale[1]).floor() as i32,
        );
        let (x1, y1) = (
            to_small(roi.x + roi.width, window.x, scale[0]).ceil() as i32,
            to_small(roi.y + roi.height, window.y, scale[1]).ceil() as i32,
        );
        let inside = Rect::new(0, 0, small.cols(), small.rows());
        let roi = Rect::new(x0, y0, (x1 - x0).max(1), (y1 - y0).max(1)) & inside;
        Ok(Self {
            image: small,
            roi,
            window,
            scale,
        })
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
            center_px: [
                (x + 0.5) * sx - 0.5 + f64::from(self.window.x),
                (y + 0.5) * sy - 0.5 + f64::from(self.window.y),
            ],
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
    fn a_shrunk_window_maps_centres_back_to_the_frame() {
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
        let size = image.size().unwrap();
        let cut = |r: Rect| image.roi(r).op("test crop")?.try_clone().op("test crop");
        let win = SearchWindow::new(size, Rect::new(250, 150, 100, 100), 80, 2.0, cut).unwrap();
        assert_eq!(win.image.size().unwrap(), Size::new(130, 130));
        assert_eq!(win.roi, Rect::new(40, 40, 50, 50));
        let moments = imgproc::moments(&win.image, false).unwrap();
        let centre = [moments.m10 / moments.m00, moments.m01 / moments.m00];
        let c = Candidate {
            center_px: centre,
            radius_px: 20.5,
            source: CandidateSource::Blob,
            contrast: None,
        };
        let back = win.to_frame(c);
        assert!((back.center_px[0] - 301.0).abs() < 0.1, "{back:?}");
        assert!((back.center_px[1] - 201.0).abs() < 0.1, "{back:?}");
        assert_eq!(back.radius_px, 41.0);
        let edge = SearchWindow::new(size, Rect::new(0, 0, 50, 60), 80, 1.0, cut).unwrap();
        assert_eq!(edge.image.size().unwrap(), Size::new(130, 140));
        assert_eq!(edge.roi, Rect::new(0, 0, 50, 60));
    }
}
