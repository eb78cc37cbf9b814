//! Injection as an IMD workflow step (seed 000 III-D, IV-B, Fig. 7): from the contact point the
//! pipette goes a little further into the gel, the nano injector advances its wire and the
//! device leaves the pipette, the wire retracts, and the manipulator withdraws the pipette.

use crate::devices::{DeviceError, Injector, InjectorSettings, Manipulator, MoveSpeed};
use crate::tasks::Cancel;
use thiserror::Error;

/// How the device is delivered.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InjectionSettings {
    /// Depth below the contact point the tip goes to before delivery, µm.
    pub insert_um: f64,
    /// How far the pipette withdraws along Z afterwards, µm.
    pub retract_um: f64,
    /// The injector's volume and rate, or its programmed ones.
    pub injector: Option<InjectorSettings>,
}

impl Default for InjectionSettings {
    /// 60 µm in, 2 mm out, the injector as programmed.
    fn default() -> Self {
        Self {
            insert_um: 60.0,
            retract_um: 2000.0,
            injector: None,
        }
    }
}

/// What the injection did.
#[derive(Clone, Debug, PartialEq)]
pub struct InjectionOutcome {
    /// Where the manipulator was when the injector fired, µm.
    pub delivered_at_um: [f64; 3],
    /// The volume the injector confirmed, nL.
    pub volume_nl: f64,
    /// Where the manipulator withdrew to, µm.
    pub retracted_to_um: [f64; 3],
}

/// Why the injection did not complete.
#[derive(Debug, Error)]
pub enum InjectionError {
    /// A device failed (or Stop was pressed); the error names it and the operation.
    #[error("injection: {0}")]
    Device(#[from] DeviceError),
    /// The settings are unusable.
    #[error("injection: insert {insert_um} µm and retract {retract_um} µm must be finite and ≥ 0")]
    InvalidSettings {
        /// Insertion depth asked for.
        insert_um: f64,
        /// Retraction asked for.
        retract_um: f64,
    },
}

/// From the contact point where `manipulator` is now: insert by `insert_um`, fire `injector`,
/// withdraw by `retract_um` along Z (seed 000 Fig. 7). On Stop the current device halts and
/// nothing further moves.
pub fn inject_and_retract(
    manipulator: &mut dyn Manipulator,
    injector: &mut dyn Injector,
    settings: &InjectionSettings,
    cancel: &Cancel,
) -> Result<InjectionOutcome, InjectionError> {
    let delivered_at_um = insert(manipulator, settings, cancel)?;
    let volume_nl = fire(injector, settings, cancel)?;
    let retracted_to_um = withdraw(manipulator, settings, cancel)?;
    Ok(InjectionOutcome {
        delivered_at_um,
        volume_nl,
        retracted_to_um,
    })
}

/// The first step of [`inject_and_retract`]: from the contact point, `insert_um` further down;
/// where the tip is then, µm.
pub fn insert(
    manipulator: &mut dyn Manipulator,
    settings: &InjectionSettings,
    cancel: &Cancel,
) -> Result<[f64; 3], InjectionError> {
    settings.check()?;
    let contact = manipulator.position_um()?;
    let inside = [contact[0], contact[1], contact[2] - settings.insert_um];
    manipulator.move_to_um(inside, MoveSpeed::Fast, cancel)?;
    Ok(manipulator.position_um()?)
}

/// The second step of [`inject_and_retract`]: program the injector if asked and fire it; the
/// volume it confirmed, nL.
pub fn fire(
    injector: &mut dyn Injector,
    settings: &InjectionSettings,
    cancel: &Cancel,
) -> Result<f64, InjectionError> {
    if let Some(s) = settings.injector {
        injector.set_settings(s)?;
    }
    Ok(injector.inject(cancel)?)
}

/// The last step of [`inject_and_retract`]: withdraw the pipette by `insert_um + retract_um`
/// straight up; where it ended, µm.
pub fn withdraw(
    manipulator: &mut dyn Manipulator,
    settings: &InjectionSettings,
    cancel: &Cancel,
) -> Result<[f64; 3], InjectionError> {
    settings.check()?;
    let at = manipulator.position_um()?;
    let out = [
        at[0],
        at[1],
        at[2] + settings.insert_um + settings.retract_um,
    ];
    manipulator.move_to_um(out, MoveSpeed::Fast, cancel)?;
    Ok(manipulator.position_um()?)
}

impl InjectionSettings {
    fn check(&self) -> Result<(), InjectionError> {
        let (insert, retract) = (self.insert_um, self.retract_um);
        if insert >= 0.0 && retract >= 0.0 && insert.is_finite() && retract.is_finite() {
            return Ok(());
        }
        Err(InjectionError::InvalidSettings {
            insert_um: insert,
            retract_um: retract,
        })
    }
}
