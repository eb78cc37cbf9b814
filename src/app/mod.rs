//! The operator UI: one file per region of seed 001 Fig. 3a, plus the login and help windows.
//! Regions draw state and emit [`command::Command`]s; the main window runs them at the end of the
//! frame. Nothing here blocks or owns a device.

mod audit_params;
pub mod audit_window;
pub mod command;
pub mod data_display;
mod drain;
mod execute;
pub mod function_buttons;
pub mod help;
pub mod image_display;
pub mod imd_mosaic;
pub mod imd_plots;
pub mod imd_views;
pub mod imd_window;
pub mod login_dialog;
pub mod main_window;
pub mod parameters;
pub mod picture_list;
pub mod run_metrics;
pub mod running_status;
pub mod users_window;
pub mod vision_parameters;
pub mod yolk_labels;

pub use main_window::{AppOptions, MicroinjectApp};
