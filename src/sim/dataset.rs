//! Labelled frames from the simulated microscope, for the recognition's accuracy test, the
//! sample images shipped in `assets/`, and labs that want test data (`microinject sim-frames`).
//! Each frame is centred near one groove, as after the stage moved a sample into view (seed 001
//! Fig. 6), with seeded offsets, focus errors and illumination. Embryos come at the stages of
//! the scene's mix ([`super::stage`]); a dead embryo (when the mix has them) has no `truth` in
//! its frame (nothing to inject) and a `dead` record instead.

use super::{
    CameraModel, DeadSpecimen, GroundTruth, Illumination, Look, Scene, SceneOptions, View, render,
};
use crate::layout::{MamLayout, SampleKind};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// How frames are drawn.
#[derive(Clone, Debug)]
pub struct DatasetOptions {
    /// Seed of the dish and of the frame offsets.
    pub seed: u64,
    /// Largest offset of the groove centre from the image centre, µm (stage positioning error).
    pub max_offset_um: f64,
    /// Largest focus error, µm.
    pub max_focus_error_um: f64,
    /// Which illumination each frame gets: `None` alternates bright-field and dark background.
    pub illumination: Option<Illumination>,
    /// Frame i aims at well number `i · well_stride` (mod the well count); a stride coprime with
    /// the count visits every well, mixing rows and zones.
    pub well_stride: usize,
    /// Scene variation (impurity densities, empty wells).
    pub scene: SceneOptions,
}

impl Default for DatasetOptions {
    fn default() -> Self {
        Self {
            seed: 1,
            max_offset_um: 400.0,
            max_focus_error_um: 60.0,
            illumination: None,
            well_stride: 1,
            scene: SceneOptions::default(),
        }
    }
}

/// One labelled frame.
pub struct LabelledFrame {
    /// The well aimed at (1-based M, N).
    pub well: (u32, u32),
    /// What that well holds.
    pub kind: SampleKind,
    /// How it was lit.
    pub illumination: Illumination,
    /// The BGR frame.
    pub image: opencv::core::Mat,
    /// What the aimed-at well's specimen looks like; `None` for an empty well.
    pub look: Option<Look>,
    /// The aimed-at specimen's truth, if it is alive and its target is in the frame.
    pub truth: Option<super::VisibleSpecimen>,
    /// The aimed-at specimen when it is a dead embryo centred in the frame: a groove without a
    /// target, which a run must skip.
    pub dead: Option<DeadSpecimen>,
    /// Everything visible in the frame.
    pub all_truth: GroundTruth,
}

/// The truth of one frame as written next to the images (`truth.jsonl`).
#[derive(Debug, Serialize)]
pub struct TruthRecord {
    /// Image file name.
    pub file: String,
    /// Well (M, N).
    pub well: (u32, u32),
    /// Sample kind in the lab's words.
    pub kind: String,
    /// "bright-field" or "dark background".
    pub illumination: &'static str,
    /// What the specimen looks like ("cell mass", "epiboly", "curled body", "dead", "larva");
    /// `null` for an empty well.
    pub look: Option<&'static str>,
    /// Injection target (yolk centre), px; `null` when out of frame or dead.
    pub target_px: Option<[f64; 2]>,
    /// True yolk radius, px.
    pub yolk_radius_px: Option<f64>,
    /// A dead embryo is in the frame: nothing to inject, the groove must be skipped.
    pub dead: bool,
    /// µm per pixel of the camera.
    pub um_per_px: f64,
}

/// `count` frames over the layout's grooves, deterministic for a seed.
pub fn labelled_frames(
    layout: &MamLayout,
    camera: &CameraModel,
    options: &DatasetOptions,
    count: usize,
) -> Result<Vec<LabelledFrame>, opencv::Error> {
    let scene = Scene::generate(layout, options.seed, &options.scene);
    let wells: Vec<_> = layout.wells().collect();
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed ^ 0x5eed_f4a3e5);
    let mut frames = Vec::with_capacity(count);
    for i in 0..count {
        let well = &wells[(i * options.well_stride.max(1)) % wells.len()];
        let mut jitter = || rng.random_range(-options.max_offset_um..=options.max_offset_um);
        let offset = [jitter(), jitter()];
        let illumination = options.illumination.unwrap_or(if i % 2 == 0 {
            Illumination::BrightField
        } else {
            Illumination::DarkBackground
        });
        let view = View {
            axis_dish_um: [well.center_um[0] + offset[0], well.center_um[1] + offset[1]],
            focus_error_um: rng.random_range(0.0..=options.max_focus_error_um),
            needle_tip_rel_axis_um: None,
            illumination,
            noise_seed: options.seed.wrapping_mul(1_000_003).wrapping_add(i as u64),
        };
        let (image, all_truth) = render(&scene, &view, camera)?;
        let here = (well.m, well.n);
        let truth = all_truth.specimens.iter().find(|s| s.well == here).cloned();
        let dead = all_truth.dead.iter().find(|s| s.well == here).cloned();
        frames.push(LabelledFrame {
            well: here,
            kind: well.kind,
            illumination,
            image,
            look: scene
                .specimens
                .iter()
                .find(|s| s.well == here)
                .map(|s| s.look()),
            truth,
            dead,
            all_truth,
        });
    }
    Ok(frames)
}

/// The operator's words for an illumination style, as written in `truth.jsonl`.
pub fn illumination_word(i: Illumination) -> &'static str {
    match i {
        Illumination::BrightField => "bright-field",
        Illumination::DarkBackground => "dark background",
    }
}

/// Write `frames` as `frame-NNN.<extension>` (png or jpg) in `dir` with a `truth.jsonl` beside
/// them, one [`TruthRecord`] per line, and the same truth as a `labels.jsonl`.
pub fn write_frames(
    frames: &[LabelledFrame],
    camera: &CameraModel,
    dir: &std::path::Path,
    extension: &str,
) -> std::io::Result<()> {
    use std::io::Write;
    std::fs::create_dir_all(dir)?;
    let mut truth = std::io::BufWriter::new(std::fs::File::create(dir.join("truth.jsonl"))?);
    let mut labels = std::io::BufWriter::new(std::fs::File::create(dir.join("labels.jsonl"))?);
    for (i, frame) in frames.iter().enumerate() {
        let file = format!("frame-{i:03}.{extension}");
        let path = dir.join(&file);
        let written = opencv::imgcodecs::imwrite_def(&path, &frame.image)
            .map_err(|e| std::io::Error::other(format!("{}: {e}", path.display())))?;
        if !written {
            return Err(std::io::Error::other(format!(
                "cannot write {}",
                path.display()
            )));
        }
        let record = TruthRecord {
            file,
            well: frame.well,
            kind: frame.kind.to_string(),
            illumination: illumination_word(frame.illumination),
            look: frame.look.map(Look::word),
            target_px: frame.truth.as_ref().map(|t| t.target_px),
            yolk_radius_px: frame.truth.as_ref().map(|t| t.yolk_radius_px),
            dead: frame.dead.is_some(),
            um_per_px: camera.um_per_px,
        };
        writeln!(
            truth,
            "{}",
            serde_json::to_string(&record).map_err(std::io::Error::other)?
        )?;
        writeln!(labels, "{}", label_line(&record.file, frame))?;
    }
    labels.flush()?;
    truth.flush()
}

/// The frame's truth as a line of a labels file (`assets/real-labels/README.md`), so
/// `replay --labels` scores simulated folders as it scores hand-labelled ones.
fn label_line(file: &str, frame: &LabelledFrame) -> serde_json::Value {
    match (&frame.truth, &frame.dead) {
        (Some(t), _) => serde_json::json!({
            "file": file,
            "yolk": {"center_px": t.yolk_center_px, "radius_px": t.yolk_radius_px},
        }),
        (None, Some(_)) => serde_json::json!({"file": file, "yolk": null, "reason": "dead embryo"}),
        (None, None) => serde_json::json!({
            "file": file,
            "yolk": null,
            "reason": "no specimen with its yolk in the frame",
        }),
    }
}
