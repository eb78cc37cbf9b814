//! The TOML shapes of a rig file (every leaf [`Spanned`], so each check can name its line) and
//! their checks into [`RigFile`] (issue 4 item 9; the file format is documented in
//! `layouts/rig-sim.toml`).

use super::checks::{RawAxis, axes, finite, pixels, positive, required, unknown_driver};
use super::spans::Source;
use crate::devices::InjectorSettings;
use crate::devices::cameras::aravis::{AravisSettings, PixelFormat};
use crate::devices::cameras::opencv::{CaptureSource, OpenCvSettings};
use crate::devices::drivers::nanoject::SerialLine;
use crate::rig::file::{
    CameraSpec, InjectorSpec, ManipulatorDriver, ManipulatorSpec, RigError, RigFile, StageDriver,
    StageSpec,
};
use serde::Deserialize;
use std::path::Path;
use toml::Spanned;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRig {
    stage: RawStage,
    manipulator: RawManipulator,
    injector: RawInjector,
    camera: RawCamera,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStage {
    driver: Spanned<String>,
    port: Option<Spanned<String>>,
    x: RawAxis,
    y: RawAxis,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawManipulator {
    driver: Spanned<String>,
    port: Option<Spanned<String>>,
    drive: Option<Spanned<i64>>,
    x: RawAxis,
    y: RawAxis,
    z: RawAxis,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawInjector {
    driver: Spanned<String>,
    port: Option<Spanned<String>>,
    line: Option<Spanned<SerialLine>>,
    volume_nl: Option<Spanned<f64>>,
    rate_nl_per_s: Option<Spanned<f64>>,
    pulse_log: Option<Spanned<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCamera {
    driver: Spanned<String>,
    index: Option<Spanned<i64>>,
    path: Option<Spanned<String>>,
    width: Option<Spanned<i64>>,
    height: Option<Spanned<i64>>,
    exposure: Option<Spanned<f64>>,
    #[serde(rename = "loop")]
    loop_file: Option<Spanned<bool>>,
    fps: Option<Spanned<f64>>,
    device: Option<Spanned<String>>,
    pixel_format: Option<Spanned<String>>,
    exposure_us: Option<Spanned<f64>>,
    gain: Option<Spanned<f64>>,
}

/// Parse and check a whole rig file.
pub(crate) fn parse(path: &Path, text: &str) -> Result<RigFile, RigError> {
    let src = Source::new(path, text);
    let raw: RawRig = toml::from_str(text).map_err(|e| src.toml_error(&e))?;
    Ok(RigFile {
        path: path.to_path_buf(),
        stage: stage(&src, raw.stage)?,
        manipulator: manipulator(&src, raw.manipulator)?,
        injector: injector(&src, raw.injector)?,
        camera: camera(&src, raw.camera)?,
    })
}

fn stage(src: &Source, s: RawStage) -> Result<StageSpec, RigError> {
    let driver = match s.driver.get_ref().as_str() {
        "sim" => StageDriver::Sim,
        "thorlabs-bbd103" => StageDriver::ThorlabsBbd103 {
            port: required(src, "stage.port", &s.port, &s.driver)?
                .get_ref()
                .clone(),
        },
        _ => {
            return Err(unknown_driver(
                src,
                "stage",
                &s.driver,
                "sim, thorlabs-bbd103",
            ));
        }
    };
    let axes = axes(src, "stage", [&s.x, &s.y])?;
    Ok(StageSpec { driver, axes })
}

fn manipulator(src: &Source, m: RawManipulator) -> Result<ManipulatorSpec, RigError> {
    let driver = match m.driver.get_ref().as_str() {
        "sim" => ManipulatorDriver::Sim,
        "sutter-mpc200" => {
            let port = required(src, "manipulator.port", &m.port, &m.driver)?;
            let drive = match &m.drive {
                None => 1,
                Some(d) if (1..=4).contains(d.get_ref()) => *d.get_ref() as u8,
                Some(d) => {
                    let reason = format!("drive {} is not 1..=4", d.get_ref());
                    return Err(src.error(d.span(), "manipulator.drive", reason));
                }
            };
            ManipulatorDriver::SutterMpc200 {
                port: port.get_ref().clone(),
                drive,
            }
        }
        _ => {
            return Err(unknown_driver(
                src,
                "manipulator",
                &m.driver,
                "sim, sutter-mpc200",
            ));
        }
    };
    let axes = axes(src, "manipulator", [&m.x, &m.y, &m.z])?;
    Ok(ManipulatorSpec { driver, axes })
}

fn injector(src: &Source, j: RawInjector) -> Result<InjectorSpec, RigError> {
    match j.driver.get_ref().as_str() {
        "sim" => Ok(InjectorSpec::Sim {
            pulse_log: j.pulse_log.map(|p| src.resolve(p.get_ref())),
        }),
        "nanoject3-trigger" => {
            let port = required(src, "injector.port", &j.port, &j.driver)?;
            let line = required(src, "injector.line", &j.line, &j.driver)?;
            let volume = required(src, "injector.volume_nl", &j.volume_nl, &j.driver)?;
            let rate = required(src, "injector.rate_nl_per_s", &j.rate_nl_per_s, &j.driver)?;
            Ok(InjectorSpec::Nanoject3Trigger {
                port: port.get_ref().clone(),
                line: *line.get_ref(),
                settings: InjectorSettings {
                    volume_nl: positive(src, "injector.volume_nl", volume)?,
                    rate_nl_per_s: positive(src, "injector.rate_nl_per_s", rate)?,
                },
            })
        }
        _ => Err(unknown_driver(
            src,
            "injector",
            &j.driver,
            "sim, nanoject3-trigger",
        )),
    }
}

fn camera(src: &Source, c: RawCamera) -> Result<CameraSpec, RigError> {
    match c.driver.get_ref().as_str() {
        "sim" => Ok(CameraSpec::Sim),
        "opencv" => {
            let source = match (&c.index, &c.path) {
                (Some(i), None) => match i32::try_from(*i.get_ref()) {
                    Ok(i) if i >= 0 => CaptureSource::Index(i),
                    _ => {
                        return Err(src.error(
                            i.span(),
                            "camera.index",
                            "not a device index ≥ 0".into(),
                        ));
                    }
                },
                (None, Some(p)) => CaptureSource::Path(src.resolve(p.get_ref())),
                _ => {
                    let reason = "driver \"opencv\" needs exactly one of index or path".into();
                    return Err(src.error(c.driver.span(), "camera.index", reason));
                }
            };
            Ok(CameraSpec::OpenCv(OpenCvSettings {
                source,
                width: pixels(src, "camera.width", &c.width)?,
                height: pixels(src, "camera.height", &c.height)?,
                exposure: c.exposure.map(Spanned::into_inner),
                loop_file: c.loop_file.is_some_and(|l| *l.get_ref()),
            }))
        }
        "folder" => {
            let path = required(src, "camera.path", &c.path, &c.driver)?;
            let fps = required(src, "camera.fps", &c.fps, &c.driver)?;
            Ok(CameraSpec::Folder {
                path: src.resolve(path.get_ref()),
                fps: positive(src, "camera.fps", fps)?,
            })
        }
        "aravis" => aravis_camera(src, &c).map(CameraSpec::Aravis),
        _ => Err(unknown_driver(
            src,
            "camera",
            &c.driver,
            "sim, opencv, aravis, folder",
        )),
    }
}

/// `driver = "aravis"`: optional `device`, `pixel_format` (default Mono8), `exposure_us`,
/// `gain`, `fps`.
fn aravis_camera(src: &Source, c: &RawCamera) -> Result<AravisSettings, RigError> {
    if let Some(e) = &c.exposure {
        let reason = "driver \"aravis\" takes exposure_us (µs)".into();
        return Err(src.error(e.span(), "camera.exposure", reason));
    }
    if let Some(d) = c.device.as_ref().filter(|d| d.get_ref().trim().is_empty()) {
        let reason = "empty; leave device out to open the first camera found".into();
        return Err(src.error(d.span(), "camera.device", reason));
    }
    let pixel_format = match &c.pixel_format {
        None => PixelFormat::Mono8,
        Some(p) => PixelFormat::from_name(p.get_ref()).ok_or_else(|| {
            let known: Vec<&str> = PixelFormat::ALL.iter().map(|f| f.name()).collect();
            let reason = format!("\"{}\" is not one of {}", p.get_ref(), known.join(", "));
            src.error(p.span(), "camera.pixel_format", reason)
        })?,
    };
    Ok(AravisSettings {
        device: c.device.as_ref().map(|d| d.get_ref().clone()),
        pixel_format,
        exposure_us: c
            .exposure_us
            .as_ref()
            .map(|v| positive(src, "camera.exposure_us", v))
            .transpose()?,
        gain: c
            .gain
            .as_ref()
            .map(|v| finite(src, "camera.gain", v))
            .transpose()?,
        fps: c
            .fps
            .as_ref()
            .map(|v| positive(src, "camera.fps", v))
            .transpose()?,
    })
}
