//! The position-based end-point force controller (thesis section 4.1): one full cycle of
//! read arm → forward kinematics and g-functions → read and process the wrench
//! (eq. 3-7 / 4-1) → Cartesian law → supervisor → resolution → joint position command.

use fmc_devices::{
    Arm, Error as _, ErrorKind, ForceTorqueSensor, FtPipeline, JointCommand, JointCommands,
    JointStates, WrenchFrame,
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

/// The position-based force controller over any law, sensor and arm (only the
/// `fmc-devices` traits).
///
/// The controller's state is its commanded configuration `q_cmd` (initialised from the
/// measured joints on the first cycle): forward kinematics and the g-functions are taken
/// at `q_cmd`, the law's displacement is resolved to `Δq` and `q_cmd + Δq` is sent as a
/// position command. The measured joints are checked for finiteness and following error.
///
/// **Safe stop** (any [`StopReason`]): every joint is commanded to hold its last measured
/// position (the position servo stops it within its deceleration limit); the supervisor
/// latches and every later cycle repeats the hold and returns the same reason.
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

    /// The chain.
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// The control period, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    fn hold<A: Arm>(&mut self, arm: &mut A) {
        self.commands.clear();
        if self.have_measure {
            for i in 0..self.q_meas.len() {
                if let Ok(c) = JointCommand::position(self.q_meas[i]) {
                    let _ = self.commands.set(i, c);
                }
            }
        } else {
            for i in 0..self.q_meas.len() {
                if let Ok(c) = JointCommand::velocity(0.0) {
                    let _ = self.commands.set(i, c);
                }
            }
        }
        if let Err(e) = arm.write(&self.commands) {
            tracing::error!(kind = %e.kind(), "safe-stop hold command failed");
        }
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
        // 1. Arm state.
        if let Err(e) = arm.read(&mut self.states) {
            return Err(self.fail(arm, StopReason::ArmFault(e.kind())));
        }
        for (q, s) in self.q_meas.iter_mut().zip(self.states.as_slice()) {
            *q = s.position;
        }
        if !self.q_meas.iter().all(|x| x.is_finite()) {
            return Err(self.fail(
                arm,
                StopReason::NonFinite {
                    what: "joint state",
                },
            ));
        }
        self.have_measure = true;
        if !self.started {
            self.q_cmd.copy_from_slice(&self.q_meas);
            self.started = true;
        }
        if let Err(r) = self.supervisor.check_joints(&self.q_meas, &self.q_cmd) {
            return Err(self.fail(arm, r));
        }
        // 2. Kinematics at the commanded configuration.
        let jac = compute_jacobian(&self.chain, &mut self.data, &self.q_cmd);
        let _ = jac;
        let pose = *self.data.tool_pose();
        let p = ft.processor_mut();
        if p.set_tool_orientation(pose.rotation).is_err() {
            return Err(self.fail(arm, StopReason::NonFinite { what: "pose" }));
        }
        if p.output_frame() != WrenchFrame::BaseAligned {
            p.apply_transform(WrenchFrame::BaseAligned);
        }
        // 3. Wrench.
        let raw = ft.read_raw();
        let raw_ok = raw.as_ref().map_err(|e| e.kind());
        if let Err(r) = self.supervisor.check_raw(raw_ok) {
            return Err(self.fail(arm, r));
        }
        let verdict = match raw {
            Ok(raw) => match ft.processor_mut().process(&raw) {
                Ok(s) => self
                    .supervisor
                    .check_wrench(s.sequence, &s.wrench.to_vector()),
                Err(e) => {
                    let r = match e.kind() {
                        ErrorKind::Saturated => StopReason::SensorSaturated,
                        _ => StopReason::NonFinite { what: "wrench" },
                    };
                    Err(r)
                }
            },
            Err(_) => Ok(SensorVerdict::Hold),
        };
        let (wrench, held) = match verdict {
            Ok(SensorVerdict::Fresh(w)) => (w, false),
            Ok(SensorVerdict::Hold) => (Vector6::zeros(), true),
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
        // 6. Command.
        if self.commands.set_positions(&self.q_next).is_err() {
            return Err(self.fail(arm, StopReason::NonFinite { what: "Δq" }));
        }
        if let Err(e) = arm.write(&self.commands) {
            return Err(self.fail(arm, StopReason::ArmFault(e.kind())));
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
