//! Recording context-camera frames in the layout `replay --pipeline pose` reads (issue 6 item
//! 6): one folder per camera name, each frame a PNG named by its capture time in whole ms
//! (`hd/000120.png`), the pose rig file beside them as `rig.toml`.

use crate::devices::DeviceError;
use crate::devices::context_cameras::{ContextCameras, ContextFrame};
use crate::tasks::Cancel;
use crate::vision::pose::PoseRig;
use opencv::core::Vector;
use opencv::imgcodecs;
use std::path::{Path, PathBuf};

const NAME: &str = "frame recorder";

/// The file a frame of `camera_name` taken at `t_ms` is recorded as.
pub fn frame_path(dir: &Path, camera_name: &str, t_ms: u64) -> PathBuf {
    dir.join(camera_name).join(format!("{t_ms:06}.png"))
}

/// Context cameras that also write every frame they deliver under a folder.
pub struct Recording<C> {
    inner: C,
    dir: PathBuf,
}

impl<C: ContextCameras> Recording<C> {
    /// Record `inner`'s frames under `dir` (created, with one folder per camera and
    /// `rig.toml`).
    pub fn new(inner: C, dir: &Path) -> Result<Self, DeviceError> {
        let failed = |reason: String| DeviceError::Failed {
            device: NAME.into(),
            operation: "create",
            reason,
        };
        let rig = inner.pose_rig();
        for c in &rig.cameras {
            std::fs::create_dir_all(dir.join(&c.name))
                .map_err(|e| failed(format!("{}: {e}", dir.display())))?;
        }
        std::fs::write(dir.join("rig.toml"), rig.to_toml()).map_err(|e| failed(e.to_string()))?;
        Ok(Self {
            inner,
            dir: dir.to_path_buf(),
        })
    }
}

impl<C: ContextCameras> ContextCameras for Recording<C> {
    fn pose_rig(&self) -> &PoseRig {
        self.inner.pose_rig()
    }

    fn next_frame(&mut self, cancel: &Cancel) -> Result<ContextFrame, DeviceError> {
        let frame = self.inner.next_frame(cancel)?;
        let name = &self.inner.pose_rig().cameras[frame.camera].name;
        let path = frame_path(&self.dir, name, (frame.t_s * 1e3).round() as u64);
        let written = imgcodecs::imwrite(&path, &frame.image, &Vector::new());
        if !matches!(written, Ok(true)) {
            return Err(DeviceError::Failed {
                device: NAME.into(),
                operation: "write frame",
                reason: format!("cannot write {}", path.display()),
            });
        }
        Ok(frame)
    }
}
