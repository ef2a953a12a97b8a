//! ATI six-axis force/torque sensors for fmc: the stand-alone F/T controller over RS-232
//! (the thesis's Gamma FT 30/100 set-up, section 3.1.2) and the Net F/T / Ethernet Axia
//! RDT protocol over UDP, each with a simulator that speaks the same bytes over a real OS
//! channel (a pseudo-terminal, UDP on loopback).
//!
//! * [`serial`]: [`serial::codec`] (commands, ASCII/binary records, a resynchronising
//!   framer; pure), [`SerialFt`] (polled) and [`SerialFtStream`] (`QS` streaming),
//!   [`SerialSimulator`] on a pseudo-terminal.
//! * [`netft`]: [`netft::codec`] (RDT requests/records, status bits, sequence tracking,
//!   READCALINFO, `netftapi2.xml`; pure), [`NetFt`], [`netft::side_channel`] (HTTP and
//!   TCP calibration), [`NetFtSimulator`].
//! * [`Calibration`] / [`SensorConfig`]: counts per unit and units (configuration or
//!   device, never a constant), rated capacity.
//! * [`sim`]: what the simulators share: [`sim::WrenchSource`], noise at the thesis's
//!   signal-to-noise ratio of 75, injectable [`sim::Faults`].
//!
//! Every driver implements [`fmc_devices::ForceTorqueSensor`] (error [`AtiError`]), so it
//! plugs into [`fmc_devices::FtPipeline`] for bias, transforms, filtering and tool
//! compensation. The protocol facts and the choices made where the reference is uncertain
//! are in `docs/devices/ati.md`.
//!
//! ```
//! use fmc_ati::{NetFt, NetFtConfig, NetFtSimConfig, NetFtSimulator, sim::ConstantWrench};
//! use fmc_devices::ForceTorqueSensor;
//! use fmc_math::Wrench;
//! use fmc_math::nalgebra::Vector3;
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! // A noiseless simulated box on loopback, with its HTTP side channel.
//! let mut sim_cfg = NetFtSimConfig::new("127.0.0.1:0".parse()?);
//! sim_cfg.http_bind = Some("127.0.0.1:0".parse()?);
//! sim_cfg.snr = f64::INFINITY;
//! let load = Wrench::new(Vector3::new(1.0, -2.0, 30.0), Vector3::new(0.1, 0.0, -0.2));
//! let sim = NetFtSimulator::spawn(sim_cfg, ConstantWrench(load))?;
//!
//! let mut cfg = NetFtConfig::new(sim.addr());
//! cfg.side_channel = fmc_ati::netft::SideChannel::Http { port: sim.http_addr().ok_or("no http")?.port() };
//! let mut ft = NetFt::connect(cfg)?; // reads counts per unit from netftapi2.xml
//! let s = ft.read()?;
//! assert!((s.wrench.force - load.force).norm() < 1e-5);
//! # Ok(())
//! # }
//! ```
#![warn(missing_docs)]

mod calibration;
mod error;
pub mod netft;
pub mod serial;
pub mod sim;

pub use calibration::{Calibration, CapacityConfig, ForceUnit, SensorConfig, TorqueUnit};
pub use error::AtiError;
pub use netft::{NetFt, NetFtConfig, NetFtSimConfig, NetFtSimulator, NetFtStats};
pub use serial::{
    SerialConfig, SerialFt, SerialFtStream, SerialSimConfig, SerialSimulator, SerialStats,
};
