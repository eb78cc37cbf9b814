//! The IMD workflow of seed 000 (Fig. 1): coarse positioning of the stage from the context
//! cameras (III-A), autofocus on the stereoscope (III-B), then centering and injection.
pub mod autofocus;
pub mod contact;
pub mod fine_alignment;
pub mod grid_search;
pub mod injection;
pub mod recording;
pub mod stage_alignment;
pub mod tip;
pub mod trajectory;
pub mod trajectory_stats;
