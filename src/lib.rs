//! microinject: vision-guided automated microinjection on commercial lab hardware.
//!
//! Module map (see README "Architecture"):
//! - [`app`]: the egui operator UI, one file per region of seed 001 Fig. 3a.
//! - [`tasks`]: the producer-consumer task queue of seed 001 Fig. 3b, workers, events, Stop.
//! - [`devices`]: device-role traits (`XyStage`, `Manipulator`, `Injector`, `Camera`) and the
//!   simulated rig's implementations.
//! - [`sim`]: the simulated microscope scene (MAM dish, specimens, impurities, needle).
//! - [`layout`]: sample-carrier layouts (MAM grids) read from TOML files in `layouts/`.
//! - [`auth`]: users file with argon2 hashes, login with lock-out.
//! - [`workflow`]: what each task does with the device roles.
//! - [`store`]: the SQLite journal of runs and attempts, CSV export.
//! - [`bench`]: headless benchmarks behind `microinject bench`.

pub mod app;
pub(crate) mod atomic_file;
pub mod auth;
pub mod bench;
pub mod cli;
pub mod devices;
pub mod layout;
pub mod replay;
pub mod rig;
pub mod runtime;
pub mod sim;
pub mod store;
pub mod tasks;
pub mod vision;
pub mod workflow;
