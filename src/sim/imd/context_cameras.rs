//! The simulated context cameras as a [`ContextCameras`] stream: each frame rendered from the
//! world's truth at its capture time on the rig clock (the stage where it is then, the HD mount
//! shaking with the stage's speed then).

use super::context_view::ContextRenderer;
use super::world::ImdWorld;
use crate::devices::DeviceError;
use crate::devices::context_cameras::{ContextCameras, ContextFrame, FrameSchedule};
use crate::tasks::Cancel;
use crate::vision::pose::PoseRig;
use std::sync::Arc;
use std::time::Duration;

const NAME: &str = "context cameras (simulated)";

/// The three simulated context cameras of an [`ImdWorld`].
pub struct SimContextCameras {
    world: Arc<ImdWorld>,
    renderer: ContextRenderer,
    schedule: FrameSchedule,
    frames: u64,
    noise_seed: u64,
}

impl SimContextCameras {
    /// The context cameras of `world`, first frames after the rig clock's now.
    pub fn new(world: Arc<ImdWorld>, noise_seed: u64) -> Result<Self, DeviceError> {
        let scene = world.scene();
        let renderer = ContextRenderer::new(scene).map_err(|e| DeviceError::Failed {
            device: NAME.into(),
            operation: "open",
            reason: e.to_string(),
        })?;
        let fps: Vec<f64> = scene.cameras.iter().map(|c| c.intrinsics.fps).collect();
        let phase: Vec<f64> = scene.cameras.iter().map(|c| c.phase).collect();
        let now = world.clock().now().as_secs_f64();
        Ok(Self {
            schedule: FrameSchedule::new(&fps, &phase, now),
            world,
            renderer,
            frames: 0,
            noise_seed,
        })
    }
}

impl ContextCameras for SimContextCameras {
    fn pose_rig(&self) -> &PoseRig {
        &self.world.scene().rig
    }

    fn next_frame(&mut self, cancel: &Cancel) -> Result<ContextFrame, DeviceError> {
        let cancelled = || DeviceError::cancelled(NAME, "next_frame");
        if cancel.is_cancelled() {
            return Err(cancelled());
        }
        let now = self.world.clock().now();
        let (camera, t_s) = self.schedule.pop(now.as_secs_f64());
        let at = Duration::from_secs_f64(t_s.max(0.0));
        if !self.world.wait_until(at, cancel) {
            return Err(cancelled());
        }
        let origin = self.world.stage_origin_mm_at(at);
        let speed = self.world.stage_speed_mm_s_at(at);
        let tip = self.world.pipette_tip_mm_at(at);
        self.renderer
            .set_injector(Some((self.world.pipette().clone(), tip)));
        self.frames += 1;
        let seed = self.noise_seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ self.frames;
        let image = self
            .renderer
            .render(camera, &origin, t_s, speed, seed)
            .map_err(|e| DeviceError::Failed {
                device: NAME.into(),
                operation: "grab",
                reason: e.to_string(),
            })?;
        Ok(ContextFrame { camera, t_s, image })
    }
}
