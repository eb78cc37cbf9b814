//! Autofocus on the stereoscope (seed 000 III-B): the focus score of eq. 4 and the searches
//! along the optical axis that maximize it.

pub mod score;
pub mod search;

pub use score::focus_score;
pub use search::{FocusSearch, ScanParabola, SearchError, scan_parabola_search, ternary_search};
