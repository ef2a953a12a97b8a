//! Minimal device doubles for fmc-control's tests and bench (the real simulated testbed is
//! fmc-sim, which fmc-control must not depend on).
#![allow(dead_code, missing_docs)]

use fmc_devices::{
    Arm, ErrorKind, ErrorType, ForceTorqueSensor, JointCommands, JointSetpoint, JointStates,
    WrenchSample,
};
use fmc_kinematics::Chain;
use fmc_math::Wrench;

pub fn powercube() -> Chain {
    let model = fmc_model::load(&fmc_testkit::fixture("robots/powercube.toml")).unwrap();
    Chain::from_model(&model)
}

/// A sensor returning a constant wrench with increasing sequence numbers.
pub struct ConstSensor {
    pub seq: u64,
    pub wrench: Wrench,
    pub fail: Option<ErrorKind>,
    pub freeze: bool,
}

impl ErrorType for ConstSensor {
    type Error = ErrorKind;
}

impl ForceTorqueSensor for ConstSensor {
    fn read(&mut self) -> Result<WrenchSample, ErrorKind> {
        if let Some(k) = self.fail {
            return Err(k);
        }
        if !self.freeze {
            self.seq += 1;
        }
        Ok(WrenchSample::new(self.wrench, self.seq))
    }
}

/// An arm whose joints jump to their position commands.
pub struct PerfectArm {
    pub q: Vec<f64>,
    pub writes: u64,
    pub fail: Option<ErrorKind>,
}

impl ErrorType for PerfectArm {
    type Error = ErrorKind;
}

impl Arm for PerfectArm {
    fn dof(&self) -> usize {
        self.q.len()
    }
    fn read(&mut self, states: &mut JointStates) -> Result<(), ErrorKind> {
        if let Some(k) = self.fail {
            return Err(k);
        }
        for (s, q) in states.as_mut_slice().iter_mut().zip(&self.q) {
            s.position = *q;
            s.velocity = 0.0;
        }
        Ok(())
    }
    fn write(&mut self, commands: &JointCommands) -> Result<(), ErrorKind> {
        self.writes += 1;
        for (q, c) in self.q.iter_mut().zip(commands.as_slice()) {
            if let Some(JointSetpoint::Position { position, .. }) = c.map(|c| c.setpoint()) {
                *q = position;
            }
        }
        Ok(())
    }
}
