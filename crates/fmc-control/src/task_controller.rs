//! [`TaskController`]: what a closed loop needs of a controller, whatever its level — the
//! position-based end-point force controller over any Cartesian law (thesis section 4.1)
//! and the torque-level task controller (impedance, active stiffness) both implement it,
//! and both stop the same way: the supervisor latches a [`StopReason`] and every later
//! cycle sends the one supervised hold (each joint at its last measured position).

use fmc_devices::{Arm, ErrorKind, ForceTorqueSensor, FtPipeline};

use crate::cartesian::CartesianLaw;
use crate::controller::{CycleReport, PositionForceController};
use crate::supervisor::{StopReason, Supervisor};
use crate::torque::TorqueTaskController;

/// A controller a closed loop runs, one [`TaskController::step`] per cycle.
///
/// Every method but `step` is object safe, so a loop's observers see the controller as
/// `&mut dyn TaskController` (to read its phase and references, or to request a stop)
/// while the loop itself calls `step` on the concrete type.
pub trait TaskController {
    /// Runs one control cycle: the newest processed wrench from `ft`, one command to and
    /// one joint read from `arm`.
    ///
    /// # Errors
    /// The [`StopReason`] once the supervisor has stopped (the hold is already sent).
    fn step<S: ForceTorqueSensor, A: Arm>(
        &mut self,
        ft: &mut FtPipeline<S>,
        arm: &mut A,
    ) -> Result<CycleReport, StopReason>
    where
        Self: Sized,
        S::Error: 'static;

    /// The supervisor that judges every cycle.
    fn supervisor(&self) -> &Supervisor;

    /// The supervisor, to request a stop or reset it between runs.
    fn supervisor_mut(&mut self) -> &mut Supervisor;

    /// Latches `reason` (the first stop wins): the next [`TaskController::step`] sends the
    /// hold and returns the latched reason. Returns it.
    fn request_stop(&mut self, reason: StopReason) -> StopReason {
        self.supervisor_mut().stop(reason)
    }

    /// The index of the task phase the controller runs (0 for a law of one phase; the
    /// number of phases once a phased task is done).
    fn phase(&self) -> usize;

    /// The force reference along the contact normal in the last cycle, N (0: none).
    fn force_reference(&self) -> f64;

    /// The main force reference along the contact normal at time `t`, s from the start
    /// of the run (known for every `t` once the contact time is), N.
    fn force_reference_at(&self, t: f64) -> f64;

    /// When contact was first detected, s from the start of the run.
    fn contact_time(&self) -> Option<f64>;

    /// The joint command of the last cycle, rad (m for a prismatic joint): the commanded
    /// configuration of a position-based controller, the measured one of a torque-level
    /// controller (whose command is a torque).
    fn commanded(&self) -> &[f64];

    /// The joints as last measured, rad (m for a prismatic joint).
    fn measured(&self) -> &[f64];

    /// Why the last safe-stop hold failed, if it did: the arm may not be holding, and the
    /// caller must escalate (brake, power off).
    fn safe_stop_error(&self) -> Option<ErrorKind>;

    /// The control period, s.
    fn period_s(&self) -> f64;
}

impl<L: CartesianLaw> TaskController for PositionForceController<L> {
    fn step<S: ForceTorqueSensor, A: Arm>(
        &mut self,
        ft: &mut FtPipeline<S>,
        arm: &mut A,
    ) -> Result<CycleReport, StopReason>
    where
        S::Error: 'static,
    {
        PositionForceController::step(self, ft, arm)
    }
    fn supervisor(&self) -> &Supervisor {
        PositionForceController::supervisor(self)
    }
    fn supervisor_mut(&mut self) -> &mut Supervisor {
        PositionForceController::supervisor_mut(self)
    }
    fn phase(&self) -> usize {
        self.law().phase()
    }
    fn force_reference(&self) -> f64 {
        self.law().force_reference()
    }
    fn force_reference_at(&self, t: f64) -> f64 {
        self.law().force_reference_at(t)
    }
    fn contact_time(&self) -> Option<f64> {
        self.law().contact_time()
    }
    fn commanded(&self) -> &[f64] {
        PositionForceController::commanded(self)
    }
    fn measured(&self) -> &[f64] {
        PositionForceController::measured(self)
    }
    fn safe_stop_error(&self) -> Option<ErrorKind> {
        PositionForceController::safe_stop_error(self)
    }
    fn period_s(&self) -> f64 {
        self.dt()
    }
}

impl TaskController for TorqueTaskController {
    fn step<S: ForceTorqueSensor, A: Arm>(
        &mut self,
        ft: &mut FtPipeline<S>,
        arm: &mut A,
    ) -> Result<CycleReport, StopReason>
    where
        S::Error: 'static,
    {
        TorqueTaskController::step(self, ft, arm)
    }
    fn supervisor(&self) -> &Supervisor {
        TorqueTaskController::supervisor(self)
    }
    fn supervisor_mut(&mut self) -> &mut Supervisor {
        TorqueTaskController::supervisor_mut(self)
    }
    fn phase(&self) -> usize {
        TorqueTaskController::phase(self)
    }
    // The torque-level laws regulate a stiffness, not a force reference.
    fn force_reference(&self) -> f64 {
        0.0
    }
    fn force_reference_at(&self, _t: f64) -> f64 {
        0.0
    }
    fn contact_time(&self) -> Option<f64> {
        TorqueTaskController::contact_time(self)
    }
    fn commanded(&self) -> &[f64] {
        self.measured()
    }
    fn measured(&self) -> &[f64] {
        TorqueTaskController::measured(self)
    }
    fn safe_stop_error(&self) -> Option<ErrorKind> {
        TorqueTaskController::safe_stop_error(self)
    }
    fn period_s(&self) -> f64 {
        self.dt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Accommodation, Resolver, SafetyLimits};
    use fmc_kinematics::Chain;

    fn chain() -> Chain {
        Chain::from_model(&fmc_model::load(&fmc_testkit::fixture("robots/powercube.toml")).unwrap())
    }

    #[test]
    fn a_requested_stop_latches_in_the_supervisor_of_either_controller() {
        let c = chain();
        let limits = |c: &Chain| {
            SafetyLimits::thesis_defaults((0..c.dof()).map(|i| c.limits_of(i)).collect())
        };
        let mut pos = PositionForceController::new(
            c.clone(),
            Accommodation::thesis(),
            Resolver::dls_default(c.dof()),
            Supervisor::new(limits(&c)).unwrap(),
            1.0 / 15.0,
        )
        .unwrap();
        let dynamic: &mut dyn TaskController = &mut pos;
        assert_eq!(
            dynamic.request_stop(StopReason::Requested),
            StopReason::Requested
        );
        // The first stop wins.
        assert_eq!(
            dynamic.request_stop(StopReason::SensorFault(ErrorKind::Timeout)),
            StopReason::Requested
        );
        assert_eq!(dynamic.supervisor().stopped(), Some(StopReason::Requested));
        assert_eq!(dynamic.phase(), 0);
        assert!((dynamic.period_s() - 1.0 / 15.0).abs() < 1e-15);

        let task =
            fmc_task::Task::load(&fmc_testkit::fixture("tasks/impedance-hand-push.toml")).unwrap();
        let mut torque =
            TorqueTaskController::new(c.clone(), &task, Supervisor::new(limits(&c)).unwrap())
                .unwrap();
        let dynamic: &mut dyn TaskController = &mut torque;
        assert_eq!(dynamic.supervisor().stopped(), None);
        dynamic.request_stop(StopReason::Requested);
        assert_eq!(dynamic.supervisor().stopped(), Some(StopReason::Requested));
    }
}
