//! The vision worker (DESIGN.md "vision worker"): Visual recognition runs off the UI thread and
//! off the motion queue, and returns the outcome with the six step images ready for display.
//! Requests coalesce: while one recognition runs, a newer request replaces any waiting one
//! (latest wins), so dragging a parameter slider never queues a backlog; frames are shared,
//! never copied.

use crate::runtime::grabber::mat_to_color_image;
use crate::tasks::Repaint;
use crate::vision::zebrafish::{Outcome, YolkParams, detect_yolk};
use crossbeam_channel::{Receiver, Sender};
use egui::ColorImage;
use opencv::core::Mat;
use std::sync::{Arc, Condvar, Mutex};

/// Recognise the target in one frame with these parameters (seed 001 Fig. 1a).
pub struct RecognizeTask {
    /// The BGR frame, shared with the image display.
    pub frame: Arc<Mat>,
    /// The detector's parameters at press time.
    pub params: YolkParams,
    /// Monotonic number so the UI keeps only the newest result.
    pub generation: u64,
}

/// A recognition result for display.
pub struct Recognition {
    /// The task's generation.
    pub generation: u64,
    /// Target or reason.
    pub outcome: Outcome,
    /// Every candidate circle examined, `(centre px, radius px)`.
    pub circles: Vec<([f64; 2], f64)>,
    /// The threshold K applied (eq. 9).
    pub threshold: u8,
    /// The six step images of seed 001 Fig. 1a (gray, histogram, binary, filtered, dilated,
    /// result), in [`crate::app::image_display::STEP_NAMES`] order.
    pub steps: Vec<ColorImage>,
}

/// What the worker sends back: a result, or why a recognition failed.
pub enum VisionEvent {
    /// A recognition finished.
    Done(Recognition),
    /// A recognition failed, in the detector's words.
    Failed {
        /// The request's generation.
        generation: u64,
        /// Why.
        error: String,
    },
}

/// The request waiting for the worker (at most one) and whether the worker should go on.
struct Slot {
    next: Option<RecognizeTask>,
    running: bool,
}

/// The vision worker and the channel its results come back on.
pub struct VisionWorker {
    slot: Arc<(Mutex<Slot>, Condvar)>,
    /// Results and errors.
    pub events: Receiver<VisionEvent>,
}

impl VisionWorker {
    /// Start the worker thread; `repaint` wakes the UI when a result is ready.
    pub fn start(repaint: Option<Repaint>) -> Self {
        let slot = Arc::new((
            Mutex::new(Slot {
                next: None,
                running: true,
            }),
            Condvar::new(),
        ));
        let (tx, events) = crossbeam_channel::unbounded();
        let worker_slot = Arc::clone(&slot);
        let spawned = std::thread::Builder::new()
            .name("vision".into())
            .spawn(move || serve(&worker_slot, &tx, repaint.as_ref()));
        if let Err(e) = spawned {
            tracing::error!("the vision worker did not start: {e}");
        }
        Self { slot, events }
    }

    /// Ask for a recognition; a request still waiting is replaced by this one.
    pub fn submit(&self, task: RecognizeTask) {
        let (lock, wake) = &*self.slot;
        lock.lock().unwrap_or_else(|p| p.into_inner()).next = Some(task);
        wake.notify_one();
    }

    /// Drop the waiting request, if any (Stop); the one running finishes and is ignored by
    /// its generation.
    pub fn cancel_waiting(&self) {
        let (lock, _) = &*self.slot;
        lock.lock().unwrap_or_else(|p| p.into_inner()).next = None;
    }
}

impl Drop for VisionWorker {
    fn drop(&mut self) {
        let (lock, wake) = &*self.slot;
        lock.lock().unwrap_or_else(|p| p.into_inner()).running = false;
        wake.notify_one();
    }
}

/// Take the newest request, run it, send the result; until the worker is dropped.
fn serve(slot: &(Mutex<Slot>, Condvar), tx: &Sender<VisionEvent>, repaint: Option<&Repaint>) {
    let (lock, wake) = slot;
    loop {
        let task = {
            let mut s = lock.lock().unwrap_or_else(|p| p.into_inner());
            loop {
                if !s.running {
                    return;
                }
                if let Some(t) = s.next.take() {
                    break t;
                }
                s = wake.wait(s).unwrap_or_else(|p| p.into_inner());
            }
        };
        let generation = task.generation;
        let result = recognize(&task);
        drop(task);
        let event = match result {
            Ok(r) => VisionEvent::Done(r),
            Err(error) => VisionEvent::Failed { generation, error },
        };
        if tx.send(event).is_err() {
            return;
        }
        if let Some(r) = repaint {
            r();
        }
    }
}

fn recognize(task: &RecognizeTask) -> Result<Recognition, String> {
    let detection = detect_yolk(&task.frame, &task.params).map_err(|e| e.to_string())?;
    let steps = detection
        .steps
        .as_ref()
        .ok_or_else(|| "the detector returned no step images".to_string())?;
    let images = [
        &steps.gray,
        &steps.histogram,
        &steps.binary,
        &steps.filtered,
        &steps.dilated,
        &steps.result,
    ]
    .into_iter()
    .map(mat_to_color_image)
    .collect::<Result<Vec<_>, _>>()?;
    Ok(Recognition {
        generation: task.generation,
        outcome: detection.outcome.clone(),
        circles: detection
            .candidates
            .iter()
            .map(|c| (c.center_px, c.radius_px))
            .collect(),
        threshold: detection.threshold,
        steps: images,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::{CV_8UC3, Scalar};

    #[test]
    fn a_newer_request_replaces_a_waiting_one() {
        let worker = VisionWorker::start(None);
        let frame = Arc::new(
            Mat::new_rows_cols_with_default(256, 320, CV_8UC3, Scalar::all(200.0)).unwrap(),
        );
        for generation in 1..=20 {
            worker.submit(RecognizeTask {
                frame: Arc::clone(&frame),
                params: YolkParams::default(),
                generation,
            });
        }
        let mut seen = Vec::new();
        while let Ok(e) = worker
            .events
            .recv_timeout(std::time::Duration::from_secs(20))
        {
            let g = match e {
                VisionEvent::Done(r) => r.generation,
                VisionEvent::Failed { generation, .. } => generation,
            };
            seen.push(g);
            if g == 20 {
                break;
            }
        }
        assert_eq!(
            seen.last(),
            Some(&20),
            "the newest request is always served"
        );
        assert!(seen.len() < 20, "waiting requests were coalesced: {seen:?}");
        assert_eq!(Arc::strong_count(&frame), 1, "the worker kept no frame");
    }
}
