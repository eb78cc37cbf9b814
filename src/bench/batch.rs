//! `microinject bench batch` (seed 001 Table 3 on the simulated rig): the path a lab takes on
//! day one, in virtual rig time: open the rig from its rig file, visual calibration of the pixel
//! scale, injection point B found in the image, both stored in a fresh journal, then Auto
//! microinjection of the whole layout with recognition charged at its measured time. Only after
//! the run does the simulator's referee score each injection against the true yolks.

use crate::layout::MamLayout;
use crate::runtime::headless::{open_headless_rig, set_up_by_vision, stored_setup, yolk_params_at};
use crate::store::Journal;
use crate::tasks::Cancel;
use crate::workflow::DEFAULT_OBJECTIVE;
use crate::workflow::InjectionPoints;
use crate::workflow::batch::bound::kinematic_lower_bound;
use crate::workflow::batch::{AutoJudge, BatchIo, BatchParams, RunLabels, run_batch, start_run};
use std::path::Path;
use std::time::Instant;

/// Run the benchmark on `rig_file` over `layout_path` with dish `seed` and print its figures.
pub fn run(rig_file: &Path, layout_path: &Path, seed: u64) -> anyhow::Result<()> {
    let layout = MamLayout::load(layout_path)?;
    let dir = super::tempfile_dir()?;
    let mut journal = Journal::open(&dir.join("bench.db"))?;
    let start = InjectionPoints::from_injection_point([0.0; 3]);
    let mut opened = open_headless_rig(rig_file, &layout, seed, start)?;
    let set_up = set_up_by_vision(
        &mut opened,
        &layout,
        &mut journal,
        DEFAULT_OBJECTIVE,
        "bench",
    )?;
    let cancel = Cancel::never();
    let (scale, points) = stored_setup(&journal, &opened.label, DEFAULT_OBJECTIVE)?;
    let params = BatchParams::new(points, scale, yolk_params_at(&scale), dir.join("images"));
    let labels = RunLabels {
        layout_path,
        rig: &opened.label,
        seed,
        operator: "bench",
    };
    let job = start_run(
        &mut journal,
        layout.clone(),
        &labels,
        &mut opened.rig,
        &params,
    )?;
    let wall = Instant::now();
    let io = BatchIo {
        rig: &mut opened.rig,
        frames: &mut opened.frames,
        journal: &mut journal,
        judge: &mut AutoJudge,
        report: &mut |_| {},
    };
    let summary = run_batch(&job, &params, io, &cancel)?;
    let wall_s = wall.elapsed().as_secs_f64();
    let total = summary
        .metrics
        .total()
        .ok_or_else(|| anyhow::anyhow!("the layout has no grooves"))?;
    let [[a, bb], [c, d]] = scale.0;
    println!(
        "{}: {} samples on {} (seed {seed}), virtual rig time",
        layout.name,
        total.n_total,
        rig_file.display()
    );
    let b = set_up.injection_point_um;
    println!(
        "set-up: visual calibration {:.2} s ([[{a:.4}, {bb:.4}], [{c:.4}, {d:.4}]] µm/px, residual {:.3} px); B found in the image in {:.2} s at ({:.1}, {:.1}, {:.1}) µm",
        set_up.calibration_s, set_up.calibration.residual_px, set_up.teach_s, b[0], b[1], b[2]
    );
    for row in &summary.metrics.rows {
        println!(
            "  N_total {:3}  T_total {:8.2} s  N_suc {:3}  R_suc {:6.2} %  T_suc {:5.2} s",
            row.n_total,
            row.t_total_s,
            row.n_suc,
            row.r_suc * 100.0,
            row.t_suc_s
        );
    }
    println!(
        "as recorded (the run's own judgement): N_suc {}, R_suc {:.2} %, T_suc {:.2} s, T_total {:.2} s, uncertain {}",
        total.n_suc,
        total.r_suc * 100.0,
        total.t_suc_s,
        total.t_total_s,
        summary.metrics.uncertain
    );
    if let Some(referee) = &opened.referee {
        let verdicts = referee.injections();
        let hits = verdicts.iter().filter(|v| v.hit).count();
        let n = total.n_total as f64;
        println!(
            "judged afterwards by the simulator's truth: {} injections, {hits} inside the true yolk: R_suc {:.2} %, T_suc {:.2} s",
            verdicts.len(),
            100.0 * hits as f64 / n,
            total.t_total_s / hits.max(1) as f64
        );
    }
    let (stage_k, needle_k) = opened.rig.kinematics();
    let injector = opened.rig.injector_settings();
    let bound = kinematic_lower_bound(
        &layout,
        total.n_total,
        stage_k,
        needle_k,
        params.points,
        injector.volume_nl / injector.rate_nl_per_s,
    );
    println!(
        "kinematic lower bound: {:.2} s (stage {:.2} s + needle {:.2} s + injection {:.2} s; {:.3} s per sample); T_total / bound = {:.3}",
        bound.total_s(),
        bound.stage_s,
        bound.needle_s,
        bound.injection_s,
        bound.total_s() / total.n_total as f64,
        total.t_total_s / bound.total_s()
    );
    let moving = bound.needle_s + bound.injection_s;
    println!(
        "the stage travel can overlap the needle's rise above its safe height, so the sum is not a strict bound; the needle travel plus the injections alone ({moving:.2} s) is: T_total / that = {:.3}",
        total.t_total_s / moving
    );
    println!("wall time of the run: {wall_s:.1} s");
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}
