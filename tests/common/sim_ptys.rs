//! Shared fixtures of the driver tests: the pty simulators and the project's drivers opened on
//! them.

use microinject::devices::drivers::sutter_mpc200::{Mpc200, Mpc200Config};
use microinject::devices::drivers::thorlabs_apt::{Bbd103, Bbd103Config};
use microinject::sim::devices::SimRigConfig;
use microinject::sim::pty::SimDevices;

/// The MPC-200 and BBD103 simulators on fresh ptys.
pub fn sims() -> SimDevices {
    SimDevices::start(SimRigConfig::default()).expect("ptys available")
}

/// The MPC-200 driver on the simulator's pty.
pub fn mpc(s: &SimDevices) -> Mpc200 {
    Mpc200::open(s.mpc200.path().to_str().unwrap(), Mpc200Config::default()).unwrap()
}

/// The BBD103 driver on the simulator's pty.
pub fn bbd(s: &SimDevices) -> Bbd103 {
    Bbd103::open(s.bbd103.path().to_str().unwrap(), Bbd103Config::default()).unwrap()
}
