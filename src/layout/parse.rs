//! Reading a MAM layout file (seed 001 Fig. 4–5) and validating it, with errors that name the
//! file, the 1-based line and the field.

use super::{Groove, MAX_GRID_EXTENT_UM, MAX_GRID_LINES, MamLayout, SampleKind, Zone};
use serde::Deserialize;
use toml::Spanned;

/// Why a layout file could not be used. Every variant names the file; parse and validation errors
/// also give the 1-based line and the field, e.g.
/// `layouts/x.toml line 7: zones[1].columns: column 12 is outside the 11-column grid`.
/// Zone indices are 0-based, in the order of the `[[zones]]` tables in the file.
#[derive(Debug, thiserror::Error)]
pub enum LayoutError {
    /// The file could not be read.
    #[error("{file}: cannot read the layout: {source}")]
    Read {
        /// The path as given.
        file: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The text is not TOML, or does not have the layout's fields and types.
    #[error("{file} line {line}: {message}")]
    Syntax {
        /// The source name.
        file: String,
        /// 1-based line of the offending text (1 when the parser gave no position).
        line: usize,
        /// The parser's explanation.
        message: String,
    },
    /// A field has a value that breaks the MAM geometry.
    #[error("{file} line {line}: {field}: {reason}")]
    Invalid {
        /// The source name.
        file: String,
        /// 1-based line of the offending value.
        line: usize,
        /// The field, e.g. `zones[1].columns`.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLayout {
    name: String,
    rows: Spanned<u32>,
    columns: Spanned<u32>,
    pitch_x_um: Spanned<f64>,
    pitch_y_um: Spanned<f64>,
    #[serde(default)]
    zones: Vec<RawZone>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawZone {
    kind: SampleKind,
    rows: Spanned<[u32; 2]>,
    columns: Spanned<[u32; 2]>,
    groove: RawGroove,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGroove {
    width_um: Spanned<f64>,
    length_um: Spanned<f64>,
}

/// Builds errors for one source text, turning byte offsets into 1-based lines.
struct Reporter<'a> {
    text: &'a str,
    file: &'a str,
}

impl Reporter<'_> {
    fn line_of(&self, offset: usize) -> usize {
        let end = offset.min(self.text.len());
        self.text.as_bytes()[..end]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1
    }

    fn invalid<T>(&self, value: &Spanned<T>, field: &str, reason: String) -> LayoutError {
        LayoutError::Invalid {
            file: self.file.to_owned(),
            line: self.line_of(value.span().start),
            field: field.to_owned(),
            reason,
        }
    }

    fn positive(&self, value: &Spanned<f64>, field: &str) -> Result<f64, LayoutError> {
        let v = *value.get_ref();
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.invalid(
                value,
                field,
                format!("must be a positive length in µm, got {v}"),
            ))
        }
    }

    fn range(
        &self,
        value: &Spanned<[u32; 2]>,
        field: &str,
        what: &str,
        count: u32,
    ) -> Result<[u32; 2], LayoutError> {
        let [first, last] = *value.get_ref();
        for i in [first, last] {
            if i < 1 || i > count {
                let reason = format!("{what} {i} is outside the {count}-{what} grid");
                return Err(self.invalid(value, field, reason));
            }
        }
        if first > last {
            let reason = format!("first {what} {first} is after last {what} {last}");
            return Err(self.invalid(value, field, reason));
        }
        Ok([first, last])
    }
}

/// Parse and validate `text`; `file` names it in errors.
pub(super) fn parse(text: &str, file: &str) -> Result<MamLayout, LayoutError> {
    let rep = Reporter { text, file };
    let raw: RawLayout = toml::from_str(text).map_err(|e| LayoutError::Syntax {
        file: file.to_owned(),
        line: e.span().map_or(1, |s| rep.line_of(s.start)),
        message: e.message().trim().to_owned(),
    })?;
    let rows = *raw.rows.get_ref();
    let columns = *raw.columns.get_ref();
    if !(1..=MAX_GRID_LINES).contains(&rows) {
        let reason = format!("needs 1 to {MAX_GRID_LINES} rows, got {rows}");
        return Err(rep.invalid(&raw.rows, "rows", reason));
    }
    if !(1..=MAX_GRID_LINES).contains(&columns) {
        let reason = format!("needs 1 to {MAX_GRID_LINES} columns, got {columns}");
        return Err(rep.invalid(&raw.columns, "columns", reason));
    }
    let pitch_x_um = rep.positive(&raw.pitch_x_um, "pitch_x_um")?;
    let pitch_y_um = rep.positive(&raw.pitch_y_um, "pitch_y_um")?;
    for (pitch, count, field, what) in [
        (&raw.pitch_x_um, columns, "pitch_x_um", "columns"),
        (&raw.pitch_y_um, rows, "pitch_y_um", "rows"),
    ] {
        let extent_um = pitch.get_ref() * f64::from(count);
        if extent_um > MAX_GRID_EXTENT_UM {
            let reason = format!(
                "{count} {what} at {} µm span {extent_um:e} µm, over {MAX_GRID_EXTENT_UM} µm",
                pitch.get_ref()
            );
            return Err(rep.invalid(pitch, field, reason));
        }
    }

    let mut zones: Vec<Zone> = Vec::with_capacity(raw.zones.len());
    for (i, rz) in raw.zones.iter().enumerate() {
        let field = |f: &str| format!("zones[{i}].{f}");
        let zone = Zone {
            kind: rz.kind,
            rows: rep.range(&rz.rows, &field("rows"), "row", rows)?,
            columns: rep.range(&rz.columns, &field("columns"), "column", columns)?,
            groove: Groove {
                width_um: rep.positive(&rz.groove.width_um, &field("groove.width_um"))?,
                length_um: rep.positive(&rz.groove.length_um, &field("groove.length_um"))?,
            },
        };
        if zone.groove.width_um >= pitch_x_um {
            let reason = format!(
                "a {} µm wide groove does not fit the {pitch_x_um} µm column pitch",
                zone.groove.width_um
            );
            return Err(rep.invalid(&rz.groove.width_um, &field("groove.width_um"), reason));
        }
        if zone.groove.length_um >= pitch_y_um {
            let reason = format!(
                "a {} µm long groove does not fit the {pitch_y_um} µm row pitch",
                zone.groove.length_um
            );
            return Err(rep.invalid(&rz.groove.length_um, &field("groove.length_um"), reason));
        }
        if let Some((j, other)) = zones.iter().enumerate().find(|(_, z)| overlap(z, &zone)) {
            let (m, n) = (
                zone.rows[0].max(other.rows[0]),
                zone.columns[0].max(other.columns[0]),
            );
            let reason = format!("overlaps zones[{j}] at well ({m}, {n})");
            return Err(rep.invalid(&rz.rows, &format!("zones[{i}]"), reason));
        }
        zones.push(zone);
    }
    Ok(MamLayout {
        name: raw.name,
        rows,
        columns,
        pitch_x_um,
        pitch_y_um,
        zones,
    })
}

fn overlap(a: &Zone, b: &Zone) -> bool {
    let disjoint = |p: [u32; 2], q: [u32; 2]| p[1] < q[0] || q[1] < p[0];
    !disjoint(a.rows, b.rows) && !disjoint(a.columns, b.columns)
}
