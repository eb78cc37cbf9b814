//! Headless replay: run a vision pipeline over recorded images, one JSON line per image, so a
//! lab can check its own images and other tools can read the results; with hand labels, a
//! report of how the yolk detector did.

pub mod holder;
pub mod labels;
pub mod pose;
pub mod report;
pub mod tip;
pub mod yolk;

pub use yolk::{ReplayError, YolkRecord, replay_yolk};

/// One replayed image for the terminal summary: its pipeline found something or not (with the
/// time it took), or the image could not be read.
pub(crate) enum Tally {
    /// Found, in this many ms.
    Found(f64),
    /// Nothing found, in this many ms.
    NotFound(f64),
    /// Unreadable.
    Unreadable,
}

/// Counts and median time of a replay: `N images: F found, M <not_found>, U unreadable; median
/// T ms per image` (the median over the images that were read).
pub(crate) fn summary_line(tallies: impl IntoIterator<Item = Tally>, not_found: &str) -> String {
    let mut ms: Vec<f64> = Vec::new();
    let (mut found, mut missed, mut errors) = (0, 0, 0);
    for tally in tallies {
        match tally {
            Tally::Found(t) => {
                found += 1;
                ms.push(t);
            }
            Tally::NotFound(t) => {
                missed += 1;
                ms.push(t);
            }
            Tally::Unreadable => errors += 1,
        }
    }
    ms.sort_by(f64::total_cmp);
    let median = ms.get(ms.len() / 2).copied().unwrap_or(0.0);
    format!(
        "{} images: {found} found, {missed} {not_found}, {errors} unreadable; median {median:.1} ms per image",
        found + missed + errors
    )
}
