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
    let (insert, retract) = (settings.insert_um, settings.retract_um);
    if !(insert >= 0.0 && retract >= 0.0 && insert.is_finite() && retract.is_finite()) {
        return Err(InjectionError::InvalidSettings {
            insert_um: insert,
            retract_um: retract,
        });
    }
    if let Some(s) = settings.injector {
        injector.set_settings(s)?;
    }
    let contact = manipulator.position_um()?;
    let inside = [contact[0], contact[1], contact[2] - insert];
    manipulator.move_to_um(inside, MoveSpeed::Fast, cancel)?;
    let delivered_at_um = manipulator.position_um()?;
    let volume_nl = injector.inject(cancel)?;
    let out = [inside[0], inside[1], inside[2] + insert + retract];
    manipulator.move_to_um(out, MoveSpeed::Fast, cancel)?;
    Ok(InjectionOutcome {
        delivered_at_um,
        volume_nl,
        retracted_to_um: manipulator.position_um()?,
    })
}
