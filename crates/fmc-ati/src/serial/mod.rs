//! The stand-alone ATI F/T controller over RS-232 (reference part 1): the byte-level
//! codec ([`codec`], pure), the driver ([`SerialFt`], [`SerialFtStream`]) and, with the
//! `sim` feature, a simulator on a pseudo-terminal (`SerialSimulator`).

pub mod codec;
mod driver;
#[cfg(feature = "sim")]
mod sim;

pub use driver::{PollCommand, SerialConfig, SerialFt, SerialFtStream, SerialStats};
#[cfg(feature = "sim")]
pub use sim::{SerialSimConfig, SerialSimulator};
