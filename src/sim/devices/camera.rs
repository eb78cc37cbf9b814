//! The simulated microscope camera: renders what the stereo microscope of seed 001 Table 1
//! would show of the MAM dish (Fig. 1, Fig. 7) at the rig's current stage position, focus and
//! needle position.

use crate::devices::{Camera, DeviceError, Frame};
use crate::sim::devices::world::SimWorld;
use crate::sim::{CameraModel, GroundTruth, Illumination, Scene, View, render};
use std::sync::{Arc, Mutex};

/// Switches the simulated illumination from another thread (the UI's parameter region) while a
/// grabber thread owns the camera.
#[derive(Clone, Debug)]
pub struct IlluminationSwitch(Arc<Mutex<Illumination>>);

impl IlluminationSwitch {
    /// Light the dish this way from the next frame on.
    pub fn set(&self, illumination: Illumination) {
        *self.0.lock().unwrap_or_else(|p| p.into_inner()) = illumination;
    }

    /// The illumination in force.
    pub fn get(&self) -> Illumination {
        *self.0.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// The microscope camera of the simulated rig, looking at a [`Scene`] through a [`CameraModel`]
/// wherever the world's XY stage has carried the dish (seed 001 Fig. 4b, Fig. 7).
pub struct SimCamera {
    world: Arc<SimWorld>,
    scene: Scene,
    model: CameraModel,
    illumination: IlluminationSwitch,
    frames: u64,
}

impl SimCamera {
    /// The name used in logs and errors.
    pub const NAME: &'static str = "microscope camera (simulated)";

    /// A camera on `world` looking at `scene`.
    pub fn new(
        world: Arc<SimWorld>,
        scene: Scene,
        model: CameraModel,
        illumination: Illumination,
    ) -> Self {
        Self {
            world,
            scene,
            model,
            illumination: IlluminationSwitch(Arc::new(Mutex::new(illumination))),
            frames: 0,
        }
    }

    /// Switch between bright-field and dark-background illumination.
    pub fn set_illumination(&mut self, illumination: Illumination) {
        self.illumination.set(illumination);
    }

    /// The current illumination.
    pub fn illumination(&self) -> Illumination {
        self.illumination.get()
    }

    /// A handle that switches this camera's illumination from another thread.
    pub fn illumination_switch(&self) -> IlluminationSwitch {
        self.illumination.clone()
    }

    /// The view the next frame will show: the dish point on the optical axis is the stage
    /// position minus the dish origin, focus and needle come from the world, and the frame
    /// counter seeds the sensor noise.
    pub fn view(&self) -> View {
        let stage = self.world.stage_position_um();
        let origin = self.world.config().dish_origin_um;
        View {
            axis_dish_um: [stage[0] - origin[0], stage[1] - origin[1]],
            focus_error_um: self.world.focus_um(),
            needle_tip_rel_axis_um: Some(self.world.needle_tip_rel_axis_um()),
            illumination: self.illumination.get(),
            noise_seed: self.frames.wrapping_mul(0x9e37_79b9_7f4a_7c15),
        }
    }

    /// Grab a frame and the ground truth of what it shows.
    pub fn grab_with_truth(&mut self) -> Result<(Frame, GroundTruth), DeviceError> {
        let timestamp_ms = self.world.clock().now().as_secs_f64() * 1e3;
        let view = self.view();
        self.frames += 1;
        let (image, truth) =
            render(&self.scene, &view, &self.model).map_err(|e| DeviceError::Failed {
                device: Self::NAME.to_owned(),
                operation: "grab (render frame)",
                reason: e.to_string(),
            })?;
        Ok((
            Frame {
                image,
                timestamp_ms,
            },
            truth,
        ))
    }
}

impl Camera for SimCamera {
    fn name(&self) -> &str {
        Self::NAME
    }

    fn resolution(&self) -> (u32, u32) {
        (self.model.width, self.model.height)
    }

    fn grab(&mut self) -> Result<Frame, DeviceError> {
        self.grab_with_truth().map(|(frame, _)| frame)
    }
}
