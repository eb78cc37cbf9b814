//! The tip-localisation study (seed 000 III-D): stereoscope frames of the simulated rig with
//! the pipette at random places, mountings and heights above the in-focus gel (so its tip is
//! defocused by 0–800 µm), each located on its own by a [`TipLocator`] and scored against the
//! simulator's true tip; errors per defocus band. `microinject bench tip` prints it; with
//! `--write DIR` the frames and their true tips are written for `replay --pipeline tip`.

use crate::sim::imd::pipette::PipetteMount;
use crate::sim::imd::pipette::stereo::PipetteInView;
use crate::sim::imd::stereoscope::{
    SampleHolder, StereoExtras, StereoscopeModel, render_stereoscope_with,
};
use crate::vision::VisionError;
use crate::vision::pipette_tip::{BackgroundTipLocator, TipLocator, TipSighting};
use nalgebra::Vector3;
use opencv::core::Mat;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::fmt;

/// Largest defocus of the tip in the study, µm.
pub const MAX_DEFOCUS_UM: f64 = 800.0;
/// Defocus bands reported, µm.
const BANDS: usize = 4;

/// One frame of the study and its truth.
pub struct TipFrame {
    /// The stereoscope frame (8-bit BGR).
    pub image: Mat,
    /// The same view without the pipette, with its own sensor noise (the background frame the
    /// workflow takes before the pipette enters the view).
    pub background: Mat,
    /// The true tip, px.
    pub tip_px: [f64; 2],
    /// The tip's height above the focal plane, µm.
    pub defocus_um: f64,
}

/// Frame `i` of the study with `seed`: the holder in focus with its gel under the view's
/// middle, the pipette mounted at 30–45° elevation and 45–75° azimuth with a 30–60 µm tip, the
/// tip anywhere in the frame but the upper-right corner the glass comes from.
pub fn tip_frame(model: &StereoscopeModel, seed: u64, i: u64) -> Result<TipFrame, VisionError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ i.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let holder = SampleHolder::default();
    let focal = 80.0;
    let g = holder.gel_offset_mm;
    let centre = [
        rng.random_range(-0.5..0.5) - g[0],
        rng.random_range(-0.5..0.5) - g[1],
        focal,
    ];
    let mount = PipetteMount {
        elevation_deg: rng.random_range(30.0..45.0),
        azimuth_deg: rng.random_range(45.0..75.0),
        tip_diameter_um: rng.random_range(30.0..60.0),
        ..PipetteMount::default()
    };
    let [w, h] = model.field_of_view_mm();
    let defocus_um = rng.random_range(0.0..MAX_DEFOCUS_UM);
    let tip = Vector3::new(
        rng.random_range(-0.42 * w..0.3 * w),
        rng.random_range(-0.42 * h..0.3 * h),
        focal + defocus_um * 1e-3,
    );
    let extras = StereoExtras {
        pipette: Some(PipetteInView {
            mount: &mount,
            tip_mm: tip,
        }),
        lamp_gain: 1.0,
    };
    let image = render_stereoscope_with(model, &holder, centre, focal, &extras, rng.random())?;
    let empty = StereoExtras::default();
    let background = render_stereoscope_with(model, &holder, centre, focal, &empty, rng.random())?;
    Ok(TipFrame {
        image,
        background,
        tip_px: model.px_from_table_mm([tip.x, tip.y]),
        defocus_um,
    })
}

/// Errors of one defocus band.
#[derive(Clone, Debug, PartialEq)]
pub struct BandStats {
    /// The band, µm of defocus.
    pub defocus_um: [f64; 2],
    /// Frames in it.
    pub frames: usize,
    /// Frames where a tip was found.
    pub found: usize,
    /// Median error of the found tips, px.
    pub median_px: f64,
    /// 95th percentile, px.
    pub p95_px: f64,
}

/// The study's result; `Display` prints a table.
#[derive(Clone, Debug, PartialEq)]
pub struct TipStudy {
    /// The locator's name.
    pub locator: String,
    /// Per band.
    pub bands: Vec<BandStats>,
    /// All frames.
    pub all: BandStats,
    /// Median time per frame, ms.
    pub median_ms: f64,
}

fn stats(defocus_um: [f64; 2], frames: usize, errors: &mut [f64]) -> BandStats {
    errors.sort_by(f64::total_cmp);
    let q = |p: f64| {
        if errors.is_empty() {
            f64::NAN
        } else {
            errors[((errors.len() - 1) as f64 * p).round() as usize]
        }
    };
    BandStats {
        defocus_um,
        frames,
        found: errors.len(),
        median_px: q(0.5),
        p95_px: q(0.95),
    }
}

/// Run `locator` over `frames` frames of the study; a frame without a tip found counts as an
/// error of infinity (so it lands in the upper percentiles).
pub fn tip_study(
    model: &StereoscopeModel,
    locator: &mut dyn TipLocator,
    frames: usize,
    seed: u64,
) -> Result<TipStudy, VisionError> {
    let name = locator.name().to_string();
    study(model, &name, frames, seed, &mut |f| {
        locator.locate(&f.image)
    })
}

/// The study of [`BackgroundTipLocator`]: each frame against its own background frame.
pub fn background_tip_study(
    model: &StereoscopeModel,
    frames: usize,
    seed: u64,
) -> Result<TipStudy, VisionError> {
    let name = BackgroundTipLocator::new(&tip_frame(model, seed, 0)?.background)?
        .name()
        .to_string();
    study(model, &name, frames, seed, &mut |f| {
        BackgroundTipLocator::new(&f.background)?.locate(&f.image)
    })
}

type Locate<'a> = dyn FnMut(&TipFrame) -> Result<Option<TipSighting>, VisionError> + 'a;

fn study(
    model: &StereoscopeModel,
    name: &str,
    frames: usize,
    seed: u64,
    locate: &mut Locate<'_>,
) -> Result<TipStudy, VisionError> {
    let band_um = MAX_DEFOCUS_UM / BANDS as f64;
    let mut per_band: Vec<(usize, Vec<f64>)> = vec![(0, Vec::new()); BANDS];
    let (mut all, mut ms) = (Vec::new(), Vec::new());
    for i in 0..frames {
        let f = tip_frame(model, seed, i as u64)?;
        let started = std::time::Instant::now();
        let seen = locate(&f)?;
        ms.push(started.elapsed().as_secs_f64() * 1e3);
        let err = seen.map_or(f64::INFINITY, |s| {
            (s.tip_px[0] - f.tip_px[0]).hypot(s.tip_px[1] - f.tip_px[1])
        });
        let b = ((f.defocus_um / band_um) as usize).min(BANDS - 1);
        per_band[b].0 += 1;
        per_band[b].1.push(err);
        all.push(err);
    }
    ms.sort_by(f64::total_cmp);
    let bands = per_band
        .iter_mut()
        .enumerate()
        .map(|(b, (n, e))| {
            let lo = b as f64 * band_um;
            let mut e: Vec<f64> = std::mem::take(e);
            let mut s = stats([lo, lo + band_um], *n, &mut e);
            s.found = e.iter().filter(|v| v.is_finite()).count();
            s
        })
        .collect();
    let mut a = all.clone();
    let mut total = stats([0.0, MAX_DEFOCUS_UM], frames, &mut a);
    total.found = all.iter().filter(|v| v.is_finite()).count();
    Ok(TipStudy {
        locator: name.to_string(),
        bands,
        all: total,
        median_ms: ms.get(ms.len() / 2).copied().unwrap_or(f64::NAN),
    })
}

impl fmt::Display for TipStudy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "tip localisation ({}), seed 000 III-D", self.locator)?;
        writeln!(
            f,
            "| tip defocus | frames | found | median error | p95 error |"
        )?;
        writeln!(f, "|---|---|---|---|---|")?;
        for b in self.bands.iter().chain(std::iter::once(&self.all)) {
            writeln!(
                f,
                "| {:.0}–{:.0} µm | {} | {} | {:.2} px | {:.2} px |",
                b.defocus_um[0], b.defocus_um[1], b.frames, b.found, b.median_px, b.p95_px
            )?;
        }
        writeln!(f, "median {:.1} ms per frame", self.median_ms)
    }
}

/// `microinject bench tip`: the study on `frames` full-size frames, printed; with `write`, the
/// frames as PNG and one `{"file", "tip_px", "defocus_um"}` line per frame in `truth.jsonl`.
pub fn run(frames: usize, seed: u64, write: Option<&std::path::Path>) -> anyhow::Result<()> {
    let model = StereoscopeModel::default();
    if let Some(dir) = write {
        use std::io::Write;
        std::fs::create_dir_all(dir)?;
        let truth_path = dir.join("truth.jsonl");
        let mut truth = std::io::BufWriter::new(std::fs::File::create(&truth_path)?);
        for i in 0..frames {
            let f = tip_frame(&model, seed, i as u64)?;
            let file = format!("tip_{i:04}.png");
            let path = dir.join(&file);
            if !opencv::imgcodecs::imwrite_def(&path, &f.image)? {
                anyhow::bail!("cannot write {}", path.display());
            }
            let line =
                serde_json::json!({"file": file, "tip_px": f.tip_px, "defocus_um": f.defocus_um});
            writeln!(truth, "{line}")?;
        }
        truth.flush()?;
        println!("{frames} frames and {} written", truth_path.display());
    }
    let mut locator = crate::vision::pipette_tip::GlassTipLocator::default();
    print!("{}", tip_study(&model, &mut locator, frames, seed)?);
    print!("{}", background_tip_study(&model, frames, seed)?);
    Ok(())
}
