//! Net F/T (9105-NETB) and Ethernet Axia over RDT (reference part 2): the pure codec
//! ([`codec`]), the driver ([`NetFt`]) over a datagram transport ([`RdtTransport`]: UDP
//! on hardware), the calibration side channels ([`side_channel`]) and, with the `sim`
//! feature, simulated boxes on the wall clock (`NetFtSimulator`, UDP) and on simulated
//! time (`SimTimeNetFtSimulator`, in process).

pub mod codec;
mod driver;
pub mod side_channel;
#[cfg(feature = "sim")]
mod sim;
mod transport;

pub use driver::{NetFt, NetFtConfig, NetFtStats, SideChannel};
#[cfg(feature = "sim")]
pub use sim::{InProcessLink, NetFtSimConfig, NetFtSimulator, SimTimeNetFtSimulator, SimTimeStats};
pub use transport::{RdtTransport, UdpTransport};
