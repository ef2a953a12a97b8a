//! What the simulators share (feature `sim`): the wrench source they are fed by, the
//! sensor's noise and saturation, and the injectable faults.

mod faults;
mod noise;

pub use faults::{FaultCounts, WireFaults};
pub use noise::{NoiseModel, SplitMix64};

use fmc_math::Wrench;

/// Where a simulator's true wrench comes from (sensor frame, SI): a closure of the time in
/// seconds, a constant, or the simulated testbed.
///
/// The time is the simulator's: seconds since the simulator started on the wall-clock
/// simulators ([`crate::SerialSimulator`], [`crate::NetFtSimulator`]: the time a record
/// is made); the record's due time on the clock, in seconds since the clock's origin, on
/// the simulated-time Net F/T ([`crate::SimTimeNetFtSimulator`]).
pub trait WrenchSource: Send {
    /// The true wrench on the transducer at time `t_s` (seconds).
    fn wrench(&mut self, t_s: f64) -> Wrench;
}

impl<F: FnMut(f64) -> Wrench + Send> WrenchSource for F {
    fn wrench(&mut self, t_s: f64) -> Wrench {
        self(t_s)
    }
}

/// A constant wrench source.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConstantWrench(pub Wrench);

impl WrenchSource for ConstantWrench {
    fn wrench(&mut self, _t_s: f64) -> Wrench {
        self.0
    }
}
