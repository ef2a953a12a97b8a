//! The position-based end-point force controller (thesis section 4.1): one full cycle of
//! forward kinematics and g-functions at the commanded configuration → the newest
//! processed wrench (eq. 3-7 / 4-1) → Cartesian law → supervisor → resolution → one
//! [`Arm::exchange`] that sends the joint position command and reads the joints back.

use fmc_devices::{
    Arm, Error as _, ErrorKind, ForceTorqueSensor, FtPipeline, JointCommand, JointCommands,
    JointStates, PipelineError, ProcessError, StatusFlags, WrenchFrame,
};
use fmc_kinematics::{Chain, ChainData, compute_jacobian};
use fmc_math::Pose;
use fmc_math::nalgebra::Vector6;

use crate::cartesian::{CartesianLaw, CartesianState};
use crate::error::ControlError;
use crate::resolve::Resolver;
use crate::supervisor::{SensorVerdict, StopReason, Supervisor};

/// What one cycle did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleReport {
    /// The processed wrench the law saw (zero on a hold cycle), base-aligned, N / N·m.
    pub wrench: Vector6<f64>,
    /// The commanded tool pose before this cycle's step.
    pub pose: Pose,
    /// The displacement commanded this cycle (after the supervisor's limits).
    pub du: Vector6<f64>,
    /// Whether the sensor gave no fresh sample (no motion commanded).
    pub held: bool,
}

/// The newest processed wrench, judged by the supervisor (steps 3 of a cycle, shared by
/// the position-based and the torque-level controllers): the pipeline told the tool's
/// orientation, its stream read to the newest sample, a fault or a non-finite wrench a
/// stop, a stale one a hold (`true`).
pub(crate) fn sense<S: ForceTorqueSensor>(
    supervisor: &mut Supervisor,
    ft: &mut FtPipeline<S>,
    pose: &Pose,
) -> Result<(Vector6<f64>, bool), StopReason>
where
    S::Error: 'static,
{
    if ft.set_tool_orientation(pose.rotation).is_err() {
        return Err(StopReason::NonFinite { what: "pose" });
    }
    if ft.processor().output_frame() != WrenchFrame::BaseAligned {
        ft.processor_mut().apply_transform(WrenchFrame::BaseAligned);
    }
    // The newest sample, the stream since the last cycle filtered.
    let verdict = match ft.read_latest() {
        // A saturated reading is not a measurement: the load is at least the capacity.
        Ok(s) if s.status.contains(StatusFlags::SATURATED) => {
            Err(supervisor.stop(crate::supervisor::saturated(&s, None)))
        }
        Ok(s) if s.status.is_error() => Err(StopReason::SensorFault(ErrorKind::DeviceFault)),
        Ok(s) => supervisor.check_wrench(s.sequence, &s.wrench.to_vector()),
        Err(PipelineError::Process(ProcessError::NonFinite { .. })) => {
            Err(StopReason::NonFinite { what: "wrench" })
        }
        Err(PipelineError::Process(ProcessError::Saturated { axis, value, limit })) => {
            Err(supervisor.stop(StopReason::SensorSaturated { axis, value, limit }))
        }
        Err(e) => supervisor
            .check_raw(Err(e.kind()))
            .map(|()| SensorVerdict::Hold),
    };
    match verdict {
        Ok(SensorVerdict::Fresh(w)) => {
            // What a person watching would see: growing oscillations, lost contact.
            supervisor.observe(&w, &pose.translation)?;
            Ok((w, false))
        }
        Ok(SensorVerdict::Hold) => Ok((Vector6::zeros(), true)),
        Err(r) => Err(r),
    }
}

/// The safe-stop hold of both controllers: every joint commanded to `q` (its last measured
/// position) when there is a measurement, to zero velocity otherwise, in one write. Returns
/// why it failed, if it did (and logs it): the arm may not be holding.
pub(crate) fn send_hold<A: Arm>(
    arm: &mut A,
    commands: &mut JointCommands,
    q: &[f64],
    have_measure: bool,
) -> Option<ErrorKind> {
    commands.clear();
    let mut built = Ok(());
    for (i, &qi) in q.iter().enumerate() {
        let c = if have_measure {
            JointCommand::position(qi)
        } else {
            JointCommand::velocity(0.0)
        };
        // A measured position is finite (checked when read), and the length is the arm's:
        // neither can fail, but a failure is reported, never dropped.
        built = built.and(
            c.map_err(|_| ErrorKind::InvalidCommand)
                .and_then(|c| commands.set(i, c).map_err(|_| ErrorKind::InvalidCommand)),
        );
    }
    let sent = built.and_then(|()| arm.write(commands).map_err(|e| e.kind()));
    let failed = sent.err();
    if let Some(kind) = failed {
        tracing::error!(%kind, "safe-stop hold command failed: the arm may not be holding");
    }
    failed
}

/// The position-based force controller over any law, sensor and arm (only the
/// `fmc-devices` traits).
///
/// The controller's state is its commanded configuration `q_cmd` (initialised from the
/// measured joints by one [`Arm::read`] on the first cycle): forward kinematics and the
/// g-functions are taken at `q_cmd`, the law's displacement is resolved to `Δq` and
/// `q_cmd + Δq` goes out in the cycle's one [`Arm::exchange`], which also reads the joints
/// back. The measured joints are checked for finiteness and for the following error
/// against the command they had a period to follow.
///
/// The wrench is [`FtPipeline::read_latest`]: every sample the sensor streamed since the
/// last cycle passes through the pipeline's filters and is counted in its
/// [`fmc_devices::PipelineStats`]; the law sees the newest.
///
/// **Safe stop** (any [`StopReason`]): every joint is commanded to hold its last measured
/// position (the position servo stops it within its deceleration limit); the supervisor
/// latches and every later cycle repeats the hold and returns the same reason. If the hold
/// command itself fails, [`PositionForceController::safe_stop_error`] says why (and an
/// error event is logged): the arm may not be holding.
#[derive(Debug)]
pub struct PositionForceController<L> {
    chain: Chain,
    data: ChainData,
    law: L,
    resolver: Resolver,
    supervisor: Supervisor,
    dt: f64,
    q_cmd: Vec<f64>,
    q_meas: Vec<f64>,
    q_next: Vec<f64>,
    dq: Vec<f64>,
    states: JointStates,
    commands: JointCommands,
    started: bool,
    have_measure: bool,
    hold_error: Option<ErrorKind>,
}

impl<L: CartesianLaw> PositionForceController<L> {
    /// A controller at period `dt` (s).
    ///
    /// # Errors
    /// [`ControlError::InvalidParameter`] for a bad period.
    pub fn new(
        chain: Chain,
        law: L,
        resolver: Resolver,
        supervisor: Supervisor,
        dt: f64,
    ) -> Result<Self, ControlError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(ControlError::InvalidParameter {
                what: "dt",
                reason: "the control period must be > 0",
            });
        }
        let n = chain.dof();
        let mut supervisor = supervisor;
        supervisor.set_period(dt);
        Ok(Self {
            data: ChainData::new(&chain),
            chain,
            law,
            resolver,
            supervisor,
            dt,
            q_cmd: vec![0.0; n],
            q_meas: vec![0.0; n],
            q_next: vec![0.0; n],
            dq: vec![0.0; n],
            states: JointStates::new(n),
            commands: JointCommands::new(n),
            started: false,
            have_measure: false,
            hold_error: None,
        })
    }

    /// The law.
    pub fn law(&self) -> &L {
        &self.law
    }

    /// The law, to change references between cycles.
    pub fn law_mut(&mut self) -> &mut L {
        &mut self.law
    }

    /// The supervisor.
    pub fn supervisor(&self) -> &Supervisor {
        &self.supervisor
    }

    /// The supervisor (to request a stop or reset).
    pub fn supervisor_mut(&mut self) -> &mut Supervisor {
        &mut self.supervisor
    }

    /// The commanded configuration.
    pub fn commanded(&self) -> &[f64] {
        &self.q_cmd
    }

    /// The joints as last measured (read back by the cycle's exchange), rad.
    pub fn measured(&self) -> &[f64] {
        &self.q_meas
    }

    /// The chain.
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// The control period, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Why the last safe-stop hold command failed, if it did (`None`: the hold was sent,
    /// or no stop happened). A failed hold means the arm may still be moving: the caller
    /// must escalate (brake, power off).
    pub fn safe_stop_error(&self) -> Option<ErrorKind> {
        self.hold_error
    }

    /// The hold command: the last measured position of every joint (zero velocity before
    /// any measurement). Every failure is kept in `hold_error` and logged.
    fn hold<A: Arm>(&mut self, arm: &mut A) {
        // Hold where the arm is now, not where it was at the last exchange (a period ago):
        // a fresh read if the arm answers, else the last measurement.
        if let Err(e) = arm.read(&mut self.states) {
            tracing::warn!(kind = %e.kind(), "safe stop: arm read failed, holding at the last measured position");
        } else if self.take_measurement().is_err() {
            tracing::warn!(
                "safe stop: arm state not finite, holding at the last measured position"
            );
        }
        self.hold_error = send_hold(arm, &mut self.commands, &self.q_meas, self.have_measure);
    }

    /// Copies the joint states into `q_meas`, refusing non-finite ones (the last finite
    /// measurement is kept for the hold).
    fn take_measurement(&mut self) -> Result<(), StopReason> {
        if !self
            .states
            .as_slice()
            .iter()
            .all(|s| s.position.is_finite())
        {
            return Err(StopReason::NonFinite {
                what: "joint state",
            });
        }
        for (q, s) in self.q_meas.iter_mut().zip(self.states.as_slice()) {
            *q = s.position;
        }
        self.have_measure = true;
        Ok(())
    }

    fn fail<A: Arm>(&mut self, arm: &mut A, reason: StopReason) -> StopReason {
        let r = self.supervisor.stop(reason);
        self.hold(arm);
        r
    }

    /// Runs one control cycle. Allocates nothing.
    ///
    /// # Errors
    /// The [`StopReason`] once the supervisor has stopped (the hold is already sent).
    pub fn step<S: ForceTorqueSensor, A: Arm>(
        &mut self,
        ft: &mut FtPipeline<S>,
        arm: &mut A,
    ) -> Result<CycleReport, StopReason>
    where
        S::Error: 'static,
    {
        if let Some(r) = self.supervisor.stopped() {
            self.hold(arm);
            return Err(r);
        }
        // Losses of contact count in the contact phase: after the law's first contact,
        // while it asks for a force along the normal (the reference of its last cycle). A
        // law that detects no contact leaves the supervisor's contact phase as it was set.
        if self.law.contact_time().is_some() {
            let reference = self.law.force_reference();
            self.supervisor.set_contact_phase(reference > 0.0);
            self.supervisor.set_contact_reference(reference);
        }
        // 1. On the first cycle, the arm's state initialises the command.
        if !self.started {
            if let Err(e) = arm.read(&mut self.states) {
                return Err(self.fail(arm, StopReason::ArmFault(e.kind())));
            }
            if let Err(r) = self.take_measurement() {
                return Err(self.fail(arm, r));
            }
            self.q_cmd.copy_from_slice(&self.q_meas);
            self.started = true;
        }
        // 2. Kinematics at the commanded configuration.
        compute_jacobian(&self.chain, &mut self.data, &self.q_cmd);
        let pose = *self.data.tool_pose();
        let (wrench, held) = match sense(&mut self.supervisor, ft, &pose) {
            Ok(v) => v,
            Err(r) => return Err(self.fail(arm, r)),
        };
        // 4. Law.
        let mut du = if held {
            Vector6::zeros()
        } else {
            match self.law.step(&CartesianState {
                wrench,
                pose,
                dt: self.dt,
            }) {
                Ok(du) => du,
                Err(_) => return Err(self.fail(arm, StopReason::NonFinite { what: "Δu" })),
            }
        };
        // 5. Supervisor, resolution, joint limits.
        if let Err(r) = self.supervisor.limit_cartesian(&mut du, &pose, self.dt) {
            return Err(self.fail(arm, r));
        }
        if let Err(e) = self
            .resolver
            .resolve(self.data.jacobian(), &du, &self.q_cmd, &mut self.dq)
        {
            return Err(self.fail(arm, StopReason::Resolution(e)));
        }
        for i in 0..self.q_next.len() {
            self.q_next[i] = self.q_cmd[i] + self.dq[i];
        }
        if let Err(r) = self
            .supervisor
            .limit_joints(&self.q_cmd, &mut self.q_next, self.dt)
        {
            return Err(self.fail(arm, r));
        }
        // 6. Command and joint state in one exchange.
        if self.commands.set_positions(&self.q_next).is_err() {
            return Err(self.fail(arm, StopReason::NonFinite { what: "Δq" }));
        }
        if let Err(e) = arm.exchange(&self.commands, &mut self.states) {
            return Err(self.fail(arm, StopReason::ArmFault(e.kind())));
        }
        if let Err(r) = self.take_measurement() {
            return Err(self.fail(arm, r));
        }
        // The joints had one period to follow the previous command.
        if let Err(r) = self.supervisor.check_joints(&self.q_meas, &self.q_cmd) {
            return Err(self.fail(arm, r));
        }
        self.q_cmd.copy_from_slice(&self.q_next);
        Ok(CycleReport {
            wrench,
            pose,
            du,
            held,
        })
    }
}
