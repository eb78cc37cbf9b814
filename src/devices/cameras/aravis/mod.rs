//! GenICam cameras (GigE Vision, USB3 Vision) through Aravis 0.8, the `aravis` crate over
//! Debian's libaravis (issue 13 item 3; PROTOCOLS.md "Cameras"). Most microscope cameras a lab
//! owns speak GenICam. The camera is opened by its Aravis device id (or the first one found),
//! given its pixel format, exposure, gain and frame rate, each checked against the camera's own
//! range and read back; then it streams continuously into [`BUFFERS`] buffers.
//!
//! A grab takes the newest complete buffer (older ones go straight back to the stream) and
//! converts it in place into the frame's BGR image ([`pixels::to_bgr`]): one copy from the
//! camera's buffer to the `Mat`, the conversion itself. The frame is stamped on the rig clock
//! with the time its first packet reached the host ([`rig_time_ms`]); the camera's own frame id
//! and timestamp are kept in [`FrameInfo`].

mod features;
pub mod pixels;

pub use pixels::PixelFormat;

use crate::devices::{Camera, Clock, DeviceError, Frame};
use ::aravis::glib;
use ::aravis::prelude::*;
use ::aravis::{BufferPayloadType, BufferStatus};
use features::{
    EXPOSURE, FRAME_RATE, GAIN, apply, frame_deadline, read, set_pixel_format, start_stream,
};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// Buffers queued on the stream: the newest is taken, the rest keep the stream fed meanwhile.
pub const BUFFERS: usize = 8;

/// A frame older than this when grabbed (or stamped in the future) means the host clock jumped:
/// it is stamped when grabbed instead.
const MAX_FRAME_AGE: Duration = Duration::from_secs(5);

/// What to open and what to ask of it (a rig file's `[camera]` with `driver = "aravis"`).
#[derive(Clone, Debug, PartialEq)]
pub struct AravisSettings {
    /// The Aravis device id (`arv-tool-0.8` lists them; the fake camera is
    /// `Aravis-Fake-<serial>`) or the camera's IP address; `None` opens the first camera found.
    pub device: Option<String>,
    /// The pixel format to stream in.
    pub pixel_format: PixelFormat,
    /// Exposure time in µs (GenICam `ExposureTime`); `None` leaves the camera's.
    pub exposure_us: Option<f64>,
    /// Gain in the camera's units (GenICam `Gain`, usually dB); `None` leaves the camera's.
    pub gain: Option<f64>,
    /// Frames per second (GenICam `AcquisitionFrameRate`); `None` leaves the camera's.
    pub fps: Option<f64>,
}

/// The camera's own facts about the last frame grabbed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameInfo {
    /// The camera's frame counter (GigE Vision block id).
    pub frame_id: u64,
    /// The camera's timestamp in ns, on its own clock.
    pub camera_timestamp_ns: u64,
    /// The frame's time on the rig clock, ms (as in [`Frame::timestamp_ms`]).
    pub timestamp_ms: f64,
}

/// Aravis's device list is process-wide state: every call here that reads or updates it
/// (discovery, opening) holds this lock.
static SYSTEM: Mutex<()> = Mutex::new(());

fn system() -> MutexGuard<'static, ()> {
    SYSTEM
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// The device ids of the GenICam cameras Aravis finds now (GigE Vision by a broadcast on each
/// network interface, about 1 s; USB3 Vision on the bus), as [`AravisSettings::device`] takes them.
pub fn discover() -> Vec<String> {
    let _system = system();
    // SAFETY: the list is updated and read under `SYSTEM`, the only place this process touches
    // it, and each id is copied before the lock is released.
    unsafe { ::aravis::get_device_list() }
        .into_iter()
        .map(|d| d.id.to_string_lossy().into_owned())
        .collect()
}

/// The rig-clock time, in ms, of a frame whose first packet reached the host at wall-clock
/// `arrived_ns` (Aravis's `system_timestamp`, ns since the Unix epoch), read when the rig clock
/// shows `rig_now` and the wall clock `wall_now_ns`. An arrival in the future or older than
/// 5 s (the wall clock jumped, or the library stamps another clock) is taken as now.
pub fn rig_time_ms(rig_now: Duration, wall_now_ns: u64, arrived_ns: u64) -> f64 {
    let now_ms = rig_now.as_secs_f64() * 1e3;
    match wall_now_ns.checked_sub(arrived_ns) {
        Some(age) if age <= MAX_FRAME_AGE.as_nanos() as u64 => now_ms - age as f64 / 1e6,
        _ => now_ms,
    }
}

/// A GenICam camera streaming through Aravis, as a [`Camera`].
pub struct AravisCamera {
    name: String,
    stream: ::aravis::Stream,
    camera: ::aravis::Camera,
    clock: Arc<dyn Clock>,
    pixel_format: PixelFormat,
    size: (u32, u32),
    grab_timeout: Duration,
    last: Option<FrameInfo>,
    warnings: Vec<String>,
}

impl AravisCamera {
    /// Open the camera of `settings`, apply its settings and start streaming; frames are stamped
    /// on `clock` (the rig clock). A device that is not there is an error after one discovery
    /// round (about 1 s), naming the cameras that are.
    pub fn open(settings: &AravisSettings, clock: Arc<dyn Clock>) -> Result<Self, DeviceError> {
        let asked = match &settings.device {
            Some(id) => format!("aravis camera '{id}'"),
            None => "aravis camera (the first found)".to_string(),
        };
        let opened = {
            let _system = system();
            ::aravis::Camera::new(settings.device.as_deref())
        };
        let camera = opened.map_err(|e| {
            let found = discover();
            let found = match found.is_empty() {
                true => "none".to_string(),
                false => found.join(", "),
            };
            failed(
                &asked,
                "open",
                format!("{} (cameras found: {found})", e.message()),
            )
        })?;
        let name = match &settings.device {
            Some(_) => asked,
            None => {
                let read = |r: Result<glib::GString, glib::Error>| {
                    r.map(|s| s.to_string()).unwrap_or_else(|e| e.to_string())
                };
                let (vendor, model) = (read(camera.vendor_name()), read(camera.model_name()));
                let serial = read(camera.device_serial_number());
                format!("aravis camera '{vendor}-{model}-{serial}'")
            }
        };
        let format = settings.pixel_format;
        set_pixel_format(&camera, format).map_err(|r| failed(&name, "set pixel format", r))?;
        let mut warnings = Vec::new();
        let asks = [
            (&EXPOSURE, settings.exposure_us),
            (&GAIN, settings.gain),
            (&FRAME_RATE, settings.fps),
        ];
        for (setting, value) in asks {
            let Some(value) = value else { continue };
            let took = apply(&camera, &name, setting, value)?;
            if (took - value).abs() > 1e-3 * value.abs().max(1.0) {
                warnings.push(format!(
                    "{name}: {}: asked {value}{unit}, the camera took {took}{unit}",
                    setting.operation,
                    unit = setting.unit
                ));
            }
        }
        let (_, _, width, height) = camera
            .region()
            .map_err(|e| failed(&name, "read the image size", e.message()))?;
        let stream = start_stream(&camera).map_err(|e| failed(&name, "start streaming", e))?;
        let grab_timeout = frame_deadline(&camera);
        Ok(Self {
            name,
            stream,
            camera,
            clock,
            pixel_format: format,
            size: (width.max(0) as u32, height.max(0) as u32),
            grab_timeout,
            last: None,
            warnings,
        })
    }

    /// Set the exposure time in µs; returns the exposure the camera took. A value outside the
    /// camera's range is refused before anything is sent.
    pub fn set_exposure_us(&mut self, exposure_us: f64) -> Result<f64, DeviceError> {
        let took = apply(&self.camera, &self.name, &EXPOSURE, exposure_us)?;
        self.grab_timeout = frame_deadline(&self.camera);
        Ok(took)
    }

    /// Set the gain in the camera's units; returns the gain the camera took.
    pub fn set_gain(&mut self, gain: f64) -> Result<f64, DeviceError> {
        apply(&self.camera, &self.name, &GAIN, gain)
    }

    /// Set the frame rate in frames/s; returns the rate the camera took.
    pub fn set_fps(&mut self, fps: f64) -> Result<f64, DeviceError> {
        let took = apply(&self.camera, &self.name, &FRAME_RATE, fps)?;
        self.grab_timeout = frame_deadline(&self.camera);
        Ok(took)
    }

    /// The exposure time in µs, as the camera reports it now.
    pub fn exposure_us(&self) -> Result<f64, DeviceError> {
        read(&self.camera, &self.name, &EXPOSURE)
    }

    /// The gain, as the camera reports it now.
    pub fn gain(&self) -> Result<f64, DeviceError> {
        read(&self.camera, &self.name, &GAIN)
    }

    /// The frame rate in frames/s, as the camera reports it now.
    pub fn fps(&self) -> Result<f64, DeviceError> {
        read(&self.camera, &self.name, &FRAME_RATE)
    }

    /// The pixel format streamed.
    pub fn pixel_format(&self) -> PixelFormat {
        self.pixel_format
    }

    /// Settings from the rig file the camera changed (e.g. an exposure rounded to its step).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The camera's frame id and timestamp of the last frame grabbed.
    pub fn last_frame(&self) -> Option<FrameInfo> {
        self.last
    }

    /// The frame in `buffer`, converted and stamped; the buffer is not kept.
    fn frame(&mut self, buffer: &::aravis::Buffer) -> Result<Frame, DeviceError> {
        let fail = |reason: String| failed(&self.name, "grab", reason);
        let frame_id = buffer.frame_id();
        let status = buffer.status();
        if status != BufferStatus::Success {
            return Err(fail(format!(
                "frame {frame_id} arrived incomplete: {status:?}"
            )));
        }
        if buffer.payload_type() != BufferPayloadType::Image {
            let kind = buffer.payload_type();
            return Err(fail(format!("frame {frame_id} is not an image: {kind:?}")));
        }
        let code = buffer.image_pixel_format();
        let format = PixelFormat::from_aravis(code).ok_or_else(|| {
            fail(format!(
                "pixel format 0x{:08x} is not one the driver converts",
                code.raw()
            ))
        })?;
        let timestamp_ms =
            rig_time_ms(self.clock.now(), wall_clock_ns(), buffer.system_timestamp());
        let (data, len) = buffer.data();
        if data.is_null() {
            return Err(fail(format!("frame {frame_id} has no data")));
        }
        // SAFETY: Aravis owns `len` bytes at `data` while the buffer is out of the stream, and the
        // caller gives it back only after this function returns.
        let bytes = unsafe { std::slice::from_raw_parts(data, len) };
        let image = pixels::to_bgr(bytes, buffer.image_width(), buffer.image_height(), format)
            .map_err(|e| fail(format!("frame {frame_id}: {e}")))?;
        self.last = Some(FrameInfo {
            frame_id,
            camera_timestamp_ns: buffer.timestamp(),
            timestamp_ms,
        });
        Ok(Frame {
            image,
            timestamp_ms,
        })
    }
}

impl Camera for AravisCamera {
    fn name(&self) -> &str {
        &self.name
    }

    fn resolution(&self) -> (u32, u32) {
        self.size
    }

    /// The newest complete frame, waiting for one up to two frame periods and an exposure plus
    /// 1 s. Older frames waiting in the stream are dropped (latest wins).
    fn grab(&mut self) -> Result<Frame, DeviceError> {
        let timeout_us = self.grab_timeout.as_micros() as u64;
        let Some(mut buffer) = self.stream.timeout_pop_buffer(timeout_us) else {
            return Err(DeviceError::Timeout {
                device: self.name.clone(),
                operation: "grab",
                after: self.grab_timeout,
            });
        };
        while let Some(newer) = self.stream.try_pop_buffer() {
            self.stream
                .push_buffer(std::mem::replace(&mut buffer, newer));
        }
        let frame = self.frame(&buffer);
        self.stream.push_buffer(buffer);
        frame
    }
}

impl Drop for AravisCamera {
    /// Stop the acquisition; the stream and the camera's control channel close after it.
    fn drop(&mut self) {
        if let Err(e) = self.camera.stop_acquisition() {
            tracing::warn!("{}: stop acquisition: {}", self.name, e.message());
        }
    }
}

fn failed(device: &str, operation: &'static str, reason: impl ToString) -> DeviceError {
    DeviceError::Failed {
        device: device.to_string(),
        operation,
        reason: reason.to_string(),
    }
}

/// Ns since the Unix epoch on the wall clock (the clock of Aravis's `system_timestamp`).
fn wall_clock_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_is_stamped_when_it_reached_the_host_on_the_rig_clock() {
        let rig_now = Duration::from_millis(5_000);
        let wall_now = 1_800_000_000_000_000_000;
        assert_eq!(
            rig_time_ms(rig_now, wall_now, wall_now - 12_000_000),
            4_988.0
        );
        assert_eq!(rig_time_ms(rig_now, wall_now, wall_now), 5_000.0);
        assert_eq!(
            rig_time_ms(rig_now, wall_now, wall_now + 1),
            5_000.0,
            "future"
        );
        assert_eq!(
            rig_time_ms(rig_now, wall_now, 0),
            5_000.0,
            "no system timestamp"
        );
        assert_eq!(
            rig_time_ms(rig_now, wall_now, wall_now - 6_000_000_000),
            5_000.0,
            "jump"
        );
    }
}
