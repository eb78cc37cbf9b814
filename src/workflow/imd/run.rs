//! The one-click IMD run (seed 000 Fig. 1, Table I, IV-B; issue 12 item 10): stage alignment →
//! autofocus → centering → pipette alignment → contact → injection → retract, over the device
//! roles, each phase timed on the rig clock and written to the journal as it ends.
//!
//! Stop is honoured in every phase: each step below checks the Stop token and halts its
//! device. Whatever ends a run early (Stop or a failure) then halts the stage and the pipette,
//! and a pipette below its park height is withdrawn straight up to it (nothing else moves),
//! as the main rig retracts a low needle to A. The journal's trial row says `stopped` or
//! `failed` before the injector was asked to fire, `uncertain` when it was asked and did not
//! confirm, `injected` once it did.

use super::autofocus::{AutofocusError, AutofocusOutcome, AutofocusSettings, autofocus};
use super::centering::{CenteringError, CenteringOutcome, CenteringSettings, centre_holder};
use super::contact::{ContactError, ContactOutcome, ContactSettings, approach_until_contact};
use super::fine_alignment::{
    StageAlignmentError, StageAlignmentOutcome, StageAlignmentSettings, align_and_centre,
};
use super::injection::{InjectionError, InjectionSettings, fire, insert};
use super::pipette_alignment::{
    AlignmentDevices, PipetteAlignmentError, PipetteAlignmentOutcome, PipetteAlignmentSettings,
    align_pipette,
};
use crate::devices::clock::Clock;
use crate::devices::context_cameras::{ContextCameras, ContextFrame};
use crate::devices::{Camera, DeviceError, Injector, Manipulator, MoveSpeed};
use crate::store::{Journal, JournalError, TrialId, TrialOutcome};
use crate::tasks::{Cancel, StopAware};
use crate::vision::holder::HolderScan;
use crate::vision::pose::pipeline::FrameReport;
use opencv::core::Mat;

/// The phases of a run, in order (Table I's four stages, the injection stage in its steps).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
pub enum ImdPhase {
    /// Coarse positioning and the rim in view (III-A).
    StageAlignment,
    /// Focus on the holder (III-B).
    Autofocus,
    /// Grid search, holder centre, the centre on the axis (III-C).
    Centering,
    /// The gel to the margin, the tip into view, into focus and over the target (III-D).
    PipetteAlignment,
    /// Down until the frame difference sees the gel give way (III-D, Fig. 5).
    Contact,
    /// Into the gel and the nano injector fires (IV-B, Fig. 7).
    Injection,
    /// The pipette withdrawn and back to its park position (Fig. 7).
    Retract,
}

impl ImdPhase {
    /// Every phase, in run order.
    pub const ALL: [ImdPhase; 7] = [
        ImdPhase::StageAlignment,
        ImdPhase::Autofocus,
        ImdPhase::Centering,
        ImdPhase::PipetteAlignment,
        ImdPhase::Contact,
        ImdPhase::Injection,
        ImdPhase::Retract,
    ];

    /// The phase's name in the journal and the window.
    pub fn name(self) -> &'static str {
        match self {
            ImdPhase::StageAlignment => "stage alignment",
            ImdPhase::Autofocus => "autofocus",
            ImdPhase::Centering => "centering",
            ImdPhase::PipetteAlignment => "pipette alignment",
            ImdPhase::Contact => "contact",
            ImdPhase::Injection => "injection",
            ImdPhase::Retract => "retract",
        }
    }
}

impl std::fmt::Display for ImdPhase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Every setting of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct ImdRunSettings {
    /// Stage alignment (coarse and fine).
    pub stage: StageAlignmentSettings,
    /// Autofocus.
    pub focus: AutofocusSettings,
    /// Centering.
    pub centering: CenteringSettings,
    /// Pipette alignment.
    pub pipette: PipetteAlignmentSettings,
    /// Where the pipette's manipulator parks (the tip out of the stereoscope's view), µm.
    pub park_um: [f64; 3],
    /// The approach to contact.
    pub contact: ContactSettings,
    /// Insertion and delivery.
    pub injection: InjectionSettings,
    /// How far the pipette withdraws straight up before going back to park, µm.
    pub withdraw_um: f64,
}

impl Default for ImdRunSettings {
    /// The defaults of each step; the pipette parks at its manipulator's 0 and withdraws 2 mm
    /// up from the gel first.
    fn default() -> Self {
        Self {
            stage: StageAlignmentSettings::default(),
            focus: AutofocusSettings::default(),
            centering: CenteringSettings::default(),
            pipette: PipetteAlignmentSettings::default(),
            park_um: [0.0; 3],
            contact: ContactSettings::default(),
            injection: InjectionSettings::default(),
            withdraw_um: 2_000.0,
        }
    }
}

/// The devices of the IMD rig, by role, and its clock.
pub struct ImdDevices<'a> {
    /// The rig clock (phase times).
    pub clock: &'a dyn Clock,
    /// The stage that carries the holder.
    pub stage: &'a mut dyn Manipulator,
    /// The context cameras.
    pub context: &'a mut dyn ContextCameras,
    /// The stereoscope camera.
    pub stereoscope: &'a mut dyn Camera,
    /// The manipulator carrying the nano injector's pipette.
    pub pipette: &'a mut dyn Manipulator,
    /// The nano injector.
    pub injector: &'a mut dyn Injector,
}

/// What the trial is recorded as.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialLabel {
    /// The rig (its file, or `sim`).
    pub rig: String,
    /// Who is logged in.
    pub operator: String,
    /// Seed of the simulated rig (0 on a real one).
    pub seed: u64,
}

/// What a run shows as it goes (the IMD window); every method does nothing by default.
pub trait RunWatch {
    /// A phase begins.
    fn phase(&mut self, _phase: ImdPhase) {}
    /// A phase ended well after `_rig_s` seconds of rig time.
    fn phase_done(&mut self, _phase: ImdPhase, _rig_s: f64) {}
    /// A context camera's frame and what the pose pipeline made of it.
    fn context_frame(&mut self, _frame: &ContextFrame, _report: &FrameReport) {}
    /// A stereoscope frame.
    fn stereo_frame(&mut self, _image: &Mat) {}
    /// An autofocus sample.
    fn focus_sample(&mut self, _z_um: f64, _score: f64) {}
    /// The centering's stitched scan: mosaic, pair residuals, markers and centre (eq. 5–10).
    fn stitched(&mut self, _scan: &HolderScan) {}
}

/// A watch that shows nothing (headless runs, the benchmark).
pub struct Unwatched;

impl RunWatch for Unwatched {}

/// Everything a completed run found and did.
#[derive(Debug)]
pub struct ImdRunOutcome {
    /// The journal's trial.
    pub trial: TrialId,
    /// Rig time of each phase, s, in run order.
    pub phase_s: Vec<(ImdPhase, f64)>,
    /// Stage alignment.
    pub alignment: StageAlignmentOutcome,
    /// Autofocus.
    pub focus: AutofocusOutcome,
    /// Centering.
    pub centering: CenteringOutcome,
    /// Pipette alignment.
    pub pipette: PipetteAlignmentOutcome,
    /// The approach to contact.
    pub contact: ContactOutcome,
    /// Where the tip was when the injector fired, µm.
    pub delivered_at_um: [f64; 3],
    /// The volume the injector confirmed, nL.
    pub volume_nl: f64,
}

impl ImdRunOutcome {
    /// Rig time of `phase`, s.
    pub fn phase_time_s(&self, phase: ImdPhase) -> f64 {
        self.phase_s
            .iter()
            .filter(|(p, _)| *p == phase)
            .map(|(_, s)| s)
            .sum()
    }
}

/// Why a phase ended early.
#[derive(Debug, thiserror::Error)]
pub enum PhaseError {
    /// Stage alignment.
    #[error(transparent)]
    StageAlignment(#[from] StageAlignmentError),
    /// Autofocus.
    #[error(transparent)]
    Autofocus(#[from] AutofocusError),
    /// Centering.
    #[error(transparent)]
    Centering(#[from] CenteringError),
    /// Pipette alignment.
    #[error(transparent)]
    PipetteAlignment(#[from] PipetteAlignmentError),
    /// Contact.
    #[error(transparent)]
    Contact(#[from] ContactError),
    /// Injection.
    #[error(transparent)]
    Injection(#[from] InjectionError),
    /// A device, outside the steps above (parking, the retract), or Stop between steps.
    #[error(transparent)]
    Device(#[from] DeviceError),
    /// The journal refused the injection intent: the injector was not fired.
    #[error(transparent)]
    Journal(#[from] JournalError),
}

/// A run that ended early; the devices are at rest and a low pipette was withdrawn.
#[derive(Debug, thiserror::Error)]
pub enum ImdRunError {
    /// A phase ended early: Stop (`stopped`) or a failure.
    #[error("IMD run, trial {trial}, {phase}: {source}")]
    Phase {
        /// The journal's trial.
        trial: TrialId,
        /// The phase.
        phase: ImdPhase,
        /// True when Stop ended it.
        stopped: bool,
        /// Why.
        source: PhaseError,
    },
    /// The journal could not record the trial.
    #[error("IMD run: {0}")]
    Journal(#[from] JournalError),
}

impl StopAware for ImdRunError {
    fn is_stop(&self) -> bool {
        matches!(self, ImdRunError::Phase { stopped: true, .. })
    }
}

/// The run in progress.
struct Run<'r, 'd> {
    d: &'r mut ImdDevices<'d>,
    journal: &'r mut Journal,
    trial: TrialId,
    cancel: &'r Cancel,
    watch: &'r mut dyn RunWatch,
    phase_s: Vec<(ImdPhase, f64)>,
    started_s: f64,
}

impl Run<'_, '_> {
    fn now_s(&self) -> f64 {
        self.d.clock.now().as_secs_f64()
    }

    /// Begin `phase`: refused at once when Stop was pressed between phases.
    fn begin(&mut self, phase: ImdPhase) -> Result<(), ImdRunError> {
        self.watch.phase(phase);
        self.started_s = self.now_s();
        if self.cancel.is_cancelled() {
            let e = DeviceError::cancelled(self.d.stage.name(), phase.name());
            return self.end(phase, Err::<(), _>(e), |_| String::new());
        }
        Ok(())
    }

    /// End `phase` with `result`, recorded in the journal with `note` of what it found.
    fn end<T, E: Into<PhaseError>>(
        &mut self,
        phase: ImdPhase,
        result: Result<T, E>,
        note: impl Fn(&T) -> String,
    ) -> Result<T, ImdRunError> {
        let rig_s = self.now_s() - self.started_s;
        match result {
            Ok(value) => {
                let text = note(&value);
                self.journal
                    .end_imd_phase(self.trial, phase.name(), "done", rig_s, &text)?;
                self.phase_s.push((phase, rig_s));
                self.watch.phase_done(phase, rig_s);
                Ok(value)
            }
            Err(e) => {
                let source = e.into();
                let stopped = self.cancel.is_cancelled();
                let ended = if stopped { "stopped" } else { "failed" };
                self.journal.end_imd_phase(
                    self.trial,
                    phase.name(),
                    ended,
                    rig_s,
                    &source.to_string(),
                )?;
                Err(ImdRunError::Phase {
                    trial: self.trial,
                    phase,
                    stopped,
                    source,
                })
            }
        }
    }

    fn phases(&mut self, s: &ImdRunSettings) -> Result<ImdRunOutcome, ImdRunError> {
        let cancel = self.cancel;
        self.begin(ImdPhase::StageAlignment)?;
        let watch = std::cell::RefCell::new(&mut *self.watch);
        let d = &mut *self.d;
        let r = align_and_centre(
            d.stage,
            d.context,
            d.stereoscope,
            &s.stage,
            cancel,
            &mut |f, r| watch.borrow_mut().context_frame(f, r),
            &mut |m, _| watch.borrow_mut().stereo_frame(m),
        );
        let alignment = self.end(ImdPhase::StageAlignment, r, |o| {
            format!(
                "{:.3} mm from the target on the fused estimate, rim {:.0} µm from the image centre",
                o.coarse.remaining_mm, o.fine.rim_distance_um
            )
        })?;

        self.begin(ImdPhase::Autofocus)?;
        let watch = &mut *self.watch;
        let d = &mut *self.d;
        let r = autofocus(d.stage, d.stereoscope, &s.focus, cancel, &mut |z, v| {
            watch.focus_sample(z, v)
        });
        let focus = self.end(ImdPhase::Autofocus, r, |o| {
            format!("z {:.1} µm after {} images", o.best_z_um, o.images)
        })?;

        self.begin(ImdPhase::Centering)?;
        let watch = std::cell::RefCell::new(&mut *self.watch);
        let d = &mut *self.d;
        let mapping = alignment.coarse.table_mm_per_stage_um;
        let r = centre_holder(
            d.stage,
            d.stereoscope,
            mapping,
            &s.centering,
            cancel,
            &mut |m, _, _| watch.borrow_mut().stereo_frame(m),
            &mut |scan| watch.borrow_mut().stitched(scan),
        );
        let centering = self.end(ImdPhase::Centering, r, |o| {
            let cavity = match &o.cavity_correction {
                Some(c) if c.applied => format!(
                    "; the cavity's rim moved it ({:.0}, {:.0}) µm",
                    c.offset_um[0], c.offset_um[1]
                ),
                Some(c) => format!(
                    "; the cavity's rim, ({:.0}, {:.0}) µm away, disagrees and was not followed",
                    c.offset_um[0], c.offset_um[1]
                ),
                None => "; no cavity rim in view".to_string(),
            };
            format!(
                "holder centre at stage ({:.0}, {:.0}) µm from {} markers{cavity}",
                o.stage_um[0],
                o.stage_um[1],
                o.search.centre().map_or(0, |c| c.markers_used)
            )
        })?;
        self.watch.stereo_frame(&centering.centred_view);
        let holder = [centering.stage_um[0], centering.stage_um[1]];
        self.journal
            .set_imd_positions(self.trial, Some(holder), None)?;

        self.begin(ImdPhase::PipetteAlignment)?;
        let r = self.align(s, &centering);
        let pipette = self.end(ImdPhase::PipetteAlignment, r, |o| {
            format!(
                "target ({:.0}, {:.0}) px, tip {:.1} px from it, blur {:.1} px after {} steps",
                o.target_px[0],
                o.target_px[1],
                (o.tip_px[0] - o.target_px[0]).hypot(o.tip_px[1] - o.target_px[1]),
                o.focus_blur_px,
                o.descent_steps
            )
        })?;
        self.journal
            .set_imd_positions(self.trial, None, Some(pipette.target_px))?;

        self.begin(ImdPhase::Contact)?;
        let d = &mut *self.d;
        let r = approach_until_contact(
            d.pipette,
            d.stereoscope,
            pipette.target_px,
            &s.contact,
            cancel,
        );
        let contact = self.end(ImdPhase::Contact, r, |o| {
            format!("contact after {:.0} µm", o.travel_um)
        })?;

        self.begin(ImdPhase::Injection)?;
        let r = self.inject(s);
        let (delivered_at_um, volume_nl) = self.end(ImdPhase::Injection, r, |(_, v)| {
            format!("{v:.1} nL confirmed")
        })?;

        self.begin(ImdPhase::Retract)?;
        let r = self.retract(s);
        self.end(ImdPhase::Retract, r, |_| String::new())?;
        Ok(ImdRunOutcome {
            trial: self.trial,
            phase_s: std::mem::take(&mut self.phase_s),
            alignment,
            focus,
            centering,
            pipette,
            contact,
            delivered_at_um,
            volume_nl,
        })
    }

    /// Park the pipette (up first), then align it over the gel.
    fn align(
        &mut self,
        s: &ImdRunSettings,
        centering: &CenteringOutcome,
    ) -> Result<PipetteAlignmentOutcome, PhaseError> {
        let parking_from_s = self.now_s();
        park(self.d.pipette, s.park_um, self.cancel)?;
        let park_s = self.now_s() - parking_from_s;
        let d = &mut *self.d;
        let mut devices = AlignmentDevices {
            stage: d.stage,
            stereoscope: d.stereoscope,
            pipette: d.pipette,
            clock: d.clock,
        };
        let watch = &mut *self.watch;
        let mut outcome = align_pipette(
            &mut devices,
            &centering.fit,
            &s.pipette,
            self.cancel,
            &mut |m| watch.stereo_frame(m),
        )?;
        outcome.steps_s.insert(0, ("park", park_s));
        Ok(outcome)
    }

    /// Into the gel, the intent committed, the injector fired, the delivery committed.
    fn inject(&mut self, s: &ImdRunSettings) -> Result<([f64; 3], f64), PhaseError> {
        let at = insert(self.d.pipette, &s.injection, self.cancel)?;
        self.journal.imd_intent(self.trial, at)?;
        let volume = fire(self.d.injector, &s.injection, self.cancel)?;
        self.journal.imd_injected(self.trial, volume)?;
        Ok((at, volume))
    }

    /// Straight up by `withdraw_um` (at least to the park height), then back to park.
    fn retract(&mut self, s: &ImdRunSettings) -> Result<(), PhaseError> {
        let p = &mut *self.d.pipette;
        let at = p.position_um()?;
        let up = [
            at[0],
            at[1],
            (at[2] + s.withdraw_um).min(s.park_um[2]).max(at[2]),
        ];
        p.move_to_um(up, MoveSpeed::Fast, self.cancel)?;
        Ok(park(p, s.park_um, self.cancel)?)
    }

    /// After Stop or a failure: halt both movers, and withdraw a low pipette straight up to its
    /// park height (its x and y stay).
    fn make_safe(&mut self, s: &ImdRunSettings) -> Result<(), DeviceError> {
        let halted = self.d.stage.halt();
        self.d.pipette.halt()?;
        halted?;
        let at = self.d.pipette.position_um()?;
        if at[2] < s.park_um[2] - 1.0 {
            let up = [at[0], at[1], s.park_um[2]];
            self.d
                .pipette
                .move_to_um(up, MoveSpeed::Fast, &Cancel::never())?;
        }
        Ok(())
    }
}

/// Bring the pipette to `park_um`: up to its height first when below it, then across.
fn park(
    pipette: &mut dyn Manipulator,
    park_um: [f64; 3],
    cancel: &Cancel,
) -> Result<(), DeviceError> {
    let at = pipette.position_um()?;
    if at[2] < park_um[2] {
        pipette.move_to_um([at[0], at[1], park_um[2]], MoveSpeed::Fast, cancel)?;
    }
    let at = pipette.position_um()?;
    let far = (0..3).any(|i| (at[i] - park_um[i]).abs() > 1.0);
    if far {
        pipette.move_to_um(park_um, MoveSpeed::Fast, cancel)?;
    }
    Ok(())
}

/// Run the whole IMD injection once (seed 000 Fig. 1), recorded in `journal` as a trial of
/// `label`. Stop (`cancel`) or a failure ends it early with the devices at rest, a low
/// pipette withdrawn, and the trial ended in the journal.
pub fn run_imd(
    d: &mut ImdDevices<'_>,
    settings: &ImdRunSettings,
    journal: &mut Journal,
    label: &TrialLabel,
    cancel: &Cancel,
    watch: &mut dyn RunWatch,
) -> Result<ImdRunOutcome, ImdRunError> {
    let trial = journal.start_imd_trial(&label.rig, &label.operator, label.seed)?;
    let mut run = Run {
        d,
        journal,
        trial,
        cancel,
        watch,
        phase_s: Vec::new(),
        started_s: 0.0,
    };
    let result = run.phases(settings);
    let (otherwise, note) = match &result {
        Ok(_) => (TrialOutcome::Failed, String::new()),
        Err(e) => {
            let mut note = e.to_string();
            if let Err(safe) = run.make_safe(settings) {
                tracing::error!("IMD run: making the rig safe after {e} failed: {safe}");
                note = format!("{note}; making the rig safe failed: {safe}");
            }
            let stopped = matches!(e, ImdRunError::Phase { stopped: true, .. });
            let kind = if stopped {
                TrialOutcome::Stopped
            } else {
                TrialOutcome::Failed
            };
            (kind, note)
        }
    };
    run.journal.finish_imd_trial(trial, otherwise, &note)?;
    result
}
