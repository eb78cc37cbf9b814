//! Criterion benchmark of the whole yolk / embryo-centre pipeline (seed 001 Fig. 1) on simulated
//! frames at 1280×1024 and 2448×2048, the two ways of computing the excessive dilation, and
//! seed 001's steps alone (`YolkParams::paper`, the robustness steps off) for the ratio.
//! Run: `cargo bench --bench yolk` (medians are what the README quotes).

use criterion::{Criterion, criterion_group, criterion_main};
use microinject::layout::MamLayout;
use microinject::sim::CameraModel;
use microinject::sim::dataset::{DatasetOptions, labelled_frames};
use microinject::vision::zebrafish::morphology::DilationMode;
use microinject::vision::zebrafish::{YolkParams, detect_yolk_fast};
use std::hint::black_box;
use std::path::Path;

fn frames(camera: &CameraModel) -> Vec<opencv::core::Mat> {
    let layout =
        MamLayout::load(Path::new(env!("CARGO_MANIFEST_DIR")).join("layouts/mam-seed001.toml"))
            .expect("shipped layout");
    let options = DatasetOptions {
        seed: 9,
        well_stride: 7,
        ..DatasetOptions::default()
    };
    labelled_frames(&layout, camera, &options, 8)
        .expect("render")
        .into_iter()
        .map(|f| f.image)
        .collect()
}

fn pipeline(c: &mut Criterion) {
    let small = CameraModel::default();
    let large = CameraModel {
        width: 2448,
        height: 2048,
        um_per_px: small.um_per_px * 1280.0 / 2448.0,
        ..CameraModel::default()
    };
    for (name, camera) in [("1280x1024", small), ("2448x2048", large)] {
        let images = frames(&camera);
        let variants = [
            ("SingleLarge", YolkParams::default()),
            (
                "Iterated",
                YolkParams {
                    dilation_mode: DilationMode::Iterated,
                    ..YolkParams::default()
                },
            ),
            ("seed 001 steps only", YolkParams::paper()),
        ];
        for (variant, params) in variants {
            let params = YolkParams {
                um_per_px: camera.um_per_px,
                ..params
            };
            let mut i = 0;
            c.bench_function(&format!("yolk pipeline {name} {variant}"), |b| {
                b.iter(|| {
                    i = (i + 1) % images.len();
                    black_box(detect_yolk_fast(&images[i], &params).expect("detect"))
                })
            });
        }
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = pipeline
}
criterion_main!(benches);
