//! Target choice by the yolk rim (robustness step after seed 001 Fig. 1a-vii/viii, issue 11):
//! the circles of every examined region compete on how well they follow a yolk edge
//! ([`RimImage::score`]), the specimen nearest the expected centre wins among near-equals, and
//! the winner is refitted to its edge. Refusals: an opaque (black) disc, or no round edge.

use opencv::core::{Mat, Rect};
use opencv::prelude::*;

use super::circles::{Candidate, CandidateSource, HoughSettings, hough_circles};
use super::outcome::{NotFoundReason, Outcome};
use super::params::YolkParams;
use super::regions::Region;
use super::rim::{RimImage, RimScore};
use super::search::SearchImage;
use super::step_clock::StepClock;
use super::target::Choice;
use super::yolk::{blob_candidates, yolk_contrast};
use super::yolk_map::YolkMapSource;
use crate::vision::error::{CvContext, VisionError};

const OP: &str = "target choice (yolk rim)";

/// The frame-wide images the candidates of every region are searched and tested in, at the
/// circle search's scale.
struct Search {
    contrast: SearchImage,
    rim: RimImage,
    yolk: Option<SearchImage>,
}

/// A candidate in search pixels, with its rim score and the box of the region it came from.
struct Scored {
    roi: [i32; 4],
    local: Candidate,
    frame: Candidate,
    score: RimScore,
}

/// The images the rim choice works on, at the working scale.
pub struct RimInputs<'a> {
    /// Mean gray (eq. 1), for the opacity test.
    pub gray: &'a Mat,
    /// The image whose edges the rim follows: the mean gray (slow illumination gradients do
    /// not move a steep edge, and flattening against neighbours that fill the frame would).
    pub rim_source: &'a Mat,
    /// Bright-field polarity: the specimen is darker than its surround.
    pub specimen_is_dark: bool,
    /// The yolk map, when the yolk test is on.
    pub yolk: Option<&'a YolkMapSource<'a>>,
    /// The binary after the low-pass filter (eq. 10, before wall rejection): the specimen.
    pub foreground: &'a Mat,
}

/// Chooses the target among the circles of `examined` regions, and of a window of
/// `expected_window_um` around the expected centre (so a specimen whose chorion touches its
/// neighbours, which wall rejection removes with them, is still searched), by their yolk rim:
/// HoughCircles on the contrast image with a low vote threshold (`rim_hough_votes`, the
/// `rim_candidates` most voted per region) plus, with the yolk test, the seed's circles on the
/// yolk map and the blob candidates. A candidate's inner disc must be at least
/// `min_foreground_fraction` specimen (the thresholded binary), and with the yolk test have
/// `min_yolk_contrast`. The strongest rim wins, unless a
/// rival specimen (centre farther than the largest yolk radius) scores at least
/// `rival_fraction` of it and lies nearer the expected centre (`expected_center_px`, or the
/// frame centre: the groove or well the stage brought under the camera).
pub fn choose_by_rim(
    examined: &[&Region],
    inputs: &RimInputs,
    seed_settings: &HoughSettings,
    p: &YolkParams,
    clock: &mut StepClock,
) -> Result<Choice, VisionError> {
    let [r_min, r_max] = p.hough_radius_range_px();
    let shrink = p.circle_search_shrink();
    let radii = [f64::from(r_min) / shrink, f64::from(r_max) / shrink];
    let rim_settings = HoughSettings {
        dp: 1.0,
        min_dist_px: 3.0,
        param2: p.rim_hough_votes,
        ..*seed_settings
    };
    let distance = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
    let frame = inputs.rim_source.size().op(OP)?;
    let sigma_px = p.rim_smooth_um / (p.um_per_px * shrink);
    let expected = p.expected_center_px.unwrap_or([
        0.5 * f64::from(frame.width - 1),
        0.5 * f64::from(frame.height - 1),
    ]);
    let half = (0.5 * p.expected_window_um / p.um_per_px).round() as i32;
    let around_expected = Region {
        bbox: [
            expected[0].round() as i32 - half,
            expected[1].round() as i32 - half,
            2 * half + 1,
            2 * half + 1,
        ],
        area_px: 0,
        foreground_px: 0,
    };
    let contrast = SearchImage::new(inputs.rim_source.try_clone().op(OP)?, shrink)?;
    let search = Search {
        rim: RimImage::new(&contrast.image, sigma_px, inputs.specimen_is_dark)?,
        yolk: match inputs.yolk {
            Some(source) => Some(SearchImage::new(source.whole_map()?, shrink)?),
            None => None,
        },
        contrast,
    };
    clock.lap("search images: shrink, rim gradient, yolk map");
    let mut scored: Vec<Scored> = Vec::new();
    for region in examined.iter().copied().chain([&around_expected]) {
        let roi = search.contrast.roi_of(region.rect());
        let mut found = if p.rim_candidates > 0 {
            let mut rim = hough_circles(&search.contrast.smoothed, roi, &rim_settings, true)?;
            rim.truncate(p.rim_candidates);
            rim
        } else {
            Vec::new()
        };
        clock.lap("rim candidates (HoughCircles, low votes)");
        if let Some(yolk) = &search.yolk {
            found.extend(hough_circles(&yolk.smoothed, roi, seed_settings, true)?);
            clock.lap("yolk-map circles (HoughCircles)");
            found.extend(blob_candidates(&yolk.smoothed, roi, radii)?);
            clock.lap("blob candidates");
        }
        let frame_roi = region.rect() & Rect::new(0, 0, frame.width, frame.height);
        for local in found {
            // Regions overlap (the expected window holds the specimens of the regions
            // around it), and a circle found twice is scored once.
            let seen = |s: &Scored| {
                distance(s.local.center_px, local.center_px) <= SAME_CIRCLE_PX
                    && (s.local.radius_px - local.radius_px).abs() <= SAME_CIRCLE_PX
            };
            if scored.iter().any(seen) {
                continue;
            }
            let frame_circle = search.contrast.to_frame(local);
            let specimen = disc_fraction(
                inputs.foreground,
                frame_circle.center_px,
                0.8 * frame_circle.radius_px,
                SPECIMEN_SAMPLES,
                |v| v > 0,
            )?;
            if specimen < p.min_foreground_fraction {
                continue;
            }
            scored.push(Scored {
                roi: [frame_roi.x, frame_roi.y, frame_roi.width, frame_roi.height],
                frame: frame_circle,
                score: search.rim.score(local.center_px, local.radius_px),
                local,
            });
        }
        clock.lap("candidate checks (specimen disc, rim score)");
    }
    // The yolk test is the costly part of a candidate's check (a dozen masked means), so it
    // runs in order of rim strength and only as far as the choice needs: up to the strongest
    // rim that passes it, then over the rivals within `rival_fraction` of that rim.
    scored.sort_by(|a, b| b.score.strength.total_cmp(&a.score.strength));
    let eligible = |s: &Scored| {
        s.local
            .contrast
            .is_none_or(|contrast| contrast >= p.min_yolk_contrast)
    };
    let mut best = None;
    for (i, s) in scored.iter_mut().enumerate() {
        test_yolk(s, &search)?;
        if eligible(s) {
            best = Some(i);
            break;
        }
    }
    let candidates: Vec<Candidate> = scored.iter().map(|s| s.frame).collect();
    let Some(best) = best else {
        return Ok(Choice::not_found(
            no_yolk_reason(&candidates, p),
            candidates,
        ));
    };
    let floor = p.rival_fraction * scored[best].score.strength;
    let rivals = scored[best + 1..]
        .iter_mut()
        .take_while(|s| s.score.strength >= floor);
    for s in rivals {
        test_yolk(s, &search)?;
    }
    let candidates: Vec<Candidate> = scored.iter().map(|s| s.frame).collect();
    let best = &scored[best];
    let chosen = scored
        .iter()
        .filter(|s| s.score.strength >= floor && eligible(s))
        .filter(|s| {
            std::ptr::eq(*s, best)
                || distance(s.frame.center_px, best.frame.center_px) > f64::from(r_max)
        })
        .min_by(|a, b| {
            distance(a.frame.center_px, expected).total_cmp(&distance(b.frame.center_px, expected))
        })
        .unwrap_or(best);
    settle(chosen, &search, inputs.gray, candidates, p)
}

/// The yolk test of seed 001's yolk map (`yolk_contrast`) for `s`, when the yolk test is on;
/// recorded on the candidate.
fn test_yolk(s: &mut Scored, search: &Search) -> Result<(), VisionError> {
    if let Some(yolk) = &search.yolk {
        let contrast = yolk_contrast(&yolk.image, s.local.center_px, s.local.radius_px)?;
        s.local.contrast = Some(contrast);
        s.frame.contrast = Some(contrast);
    }
    Ok(())
}

/// Refits the chosen circle to its rim, then refuses it when black inside or without a round
/// edge; otherwise the target.
fn settle(
    chosen: &Scored,
    search: &Search,
    gray: &Mat,
    candidates: Vec<Candidate>,
    p: &YolkParams,
) -> Result<Choice, VisionError> {
    let (center, radius) = search
        .rim
        .fit(chosen.local.center_px, chosen.local.radius_px)
        .unwrap_or((chosen.local.center_px, chosen.local.radius_px));
    let contrast = match &search.yolk {
        Some(yolk) => Some(yolk_contrast(&yolk.image, center, radius)?),
        None => None,
    };
    let fitted = search.contrast.to_frame(Candidate {
        center_px: center,
        radius_px: radius,
        source: CandidateSource::RimFit,
        contrast,
    });
    let coverage = search.rim.score(center, radius).coverage;
    if coverage < p.min_rim_coverage {
        let reason = NotFoundReason::NoRoundEdge {
            coverage,
            min_coverage: p.min_rim_coverage,
        };
        return Ok(Choice::not_found(reason, candidates));
    }
    let black = f64::from(p.black_level);
    let black_fraction = disc_fraction(
        gray,
        fitted.center_px,
        0.8 * fitted.radius_px,
        f64::INFINITY,
        |v| f64::from(v) <= black,
    )?;
    if black_fraction >= p.max_black_fraction {
        let reason = NotFoundReason::Opaque { black_fraction };
        return Ok(Choice::not_found(reason, candidates));
    }
    Ok(Choice {
        outcome: Outcome::Found {
            center_px: fitted.center_px,
            radius_px: fitted.radius_px,
            roi: chosen.roi,
        },
        candidates,
        chosen: Some(fitted),
    })
}

/// Two candidates whose centres and radii agree to this many search px are the same circle.
const SAME_CIRCLE_PX: f64 = 0.5;

/// Samples per axis of the specimen disc test: the disc's foreground fraction is counted on
/// a grid of about this many points across its diameter (speed step, issue 13: a few hundred
/// pixels decide a fraction compared with 0.25 as well as tens of thousands).
const SPECIMEN_SAMPLES: f64 = 20.0;

/// Fraction of the disc (`center`, `radius`, frame px; the part inside the 8-bit `image`)
/// where `holds` is true of the pixel, counted on a grid of about `samples` points across the
/// diameter (`f64::INFINITY`: every pixel).
fn disc_fraction(
    image: &Mat,
    center: [f64; 2],
    radius: f64,
    samples: f64,
    holds: impl Fn(u8) -> bool,
) -> Result<f64, VisionError> {
    let r = radius.ceil() as i32;
    let (cx, cy) = (center[0].round() as i32, center[1].round() as i32);
    let step = ((2.0 * f64::from(r) / samples).floor() as usize).max(1);
    let (mut inside, mut true_there) = (0u32, 0u32);
    for y in (cy - r..=cy + r).step_by(step) {
        if !(0..image.rows()).contains(&y) {
            continue;
        }
        let row = image.at_row::<u8>(y).op(OP)?;
        for x in (cx - r..=cx + r).step_by(step) {
            let (dx, dy) = (x - cx, y - cy);
            if dx * dx + dy * dy > r * r {
                continue;
            }
            if let Some(&v) = usize::try_from(x).ok().and_then(|x| row.get(x)) {
                inside += 1;
                true_there += u32::from(holds(v));
            }
        }
    }
    Ok(if inside == 0 {
        0.0
    } else {
        f64::from(true_there) / f64::from(inside)
    })
}

fn no_yolk_reason(candidates: &[Candidate], p: &YolkParams) -> NotFoundReason {
    match candidates
        .iter()
        .filter_map(|c| c.contrast)
        .max_by(f64::total_cmp)
    {
        Some(best_contrast) => NotFoundReason::NoYolk {
            best_contrast,
            min_contrast: p.min_yolk_contrast,
        },
        None => NotFoundReason::NoCircle,
    }
}
