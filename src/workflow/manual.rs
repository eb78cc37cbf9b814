//! The manual (button-driven) tasks of seed 001's function region: Start, jog, go to standby A,
//! go to injection B. Auto microinjection (Fig. 6) builds on the same rig operations.

use crate::devices::MoveSpeed;
use crate::tasks::TaskContext;
use crate::workflow::rig::WorkflowError;
use crate::workflow::task::ManualTask;
use crate::workflow::{InjectionPoints, RigDevices, RigEvent};

/// Puncture speed for the 45° A → B diagonal: MPC-200 straight-line velocity step 15,
/// (15 + 1) · 81.25 = 1300 µm/s on the longest axis.
pub const PUNCTURE_SPEED: MoveSpeed = MoveSpeed::StraightLine { v: 15 };

/// Run one manual task on the rig, reporting through `ctx`.
pub fn execute(
    task: &ManualTask,
    rig: &mut RigDevices,
    ctx: &TaskContext<RigEvent>,
) -> Result<(), WorkflowError> {
    let cancel = ctx.cancel();
    match task {
        ManualTask::Start { points } | ManualTask::GoToStandby { points } => {
            rig.set_points(*points);
            go_to_standby(rig, *points, ctx)
        }
        ManualTask::JogStage {
            dx_um,
            dy_um,
            points,
        } => {
            rig.set_points(*points);
            let [x, y] = rig.stage_um()?;
            rig.move_stage_to([x + dx_um, y + dy_um], cancel)
        }
        ManualTask::JogNeedle { d_um } => {
            let [x, y, z] = rig.needle_um()?;
            rig.move_needle_to(
                [x + d_um[0], y + d_um[1], z + d_um[2]],
                MoveSpeed::Fast,
                cancel,
            )
        }
        ManualTask::GoToInjection { points } => {
            rig.set_points(*points);
            if !is_at(rig.needle_um()?, points.standby_point_um) {
                go_to_standby(rig, *points, ctx)?;
            }
            ctx.progress("needle from A to B along the 45° diagonal".into());
            rig.move_needle_to(points.injection_point_um, PUNCTURE_SPEED, cancel)
        }
        ManualTask::SetInjector(settings) => {
            rig.set_injector(*settings)?;
            ctx.send(RigEvent::InjectorProgrammed(*settings));
            Ok(())
        }
    }
}

/// Retract to standby point A. From below the safe height the needle backs out along the same
/// straight line it went in on, so it never drags sideways through the sample.
fn go_to_standby(
    rig: &mut RigDevices,
    points: InjectionPoints,
    ctx: &TaskContext<RigEvent>,
) -> Result<(), WorkflowError> {
    let z = rig.needle_um()?[2];
    let speed = if z < points.safe_height_um() {
        PUNCTURE_SPEED
    } else {
        MoveSpeed::Fast
    };
    ctx.progress("needle to standby A".into());
    rig.move_needle_to(points.standby_point_um, speed, ctx.cancel())
}

/// Within one microstep-ish tolerance (1 µm) on every axis.
fn is_at(a: [f64; 3], b: [f64; 3]) -> bool {
    a.iter().zip(b.iter()).all(|(p, q)| (p - q).abs() <= 1.0)
}
