//! The whole pipeline of seed 001 Fig. 1a (i → viii) and Fig. 6's "visual processing program":
//! colour frame in, yolk (larva) or embryo centre out, with every step image.

use opencv::core::{Mat, Rect, Size};
use opencv::imgproc;
use opencv::prelude::*;

use super::background::{
    BackgroundRule, BackgroundSource, Polarity, contrast_image, decide_polarity,
};
use super::circles::Candidate;
use super::gray::{as_bgr8, mean_gray};
use super::morphology::{excessive_dilation, low_pass_filter};
use super::params::YolkParams;
use super::regions::{Region, particle_analysis};
use super::render::{histogram_plot, result_overlay};
use super::rim_choice::RimInputs;
use super::step_clock::{StepClock, StepTimes};
use super::target::{Choice, Outcome, choose_target};
use super::threshold::{ThresholdMode, binarize, choose_threshold, clamp_to_noise};
use super::walls::{WallRules, reject_walls};
use super::yolk_map::YolkMapSource;
use crate::vision::error::{CvContext, VisionError};

/// The image of every step, for the UI's step windows (seed 001 Fig. 1a-ii … viii).
#[derive(Debug)]
pub struct StepImages {
    /// Mean gray, eq. 1 (Fig. 1a-ii).
    pub gray: Mat,
    /// The specimen-bright image that is thresholded (flattened and/or inverted gray).
    pub contrast: Mat,
    /// Histogram plot with the threshold line (Fig. 1a-iii).
    pub histogram: Mat,
    /// Binary image, pixels `> K` (Fig. 1a-iv).
    pub binary: Mat,
    /// After the low-pass filter (Fig. 1a-v).
    pub filtered: Mat,
    /// After wall rejection, when enabled.
    pub walls_removed: Option<Mat>,
    /// After the excessive dilation (Fig. 1a-vi).
    pub dilated: Mat,
    /// The yolk map scored by the yolk test, when enabled.
    pub yolk_map: Option<Mat>,
    /// Colour frame with regions, ROI, circles and the target (Fig. 1a-viii), drawn on the
    /// frame itself.
    pub result: Mat,
}

/// Everything one frame gave (seed 001 Fig. 1a).
#[derive(Debug)]
pub struct YolkDetection {
    /// Target or reason.
    pub outcome: Outcome,
    /// The threshold `K` applied to the contrast image (eq. 9, then kept within the noise band
    /// when flattening).
    pub threshold: u8,
    /// The polarity applied: the configured one, or the one [`decide_polarity`] chose.
    pub polarity_used: Polarity,
    /// Particles of the dilated image, largest first (Fig. 1a-vii).
    pub regions: Vec<Region>,
    /// Candidate circles of the examined regions (Fig. 1a-vii, blue).
    pub candidates: Vec<Candidate>,
    /// The chosen circle (Fig. 1a-viii, green), when found.
    pub chosen: Option<Candidate>,
    /// Step images at the frame's size; `None` from [`detect_yolk_fast`].
    pub steps: Option<StepImages>,
    /// How long each step took on this frame.
    pub times: StepTimes,
}

/// Finds the yolk (larva) or embryo centre and renders every step image (seed 001 Fig. 1a).
pub fn detect_yolk(frame: &Mat, params: &YolkParams) -> Result<YolkDetection, VisionError> {
    run(frame, params, true)
}

/// [`detect_yolk`] without the histogram plot and overlay, for batch runs (seed 001 Fig. 6).
pub fn detect_yolk_fast(frame: &Mat, params: &YolkParams) -> Result<YolkDetection, VisionError> {
    run(frame, params, false)
}

/// Runs the pipeline at the working scale `p.work_um_per_px`: a finer frame is first shrunk by
/// area averaging, and every position, radius and area is mapped back to frame pixels, every
/// step image enlarged to the frame's size, and the result overlay drawn on the frame itself.
fn run(frame: &Mat, p: &YolkParams, render: bool) -> Result<YolkDetection, VisionError> {
    let op = "yolk detection";
    p.validate()
        .map_err(|reason| VisionError::InvalidParams { op, reason })?;
    let mut clock = StepClock::start();
    let shrink = p.um_per_px / p.work_um_per_px;
    let mut d = if shrink >= 1.0 || shrink.is_nan() || frame.cols() < 2 {
        run_at_scale(frame, p, render, clock)?
    } else {
        let mut small = Mat::default();
        imgproc::resize(
            frame,
            &mut small,
            Size::new(0, 0),
            shrink,
            shrink,
            imgproc::INTER_AREA,
        )
        .op("shrink to the working scale")?;
        clock.lap("shrink to the working scale");
        let up = f64::from(frame.cols()) / f64::from(small.cols().max(1));
        let working = YolkParams {
            um_per_px: p.um_per_px * up,
            expected_center_px: p
                .expected_center_px
                .map(|c| c.map(|v| (v + 0.5) / up - 0.5)),
            ..p.clone()
        };
        let mut d = run_at_scale(&small, &working, render, clock)?;
        d.scale_to_frame(up, frame.size().op(op)?)?;
        d
    };
    if let Some(steps) = &mut d.steps {
        let roi = match &d.outcome {
            Outcome::Found {
                roi: [x, y, w, h], ..
            } => Some(Rect::new(*x, *y, *w, *h)),
            Outcome::NotFound { .. } => None,
        };
        let bgr = as_bgr8(frame)?;
        steps.result = result_overlay(&bgr, &d.regions, roi, &d.candidates, d.chosen.as_ref())?;
    }
    Ok(d)
}

impl YolkDetection {
    /// Map every position, radius and area found at a working scale back to the frame
    /// (`up` frame px per working px), and enlarge the step images to `frame`.
    fn scale_to_frame(&mut self, up: f64, frame: Size) -> Result<(), VisionError> {
        let px = |v: i32| (f64::from(v) * up).round() as i32;
        let circle = |c: &mut Candidate| {
            c.center_px = c.center_px.map(|v| (v + 0.5) * up - 0.5);
            c.radius_px *= up;
        };
        if let Outcome::Found {
            center_px,
            radius_px,
            roi,
        } = &mut self.outcome
        {
            *center_px = center_px.map(|c| (c + 0.5) * up - 0.5);
            *radius_px *= up;
            *roi = roi.map(px);
        }
        self.candidates.iter_mut().for_each(circle);
        self.chosen.iter_mut().for_each(circle);
        for r in &mut self.regions {
            r.bbox = r.bbox.map(px);
            r.area_px = (f64::from(r.area_px) * up * up).round() as i32;
            r.foreground_px = (f64::from(r.foreground_px) * up * up).round() as i32;
        }
        if let Some(steps) = &mut self.steps {
            steps.enlarge_to(frame)?;
        }
        Ok(())
    }
}

impl StepImages {
    /// Every image but the histogram enlarged to `frame` (nearest neighbour: binaries stay
    /// 0/255, and each working pixel shows as the block of frame pixels it stands for).
    fn enlarge_to(&mut self, frame: Size) -> Result<(), VisionError> {
        let enlarge = |image: &mut Mat| -> Result<(), VisionError> {
            let mut out = Mat::default();
            imgproc::resize(&*image, &mut out, frame, 0.0, 0.0, imgproc::INTER_NEAREST)
                .op("step images at the frame's size")?;
            *image = out;
            Ok(())
        };
        for image in [
            &mut self.gray,
            &mut self.contrast,
            &mut self.binary,
            &mut self.filtered,
            &mut self.dilated,
        ] {
            enlarge(image)?;
        }
        for image in [&mut self.walls_removed, &mut self.yolk_map]
            .into_iter()
            .flatten()
        {
            enlarge(image)?;
        }
        Ok(())
    }
}

fn run_at_scale(
    frame: &Mat,
    p: &YolkParams,
    render: bool,
    mut clock: StepClock,
) -> Result<YolkDetection, VisionError> {
    let bgr = as_bgr8(frame)?;
    let gray = mean_gray(&bgr)?;
    clock.lap("mean gray (eq. 1)");
    let px = |um: f64| um / p.um_per_px;
    let window = (px(p.flatten_window_um), px(p.flatten_sigma_um));
    let source = BackgroundSource::new(&gray, window.0, window.1)?;
    let background = |rule| source.estimate(rule);
    let (polarity, estimated) = match p.polarity {
        Polarity::Auto => {
            let bg = background(BackgroundRule::Median)?;
            (decide_polarity(&gray, &bg, p.noise_floor_sigmas)?, Some(bg))
        }
        chosen => (chosen, None),
    };
    clock.lap("polarity (median background)");
    let envelope = match polarity {
        Polarity::BrightSpecimen => BackgroundRule::DarkEnvelope,
        _ => BackgroundRule::BrightEnvelope,
    };
    let dark = polarity == Polarity::DarkSpecimen;
    let median_contrast = |estimated: Option<Mat>| {
        let median_bg = match (p.flatten, estimated) {
            (false, _) => None,
            (true, Some(bg)) => Some(bg),
            (true, None) => Some(background(BackgroundRule::Median)?),
        };
        contrast_image(&gray, median_bg.as_ref(), dark)
    };
    // The envelope-flattened image is thresholded; the rim follows the median-flattened one,
    // made only when the rim step runs.
    let (contrast, rim_contrast) = if p.flatten && p.flatten_envelope {
        let thresholded = contrast_image(&gray, Some(&background(envelope)?), dark)?;
        let rim = p.rim_fit.then(|| median_contrast(estimated)).transpose()?;
        (thresholded, rim)
    } else {
        (median_contrast(estimated)?, None)
    };
    clock.lap("flattening");
    let flattened = p.flatten;
    let hist = contrast.histogram;
    let mut k = choose_threshold(&hist, p.threshold);
    if flattened && !matches!(p.threshold, ThresholdMode::Fixed(_)) {
        let sigmas = [p.noise_floor_sigmas, p.threshold_ceiling_sigmas];
        k = clamp_to_noise(k, contrast.noise_sigma, sigmas);
    }
    let binary = binarize(&contrast.image, k)?;
    clock.lap("threshold (eq. 2-9)");
    let filtered = low_pass_filter(&binary, p.filter_kernel_px)?;
    clock.lap("low-pass filter (Fig. 1a-v)");
    let walls_removed = if p.reject_walls {
        let rules = WallRules {
            min_length_px: px(p.wall_length_um),
            core_diameter_px: (0.5 * px(p.yolk_diameter_um[0])).round() as i32,
            border_fraction: p.wall_border_fraction,
            opening_shrink: (p.wall_opening_um_per_px / p.um_per_px).max(1.0),
        };
        Some(reject_walls(&filtered, rules)?.0)
    } else {
        None
    };
    clock.lap("wall rejection");
    let cleaned = walls_removed.as_ref().unwrap_or(&filtered);
    let (side, times) = (p.dilation_kernel_px, p.dilation_iterations);
    let dilated = excessive_dilation(cleaned, side, times, p.dilation_mode)?;
    clock.lap("excessive dilation (eq. 10-11)");
    let regions = particle_analysis(&dilated, cleaned)?;
    clock.lap("particle analysis (Fig. 1a-vii)");
    let yolk = if p.yolk_test {
        let (w, step) = (p.chroma_weight, p.tint_sample_step);
        Some(YolkMapSource::new(&bgr, &contrast.image, w, step)?)
    } else {
        None
    };
    clock.lap("yolk map tint");
    let Choice {
        outcome,
        candidates,
        chosen,
    } = choose_target(
        &regions,
        &RimInputs {
            gray: &gray,
            rim_source: &rim_contrast.as_ref().unwrap_or(&contrast).image,
            specimen_is_dark: false,
            yolk: yolk.as_ref(),
            foreground: &filtered,
        },
        p,
        &mut clock,
    )?;
    clock.lap("yolk test, rim fit and target (Fig. 1a-viii)");
    let steps = if render {
        let yolk_map = yolk.as_ref().map(YolkMapSource::whole_map).transpose()?;
        Some(StepImages {
            histogram: histogram_plot(&hist, k)?,
            result: Mat::default(),
            gray,
            contrast: contrast.image,
            binary,
            filtered,
            walls_removed,
            dilated,
            yolk_map,
        })
    } else {
        None
    };
    if render {
        clock.lap("step images");
    }
    Ok(YolkDetection {
        outcome,
        threshold: k,
        polarity_used: polarity,
        regions,
        candidates,
        chosen,
        steps,
        times: clock.finish(),
    })
}
