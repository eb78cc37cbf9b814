//! The whole simulated IMD rig (seed 000 Fig. 1–2): one world on one rig clock, the stage that
//! carries the holder, the three context cameras and the stereoscope camera, each behind the
//! device-role trait the workflow uses.

use super::ImdScene;
use super::context_cameras::SimContextCameras;
use super::stage::SimImdStage;
use super::stereoscope::{SampleHolder, StereoscopeModel, render_stereoscope};
use super::world::{ImdStageConfig, ImdWorld};
use crate::devices::clock::{Clock, RealClock, VirtualClock};
use crate::devices::{Camera, DeviceError, Frame};
use std::sync::Arc;

const STEREOSCOPE: &str = "stereoscope camera (simulated)";

/// Frame rate of the simulated stereoscope camera: a grab waits for the next frame boundary, as a
/// live camera's newest frame after a move does.
pub const STEREOSCOPE_FPS: f64 = 15.0;

/// The stereoscope camera: renders the holder where the stage has it at the rig clock's now.
pub struct SimStereoscopeCamera {
    world: Arc<ImdWorld>,
    model: StereoscopeModel,
    holder: SampleHolder,
    frames: u64,
    noise_seed: u64,
}

impl SimStereoscopeCamera {
    /// The optics of this camera.
    pub fn model(&self) -> &StereoscopeModel {
        &self.model
    }
}

impl Camera for SimStereoscopeCamera {
    fn name(&self) -> &str {
        STEREOSCOPE
    }

    fn resolution(&self) -> (u32, u32) {
        (self.model.width, self.model.height)
    }

    fn grab(&mut self) -> Result<Frame, DeviceError> {
        let now_s = self.world.clock().now().as_secs_f64();
        let next_s = ((now_s * STEREOSCOPE_FPS).floor() + 1.0) / STEREOSCOPE_FPS;
        let until = std::time::Duration::from_secs_f64(next_s);
        self.world.wait_until(until, &crate::tasks::Cancel::never());
        let now = self.world.clock().now();
        let centre = self.world.stage_origin_mm_at(now);
        self.frames += 1;
        let seed = self.noise_seed.wrapping_mul(0x2545_F491_4F6C_DD1D) ^ self.frames;
        let focal = self.world.scene().focal_plane_z_mm;
        let image = render_stereoscope(&self.model, &self.holder, centre.into(), focal, seed)
            .map_err(|e| DeviceError::Failed {
                device: STEREOSCOPE.into(),
                operation: "grab",
                reason: e.to_string(),
            })?;
        Ok(Frame {
            image,
            timestamp_ms: now.as_secs_f64() * 1e3,
        })
    }
}

/// The simulated IMD rig's devices.
pub struct SimImdRig {
    /// The shared truth.
    pub world: Arc<ImdWorld>,
    /// The stage that carries the sample holder.
    pub stage: SimImdStage,
    /// The three context cameras.
    pub context: SimContextCameras,
    /// The stereoscope camera.
    pub stereoscope: SimStereoscopeCamera,
}

impl SimImdRig {
    /// A rig on `clock` with the given table and stage.
    pub fn new(
        clock: Arc<dyn Clock>,
        scene: ImdScene,
        stage_config: ImdStageConfig,
        noise_seed: u64,
    ) -> Result<Self, DeviceError> {
        let world = ImdWorld::new(clock, scene, stage_config);
        Ok(Self {
            stage: SimImdStage::new(world.clone()),
            context: SimContextCameras::new(world.clone(), noise_seed)?,
            stereoscope: SimStereoscopeCamera {
                world: world.clone(),
                model: StereoscopeModel::default(),
                holder: SampleHolder::default(),
                frames: 0,
                noise_seed,
            },
            world,
        })
    }

    /// The default table on virtual rig time (fast, reproducible).
    pub fn virtual_time(scene: ImdScene, noise_seed: u64) -> Result<Self, DeviceError> {
        Self::new(
            Arc::new(VirtualClock::default()),
            scene,
            ImdStageConfig::default(),
            noise_seed,
        )
    }

    /// The default table on the wall clock (the app's live rig).
    pub fn real_time(scene: ImdScene, noise_seed: u64) -> Result<Self, DeviceError> {
        Self::new(
            Arc::new(RealClock::default()),
            scene,
            ImdStageConfig::default(),
            noise_seed,
        )
    }
}
