//! Camera grabber thread (DESIGN.md "camera grabbers"): grabs frames as fast as the pacing
//! allows and keeps only the newest ("latest wins", never a backlog).

use crate::devices::{Camera, DeviceError, Frame};
use crate::tasks::Cancel;
use crate::workflow::frames::FrameSource;
use opencv::core::Mat;
use opencv::imgproc;
use opencv::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The newest frame, ready for display (RGB) and for vision (BGR).
pub struct LiveFrame {
    /// Frame number since the grabber started.
    pub seq: u64,
    /// Capture time on the rig clock, ms.
    pub timestamp_ms: f64,
    /// The frame as an egui image, for the live view.
    pub rgb: egui::ColorImage,
    /// The frame as grabbed (BGR), for Snap and vision; shared with the workflows' newest
    /// frame, not copied.
    pub bgr: Arc<Mat>,
}

/// A change to the camera, run on the grabber thread between two frames.
pub type CameraCommand<C> = Box<dyn FnOnce(&mut C) + Send>;

struct Shared {
    latest: Mutex<Option<LiveFrame>>,
    /// The newest frame as grabbed (the same pixels as `latest`'s), kept for workflows (the
    /// UI takes `latest`); copied only when a workflow asks for it.
    newest: Mutex<Option<(f64, Arc<Mat>)>>,
    last_error: Mutex<Option<String>>,
    running: AtomicBool,
    video_on: AtomicBool,
}

/// Handle to the grabber thread. Dropping it stops the thread.
pub struct Grabber<C: Camera + 'static> {
    shared: Arc<Shared>,
    name: String,
    commands: crossbeam_channel::Sender<CameraCommand<C>>,
    thread: Option<JoinHandle<()>>,
}

impl<C: Camera + 'static> Grabber<C> {
    /// Start grabbing from `camera` at up to `max_fps`; `repaint` is called after each new frame.
    pub fn start(mut camera: C, max_fps: f64, repaint: Arc<dyn Fn() + Send + Sync>) -> Self {
        let name = camera.name().to_string();
        let shared = Arc::new(Shared {
            latest: Mutex::new(None),
            newest: Mutex::new(None),
            last_error: Mutex::new(None),
            running: AtomicBool::new(true),
            video_on: AtomicBool::new(true),
        });
        let (commands, rx) = crossbeam_channel::unbounded::<CameraCommand<C>>();
        let period = Duration::from_secs_f64(1.0 / max_fps.max(1.0));
        let worker = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name("camera-grabber".into())
            .spawn(move || {
                let mut seq = 0u64;
                while worker.running.load(Ordering::SeqCst) {
                    let started = Instant::now();
                    for command in rx.try_iter() {
                        command(&mut camera);
                    }
                    if worker.video_on.load(Ordering::SeqCst) {
                        seq += 1;
                        let outcome = camera.grab().map_err(|e| e.to_string()).and_then(|f| {
                            let image = Arc::new(f.image);
                            *lock(&worker.newest) = Some((f.timestamp_ms, Arc::clone(&image)));
                            to_live(seq, f.timestamp_ms, image)
                        });
                        match outcome {
                            Ok(frame) => {
                                *lock(&worker.latest) = Some(frame);
                                *lock(&worker.last_error) = None;
                                repaint();
                            }
                            Err(e) => *lock(&worker.last_error) = Some(e),
                        }
                    }
                    if let Some(rest) = period.checked_sub(started.elapsed()) {
                        std::thread::sleep(rest);
                    }
                }
            })
            .ok();
        Self {
            shared,
            name,
            commands,
            thread,
        }
    }

    /// Take the newest frame if one arrived since the last call.
    pub fn take_latest(&self) -> Option<LiveFrame> {
        lock(&self.shared.latest).take()
    }

    /// The last grab error, in the camera's words, until a grab succeeds again.
    pub fn last_error(&self) -> Option<String> {
        lock(&self.shared.last_error).clone()
    }

    /// Switch the live video on or off (seed 001 "Video" button).
    pub fn set_video(&self, on: bool) {
        self.shared.video_on.store(on, Ordering::SeqCst);
    }

    /// Whether live video is on.
    pub fn video_on(&self) -> bool {
        self.shared.video_on.load(Ordering::SeqCst)
    }

    /// True if the grabber thread could be started.
    pub fn is_running(&self) -> bool {
        self.thread.is_some()
    }

    /// A frame source for workflows, fed by this grabber (seed 001 Fig. 6 "obtaining color
    /// images" during Auto microinjection).
    pub fn frames(&self) -> GrabberFrames {
        GrabberFrames {
            shared: Arc::clone(&self.shared),
            name: self.name.clone(),
        }
    }

    /// Run `command` on the camera between two frames.
    pub fn configure(&self, command: CameraCommand<C>) {
        // A send fails only when the thread has ended; then there is no camera to configure.
        let _ = self.commands.send(command);
    }
}

impl<C: Camera + 'static> Drop for Grabber<C> {
    fn drop(&mut self) {
        self.shared.running.store(false, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Frames from a running [`Grabber`], for a workflow on another thread.
pub struct GrabberFrames {
    shared: Arc<Shared>,
    name: String,
}

impl FrameSource for GrabberFrames {
    /// Wait (in real time, 2 ms steps) for a frame captured at or after rig time `t`.
    fn frame_after(&mut self, t: Duration, cancel: &Cancel) -> Result<Frame, DeviceError> {
        let deadline = Instant::now() + FRAME_DEADLINE;
        loop {
            if cancel.is_cancelled() {
                return Err(DeviceError::Cancelled {
                    device: self.name.clone(),
                    operation: "wait for a frame",
                });
            }
            if let Some((timestamp_ms, image)) = lock(&self.shared.newest).as_ref()
                && *timestamp_ms >= t.as_secs_f64() * 1e3
            {
                return Ok(Frame {
                    image: image.try_clone().map_err(|e| DeviceError::Protocol {
                        device: self.name.clone(),
                        command: "copy the newest frame",
                        reason: e.to_string(),
                    })?,
                    timestamp_ms: *timestamp_ms,
                });
            }
            if Instant::now() > deadline || !self.shared.running.load(Ordering::SeqCst) {
                return Err(DeviceError::Timeout {
                    device: self.name.clone(),
                    operation: "wait for a frame",
                    after: FRAME_DEADLINE,
                });
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}

/// How long a workflow waits for a fresh frame before the camera counts as stalled.
pub const FRAME_DEADLINE: Duration = Duration::from_secs(5);

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// Convert a BGR frame for display.
fn to_live(seq: u64, timestamp_ms: f64, bgr: Arc<Mat>) -> Result<LiveFrame, String> {
    Ok(LiveFrame {
        seq,
        timestamp_ms,
        rgb: mat_to_color_image(&bgr).map_err(|e| format!("camera frame: {e}"))?,
        bgr,
    })
}

/// An OpenCV 8-bit image (BGR, or single-channel gray) as an egui image: one conversion,
/// written by `cvt_color` straight into the image's pixels (RGBA, opaque, so premultiplied
/// alpha equals straight alpha), with no intermediate RGB copy.
pub fn mat_to_color_image(image: &Mat) -> Result<egui::ColorImage, String> {
    let code = match image.channels() {
        1 => imgproc::COLOR_GRAY2RGBA,
        3 => imgproc::COLOR_BGR2RGBA,
        n => return Err(format!("cannot display an image with {n} channels")),
    };
    let (cols, rows) = (image.cols(), image.rows());
    let size = [cols.max(0) as usize, rows.max(0) as usize];
    let mut pixels = vec![egui::Color32::BLACK; size[0] * size[1]];
    if pixels.is_empty() {
        return Ok(egui::ColorImage::new(size, pixels));
    }
    let bytes: &mut [u8] = bytemuck::cast_slice_mut(&mut pixels);
    let start = bytes.as_ptr();
    let mut rgba = Mat::new_rows_cols_with_bytes_mut::<opencv::core::Vec4b>(rows, cols, bytes)
        .map_err(|e| format!("display buffer: {e}"))?;
    imgproc::cvt_color_def(image, &mut rgba, code)
        .map_err(|e| format!("conversion to RGBA failed: {e}"))?;
    if !std::ptr::eq(rgba.data(), start) {
        return Err("conversion to RGBA wrote outside the display buffer".into());
    }
    drop(rgba);
    Ok(egui::ColorImage::new(size, pixels))
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::{CV_8UC1, CV_8UC3, Scalar};

    #[test]
    fn one_conversion_gives_opaque_rgba_from_bgr_and_gray() {
        let bgr =
            Mat::new_rows_cols_with_default(3, 5, CV_8UC3, Scalar::new(10.0, 20.0, 30.0, 0.0))
                .unwrap();
        let image = mat_to_color_image(&bgr).unwrap();
        assert_eq!(image.size, [5, 3]);
        assert!(
            image
                .pixels
                .iter()
                .all(|p| p.to_array() == [30, 20, 10, 255])
        );
        let gray = Mat::new_rows_cols_with_default(2, 2, CV_8UC1, Scalar::all(7.0)).unwrap();
        let image = mat_to_color_image(&gray).unwrap();
        assert!(image.pixels.iter().all(|p| p.to_array() == [7, 7, 7, 255]));
        let empty = mat_to_color_image(&Mat::default()).unwrap();
        assert_eq!(empty.size, [0, 0]);
    }
}
