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
use super::search::SearchWindow;
use super::step_clock::StepClock;
use super::target::Choice;
use super::yolk::{blob_candidates, yolk_contrast};
use super::yolk_map::YolkMapSource;
use crate::vision::error::{CvContext, VisionError};

const OP: &str = "target choice (yolk rim)";

/// The frame's images at the circle search's scale, made once per frame (speed step, issue 13):
/// every searched window is a rectangle of them, so overlapping windows share their pixels.
struct SearchImages {
    contrast: SearchWindow,
    rim: RimImage,
    yolk: Option<SearchWindow>,
}

/// One searched window: a rectangle of [`SearchImages`], and the frame boxes of the regions
/// merged into it (the examined regions first, the box around the expected centre last).
struct Window {
    search: Rect,
    members: Vec<Rect>,
}

/// A candidate in search pixels, with its rim score.
struct Scored {
    window: usize,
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
/// `rim_candidates` most voted per region searched) plus, with the yolk test, the seed's circles on the
/// yolk map and the blob candidates. Windows that overlap by half the smaller are searched
/// once, as their union. A candidate's inner disc must be at least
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
    let frame = inputs.rim_source.size().op(OP)?;
    let sigma_px = p.rim_smooth_um / (p.um_per_px * shrink);
    let expected = p.expected_center_px.unwrap_or([
        0.5 * f64::from(frame.width - 1),
        0.5 * f64::from(frame.height - 1),
    ]);
    let half = (0.5 * p.expected_window_um / p.um_per_px).round() as i32;
    let around_expected = Rect::new(
        expected[0].round() as i32 - half,
        expected[1].round() as i32 - half,
        2 * half + 1,
        2 * half + 1,
    );
    let contrast = SearchWindow::whole(inputs.rim_source, shrink)?;
    let rim = RimImage::new(&contrast.image, sigma_px, inputs.specimen_is_dark)?;
    clock.lap("rim windows: crop, shrink, gradient");
    let yolk = match inputs.yolk {
        Some(source) => Some(SearchWindow::whole(&source.whole_map()?, shrink)?),
        None => None,
    };
    clock.lap("yolk map at the search scale");
    let images = SearchImages {
        contrast,
        rim,
        yolk,
    };
    let boxes = examined.iter().map(|r| r.rect()).chain([around_expected]);
    let windows = merge_windows(boxes.map(|b| (images.contrast.image_rect(b), b)));
    let mut scored = Vec::new();
    for (index, window) in windows.iter().enumerate() {
        let search = window.search;
        let mut found = hough_circles(&images.contrast.image, search, &rim_settings, true)?;
        found.truncate(p.rim_candidates * window.members.len());
        clock.lap("rim candidates (HoughCircles, low votes)");
        if let Some(map) = &images.yolk {
            found.extend(hough_circles(&map.image, search, seed_settings, true)?);
            found.extend(blob_candidates(&map.image, search, radii)?);
        }
        clock.lap("yolk-map circles and blobs");
        for local in found {
            let frame_circle = images.contrast.to_frame(local);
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
                window: index,
                frame: frame_circle,
                score: images.rim.score(local.center_px, local.radius_px),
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
        test_yolk(s, &images)?;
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
        test_yolk(s, &images)?;
    }
    let candidates: Vec<Candidate> = scored.iter().map(|s| s.frame).collect();
    let best = &scored[best];
    let distance = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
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
    let roi = region_of(&windows[chosen.window], chosen.frame.center_px, frame);
    settle(chosen, &images, roi, inputs.gray, candidates, p)
}

/// Samples per axis of the specimen disc test: the disc's foreground fraction is counted on
/// a grid of about this many points across its diameter (speed step: a few hundred pixels
/// decide a fraction compared with 0.25 as well as tens of thousands).
const SPECIMEN_SAMPLES: f64 = 20.0;

/// Merges the windows (search rectangle, frame box) in order: one whose overlap with a
/// window so far is at least half the smaller of the two joins it as their union.
fn merge_windows(boxes: impl Iterator<Item = (Rect, Rect)>) -> Vec<Window> {
    let area = |r: Rect| i64::from(r.width.max(0)) * i64::from(r.height.max(0));
    let mut windows: Vec<Window> = Vec::new();
    for (search, frame_box) in boxes {
        if area(search) == 0 {
            continue;
        }
        let joins = windows
            .iter_mut()
            .find(|w| 2 * area(w.search & search) >= area(w.search).min(area(search)));
        match joins {
            Some(w) => {
                w.search |= search;
                w.members.push(frame_box);
            }
            None => windows.push(Window {
                search,
                members: vec![frame_box],
            }),
        }
    }
    windows
}

/// The box reported with the target: the first region of its window holding its centre, else
/// the window's first region; clipped to the frame.
fn region_of(window: &Window, center: [f64; 2], frame: opencv::core::Size) -> [i32; 4] {
    let holds = |r: &&Rect| {
        (f64::from(r.x)..f64::from(r.x + r.width)).contains(&center[0])
            && (f64::from(r.y)..f64::from(r.y + r.height)).contains(&center[1])
    };
    let chosen = window
        .members
        .iter()
        .find(holds)
        .unwrap_or(&window.members[0]);
    let roi = *chosen & Rect::new(0, 0, frame.width, frame.height);
    [roi.x, roi.y, roi.width, roi.height]
}

/// The yolk test of seed 001's yolk map (`yolk_contrast`) for `s`, in its window, when the
/// yolk test is on; recorded on the candidate.
fn test_yolk(s: &mut Scored, images: &SearchImages) -> Result<(), VisionError> {
    if let Some(map) = &images.yolk {
        let contrast = yolk_contrast(&map.image, s.local.center_px, s.local.radius_px)?;
        s.local.contrast = Some(contrast);
        s.frame.contrast = Some(contrast);
    }
    Ok(())
}

/// Refits the chosen circle to its rim, then refuses it when black inside or without a round
/// edge; otherwise the target, reported with the box `roi` (frame px).
fn settle(
    chosen: &Scored,
    images: &SearchImages,
    roi: [i32; 4],
    gray: &Mat,
    candidates: Vec<Candidate>,
    p: &YolkParams,
) -> Result<Choice, VisionError> {
    let (center, radius) = images
        .rim
        .fit(chosen.local.center_px, chosen.local.radius_px)
        .unwrap_or((chosen.local.center_px, chosen.local.radius_px));
    let contrast = match &images.yolk {
        Some(map) => Some(yolk_contrast(&map.image, center, radius)?),
        None => None,
    };
    let fitted = images.contrast.to_frame(Candidate {
        center_px: center,
        radius_px: radius,
        source: CandidateSource::RimFit,
        contrast,
    });
    let coverage = images.rim.score(center, radius).coverage;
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
            roi,
        },
        candidates,
        chosen: Some(fitted),
    })
}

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
