//! Issue 5 item 6: each safety interlock of src/workflow/safety.rs, on the simulated rig, and
//! that a task on the motion worker cannot bypass them.

use microinject::devices::MoveSpeed;
use microinject::sim::devices::{SimRig, SimRigConfig, SimWorld};
use microinject::tasks::{Cancel, Event, TaskBoard, TaskContext};
use microinject::workflow::manual::{self, PUNCTURE_SPEED};
use microinject::workflow::rig::WorkflowError;
use microinject::workflow::safety::InterlockError;
use microinject::workflow::{InjectionPoints, RigDevices, RigEvent, Task};
use std::sync::{Arc, Mutex};
use std::time::Duration;

fn rig() -> (RigDevices, Arc<SimWorld>, InjectionPoints) {
    let config = SimRigConfig::default();
    let points = InjectionPoints::from_injection_point(config.needle_tip_at_axis_um);
    let sim = SimRig::virtual_time(config);
    let world = Arc::clone(&sim.world);
    let rig = RigDevices::new(
        Box::new(sim.stage),
        Box::new(sim.manipulator),
        Box::new(sim.injector),
        points,
    )
    .with_clock(Arc::clone(world.clock()));
    (rig, world, points)
}

fn is_interlock(e: &WorkflowError) -> bool {
    matches!(e, WorkflowError::Interlock(_))
}

#[test]
fn stage_refuses_to_move_with_the_needle_at_b() {
    let (mut rig, world, p) = rig();
    let never = Cancel::never();
    rig.move_needle_to(p.injection_point_um, PUNCTURE_SPEED, &never)
        .unwrap();
    let before = world.stage_position_um();
    let e = rig
        .move_stage_to([before[0] + 4000.0, before[1]], &never)
        .unwrap_err();
    assert!(matches!(
        e,
        WorkflowError::Interlock(InterlockError::NeedleBelowSafeHeight { .. })
    ));
    assert_eq!(world.stage_position_um(), before);
    assert!(!world.stage_is_moving());
}

#[test]
fn stage_refuses_while_the_needle_heads_below_the_safe_height() {
    let (mut rig, world, p) = rig();
    rig.start_needle_move(p.injection_point_um, PUNCTURE_SPEED)
        .unwrap();
    let before = world.stage_position_um();
    let e = rig
        .start_stage_move([before[0] + 4000.0, before[1]])
        .unwrap_err();
    assert!(is_interlock(&e), "{e}");
    assert!(!world.stage_is_moving());
}

#[test]
fn needle_cannot_go_down_while_the_stage_moves_but_may_rise() {
    let (mut rig, world, p) = rig();
    let never = Cancel::never();
    let s = world.stage_position_um();
    rig.start_stage_move([s[0] + 8000.0, s[1]]).unwrap();
    let e = rig
        .start_needle_move(p.injection_point_um, PUNCTURE_SPEED)
        .unwrap_err();
    assert!(is_interlock(&e), "{e}");
    let e = rig.inject(&never).unwrap_err();
    assert!(is_interlock(&e), "{e}");
    assert!(world.injections().is_empty());
    let high = p.standby_point_um.map(|x| x + 100.0);
    rig.start_needle_move(high, MoveSpeed::Fast).unwrap();
    rig.wait_stage(&never).unwrap();
    rig.wait_needle(&never).unwrap();
    assert_eq!(world.stage_position_um(), [s[0] + 8000.0, s[1]]);
}

#[test]
fn overlapped_moves_never_put_the_stage_in_motion_under_a_low_needle() {
    let (mut rig, world, p) = rig();
    let never = Cancel::never();
    rig.move_needle_to(p.injection_point_um, PUNCTURE_SPEED, &never)
        .unwrap();
    rig.move_needle_to(p.safe_waypoint_um(), PUNCTURE_SPEED, &never)
        .unwrap();
    let s = world.stage_position_um();
    rig.start_stage_move([s[0] + 4000.0, s[1]]).unwrap();
    rig.start_needle_move(p.standby_point_um, MoveSpeed::Fast)
        .unwrap();
    let clock = Arc::clone(world.clock());
    while world.stage_is_moving() || world.manipulator_is_moving() {
        if world.stage_is_moving() {
            assert!(world.manipulator_position_um()[2] >= p.safe_height_um());
        }
        clock.sleep(Duration::from_millis(1));
    }
    rig.wait_stage(&never).unwrap();
    rig.wait_needle(&never).unwrap();
}

#[test]
fn soft_limits_refuse_before_anything_moves() {
    let (mut rig, world, _) = rig();
    let e = rig
        .move_stage_to([500_000.0, 0.0], &Cancel::never())
        .unwrap_err();
    assert!(matches!(e, WorkflowError::Device(_)), "{e}");
    assert_eq!(
        world.stage_position_um(),
        SimRigConfig::default().stage_start_um
    );
}

#[test]
fn stop_halts_and_retracts_the_needle_to_standby_a() {
    let (mut rig, world, p) = rig();
    rig.start_needle_move(p.injection_point_um, PUNCTURE_SPEED)
        .unwrap();
    world.clock().sleep(Duration::from_millis(1200));
    assert!(world.manipulator_position_um()[2] < p.safe_height_um());
    rig.stop_and_retract().unwrap();
    assert_eq!(world.manipulator_position_um(), p.standby_point_um);
}

#[test]
fn a_jog_stage_task_cannot_bypass_the_interlock() {
    let (rig, world, points) = rig();
    let devices = Mutex::new(rig);
    let (board, events) = TaskBoard::new(
        1,
        Arc::new(move |task: &Task, ctx: &TaskContext<RigEvent>| {
            let mut rig = devices.lock().unwrap();
            manual::execute(task, &mut rig, ctx)
        }),
        None,
    );
    board.submit(Task::GoToInjection { points });
    board.submit(Task::JogStage {
        dx_um: 1000.0,
        dy_um: 0.0,
        points,
    });
    let mut outcomes = Vec::new();
    while outcomes.len() < 2 {
        match events.recv_timeout(Duration::from_secs(30)).unwrap() {
            Event::Finished { label, .. } => outcomes.push(format!("finished {label}")),
            Event::Failed { error, .. } => outcomes.push(format!("failed {error}")),
            _ => {}
        }
    }
    assert!(outcomes[0].starts_with("finished"), "{outcomes:?}");
    assert!(
        outcomes[1].contains("cannot move while the needle is down"),
        "{outcomes:?}"
    );
    assert_eq!(
        world.stage_position_um(),
        SimRigConfig::default().stage_start_um
    );
    assert_eq!(world.manipulator_position_um(), points.injection_point_um);
}
