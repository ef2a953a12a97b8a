//! What both simulators share: the wrench source they are fed by, the sensor's noise and
//! saturation, and the injectable faults.

mod faults;
mod noise;

pub use faults::{FaultCounts, Faults};
pub use noise::{NoiseModel, SplitMix64};

use fmc_math::Wrench;

/// Where a simulator's true wrench comes from (sensor frame, SI): a closure of the time in
/// seconds since the simulator started, a constant, or the simulated testbed.
pub trait WrenchSource: Send {
    /// The true wrench on the transducer at time `t_s`.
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
