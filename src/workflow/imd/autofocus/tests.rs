//! Unit tests of autofocus (seed 000 III-B) over fake device roles: a stage that records its
//! moves and halts, and a camera that renders the simulated stereoscope at the stage's position;
//! both searches focus, the range is clipped to the soft limits, Stop halts, failures are named.

use super::*;
use crate::devices::{AxisLimits, Frame};
use crate::sim::imd::stereoscope::{SampleHolder, StereoscopeModel, render_stereoscope};
use crate::tasks::StopSignal;
use std::sync::{Arc, Mutex};

/// Shared truth of the fake rig: the stage position and what happened.
#[derive(Default)]
struct Rig {
    at_um: [f64; 3],
    moves: Vec<[f64; 3]>,
    halts: usize,
}

struct FakeStage {
    rig: Arc<Mutex<Rig>>,
    limits: [AxisLimits; 3],
    stop_after: Option<(usize, StopSignal)>,
}

impl Manipulator for FakeStage {
    fn name(&self) -> &str {
        "fake stage"
    }
    fn position_um(&mut self) -> Result<[f64; 3], DeviceError> {
        Ok(self.rig.lock().unwrap().at_um)
    }
    fn limits_um(&self) -> [AxisLimits; 3] {
        self.limits
    }
    fn kinematics(&self) -> crate::devices::AxisKinematics {
        crate::devices::AxisKinematics {
            vmax_um_s: f64::INFINITY,
            accel_um_s2: f64::INFINITY,
        }
    }
    fn start_move_to_um(&mut self, _: [f64; 3], _: MoveSpeed) -> Result<(), DeviceError> {
        unreachable!("bug: autofocus moves the stage with move_to_um only")
    }
    fn wait_for_move(&mut self, _: &Cancel) -> Result<(), DeviceError> {
        Ok(())
    }
    fn is_moving(&mut self) -> Result<bool, DeviceError> {
        Ok(false)
    }
    fn move_to_um(
        &mut self,
        target_um: [f64; 3],
        _speed: MoveSpeed,
        cancel: &Cancel,
    ) -> Result<(), DeviceError> {
        crate::devices::limits::check_soft_limits(
            "fake stage",
            "move_to_um",
            target_um,
            self.limits,
        )?;
        let mut rig = self.rig.lock().unwrap();
        if let Some((n, stop)) = &self.stop_after
            && rig.moves.len() >= *n
        {
            stop.raise();
        }
        if cancel.is_cancelled() {
            return Err(DeviceError::Cancelled {
                device: "fake stage".into(),
                operation: "move_to_um",
            });
        }
        rig.at_um = target_um;
        rig.moves.push(target_um);
        Ok(())
    }
    fn halt(&mut self) -> Result<(), DeviceError> {
        self.rig.lock().unwrap().halts += 1;
        Ok(())
    }
}

/// Renders the holder with the simulated stereoscope at the fake stage's position: stage z
/// `focus_um` puts the holder's top face in the focal plane.
struct FakeCamera {
    rig: Arc<Mutex<Rig>>,
    model: StereoscopeModel,
    focus_um: f64,
    grabs: u64,
    fail: bool,
}

impl Camera for FakeCamera {
    fn name(&self) -> &str {
        "fake stereoscope"
    }
    fn resolution(&self) -> (u32, u32) {
        (self.model.width, self.model.height)
    }
    fn grab(&mut self) -> Result<Frame, DeviceError> {
        if self.fail {
            return Err(DeviceError::Failed {
                device: "fake stereoscope".into(),
                operation: "grab",
                reason: "cable".into(),
            });
        }
        let p = self.rig.lock().unwrap().at_um;
        self.grabs += 1;
        let centre = [
            6.0 + p[0] * 1e-3,
            2.0 + p[1] * 1e-3,
            80.0 + (p[2] - self.focus_um) * 1e-3,
        ];
        let holder = SampleHolder::default();
        let image =
            render_stereoscope(&self.model, &holder, centre, 80.0, self.grabs).map_err(|e| {
                DeviceError::Failed {
                    device: "fake stereoscope".into(),
                    operation: "grab",
                    reason: e.to_string(),
                }
            })?;
        Ok(Frame {
            image,
            timestamp_ms: self.grabs as f64,
        })
    }
}

fn rig(focus_um: f64, z_limits: AxisLimits) -> (FakeStage, FakeCamera, Arc<Mutex<Rig>>) {
    let shared = Arc::new(Mutex::new(Rig {
        at_um: [250.0, -40.0, 0.0],
        ..Rig::default()
    }));
    let wide = AxisLimits::new(-25_000.0, 25_000.0);
    let stage = FakeStage {
        rig: Arc::clone(&shared),
        limits: [wide, wide, z_limits],
        stop_after: None,
    };
    let model = StereoscopeModel {
        width: 320,
        height: 256,
        ..StereoscopeModel::default()
    };
    let camera = FakeCamera {
        rig: Arc::clone(&shared),
        model,
        focus_um,
        grabs: 0,
        fail: false,
    };
    (stage, camera, shared)
}

#[test]
fn both_methods_focus_and_leave_the_stage_at_the_best_z() {
    for method in [FocusMethod::ScanParabola, FocusMethod::Ternary] {
        let (mut stage, mut camera, shared) = rig(420.0, AxisLimits::new(-5000.0, 5000.0));
        let settings = AutofocusSettings {
            method,
            ..AutofocusSettings::default()
        };
        let mut seen = Vec::new();
        let out = autofocus(
            &mut stage,
            &mut camera,
            &settings,
            &Cancel::never(),
            &mut |z, s| seen.push((z, s)),
        )
        .unwrap();
        assert!((out.best_z_um - 420.0).abs() <= 10.0, "{method:?}: {out:?}");
        assert_eq!(seen, out.samples);
        assert_eq!(out.images as u64, camera.grabs);
        let rig = shared.lock().unwrap();
        assert_eq!(rig.at_um, [250.0, -40.0, out.best_z_um]);
        assert!(rig.moves.iter().all(|m| m[0] == 250.0 && m[1] == -40.0));
        assert_eq!(rig.moves.len(), out.images + 1);
        if method == FocusMethod::ScanParabola {
            assert!(out.images <= 12, "{out:?}");
        }
    }
}

#[test]
fn the_range_is_clipped_to_the_z_soft_limits() {
    let (mut stage, mut camera, _) = rig(-150.0, AxisLimits::new(-200.0, 5000.0));
    let settings = AutofocusSettings::default();
    let out = autofocus(
        &mut stage,
        &mut camera,
        &settings,
        &Cancel::never(),
        &mut |_, _| {},
    )
    .unwrap();
    assert_eq!(out.range_um, [-200.0, 1000.0]);
    assert!(out.samples.iter().all(|s| (-200.0..=1000.0).contains(&s.0)));
    assert!((out.best_z_um + 150.0).abs() <= 10.0, "{out:?}");
    let (mut stage, mut camera, _) = rig(0.0, AxisLimits::new(2000.0, 5000.0));
    let e = autofocus(
        &mut stage,
        &mut camera,
        &settings,
        &Cancel::never(),
        &mut |_, _| {},
    );
    assert!(matches!(e, Err(AutofocusError::EmptyRange { .. })), "{e:?}");
}

#[test]
fn stop_halts_the_stage() {
    let (mut stage, mut camera, shared) = rig(420.0, AxisLimits::new(-5000.0, 5000.0));
    let stop = StopSignal::new();
    let cancel = stop.token();
    stage.stop_after = Some((3, stop));
    let settings = AutofocusSettings::default();
    let e = autofocus(&mut stage, &mut camera, &settings, &cancel, &mut |_, _| {}).unwrap_err();
    assert!(matches!(e, AutofocusError::Cancelled { .. }), "{e}");
    let rig = shared.lock().unwrap();
    assert_eq!((rig.moves.len(), rig.halts), (3, 1));
}

#[test]
fn device_failures_name_the_device() {
    let (mut stage, mut camera, _) = rig(420.0, AxisLimits::new(-5000.0, 5000.0));
    camera.fail = true;
    let settings = AutofocusSettings::default();
    let e = autofocus(
        &mut stage,
        &mut camera,
        &settings,
        &Cancel::never(),
        &mut |_, _| {},
    )
    .unwrap_err();
    assert!(matches!(
        e,
        AutofocusError::Device(DeviceError::Failed { .. })
    ));
    assert!(
        e.to_string()
            .contains("fake stereoscope: grab failed: cable"),
        "{e}"
    );
    let bad = AutofocusSettings {
        eps_um: 0.0,
        ..settings
    };
    let e = autofocus(
        &mut stage,
        &mut camera,
        &bad,
        &Cancel::never(),
        &mut |_, _| {},
    );
    assert!(matches!(e, Err(AutofocusError::InvalidSettings { .. })));
}
