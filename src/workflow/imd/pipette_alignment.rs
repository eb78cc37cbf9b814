//! Coarse and fine alignment of the pipette (seed 000 III-D, issue 12 item 7), after centering:
//!
//! 1. the gel is located in the stereoscope image and the stage translates the sample along the
//!    image's X until the gel sits at the view's margin (its edge at `gel_edge_x`), so the rest
//!    of the view is free for the pipette; a frame of that view without the pipette is kept as
//!    the background the tip is located against ([`BackgroundTipLocator`]);
//! 2. coarse: the pipette enters the view high above the medium beside the gel (from where a
//!    usually mounted pipette has its tip; a mounting error of a millimetre still lands in the
//!    view), its tip is located and stabilised, and the pixel offset to the descent point is
//!    turned into a manipulator move through the stereoscope's intrinsics (µm per px);
//! 3. fine: the pipette is advanced along Z, a frame after each step, until the located tip's
//!    blur says it is in focus ([`super::focus_descent`]: the step follows the blur's fall per
//!    µm, and a tip that went through the focal plane is brought back to its sharpest Z);
//!    the pipette is lifted by `approach_clearance_um`, so that it cannot plough into the gel,
//!    the tip is located again (stabilised) and the X correction that puts it over the target
//!    inside the gel, `target_inset_um` from its edge, is made and checked.
//!
//! The target is where the frame difference of the contact step watches (III-D, Fig. 5).

use super::centering::ScanFit;
use super::focus_descent::{FocusError, FocusSearch, descend_to_focus};
use super::tip::{TipError, TipSettings, locate_tip};
use crate::devices::clock::Clock;
use crate::devices::{Camera, DeviceError, Manipulator, MoveSpeed};
use crate::tasks::Cancel;
use crate::vision::VisionError;
use crate::vision::gel::{GelParams, GelSighting, locate_gel, medium_beyond_gel};
use crate::vision::pipette_tip::BackgroundTipLocator;
use opencv::core::Mat;

/// How the pipette is aligned.
#[derive(Clone, Debug, PartialEq)]
pub struct PipetteAlignmentSettings {
    /// The stereoscope's intrinsics for the pipette's manipulator: manipulator µm (x, y) per
    /// image px (u, v), columns for u and v. The simulated stereoscope: 6 µm/px, image y along
    /// −y.
    pub um_per_px: [[f64; 2]; 2],
    /// The gel detector.
    pub gel: GelParams,
    /// Where the gel's right edge is put, as a fraction of the frame's width from the left.
    pub gel_edge_x: f64,
    /// Largest error of the gel edge's place before the stage moves again, px.
    pub gel_tolerance_px: f64,
    /// Where a usually mounted pipette has its tip with the manipulator at its start: from the
    /// stereoscope's axis along the manipulator's x and y, and above the focal plane, mm.
    pub parked_tip_mm: [f64; 3],
    /// Height above the focal plane the pipette enters the view at, µm.
    pub entry_height_um: f64,
    /// Where the pipette descends: this far right of the gel's edge, µm, or halfway to the
    /// cavity's wall when that is nearer.
    pub descent_offset_um: f64,
    /// The target: this far inside the gel's edge, µm, on the row of the gel's centre.
    pub target_inset_um: f64,
    /// The tip counts as in focus at this blur σ, px.
    pub focus_blur_px: f64,
    /// Most moves of the descent to focus, its refinement included.
    pub max_steps: usize,
    /// Largest descent step, µm.
    pub max_step_um: f64,
    /// Smallest descent step, µm.
    pub min_step_um: f64,
    /// Largest descent in all, µm below the entry height.
    pub max_descent_um: f64,
    /// How far the pipette is lifted once in focus, before it moves over the gel, µm: the
    /// focus found from the tip's blur lies within about ±80 µm of the focal plane (the
    /// simulated stereoscope), so a tip in focus beside the gel may be below the gel's surface;
    /// lifted, it never ploughs into the gel sideways, and contact comes from above (III-D).
    pub approach_clearance_um: f64,
    /// Largest distance left between the tip and the target, px.
    pub target_tolerance_px: f64,
    /// Tip localisation while coarse aligning (a short window: the tip is defocused).
    pub coarse_tip: TipSettings,
    /// Tip localisation in focus (seed 000 III-D: about 1 s).
    pub fine_tip: TipSettings,
}

impl Default for PipetteAlignmentSettings {
    /// The simulated rig: 6 µm/px; the gel's edge at 30 % of the width; the pipette parked with
    /// its tip 2.1 mm right of, 5.3 mm behind and 6 mm above the focus; entering 600 µm up,
    /// 400 µm right of the gel; the target 500 µm inside the gel; in focus at a blur of 2 px;
    /// descent steps of 10–250 µm, at most 24 moves and 1.2 mm; lifted 200 µm once in focus; 4 px to the target.
    fn default() -> Self {
        Self {
            um_per_px: [[6.0, 0.0], [0.0, -6.0]],
            gel: GelParams::default(),
            gel_edge_x: 0.3,
            gel_tolerance_px: 15.0,
            parked_tip_mm: [2.1, 5.3, 6.0],
            entry_height_um: 600.0,
            descent_offset_um: 400.0,
            target_inset_um: 500.0,
            focus_blur_px: 2.0,
            max_steps: 24,
            max_step_um: 250.0,
            min_step_um: 10.0,
            max_descent_um: 1200.0,
            approach_clearance_um: 200.0,
            target_tolerance_px: 4.0,
            coarse_tip: TipSettings {
                window_s: 0.5,
                min_sightings: 5,
                max_frames: 30,
            },
            fine_tip: TipSettings::default(),
        }
    }
}

/// Where alignment left the pipette.
#[derive(Clone, Debug, PartialEq)]
pub struct PipetteAlignmentOutcome {
    /// The gel after the stage put it at the margin.
    pub gel: GelSighting,
    /// The target in the image, px: where the frame difference watches.
    pub target_px: [f64; 2],
    /// The tip's last stabilised place, px.
    pub tip_px: [f64; 2],
    /// The tip's blur when it counted as in focus, px.
    pub focus_blur_px: f64,
    /// Descent steps made.
    pub descent_steps: usize,
    /// The manipulator's position at the end, µm.
    pub pipette_um: [f64; 3],
    /// Rig time of each step, s, in the order they ran (the moves over the target and their
    /// checks summed).
    pub steps_s: Vec<(&'static str, f64)>,
}

/// Rig time of the alignment's steps: [`StepLaps::lap`] closes the current step.
struct StepLaps<'c> {
    clock: &'c dyn Clock,
    last_s: f64,
    steps_s: Vec<(&'static str, f64)>,
}

impl<'c> StepLaps<'c> {
    fn start(clock: &'c dyn Clock) -> Self {
        Self {
            clock,
            last_s: clock.now().as_secs_f64(),
            steps_s: Vec::new(),
        }
    }

    /// Records the rig time since the last lap as `step`, added to it when it ran before.
    fn lap(&mut self, step: &'static str) {
        let now = self.clock.now().as_secs_f64();
        let s = now - self.last_s;
        match self.steps_s.iter_mut().find(|(name, _)| *name == step) {
            Some((_, total)) => *total += s,
            None => self.steps_s.push((step, s)),
        }
        self.last_s = now;
    }
}

/// Alignment failed; every device is at rest.
#[derive(Debug, thiserror::Error)]
pub enum PipetteAlignmentError {
    /// A device failed, or Stop was pressed.
    #[error("pipette alignment: {0}")]
    Device(#[from] DeviceError),
    /// A vision step failed on a frame.
    #[error("pipette alignment: {0}")]
    Vision(#[from] VisionError),
    /// The tip was not seen often enough.
    #[error("pipette alignment: {0}")]
    Tip(#[from] TipError),
    /// No gel in the stereoscope's view.
    #[error("pipette alignment: no gel in the stereoscope's view")]
    NoGel,
    /// The stage mapping cannot move the gel.
    #[error("pipette alignment: the stage mapping from centering is singular")]
    SingularMapping,
    /// The tip never came into focus.
    #[error("pipette alignment: {0}")]
    Focus(#[from] FocusError),
    /// The tip did not reach the target.
    #[error("pipette alignment: the tip is still {0:.1} px from the target")]
    OffTarget(f64),
}

/// The devices alignment uses.
pub struct AlignmentDevices<'a> {
    /// The stage that carries the holder.
    pub stage: &'a mut dyn Manipulator,
    /// The stereoscope camera.
    pub stereoscope: &'a mut dyn Camera,
    /// The manipulator carrying the nano injector's pipette.
    pub pipette: &'a mut dyn Manipulator,
    /// The rig clock (the steps' times).
    pub clock: &'a dyn Clock,
}

/// Align the pipette over the gel (seed 000 III-D), from the holder centred on the axis and the
/// pipette at its start; `scan` is centering's stage mapping. `on_frame` sees every stereoscope
/// frame taken.
pub fn align_pipette(
    d: &mut AlignmentDevices<'_>,
    scan: &ScanFit,
    settings: &PipetteAlignmentSettings,
    cancel: &Cancel,
    on_frame: &mut dyn FnMut(&Mat),
) -> Result<PipetteAlignmentOutcome, PipetteAlignmentError> {
    let m = settings.um_per_px;
    if (m[0][0] * m[1][1] - m[0][1] * m[1][0]).abs() < 1e-9 {
        return Err(PipetteAlignmentError::SingularMapping);
    }
    let mut laps = StepLaps::start(d.clock);
    let gel = gel_to_margin(d, scan, settings, cancel, on_frame)?;
    laps.lap("gel to the margin");
    let background = d.stereoscope.grab()?.image;
    let mut locator = BackgroundTipLocator::new(&background)?;
    let px = |um: f64| um / settings.gel.um_per_px;
    let edge_x = gel.centre_px[0] + gel.radius_px;
    let row = gel.centre_px[1];
    // Beside the gel, but at most halfway to the cavity's wall (its dark rim is taken for the
    // glass when the tip comes down next to it).
    let beyond = px(settings.descent_offset_um);
    let descent_offset =
        medium_beyond_gel(&background, &gel)?.map_or(beyond, |m| beyond.min(0.5 * m));
    let descent_px = [edge_x + descent_offset, row];
    let target_px = [
        edge_x - px(settings.target_inset_um).min(0.9 * gel.radius_px),
        row,
    ];

    // Coarse: into the view above the descent point, from the usual mounting.
    let start = d.pipette.position_um()?;
    let from_axis = offset_um(&m, centre_px(d.stereoscope.resolution()), descent_px);
    let p = settings.parked_tip_mm;
    let entry = [
        start[0] + from_axis[0] - p[0] * 1e3,
        start[1] + from_axis[1] - p[1] * 1e3,
        start[2] + settings.entry_height_um - p[2] * 1e3,
    ];
    laps.lap("background frame");
    d.pipette.move_to_um(entry, MoveSpeed::Fast, cancel)?;
    laps.lap("into the view");
    let tip = locate_tip(d.stereoscope, &mut locator, &settings.coarse_tip, cancel)?;
    laps.lap("coarse tip");
    move_tip_to(d.pipette, &m, tip.tip_px, descent_px, cancel)?;
    laps.lap("over the descent point");

    // Fine: down along Z until the tip is in focus, then over the target.
    let limits = FocusSearch {
        focus_blur_px: settings.focus_blur_px,
        max_moves: settings.max_steps,
        max_step_um: settings.max_step_um,
        min_step_um: settings.min_step_um,
        max_descent_um: settings.max_descent_um,
    };
    let focus = descend_to_focus(
        d.stereoscope,
        d.pipette,
        &mut locator,
        &limits,
        cancel,
        on_frame,
    )?;
    let (blur, steps) = (focus.blur_px, focus.moves);
    laps.lap("descent to focus");
    let mut up = d.pipette.position_um()?;
    up[2] += settings.approach_clearance_um;
    d.pipette.move_to_um(up, MoveSpeed::Fast, cancel)?;
    laps.lap("lift");
    let mut tip = locate_tip(d.stereoscope, &mut locator, &settings.fine_tip, cancel)?;
    laps.lap("fine tip");
    for correction in 0..=MAX_CORRECTIONS {
        if distance(tip.tip_px, target_px) <= settings.target_tolerance_px {
            return Ok(PipetteAlignmentOutcome {
                gel,
                target_px,
                tip_px: tip.tip_px,
                focus_blur_px: blur,
                descent_steps: steps,
                pipette_um: d.pipette.position_um()?,
                steps_s: laps.steps_s,
            });
        }
        if correction == MAX_CORRECTIONS {
            break;
        }
        move_tip_to(d.pipette, &m, tip.tip_px, target_px, cancel)?;
        tip = locate_tip(d.stereoscope, &mut locator, &settings.fine_tip, cancel)?;
        laps.lap("over the target: moves and checks");
    }
    Err(PipetteAlignmentError::OffTarget(distance(
        tip.tip_px, target_px,
    )))
}

/// X corrections over the target at most, each checked on a fresh stabilised tip.
const MAX_CORRECTIONS: usize = 3;

/// Manipulator µm (x, y) that move a tip seen at `from_px` to `to_px`, through the intrinsics.
fn offset_um(um_per_px: &[[f64; 2]; 2], from_px: [f64; 2], to_px: [f64; 2]) -> [f64; 2] {
    let (du, dv) = (to_px[0] - from_px[0], to_px[1] - from_px[1]);
    [
        um_per_px[0][0] * du + um_per_px[0][1] * dv,
        um_per_px[1][0] * du + um_per_px[1][1] * dv,
    ]
}

fn centre_px((w, h): (u32, u32)) -> [f64; 2] {
    [(f64::from(w) - 1.0) / 2.0, (f64::from(h) - 1.0) / 2.0]
}

fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Move the pipette in x, y so its tip goes from `from_px` to `to_px` (seed 000 III-D: "using
/// the camera's intrinsic parameters, convert this 2D offset into the required metric
/// displacement").
fn move_tip_to(
    pipette: &mut dyn Manipulator,
    um_per_px: &[[f64; 2]; 2],
    from_px: [f64; 2],
    to_px: [f64; 2],
    cancel: &Cancel,
) -> Result<(), DeviceError> {
    let d = offset_um(um_per_px, from_px, to_px);
    let mut p = pipette.position_um()?;
    p[0] += d[0];
    p[1] += d[1];
    pipette.move_to_um(p, MoveSpeed::Fast, cancel)
}

/// Locate the gel and move the stage along the image's X until its right edge is at
/// `gel_edge_x` of the width (two tries); the gel as seen after the last move.
fn gel_to_margin(
    d: &mut AlignmentDevices<'_>,
    scan: &ScanFit,
    settings: &PipetteAlignmentSettings,
    cancel: &Cancel,
    on_frame: &mut dyn FnMut(&Mat),
) -> Result<GelSighting, PipetteAlignmentError> {
    let goal = settings.gel_edge_x * f64::from(d.stereoscope.resolution().0);
    let mut moves = 0;
    loop {
        if cancel.is_cancelled() {
            return Err(DeviceError::cancelled(d.stereoscope.name(), "locate the gel").into());
        }
        let frame = d.stereoscope.grab()?;
        on_frame(&frame.image);
        let gel = locate_gel(&frame.image, &settings.gel)?.ok_or(PipetteAlignmentError::NoGel)?;
        let shift_px = goal - (gel.centre_px[0] + gel.radius_px);
        if shift_px.abs() <= settings.gel_tolerance_px || moves == 2 {
            return Ok(gel);
        }
        // The image content moves opposite to the scan-frame point at the image centre.
        let shift_mm = shift_px * settings.gel.um_per_px * 1e-3;
        let here = d.stage.position_um()?;
        let now = scan.scan_mm_at([here[0], here[1]]);
        let to = scan
            .stage_um_for([now[0] - shift_mm, now[1]])
            .ok_or(PipetteAlignmentError::SingularMapping)?;
        d.stage
            .move_to_um([to[0], to[1], here[2]], MoveSpeed::Fast, cancel)?;
        moves += 1;
    }
}
