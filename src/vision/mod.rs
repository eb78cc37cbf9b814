//! Machine vision: pure functions over images (`Mat` in, typed results and the intermediate
//! images out), so the UI's step windows, the headless replay and the tests call the same code.
//!
//! - [`zebrafish`]: embryo centre and larval yolk centre, seed 001 eq. 1–11 and Fig. 1–2.
//! - [`pose`]: stage pose from ArUco markers, seed 000 III-A eq. 1–3.
//! - [`focus`]: autofocus score (seed 000 III-B eq. 4) and searches along the optical axis.
//! - [`holder`]: marker-aided centering, seed 000 III-C eq. 5–10 and Algorithm 1.
//! - [`holder_edge`]: the sample holder's rim in the stereoscope image, seed 000 III-C.
//! - [`needle_tip`]: the injection needle's tip and its first touch of the agarose.
//! - [`contact`]: the pipette touching the gel, by frame difference (seed 000 III-D).
//! - [`gel`]: the agarose gel in the holder's cavity, seed 000 III-D.
//! - [`pipette_tip`]: the glass pipette's tip in the stereoscope image, seed 000 III-D.
//! - [`phase_correlation`]: image sizes at which OpenCV's phase correlation is unbiased.
//! - [`error`]: [`VisionError`], the one error type of the vision pipelines.

pub mod contact;
pub mod error;
pub mod focus;
pub mod gel;
pub mod holder;
pub mod holder_edge;
pub mod needle_tip;
pub mod phase_correlation;
pub mod pipette_tip;
pub mod pose;
pub mod zebrafish;

pub use error::VisionError;
