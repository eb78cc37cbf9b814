//! Checks shared by the rig-file roles (issue 4 item 9): axis tables, required and positive
//! fields, driver names; each error names the file, line and field through [`Source`].

use super::spans::Source;
use crate::devices::AxisLimits;
use crate::rig::file::{RigAxis, RigError};
use serde::Deserialize;
use toml::Spanned;

/// One `[role.x]` table: device axis, sign, soft limits.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawAxis {
    pub(crate) axis: Option<Spanned<i64>>,
    pub(crate) sign: Option<Spanned<i64>>,
    pub(crate) min_um: Spanned<f64>,
    pub(crate) max_um: Spanned<f64>,
}

/// An unknown `driver` value, listing the known ones.
pub(crate) fn unknown_driver(
    src: &Source,
    role: &str,
    d: &Spanned<String>,
    known: &str,
) -> RigError {
    let reason = format!("unknown driver \"{}\" (known: {known})", d.get_ref());
    src.error(d.span(), &format!("{role}.driver"), reason)
}

/// The value of an optional field the driver needs; else an error at the driver's line.
pub(crate) fn required<'a, T>(
    src: &Source,
    field: &str,
    value: &'a Option<Spanned<T>>,
    driver: &Spanned<String>,
) -> Result<&'a Spanned<T>, RigError> {
    value.as_ref().ok_or_else(|| {
        let reason = format!("required by driver \"{}\"", driver.get_ref());
        src.error(driver.span(), field, reason)
    })
}

/// The rig axes of a role from its `[role.x]`… tables: device axes 1..=N, each once; sign ±1;
/// finite limits with min < max.
pub(crate) fn axes<const N: usize>(
    src: &Source,
    role: &str,
    raw: [&RawAxis; N],
) -> Result<[RigAxis; N], RigError> {
    const NAMES: [&str; 3] = ["x", "y", "z"];
    let mut out = [RigAxis {
        device_axis: 0,
        sign: 1.0,
        limits_um: AxisLimits::new(0.0, 0.0),
    }; N];
    for (i, a) in raw.iter().enumerate() {
        let field = |f: &str| format!("{role}.{}.{f}", NAMES[i]);
        let device_axis = match &a.axis {
            None => i,
            Some(s) if (1..=N as i64).contains(s.get_ref()) => (*s.get_ref() - 1) as usize,
            Some(s) => {
                let reason = format!("device axis {} is not 1..={N}", s.get_ref());
                return Err(src.error(s.span(), &field("axis"), reason));
            }
        };
        if let Some(j) = out[..i].iter().position(|o| o.device_axis == device_axis) {
            let reason = format!(
                "device axis {} is already rig {}",
                device_axis + 1,
                NAMES[j]
            );
            let span = a.axis.as_ref().map_or(a.min_um.span(), Spanned::span);
            return Err(src.error(span, &field("axis"), reason));
        }
        let sign = match a.sign.as_ref().map(|s| (s, *s.get_ref())) {
            None | Some((_, 1)) => 1.0,
            Some((_, -1)) => -1.0,
            Some((s, v)) => {
                return Err(src.error(s.span(), &field("sign"), format!("{v} is not 1 or -1")));
            }
        };
        let (min, max) = (*a.min_um.get_ref(), *a.max_um.get_ref());
        if !min.is_finite() {
            return Err(src.error(
                a.min_um.span(),
                &field("min_um"),
                "must be a finite number".into(),
            ));
        }
        if !(max.is_finite() && max > min) {
            let reason = format!("{max} must be a finite number above min_um = {min}");
            return Err(src.error(a.max_um.span(), &field("max_um"), reason));
        }
        out[i] = RigAxis {
            device_axis,
            sign,
            limits_um: AxisLimits::new(min, max),
        };
    }
    Ok(out)
}

/// A finite number > 0.
pub(crate) fn positive(src: &Source, field: &str, v: &Spanned<f64>) -> Result<f64, RigError> {
    let x = *v.get_ref();
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(src.error(v.span(), field, format!("{x} must be a finite number > 0")))
    }
}

/// A finite number.
pub(crate) fn finite(src: &Source, field: &str, v: &Spanned<f64>) -> Result<f64, RigError> {
    let x = *v.get_ref();
    if x.is_finite() {
        Ok(x)
    } else {
        Err(src.error(v.span(), field, format!("{x} must be a finite number")))
    }
}

/// An optional pixel count > 0.
pub(crate) fn pixels(
    src: &Source,
    field: &str,
    v: &Option<Spanned<i64>>,
) -> Result<Option<u32>, RigError> {
    match v {
        None => Ok(None),
        Some(s) => match u32::try_from(*s.get_ref()) {
            Ok(p) if p > 0 => Ok(Some(p)),
            _ => Err(src.error(
                s.span(),
                field,
                format!("{} is not a pixel count > 0", s.get_ref()),
            )),
        },
    }
}
