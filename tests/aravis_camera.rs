//! GenICam cameras through Aravis (issue 13 item 3), against Aravis's own fake GigE camera
//! (`arv-fake-gv-camera-0.8`, Debian's aravis-tools). The test starts it on loopback with a
//! serial of its own, waits until discovery finds it, and kills it when done, also on failure.
//! The shipped `layouts/rig-aravis-fake.toml` is opened by `open_rig` as the app opens it; its
//! exposure and gain reach the camera and are read back; the frames are the fake camera's
//! diagonal ramp at that exposure and gain, stamped in order on the rig clock. A device id that
//! is not there is a named error after a discovery round, not a hang.
//!
//! The fake camera draws `min(255, ((x + y + n) mod 255) · s)` for its frame counter `n`, with
//! `s = 1 + GainRaw + log10(exposure_us / 10000)` (Aravis 0.8 `arv_fake_camera_diagonal_ramp`).

use microinject::devices::cameras::aravis::{AravisCamera, AravisSettings, PixelFormat, discover};
use microinject::devices::{Camera, Clock, DeviceError, Frame, RealClock};
use microinject::layout::MamLayout;
use microinject::rig::file::{CameraSpec, RigError, RigFile};
use microinject::rig::{RigOptions, open_rig};
use opencv::prelude::*;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};

const FAKE: &str = "arv-fake-gv-camera-0.8";
/// The fake camera's image size (Aravis 0.8 defaults).
const SIZE: (u32, u32) = (512, 512);

fn layout(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("layouts")
        .join(name)
}

/// Aravis's fake GigE camera as a child process, killed when dropped.
struct FakeCamera {
    child: Child,
    /// Its Aravis device id, `Aravis-Fake-<serial>`.
    id: String,
}

impl FakeCamera {
    /// Start the fake camera on 127.0.0.1 (GVCP port 3956) as `serial` and wait until
    /// discovery finds it. `None`, with a message, only when the program is not installed and
    /// this is not CI (CI installs it through scripts/setup.sh).
    fn start(serial: &str) -> Option<FakeCamera> {
        let spawned = Command::new(FAKE)
            .args(["-i", "127.0.0.1", "-s", serial])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn();
        let child = match spawned {
            Ok(child) => child,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                assert!(
                    std::env::var_os("CI").is_none(),
                    "{FAKE} is not installed: scripts/setup.sh installs Debian's aravis-tools"
                );
                eprintln!(
                    "SKIPPED: {FAKE} is not installed (Debian's aravis-tools; scripts/setup.sh installs it)"
                );
                return None;
            }
            Err(e) => panic!("{FAKE}: {e}"),
        };
        let mut fake = FakeCamera {
            child,
            id: format!("Aravis-Fake-{serial}"),
        };
        let deadline = Instant::now() + Duration::from_secs(20);
        loop {
            if let Some(status) = fake.child.try_wait().expect("fake camera status") {
                let mut said = String::new();
                if let Some(mut err) = fake.child.stderr.take() {
                    let _ = err.read_to_string(&mut said);
                }
                panic!("{FAKE} -i 127.0.0.1 -s {serial} exited ({status}): {said}");
            }
            let found = discover();
            if found.contains(&fake.id) {
                return Some(fake);
            }
            assert!(
                Instant::now() < deadline,
                "{FAKE} -i 127.0.0.1 -s {serial} runs but discovery does not find {} after 20 s (found {found:?}); is another fake camera holding 127.0.0.1:3956?",
                fake.id
            );
        }
    }
}

impl Drop for FakeCamera {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The simulated stage, manipulator and injector for the other roles.
fn options() -> RigOptions {
    RigOptions::simulated(MamLayout::load(layout("mam-seed001.toml")).unwrap(), 1)
}

/// The shipped rig-aravis-fake.toml with its camera id replaced by `id`.
fn rig_file(id: &str) -> RigFile {
    let text = std::fs::read_to_string(layout("rig-aravis-fake.toml")).unwrap();
    let shipped = "device = \"Aravis-Fake-GV01\"";
    assert!(text.contains(shipped), "{shipped}");
    let text = text.replacen(shipped, &format!("device = \"{id}\""), 1);
    RigFile::parse(Path::new("layouts/rig-aravis-fake.toml"), &text).unwrap()
}

/// The blue channel of a BGR frame, row by row.
fn gray(frame: &Frame) -> Vec<u8> {
    let m = &frame.image;
    assert_eq!(
        (m.cols() as u32, m.rows() as u32, m.channels()),
        (SIZE.0, SIZE.1, 3)
    );
    assert!(m.is_continuous());
    m.data_bytes().unwrap().iter().step_by(3).copied().collect()
}

/// The fake camera's ramp at scale `s` for counter phase `k`, at (x, y).
fn ramp(x: u32, y: u32, k: u32, s: f64) -> u8 {
    (f64::from((x + y + k) % 255) * s).clamp(0.0, 255.0) as u8
}

/// Check `frame` is the fake camera's ramp at scale `s` (its phase read off the first row,
/// where the ramp passes through 0); returns the largest difference from the ramp.
fn ramp_error(frame: &Frame, s: f64) -> u8 {
    let g = gray(frame);
    let width = SIZE.0;
    let x0 = g[..width as usize]
        .iter()
        .position(|&v| v == 0)
        .expect("the first row of a 512-wide ramp passes through 0") as u32;
    let k = (255 - x0 % 255) % 255;
    let mut worst = 0;
    for (i, &v) in g.iter().enumerate() {
        let (x, y) = (i as u32 % width, i as u32 / width);
        worst = worst.max(v.abs_diff(ramp(x, y, k, s)));
    }
    worst
}

#[test]
fn the_shipped_fake_camera_rig_file_asks_for_mono8_exposure_gain_and_rate() {
    let file = RigFile::load(&layout("rig-aravis-fake.toml")).unwrap();
    assert_eq!(
        file.camera,
        CameraSpec::Aravis(AravisSettings {
            device: Some("Aravis-Fake-GV01".into()),
            pixel_format: PixelFormat::Mono8,
            exposure_us: Some(20_000.0),
            gain: Some(1.0),
            fps: Some(50.0),
        })
    );
}

#[test]
fn the_fake_gige_camera_streams_through_the_rig_file_on_the_rig_clock() {
    let Some(fake) = FakeCamera::start(&format!("MI{}", std::process::id() % 100_000)) else {
        return;
    };
    let file = rig_file(&fake.id);

    // As the app opens it: open_rig, the camera role a Box<dyn Camera> on the rig clock.
    let (mut rig, referee) = open_rig(&file, &options()).unwrap();
    assert!(referee.is_none(), "no simulated camera, no referee");
    assert!(!rig.clock.is_virtual(), "a real camera runs on real time");
    assert_eq!(
        rig.names.camera,
        format!("aravis camera '{}' (aravis)", fake.id)
    );
    assert!(rig.warnings.is_empty(), "{:?}", rig.warnings);
    assert_eq!(rig.camera.resolution(), SIZE);
    let frames: Vec<Frame> = (0..10).map(|_| rig.camera.grab().unwrap()).collect();
    let now_ms = rig.clock.now().as_secs_f64() * 1e3;
    let stamps: Vec<f64> = frames.iter().map(|f| f.timestamp_ms).collect();
    assert!(stamps.windows(2).all(|w| w[1] > w[0]), "{stamps:?}");
    assert!(
        stamps[0] >= 0.0 && stamps[9] <= now_ms,
        "{stamps:?} vs {now_ms}"
    );
    let s = 1.0 + 1.0 + (20_000.0f64 / 10_000.0).log10();
    for f in &frames {
        assert!(
            ramp_error(f, s) <= 1,
            "the ramp at exposure 20000 µs, gain 1"
        );
    }
    assert_ne!(gray(&frames[0]), gray(&frames[1]), "the ramp moves");
    drop(rig);

    // The driver's constructor as open_rig calls it: read back, set, refuse.
    let CameraSpec::Aravis(settings) = &file.camera else {
        panic!("{:?}", file.camera)
    };
    let clock: Arc<dyn Clock> = Arc::new(RealClock::default());
    let mut cam = AravisCamera::open(settings, Arc::clone(&clock)).unwrap();
    assert_eq!(cam.pixel_format(), PixelFormat::Mono8);
    assert_eq!(cam.exposure_us().unwrap(), 20_000.0);
    assert_eq!(cam.gain().unwrap(), 1.0);
    assert_eq!(cam.fps().unwrap(), 50.0);
    let e = cam.set_exposure_us(1e9).unwrap_err();
    let DeviceError::InvalidArgument {
        device, operation, ..
    } = &e
    else {
        panic!("{e}")
    };
    assert_eq!(
        (device.as_str(), *operation),
        (rig_name(&fake).as_str(), "set exposure")
    );
    assert!(
        e.to_string().starts_with(&format!(
            "{}: set exposure: 1000000000 µs is outside",
            rig_name(&fake)
        )),
        "{e}"
    );
    assert_eq!(
        cam.exposure_us().unwrap(),
        20_000.0,
        "refused before anything was sent"
    );
    assert_eq!(cam.set_gain(0.0).unwrap(), 0.0);
    assert_eq!(cam.set_exposure_us(10_000.0).unwrap(), 10_000.0);
    // The third frame from now was drawn after the change (one may be on the wire).
    let frames: Vec<Frame> = (0..3).map(|_| cam.grab().unwrap()).collect();
    assert_eq!(
        ramp_error(&frames[2], 1.0),
        0,
        "the plain ramp at gain 0, 10000 µs"
    );
    let info = cam.last_frame().unwrap();
    assert_eq!(info.timestamp_ms, frames[2].timestamp_ms);
    assert!(info.timestamp_ms <= clock.now().as_secs_f64() * 1e3);
    let stamps: Vec<f64> = frames.iter().map(|f| f.timestamp_ms).collect();
    assert!(stamps.windows(2).all(|w| w[1] > w[0]), "{stamps:?}");
    drop(cam);
    drop(fake);
}

/// The driver's name for the fake camera.
fn rig_name(fake: &FakeCamera) -> String {
    format!("aravis camera '{}'", fake.id)
}

#[test]
fn a_camera_that_is_not_there_is_a_named_error_not_a_hang() {
    let file = rig_file("Aravis-Fake-NOSUCH");
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(open_rig(&file, &options()).map(|_| ()));
    });
    let opened = rx
        .recv_timeout(Duration::from_secs(60))
        .expect("opening a missing camera returns");
    let e = opened.unwrap_err();
    let RigError::Device {
        role: "camera",
        source:
            DeviceError::Failed {
                device,
                operation,
                reason,
            },
        ..
    } = &e
    else {
        panic!("{e}")
    };
    assert_eq!(
        (device.as_str(), *operation),
        ("aravis camera 'Aravis-Fake-NOSUCH'", "open")
    );
    assert!(reason.contains("'Aravis-Fake-NOSUCH' not found"), "{e}");
    assert!(reason.contains("cameras found: "), "{e}");
    assert!(
        e.to_string().starts_with(
            "layouts/rig-aravis-fake.toml: camera: aravis camera 'Aravis-Fake-NOSUCH': open failed: "
        ),
        "{e}"
    );
}
