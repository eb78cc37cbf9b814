//! The GenICam features the Aravis driver sets (issue 13 item 3): pixel format, then exposure,
//! gain and frame rate, each checked against the camera's own range, its automatic mode switched
//! off, set and read back; and the continuous stream into [`super::BUFFERS`] buffers.

use super::{BUFFERS, PixelFormat, failed};
use crate::devices::DeviceError;
use ::aravis::Auto;
use ::aravis::glib;
use ::aravis::prelude::*;
use std::time::Duration;

/// A camera setting that is a number with a range: exposure, gain, frame rate.
pub(super) struct Setting {
    pub(super) operation: &'static str,
    pub(super) unit: &'static str,
    available: fn(&::aravis::Camera) -> Result<bool, glib::Error>,
    bounds: fn(&::aravis::Camera) -> Result<(f64, f64), glib::Error>,
    manual: fn(&::aravis::Camera) -> Result<(), glib::Error>,
    set: fn(&::aravis::Camera, f64) -> Result<(), glib::Error>,
    get: fn(&::aravis::Camera) -> Result<f64, glib::Error>,
}

pub(super) const EXPOSURE: Setting = Setting {
    operation: "set exposure",
    unit: " µs",
    available: |c| c.is_exposure_time_available(),
    bounds: |c| c.exposure_time_bounds(),
    manual: |c| match c.is_exposure_auto_available()? {
        true => c.set_exposure_time_auto(Auto::Off),
        false => Ok(()),
    },
    set: |c, v| c.set_exposure_time(v),
    get: |c| c.exposure_time(),
};

pub(super) const GAIN: Setting = Setting {
    operation: "set gain",
    unit: "",
    available: |c| c.is_gain_available(),
    bounds: |c| c.gain_bounds(),
    manual: |c| match c.is_gain_auto_available()? {
        true => c.set_gain_auto(Auto::Off),
        false => Ok(()),
    },
    set: |c, v| c.set_gain(v),
    get: |c| c.gain(),
};

pub(super) const FRAME_RATE: Setting = Setting {
    operation: "set frame rate",
    unit: " frames/s",
    available: |c| c.is_frame_rate_available(),
    bounds: |c| c.frame_rate_bounds(),
    manual: |_| Ok(()),
    set: |c, v| c.set_frame_rate(v),
    get: |c| c.frame_rate(),
};

pub(super) fn read(
    camera: &::aravis::Camera,
    device: &str,
    s: &Setting,
) -> Result<f64, DeviceError> {
    (s.get)(camera).map_err(|e| failed(device, s.operation, e.message()))
}

/// Check `value` against the camera's range for `s`, switch its automatic mode off, set it and
/// read it back.
pub(super) fn apply(
    camera: &::aravis::Camera,
    device: &str,
    s: &Setting,
    value: f64,
) -> Result<f64, DeviceError> {
    let fail = |e: glib::Error| failed(device, s.operation, e.message());
    let refuse = |reason: String| DeviceError::InvalidArgument {
        device: device.to_string(),
        operation: s.operation,
        reason,
    };
    if !(s.available)(camera).map_err(fail)? {
        return Err(refuse("the camera does not offer this setting".into()));
    }
    let (min, max) = (s.bounds)(camera).map_err(fail)?;
    if !(value.is_finite() && min <= value && value <= max) {
        return Err(refuse(format!(
            "{value}{unit} is outside the camera's range {min}..={max}{unit}",
            unit = s.unit
        )));
    }
    (s.manual)(camera).map_err(fail)?;
    (s.set)(camera, value).map_err(fail)?;
    (s.get)(camera).map_err(fail)
}

/// How long a grab waits for a frame: two frame periods and an exposure, plus 1 s.
pub(super) fn frame_deadline(camera: &::aravis::Camera) -> Duration {
    let period_s = camera
        .frame_rate()
        .ok()
        .filter(|f| *f > 0.0)
        .map_or(0.0, |f| 1.0 / f);
    let exposure_s = camera.exposure_time().map_or(0.0, |us| us.max(0.0) / 1e6);
    Duration::from_secs(1) + Duration::from_secs_f64(2.0 * period_s + exposure_s)
}

/// Ask for `format`, if the camera offers it.
pub(super) fn set_pixel_format(
    camera: &::aravis::Camera,
    format: PixelFormat,
) -> Result<(), String> {
    let offered = camera
        .dup_available_pixel_formats()
        .map_err(|e| e.message().to_string())?;
    if !offered.contains(&i64::from(format.aravis().raw())) {
        let names = camera
            .dup_available_pixel_formats_as_strings()
            .map(|n| n.join(", "))
            .unwrap_or_else(|e| e.message().to_string());
        return Err(format!(
            "{} is not offered (the camera offers {names})",
            format.name()
        ));
    }
    camera
        .set_pixel_format(format.aravis())
        .map_err(|e| e.message().to_string())
}

/// Continuous acquisition into [`BUFFERS`] buffers of the camera's payload size.
pub(super) fn start_stream(camera: &::aravis::Camera) -> Result<::aravis::Stream, String> {
    let text = |e: glib::Error| e.message().to_string();
    camera
        .set_acquisition_mode(::aravis::AcquisitionMode::Continuous)
        .map_err(text)?;
    let stream = camera.create_stream().map_err(text)?;
    let payload = camera.payload().map_err(text)? as usize;
    for _ in 0..BUFFERS {
        stream.push_buffer(::aravis::Buffer::new_allocate(payload));
    }
    camera.start_acquisition().map_err(text)?;
    Ok(stream)
}
