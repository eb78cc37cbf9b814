//! Real cameras (issue 4 item 8; PROTOCOLS.md "Cameras"). The simulated microscope camera is
//! [`crate::sim::devices::camera`].
//!
//! | module | what |
//! |---|---|
//! | [`aravis`] | GenICam (GigE Vision, USB3 Vision) cameras through Aravis 0.8 |
//! | [`opencv`] | OpenCV videoio: V4L2 device by index or path, or a video file |
//! | [`folder`] | an image folder played as a stream at a given fps |

pub mod aravis;
pub mod folder;
pub mod opencv;

use crate::devices::{Camera, DeviceError, Frame};

/// A boxed camera is a camera, so a rig's `Box<dyn Camera>` runs under
/// [`crate::runtime::Grabber`].
impl Camera for Box<dyn Camera> {
    fn name(&self) -> &str {
        (**self).name()
    }

    fn resolution(&self) -> (u32, u32) {
        (**self).resolution()
    }

    fn grab(&mut self) -> Result<Frame, DeviceError> {
        (**self).grab()
    }
}
