//! Stop reaches every device at any moment (issue 10 item 2): the real MPC-200 and BBD103
//! drivers against the pty simulators, driven from one thread with overlapped moves (start the
//! stage, start the needle, wait for both); Stop raised from another thread ends both waits
//! with `Cancelled`, the devices at rest short of their targets. Prints the Stop → halted
//! latency of each driver.

use microinject::devices::{DeviceError, Manipulator, MoveSpeed, XyStage};
use microinject::tasks::StopSignal;
use std::time::{Duration, Instant};

#[path = "common/sim_ptys.rs"]
mod sim_ptys;
use sim_ptys::{bbd, mpc, sims};

/// Loose bound for a loaded test machine; `microinject bench stop` measures against 50 ms.
const LATENCY_BOUND: Duration = Duration::from_millis(250);

#[track_caller]
fn assert_cancelled(r: Result<(), DeviceError>) {
    let e = r.expect_err("Stop ends the wait");
    assert!(matches!(e, DeviceError::Cancelled { .. }), "{e}");
}

/// True when `halted` is short of `target`: on the way on every axis (an axis moves on its
/// own and may already be there) and more than 1 µm short on at least one.
fn short_of<const N: usize>(start: [f64; N], halted: [f64; N], target: [f64; N]) -> bool {
    let on_the_way = (0..N).all(|i| {
        let (lo, hi) = (start[i].min(target[i]), start[i].max(target[i]));
        (lo - 0.1..=hi + 0.1).contains(&halted[i])
    });
    on_the_way && (0..N).any(|i| (target[i] - halted[i]).abs() > 1.0)
}

#[test]
fn stop_halts_overlapped_stage_and_needle_moves_from_one_thread() {
    let s = sims();
    let mut needle = mpc(&s);
    let mut stage = bbd(&s);
    let needle_start = needle.position_um().unwrap();
    let stage_start = stage.position_um().unwrap();
    let needle_target = [20_000.0, 20_000.0, 20_000.0];
    let stage_target = [100_000.0, 70_000.0];
    stage.start_move_to_um(stage_target).unwrap();
    needle
        .start_move_to_um(needle_target, MoveSpeed::Fast)
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(2);
    while !(s.world.stage_is_moving() && s.world.manipulator_is_moving()) {
        assert!(
            Instant::now() < deadline,
            "both devices never moved at once"
        );
        std::thread::sleep(Duration::from_millis(1));
    }
    assert!(needle.is_moving().unwrap());

    let stop = StopSignal::new();
    let token = stop.token();
    let raiser = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(100));
        let raised = Instant::now();
        stop.raise();
        raised
    });
    assert_cancelled(stage.wait_for_move(&token));
    let stage_done = Instant::now();
    assert_cancelled(needle.wait_for_move(&token));
    let needle_done = Instant::now();
    let raised = raiser.join().unwrap();
    let stage_latency = stage_done - raised;
    let needle_latency = needle_done - raised;
    println!(
        "Stop → halted: BBD103 {:.2} ms (waited first), MPC-200 {:.2} ms (waited second, after the stage's halt)",
        stage_latency.as_secs_f64() * 1e3,
        needle_latency.as_secs_f64() * 1e3
    );
    assert!(stage_latency < LATENCY_BOUND, "{stage_latency:?}");
    assert!(needle_latency < LATENCY_BOUND, "{needle_latency:?}");

    assert!(!s.world.stage_is_moving() && !s.world.manipulator_is_moving());
    assert!(!needle.is_moving().unwrap());
    let world_stage = s.world.stage_position_um();
    let world_needle = s.world.manipulator_position_um();
    let read_stage = stage.position_um().unwrap();
    let read_needle = needle.position_um().unwrap();
    for i in 0..2 {
        assert!(
            (read_stage[i] - world_stage[i]).abs() <= 0.05,
            "{read_stage:?} {world_stage:?}"
        );
    }
    assert_eq!(read_needle, world_needle);
    assert!(
        short_of(stage_start, read_stage, stage_target),
        "{read_stage:?}"
    );
    assert!(
        short_of(needle_start, read_needle, needle_target),
        "{read_needle:?}"
    );
    std::thread::sleep(Duration::from_millis(50));
    assert_eq!(
        s.world.stage_position_um(),
        world_stage,
        "the stage stays put"
    );
    assert_eq!(
        s.world.manipulator_position_um(),
        world_needle,
        "the needle stays put"
    );
}

#[test]
fn each_driver_halts_within_the_bound_when_waited_alone() {
    let s = sims();
    let mut needle = mpc(&s);
    let mut stage = bbd(&s);
    let stop = StopSignal::new();
    let raise_after = |d: Duration| {
        let token = stop.token();
        let stop = stop.clone();
        let raiser = std::thread::spawn(move || {
            std::thread::sleep(d);
            let raised = Instant::now();
            stop.raise();
            raised
        });
        (token, raiser)
    };

    let start = needle.position_um().unwrap();
    let target = [start[0] + 3000.0, start[1], start[2]];
    needle.start_move_to_um(target, MoveSpeed::Fast).unwrap();
    let (token, raiser) = raise_after(Duration::from_millis(100));
    let outcome = needle.wait_for_move(&token);
    let needle_latency = Instant::now() - raiser.join().unwrap();
    assert_cancelled(outcome);
    assert!(!s.world.manipulator_is_moving());
    assert!(short_of(start, needle.position_um().unwrap(), target));

    let start = stage.position_um().unwrap();
    let target = [start[0] + 30_000.0, start[1]];
    stage.start_move_to_um(target).unwrap();
    let (token, raiser) = raise_after(Duration::from_millis(60));
    let outcome = stage.wait_for_move(&token);
    let stage_latency = Instant::now() - raiser.join().unwrap();
    assert_cancelled(outcome);
    assert!(!s.world.stage_is_moving());
    assert!(short_of(start, stage.position_um().unwrap(), target));

    println!(
        "Stop → halted alone: MPC-200 {:.1} ms, BBD103 {:.1} ms",
        needle_latency.as_secs_f64() * 1e3,
        stage_latency.as_secs_f64() * 1e3
    );
    assert!(needle_latency < LATENCY_BOUND, "{needle_latency:?}");
    assert!(stage_latency < LATENCY_BOUND, "{stage_latency:?}");
}
