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

/// The control-cycle fixture shared by the no-allocation test, the cycle bench and the
/// loop-jitter example: compliant control (eq. 4-11, 0.01 mm/lbf, 22 N reference on z) on
/// the PowerCube at `rate_hz`, DLS resolution, thesis safety limits, a constant `wrench`
/// through a 16-point moving-average pipeline, and a perfect arm at a fixed pose.
pub fn compliant_cycle(
    rate_hz: f64,
    wrench: Wrench,
) -> (
    fmc_control::PositionForceController<fmc_control::CompliantControl>,
    fmc_devices::FtPipeline<ConstSensor>,
    PerfectArm,
) {
    use fmc_control::{
        CompliantControl, PositionForceController, Resolver, SafetyLimits, Supervisor,
        gains_mm_per_lbf,
    };
    let chain = powercube();
    let limits: Vec<_> = (0..6).map(|i| chain.limits_of(i)).collect();
    let law = CompliantControl::new(
        gains_mm_per_lbf([0.01, 0.01, 0.01]),
        fmc_math::nalgebra::Vector6::new(0.0, 0.0, 22.0, 0.0, 0.0, 0.0),
    )
    .unwrap();
    let sup = Supervisor::new(SafetyLimits::thesis_defaults(limits)).unwrap();
    let ctl =
        PositionForceController::new(chain, law, Resolver::dls_default(6), sup, 1.0 / rate_hz)
            .unwrap();
    let mut ft = fmc_devices::FtPipeline::new(ConstSensor {
        seq: 0,
        wrench,
        fail: None,
        freeze: false,
    });
    ft.processor_mut()
        .set_smoothing(fmc_devices::Smoothing::MovingAverage { points: 16 })
        .unwrap();
    let arm = PerfectArm {
        q: CYCLE_POSE.to_vec(),
        writes: 0,
        fail: None,
    };
    (ctl, ft, arm)
}

/// The arm pose of [`compliant_cycle`].
pub const CYCLE_POSE: [f64; 6] = [0.1, -0.5, 1.0, 0.2, 0.8, -0.3];
