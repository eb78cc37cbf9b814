//! Region of interest and target choice (seed 001 Fig. 1a-viii): the outcome of a frame.

use opencv::prelude::*;

pub use super::outcome::{NotFoundReason, Outcome};

use super::circles::{Candidate, HoughSettings, hough_circles};
use super::params::YolkParams;
use super::regions::Region;
use super::rim_choice::{RimInputs, choose_by_rim};
use super::search::SearchImage;
use super::step_clock::StepClock;
use super::yolk::{blob_candidates, yolk_contrast};
use crate::vision::error::{CvContext, VisionError};

/// The outcome, every candidate examined and the chosen one.
pub struct Choice {
    /// Target or reason.
    pub outcome: Outcome,
    /// Candidate circles of the examined regions.
    pub candidates: Vec<Candidate>,
    /// The chosen candidate, when found.
    pub chosen: Option<Candidate>,
}

impl Choice {
    pub(super) fn not_found(reason: NotFoundReason, candidates: Vec<Candidate>) -> Self {
        Self {
            outcome: Outcome::NotFound { reason },
            candidates,
            chosen: None,
        }
    }
}

/// Region of interest and target (seed 001 Fig. 1a-viii). The seed takes the largest region
/// and the largest circle in it. With the yolk test, each of the `regions_examined` largest
/// regions offers Hough circles on the yolk map plus blob candidates; those with a yolk
/// contrast of at least `min_yolk_contrast` compete on contrast × radius: the largest
/// *contrasted* circle, so the seed's preference for size survives (a small black eye loses
/// to the larger yolk) while the rim test of the contrast rejects loose circles. Regions hold enough
/// foreground before dilation (`min_region_area_um2`) and not too much (`max_region_fraction`).
///
/// With `rim_fit` (the default), the examined regions' circles compete on their yolk rim
/// instead ([`choose_by_rim`]).
pub fn choose_target(
    regions: &[Region],
    inputs: &RimInputs,
    p: &YolkParams,
    clock: &mut StepClock,
) -> Result<Choice, VisionError> {
    const OP: &str = "target choice";
    let (gray, yolk) = (inputs.gray, inputs.yolk);
    let frame_px = f64::from(gray.rows()) * f64::from(gray.cols());
    let min_area_px = p.min_region_area_px();
    let big: Vec<&Region> = regions
        .iter()
        .filter(|r| f64::from(r.foreground_px) >= min_area_px)
        .collect();
    let fits = |r: &&&Region| f64::from(r.foreground_px) <= p.max_region_fraction * frame_px;
    let examined: Vec<&Region> = big
        .iter()
        .filter(fits)
        .take(p.regions_examined.max(1))
        .copied()
        .collect();
    let region_reason = if big.is_empty() {
        NotFoundReason::NoRegion { min_area_px }
    } else {
        NotFoundReason::RegionTooLarge {
            max_fraction: p.max_region_fraction,
        }
    };
    if examined.is_empty() && !p.rim_fit {
        return Ok(Choice::not_found(region_reason, Vec::new()));
    }
    let [r_min, r_max] = p.hough_radius_range_px();
    let shrink = p.circle_search_shrink();
    let settings = HoughSettings {
        dp: p.hough_dp,
        min_dist_px: (p.hough_min_dist_px.unwrap_or(f64::from(r_min)) / shrink).max(1.0),
        param1: p.hough_param1,
        param2: p.hough_param2,
        radius_px: [
            ((f64::from(r_min) / shrink).floor() as i32).max(1),
            ((f64::from(r_max) / shrink).ceil() as i32).max(2),
        ],
    };
    if p.rim_fit {
        let choice = choose_by_rim(&examined, inputs, &settings, p, clock)?;
        return Ok(match choice.outcome {
            Outcome::NotFound { .. } if examined.is_empty() => {
                Choice::not_found(region_reason, choice.candidates)
            }
            _ => choice,
        });
    }
    let radii = [f64::from(r_min) / shrink, f64::from(r_max) / shrink];
    let search = match yolk {
        Some(source) => SearchImage::new(source.whole_map()?, shrink)?,
        None => SearchImage::new(gray.try_clone().op(OP)?, shrink)?,
    };
    let mut all = Vec::new();
    let mut best: Option<(Candidate, Region)> = None;
    for region in examined {
        let roi = search.roi_of(region.rect());
        let found = if yolk.is_some() {
            let mut found = hough_circles(&search.smoothed, roi, &settings, true)?;
            found.extend(blob_candidates(&search.smoothed, roi, radii)?);
            let mut scored = Vec::with_capacity(found.len());
            for c in found {
                let contrast = yolk_contrast(&search.image, c.center_px, c.radius_px)?;
                scored.push(search.to_frame(Candidate {
                    contrast: Some(contrast),
                    ..c
                }));
            }
            scored
        } else {
            let found = hough_circles(&search.smoothed, roi, &settings, false)?;
            found.into_iter().map(|c| search.to_frame(c)).collect()
        };
        let rank = |c: &Candidate| match c.contrast {
            Some(contrast) if contrast >= p.min_yolk_contrast => contrast * c.radius_px,
            Some(_) => f64::NEG_INFINITY,
            None => c.radius_px,
        };
        for c in &found {
            if rank(c).is_finite() && best.as_ref().is_none_or(|(b, _)| rank(c) > rank(b)) {
                best = Some((*c, *region));
            }
        }
        all.extend(found);
    }
    if let Some((chosen, region)) = best {
        let outcome = Outcome::Found {
            center_px: chosen.center_px,
            radius_px: chosen.radius_px,
            roi: region.bbox,
        };
        return Ok(Choice {
            outcome,
            candidates: all,
            chosen: Some(chosen),
        });
    }
    let best_contrast = all.iter().filter_map(|c| c.contrast).max_by(f64::total_cmp);
    let reason = match best_contrast {
        Some(best_contrast) => NotFoundReason::NoYolk {
            best_contrast,
            min_contrast: p.min_yolk_contrast,
        },
        None => NotFoundReason::NoCircle,
    };
    Ok(Choice::not_found(reason, all))
}
