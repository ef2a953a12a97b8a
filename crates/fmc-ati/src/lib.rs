//! ATI six-axis force/torque sensors for fmc: the stand-alone F/T controller over RS-232
//! (the thesis's Gamma FT 30/100 set-up, section 3.1.2) and the Net F/T / Ethernet Axia
//! RDT protocol over UDP, each with a simulator that speaks the same bytes.
//!
//! * [`serial`]: [`serial::codec`] (commands, ASCII/binary records, a resynchronising
//!   framer; pure), [`SerialFt`] (polled) and [`SerialFtStream`] (`QS` streaming),
//!   `SerialSimulator` on a pseudo-terminal.
//! * [`netft`]: [`netft::codec`] (RDT requests/records, status bits, sequence tracking,
//!   READCALINFO, `netftapi2.xml`; pure), [`NetFt`] over an [`netft::RdtTransport`]
//!   (UDP: [`netft::UdpTransport`]), [`netft::side_channel`] (HTTP and TCP calibration),
//!   `NetFtSimulator` (wall clock, UDP) and `SimTimeNetFtSimulator` (simulated time, in
//!   process).
//! * [`Calibration`] / [`SensorConfig`]: counts per unit and units (configuration or
//!   device, never a constant), rated capacity.
//! * `sim`: what the simulators share: `sim::WrenchSource`, noise at the thesis's
//!   signal-to-noise ratio of 75, injectable `sim::WireFaults`.
//!
//! **Features.** `sim` (default) builds the simulators and `sim::`. A hardware build
//! (`default-features = false`) has the drivers, codecs and calibration only.
//!
//! **Time.** Every driver stamps its samples on the clock of its configuration
//! ([`NetFtConfig::clock`], [`SerialConfig::clock`]; a wall clock by default, a cell's
//! `fmc_devices::SimClock` in a simulated cell). OS timeouts run on the host's monotonic
//! clock; the in-process link of the simulated-time Net F/T waits in simulated time.
//!
//! **Streams.** The streaming drivers ([`NetFt`], [`SerialFtStream`]) implement
//! [`fmc_devices::ForceTorqueSensor::try_read`]: the records already received, oldest
//! first, without waiting, so [`fmc_devices::FtPipeline::read_latest`] filters the whole
//! stream and hands a control loop the newest sample. The polled [`SerialFt`] has none
//! queued (`Ok(None)`).
//!
//! Every driver implements [`fmc_devices::ForceTorqueSensor`] (error [`AtiError`]), so it
//! plugs into [`fmc_devices::FtPipeline`] for bias, transforms, filtering and tool
//! compensation. The protocol facts and the choices made where the reference is uncertain
//! are in `docs/devices/ati.md`.
#![cfg_attr(
    feature = "sim",
    doc = r#"
```
use fmc_ati::{NetFtSimConfig, SimTimeNetFtSimulator, sim::ConstantWrench};
use fmc_devices::{ForceTorqueSensor, SimClock};
use fmc_math::Wrench;
use fmc_math::nalgebra::Vector3;

# fn main() -> Result<(), Box<dyn std::error::Error>> {
// A noiseless simulated box on simulated time, read by the real driver.
let clock = SimClock::new();
let mut sim_cfg = NetFtSimConfig::default();
sim_cfg.snr = f64::INFINITY;
let load = Wrench::new(Vector3::new(1.0, -2.0, 30.0), Vector3::new(0.1, 0.0, -0.2));
let sim = SimTimeNetFtSimulator::new(sim_cfg, clock.clone(), ConstantWrench(load))?;
let mut ft = sim.connect(sim.driver_config())?; // counts per unit from the box
let s = ft.read()?; // starts the stream; waits 1/7000 s of simulated time
assert!((s.wrench.force - load.force).norm() < 1e-5);
assert_eq!(s.timestamp.as_nanos(), 142_857);
# Ok(())
# }
```
"#
)]
#![warn(missing_docs)]

mod calibration;
mod error;
pub mod netft;
mod open;
pub mod serial;
#[cfg(feature = "sim")]
pub mod sim;

pub use calibration::{Calibration, CapacityConfig, ForceUnit, SensorConfig, TorqueUnit};
pub use error::AtiError;
pub use netft::{NetFt, NetFtConfig, NetFtStats};
#[cfg(feature = "sim")]
pub use netft::{NetFtSimConfig, NetFtSimulator, SimTimeNetFtSimulator};
pub use open::{
    BoxedSensor, OpenError, RDT_PORT, SensorAddress, SensorSpec, netft_address, open_sensor,
};
pub use serial::{SerialConfig, SerialFt, SerialFtStream, SerialStats};
#[cfg(feature = "sim")]
pub use serial::{SerialSimConfig, SerialSimulator};
