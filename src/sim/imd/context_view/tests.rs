//! Unit tests of the context-camera renderer (seed 000 III-A): the cached distortion remap
//! inverts OpenCV's `projectPoints`.

use super::camera::{CameraCache, lens};
use crate::sim::imd::scene::ImdScene;
use opencv::core::{self, Mat, Point2d, Point3d, Vector};
use opencv::prelude::*;
use opencv::{calib3d, imgproc};

/// The cached remap is the inverse of OpenCV's distortion: a frame pixel's canvas pixel,
/// back in ideal coordinates and through `projectPoints`, lands on that frame pixel.
#[test]
fn distortion_map_inverts_project_points() {
    let scene = ImdScene::default();
    for truth in &scene.cameras {
        let cache = CameraCache::new(truth).unwrap();
        let (mut fx, mut fy) = (Mat::default(), Mat::default());
        let (m1, m2) = &cache.map;
        imgproc::convert_maps(m1, m2, &mut fx, &mut fy, core::CV_32FC1, false).unwrap();
        let c = &truth.intrinsics;
        let (k, dist) = lens(c).unwrap();
        let pixels: Vec<(i32, i32)> = (0..c.height as i32)
            .step_by(53)
            .flat_map(|v| (0..c.width as i32).step_by(71).map(move |u| (u, v)))
            .collect();
        let rays: Vector<Point3d> = pixels
            .iter()
            .map(|&(u, v)| {
                let x = f64::from(*fx.at_2d::<f32>(v, u).unwrap()) + cache.offset[0];
                let y = f64::from(*fy.at_2d::<f32>(v, u).unwrap()) + cache.offset[1];
                Point3d::new((x - c.cx) / c.fx, (y - c.cy) / c.fy, 1.0)
            })
            .collect();
        let zero = Mat::from_slice(&[0.0f64; 3]).unwrap();
        let mut back = Vector::<Point2d>::new();
        calib3d::project_points_def(&rays, &zero, &zero, &k, &dist, &mut back).unwrap();
        for (&(u, v), p) in pixels.iter().zip(back.iter()) {
            let err = (p.x - f64::from(u)).hypot(p.y - f64::from(v));
            assert!(
                err < 0.05,
                "{}: pixel ({u}, {v}) maps back {err:.3} px off",
                c.name
            );
        }
    }
}
