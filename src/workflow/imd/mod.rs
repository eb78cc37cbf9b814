//! The IMD workflow of seed 000 (Fig. 1): coarse positioning of the stage from the context
//! cameras (III-A), autofocus on the stereoscope (III-B), marker-aided centering (III-C), the
//! pipette's alignment, contact and injection (III-D), and the one-click run of them all
//! ([`run`]).
pub mod autofocus;
pub mod centering;
pub mod contact;
pub mod fine_alignment;
pub mod focus_descent;
pub mod grid_search;
pub mod injection;
pub mod pipette_alignment;
pub mod recording;
pub mod run;
pub mod stage_alignment;
pub mod tip;
pub mod trajectory;
pub mod trajectory_stats;
