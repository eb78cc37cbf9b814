//! Teaching injection point B by vision (seed 001 "Preparation for the experimental study": B
//! is the needle tip on the agarose surface at the image centre; issue 10 item 4): what an
//! operator does with the joystick, done from the camera image alone, with no hand calibration
//! of the needle.
//!
//! 1. A reference frame with the needle where it is; then the needle advances along +x (the
//!    seed's needle comes in from −x) until a needle-sized change shows a tip in the frame.
//! 2. The needle goes down in coarse steps, the tip found again in every frame, until its
//!    sighting holds still (out of focus, the blur halo drags the sighting ahead of the tip;
//!    it holds still as the tip comes into focus at the agarose surface), then rises above it.
//! 3. Two small moves (+x, +y) measure how needle µm map onto image px, and the tip is servoed
//!    onto the image centre.
//! 4. The needle goes down in fine steps until the agarose just ahead of the tip changes (the
//!    dimple of contact, seed 000 III-D's frame difference). The last position before contact
//!    is B.
//!
//! The view must show clear agarose at the centre: the tip goes down to the surface there.
//!
//! The stage does not move: the interlocks hold throughout (the needle goes down only while the
//! stage is at rest).

use super::StageFromPixel;
use super::error::CalibrationError;
use crate::devices::MoveSpeed;
use crate::tasks::Cancel;
use crate::vision::needle_tip::{contact_score, find_needle};
use crate::workflow::RigDevices;
use crate::workflow::frames::FrameSource;
use crate::workflow::rig::WorkflowError;
use opencv::core::Mat;
use opencv::prelude::*;

/// Largest step of the search along +x, µm (at most a third of the field of view).
const SEARCH_STEP_UM: f64 = 500.0;
/// Most search steps (6 mm).
const SEARCH_STEPS: usize = 12;
/// Moves that measure needle µm → image px, µm.
const PROBE_UM: f64 = 150.0;
/// Coarse descent step, µm.
const COARSE_STEP_UM: f64 = 100.0;
/// The tip counts as sharp once its sighting holds still between coarse steps: far out of focus
/// the blur halo drags the sighting around, and it settles as the needle comes into focus.
/// Still: moving less than [`TIP_STILL_PX`] for [`STILL_STEPS`] steps in a row, or less than
/// [`TIP_QUIET_PX`] for [`QUIET_STEPS`] (the sensor noise alone jitters a sighting by about a
/// pixel).
const TIP_STILL_PX: f64 = 1.0;
/// See [`TIP_STILL_PX`].
const STILL_STEPS: usize = 2;
/// See [`TIP_STILL_PX`].
const TIP_QUIET_PX: f64 = 2.5;
/// See [`TIP_STILL_PX`].
const QUIET_STEPS: usize = 4;
/// How far the needle rises from where the tip came into focus, µm: more than the depth of
/// field, so the fine descent starts above the surface.
const RISE_AFTER_FOCUS_UM: f64 = 300.0;
/// How far the fine descent may go below where it starts, µm: the steady sighting can come
/// up to about a millimetre above the surface.
const FINE_RANGE_UM: f64 = 1500.0;
/// Fine descent step near the surface, µm (the accuracy of B in z).
const FINE_STEP_UM: f64 = 10.0;
/// Most descent, µm, before giving up (the needle never went lower than this below its start).
const MAX_DESCENT_UM: f64 = 4000.0;
/// Contact: the agarose ahead of the tip changed by this many noise σ.
const CONTACT_SCORE: f64 = 3.0;
/// The tip is on the crosshair within this many px.
const CENTRED_PX: f64 = 1.5;

fn frame(
    rig: &mut RigDevices,
    frames: &mut dyn FrameSource,
    cancel: &Cancel,
) -> Result<Mat, CalibrationError> {
    let t = rig.clock().now();
    Ok(frames
        .frame_after(t, cancel)
        .map_err(WorkflowError::from)?
        .image)
}

fn not_found(reason: String) -> CalibrationError {
    CalibrationError::NeedleNotFound { reason }
}

/// Where the needle tip is now, px.
fn tip(
    rig: &mut RigDevices,
    frames: &mut dyn FrameSource,
    reference: &Mat,
    cancel: &Cancel,
) -> Result<Option<[f64; 2]>, CalibrationError> {
    let f = frame(rig, frames, cancel)?;
    let seen = find_needle(reference, &f).map_err(|e| not_found(e.to_string()))?;
    Ok(seen.map(|s| s.tip_px))
}

fn move_needle(
    rig: &mut RigDevices,
    to: [f64; 3],
    cancel: &Cancel,
) -> Result<(), CalibrationError> {
    Ok(rig.move_needle_to(to, MoveSpeed::Fast, cancel)?)
}

/// Find injection point B from the image (see the module text); `scale` is the visual
/// calibration (its size limits the search to the field of view). Returns B in manipulator µm.
pub fn find_injection_point(
    rig: &mut RigDevices,
    frames: &mut dyn FrameSource,
    scale: &StageFromPixel,
    cancel: &Cancel,
) -> Result<[f64; 3], CalibrationError> {
    let start = rig.needle_um().map_err(WorkflowError::from)?;
    let reference = frame(rig, frames, cancel)?;
    let (w, h) = (f64::from(reference.cols()), f64::from(reference.rows()));
    let [[a, b], [c, d]] = scale.0;
    let field_um = w * (a * d - b * c).abs().sqrt();
    let search_step = SEARCH_STEP_UM.min(field_um / 3.0);
    let centre = [w / 2.0, h / 2.0];
    let inside = |p: [f64; 2]| p[0] > 40.0 && p[1] > 40.0 && p[0] < w - 40.0 && p[1] < h - 40.0;
    let mut at = start;
    let mut seen = None;
    for _ in 0..SEARCH_STEPS {
        at[0] += search_step;
        move_needle(rig, at, cancel)?;
        if let Some(t) = tip(rig, frames, &reference, cancel)?
            && inside(t)
        {
            seen = Some(t);
            break;
        }
    }
    let Some(t0) = seen else {
        return Err(not_found(format!(
            "no needle tip came into view over {:.0} mm along +x",
            search_step * SEARCH_STEPS as f64 / 1000.0
        )));
    };
    tracing::debug!(?at, tip_px = ?t0, "needle tip in view");
    let mut tip_px = t0;
    let (mut still, mut quiet) = (0, 0);
    while still < STILL_STEPS && quiet < QUIET_STEPS {
        if start[2] - at[2] > MAX_DESCENT_UM {
            return Err(not_found("the tip never came into focus".into()));
        }
        at[2] -= COARSE_STEP_UM;
        move_needle(rig, at, cancel)?;
        let seen = tip(rig, frames, &reference, cancel)?.unwrap_or(tip_px);
        let moved = (seen[0] - tip_px[0]).hypot(seen[1] - tip_px[1]);
        tracing::debug!(z = at[2], ?seen, moved, "coarse descent");
        still = if moved < TIP_STILL_PX { still + 1 } else { 0 };
        quiet = if moved < TIP_QUIET_PX { quiet + 1 } else { 0 };
        tip_px = seen;
    }
    at[2] += RISE_AFTER_FOCUS_UM;
    move_needle(rig, at, cancel)?;
    let t1 = tip(rig, frames, &reference, cancel)?
        .ok_or_else(|| not_found("the tip left the view after focusing".into()))?;
    let px_per_um = probe(rig, frames, &reference, at, t1, cancel)?;
    tracing::debug!(?px_per_um, "needle µm → image px");
    centre_tip(
        rig,
        frames,
        &reference,
        &mut at,
        &mut tip_px,
        px_per_um,
        centre,
        cancel,
    )?;
    let ahead = direction(px_per_um);
    let mut before = frame(rig, frames, cancel)?;
    let floor = at[2] - FINE_RANGE_UM;
    loop {
        let next = [at[0], at[1], at[2] - FINE_STEP_UM];
        if next[2] < floor {
            return Err(not_found("the needle never touched the agarose".into()));
        }
        move_needle(rig, next, cancel)?;
        let f = frame(rig, frames, cancel)?;
        let score =
            contact_score(&before, &f, tip_px, ahead).map_err(|e| not_found(e.to_string()))?;
        tracing::debug!(z = next[2], score, "fine descent");
        if score > CONTACT_SCORE {
            move_needle(rig, at, cancel)?;
            return Ok(at);
        }
        at = next;
        before = f;
    }
}

/// Image px moved per needle µm along x and y (columns of a 2 × 2 matrix), from two probes.
fn probe(
    rig: &mut RigDevices,
    frames: &mut dyn FrameSource,
    reference: &Mat,
    at: [f64; 3],
    t0: [f64; 2],
    cancel: &Cancel,
) -> Result<[[f64; 2]; 2], CalibrationError> {
    let mut cols = [[0.0; 2]; 2];
    for (axis, col) in cols.iter_mut().enumerate() {
        let mut p = at;
        p[axis] += PROBE_UM;
        move_needle(rig, p, cancel)?;
        let t = tip(rig, frames, reference, cancel)?
            .ok_or_else(|| not_found("the tip left the view while probing".into()))?;
        *col = [(t[0] - t0[0]) / PROBE_UM, (t[1] - t0[1]) / PROBE_UM];
        move_needle(rig, at, cancel)?;
    }
    let det = cols[0][0] * cols[1][1] - cols[1][0] * cols[0][1];
    if det.is_nan() || det.abs() <= 1e-3 {
        return Err(not_found(format!(
            "the tip did not follow the needle's x and y moves (px per µm {cols:?})"
        )));
    }
    Ok(cols)
}

/// The needle's +x direction in the image, as a unit vector (the way it advances).
fn direction(px_per_um: [[f64; 2]; 2]) -> [f64; 2] {
    let [dx, dy] = px_per_um[0];
    let n = dx.hypot(dy).max(1e-9);
    [dx / n, dy / n]
}

/// Servo the tip onto `centre`: look, solve the px offset through `px_per_um`, move, look again
/// (at most five times); `tip_px` ends as the last sighting.
#[allow(clippy::too_many_arguments)]
fn centre_tip(
    rig: &mut RigDevices,
    frames: &mut dyn FrameSource,
    reference: &Mat,
    at: &mut [f64; 3],
    tip_px: &mut [f64; 2],
    px_per_um: [[f64; 2]; 2],
    centre: [f64; 2],
    cancel: &Cancel,
) -> Result<(), CalibrationError> {
    let [[a, c], [b, d]] = px_per_um;
    let det = a * d - b * c;
    for _ in 0..5 {
        *tip_px = tip(rig, frames, reference, cancel)?
            .ok_or_else(|| not_found("the tip left the view while centring".into()))?;
        let e = [centre[0] - tip_px[0], centre[1] - tip_px[1]];
        if e[0].hypot(e[1]) <= CENTRED_PX {
            return Ok(());
        }
        let du = [(d * e[0] - b * e[1]) / det, (-c * e[0] + a * e[1]) / det];
        at[0] += du[0];
        at[1] += du[1];
        move_needle(rig, *at, cancel)?;
    }
    Ok(())
}
