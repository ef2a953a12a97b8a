//! Net F/T (9105-NETB) and Ethernet Axia over RDT/UDP (reference part 2): the pure codec
//! ([`codec`]), the driver ([`NetFt`]), the calibration side channels ([`side_channel`])
//! and a simulator ([`NetFtSimulator`]).

pub mod codec;
mod driver;
pub mod side_channel;
mod sim;

pub use driver::{NetFt, NetFtConfig, NetFtStats, SideChannel};
pub use sim::{NetFtSimConfig, NetFtSimulator};
