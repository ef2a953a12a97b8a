//! The simulated world: arm plant, contacts, hand force, sensor model, faults, and the
//! device handles that implement the fmc-devices traits over it.

use std::cell::RefCell;
use std::rc::Rc;
use std::sync::Arc;

use fmc_devices::{
    Arm, Clock, ErrorKind, ErrorType, ForceTorqueSensor, JointCommands, JointSetpoint, JointStates,
    Pacer, SimClock, StatusFlags, Timestamp, ToolLoad, WrenchSample,
};
use fmc_kinematics::{Chain, ChainData, compute_jacobian, forward_kinematics};
use fmc_math::nalgebra::{Vector3, Vector6};
use fmc_math::{Pose, Wrench};
use fmc_signal::SplitMix64;

use crate::contact::ContactPlane;
use crate::error::SimError;
use crate::plant::{JointTarget, Plant, RigidPlant, ServoParams, ServoPlant};

/// Which plant the world simulates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fidelity {
    /// (a) The modules' own position servo ([`ServoPlant`]).
    PositionServo(ServoParams),
    /// (b) Rigid-body dynamics with an inner computed-torque loop at this natural
    /// frequency, rad/s ([`RigidPlant`]).
    RigidBody {
        /// Inner-loop natural frequency, rad/s.
        omega: f64,
    },
}

/// The simulated F/T sensor's model (section 3.1.2).
#[derive(Debug, Clone, PartialEq)]
pub struct SensorModel {
    /// Pose of the sensor frame in the tool frame (appendix E); the sensor origin is taken
    /// at the tool point.
    pub tool_from_sensor: Pose,
    /// Constant offset added to every reading, sensor frame (N, N·m).
    pub bias: Vector6<f64>,
    /// Mass of the tool distal to the sensor, kg (its weight is read by the sensor).
    pub tool_mass: f64,
    /// The tool's centre of mass in the sensor frame, m.
    pub tool_com: Vector3<f64>,
    /// Signal-to-noise ratio: each axis gets Gaussian noise of standard deviation
    /// `|signal| / snr + floor` (the thesis's 75, section 3.1.2.2).
    pub snr: f64,
    /// Noise floor per force axis, N (torque axes: floor × 0.05 m).
    pub noise_floor: f64,
    /// Noise seed.
    pub seed: u64,
    /// Rated capacity per axis, sensor frame (`Fx Fy Fz τx τy τz`, N and N·m; `None`: an
    /// ideal transducer that never saturates). As a real transducer does, a reading
    /// whose magnitude reaches the capacity on any axis is clipped to it on that axis and
    /// flagged [`fmc_devices::StatusFlags::SATURATED`] (the ATI drivers' decoding of the
    /// controller's saturation bits); the value is then not a measurement.
    pub capacity: Option<Vector6<f64>>,
}

impl SensorModel {
    /// The same sensor with a rated capacity: transverse force on x and y, axial on z,
    /// the same torque on every axis (a robot file's `[ft_sensor] capacity`).
    pub fn with_capacity(mut self, transverse_n: f64, axial_n: f64, torque_nm: f64) -> Self {
        self.capacity = Some(Vector6::new(
            transverse_n,
            transverse_n,
            axial_n,
            torque_nm,
            torque_nm,
            torque_nm,
        ));
        self
    }

    /// The thesis's Gamma 30/100 as mounted (appendix E rotation from the robot file when
    /// given), SNR 75 on the signal, a 0.05 lbf floor, a 2 N / 0.1 N·m offset, a 0.5 kg tool
    /// 5 cm beyond the sensor — the last three are documented choices.
    pub fn thesis(tool_from_sensor: Pose, seed: u64) -> Self {
        Self {
            tool_from_sensor,
            bias: Vector6::new(2.0, -1.5, 3.0, 0.1, -0.05, 0.02),
            tool_mass: 0.5,
            tool_com: Vector3::new(0.0, 0.0, 0.05),
            snr: 75.0,
            noise_floor: fmc_math::units::lbf_to_n(0.05),
            seed,
            capacity: None,
        }
    }

    /// The tool's load on the sensor (mass and centre of mass, sensor frame) as the
    /// pipeline's gravity compensation models it: the simulated sensor reads
    /// [`ToolLoad::gravity_wrench`] of it, the same wrench a [`fmc_devices::WrenchProcessor`]
    /// subtracts.
    pub fn tool_load(&self) -> ToolLoad {
        ToolLoad {
            mass: self.tool_mass,
            com: self.tool_com,
        }
    }

    /// A noiseless, bias-free, weightless sensor (for exact tests).
    pub fn ideal(tool_from_sensor: Pose) -> Self {
        Self {
            tool_from_sensor,
            bias: Vector6::zeros(),
            tool_mass: 0.0,
            tool_com: Vector3::zeros(),
            snr: f64::INFINITY,
            noise_floor: 0.0,
            seed: 0,
            capacity: None,
        }
    }
}

/// Scheduled faults, by device read count (1-based: the `n`-th read).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FaultPlan {
    /// From this sensor read on, the sensor repeats its last sample (stale stream).
    pub sensor_stale_from: Option<u64>,
    /// This sensor read returns NaN on every axis.
    pub sensor_nan_at: Option<u64>,
    /// From this sensor read on, the sensor reports a device fault.
    pub sensor_fault_from: Option<u64>,
    /// From this arm read on, the arm reports a device fault.
    pub arm_fault_from: Option<u64>,
    /// This sensor read is garbled (a record that does not decode): the read fails with
    /// [`ErrorKind::Protocol`].
    pub sensor_garbled_at: Option<u64>,
    /// From this sensor read on, every read is garbled (a stream that no longer decodes):
    /// each fails with [`ErrorKind::Protocol`].
    pub sensor_garbled_from: Option<u64>,
}

/// An external force on the tool (a hand pushing, section 4.2): the wrench (N, N·m, base
/// frame, at the tool point) at time `t` and tool pose.
pub trait ExternalForce: Send {
    /// The wrench now.
    fn wrench(&mut self, t: f64, pose: &Pose) -> Vector6<f64>;
}

impl<F: FnMut(f64, &Pose) -> Vector6<f64> + Send> ExternalForce for F {
    fn wrench(&mut self, t: f64, pose: &Pose) -> Vector6<f64> {
        self(t, pose)
    }
}

/// The world's configuration.
#[derive(Debug, Clone)]
pub struct WorldConfig {
    /// Initial joints, rad.
    pub q0: Vec<f64>,
    /// Plant fidelity.
    pub fidelity: Fidelity,
    /// Integration step, s.
    pub substep: f64,
    /// Contact surfaces.
    pub contacts: Vec<ContactPlane>,
    /// The sensor.
    pub sensor: SensorModel,
    /// Scheduled faults.
    pub faults: FaultPlan,
}

/// The nominal PowerCube pose of the experiments: `q = (0, −30, −60, 0, 90, 0)°`, tool at
/// `(0.28, 0, −0.2295)` m pointing down (manipulability 0.027, condition number 9.8).
pub fn nominal_q() -> [f64; 6] {
    let d = |x: f64| x.to_radians();
    [0.0, d(-30.0), d(-60.0), 0.0, d(90.0), 0.0]
}

/// The simulated world.
pub struct World {
    chain: Arc<Chain>,
    kin: ChainData,
    plant: Plant,
    contacts: Vec<ContactPlane>,
    hand: Option<Box<dyn ExternalForce>>,
    substep: f64,
    t: f64,
    tool: Pose,
    tool_velocity: Vector3<f64>,
    contact_force: Vector3<f64>,
    hand_wrench: Vector6<f64>,
    sensor: SensorModel,
    rng: SplitMix64,
    faults: FaultPlan,
    sensor_reads: u64,
    arm_reads: u64,
    last_sample: Option<WrenchSample>,
    stream: std::collections::VecDeque<Result<WrenchSample, ErrorKind>>,
    stream_overruns: u64,
    ext: Vec<f64>,
    clock: SimClock,
}

impl core::fmt::Debug for World {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("World")
            .field("t", &self.t)
            .field("q", &self.plant.q())
            .field("tool", &self.tool)
            .finish_non_exhaustive()
    }
}

impl World {
    /// A world at rest at `config.q0`.
    ///
    /// # Errors
    /// [`SimError::Invalid`] for sizes or a bad step.
    pub fn new(chain: Arc<Chain>, config: WorldConfig) -> Result<Self, SimError> {
        let n = chain.dof();
        if config.q0.len() != n || !config.q0.iter().all(|x| x.is_finite()) {
            return Err(SimError::Invalid {
                setting: "q0",
                requirement: "one finite value per joint",
            });
        }
        if !(config.substep > 0.0 && config.substep <= 0.01) {
            return Err(SimError::Invalid {
                setting: "substep",
                requirement: "in (0, 10 ms]",
            });
        }
        let plant = match config.fidelity {
            Fidelity::PositionServo(p) => Plant::Servo(ServoPlant::new(&config.q0, p)),
            Fidelity::RigidBody { omega } => {
                Plant::Rigid(Box::new(RigidPlant::new(chain.clone(), &config.q0, omega)?))
            }
        };
        let mut kin = ChainData::new(&chain);
        let tool = *forward_kinematics(&chain, &mut kin, &config.q0);
        let mut w = Self {
            kin,
            plant,
            contacts: config.contacts,
            hand: None,
            substep: config.substep,
            t: 0.0,
            tool,
            tool_velocity: Vector3::zeros(),
            contact_force: Vector3::zeros(),
            hand_wrench: Vector6::zeros(),
            rng: SplitMix64::new(config.sensor.seed),
            sensor: config.sensor,
            faults: config.faults,
            sensor_reads: 0,
            stream: std::collections::VecDeque::with_capacity(STREAM_QUEUE_LEN),
            stream_overruns: 0,
            arm_reads: 0,
            last_sample: None,
            ext: vec![0.0; n],
            chain,
            clock: SimClock::new(),
        };
        w.update_forces();
        Ok(w)
    }

    /// The world's simulated clock: it reads the world's time ([`World::time`]) and every
    /// sensor sample is stamped with it. Give it to the pipeline and the loop runner so
    /// that the whole simulated cell runs on one time.
    pub fn clock(&self) -> &SimClock {
        &self.clock
    }

    /// Puts the world on a shared clock (moved forward to the world's time if behind).
    pub fn set_clock(&mut self, clock: SimClock) {
        self.clock = clock;
        self.sync_clock();
    }

    fn sync_clock(&self) {
        if let Some(t) = Timestamp::from_secs_f64(self.t) {
            self.clock.advance_to(t);
        }
    }

    /// Sets (or clears) the external hand force.
    pub fn set_hand(&mut self, hand: Option<Box<dyn ExternalForce>>) {
        self.hand = hand;
        self.update_forces();
    }

    /// The contact surfaces.
    pub fn contacts_mut(&mut self) -> &mut Vec<ContactPlane> {
        &mut self.contacts
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The true tool pose.
    pub fn tool_pose(&self) -> Pose {
        self.tool
    }

    /// The true tool linear velocity, m/s.
    pub fn tool_velocity(&self) -> Vector3<f64> {
        self.tool_velocity
    }

    /// The true contact force on the tool (base frame), N.
    pub fn contact_force(&self) -> Vector3<f64> {
        self.contact_force
    }

    /// The true hand wrench.
    pub fn hand_wrench(&self) -> Vector6<f64> {
        self.hand_wrench
    }

    /// The true external wrench on the tool (contact + hand), base-aligned, N / N·m.
    pub fn external_wrench(&self) -> Vector6<f64> {
        let f = self.contact_force;
        self.hand_wrench + Vector6::new(f.x, f.y, f.z, 0.0, 0.0, 0.0)
    }

    /// Joint positions.
    pub fn q(&self) -> &[f64] {
        self.plant.q()
    }

    /// The chain.
    pub fn chain(&self) -> &Arc<Chain> {
        &self.chain
    }

    fn update_forces(&mut self) {
        let p = self.tool.translation;
        self.contact_force = self
            .contacts
            .iter()
            .map(|c| c.force(&p, &self.tool_velocity))
            .sum();
        self.hand_wrench = match &mut self.hand {
            Some(h) => h.wrench(self.t, &self.tool),
            None => Vector6::zeros(),
        };
    }

    /// Advances the world by `dt` (in substeps).
    ///
    /// # Errors
    /// [`SimError::Dynamics`] if the rigid-body integration fails.
    pub fn advance(&mut self, dt: f64) -> Result<(), SimError> {
        let steps = (dt / self.substep).round().max(1.0) as usize;
        let h = dt / steps as f64;
        for _ in 0..steps {
            let w = self.external_wrench();
            if let Plant::Rigid(r) = &mut self.plant {
                let j = compute_jacobian(&self.chain, &mut self.kin, &r.q);
                for k in 0..self.ext.len() {
                    self.ext[k] = j.fixed_view::<6, 1>(0, k).dot(&w);
                }
                r.set_external(&self.ext);
                r.step(h)?;
            } else if let Plant::Servo(s) = &mut self.plant {
                s.step(h);
            }
            let before = self.tool.translation;
            self.tool = *forward_kinematics(&self.chain, &mut self.kin, self.plant.q());
            self.tool_velocity = (self.tool.translation - before) / h;
            self.t += h;
            self.update_forces();
        }
        self.sync_clock();
        Ok(())
    }

    /// Takes one sensor reading now and queues it in the sensor's stream, as the F/T
    /// controller streams (a simulated cell's pacer calls this at the stream rate while it
    /// advances the world); [`SimFtSensor`]'s `try_read` returns the queued readings oldest
    /// first. A full queue ([`STREAM_QUEUE_LEN`]) drops its oldest reading and counts it.
    pub fn stream_sample(&mut self) {
        if self.stream.len() == STREAM_QUEUE_LEN {
            self.stream.pop_front();
            self.stream_overruns += 1;
        }
        let s = self.read_sensor();
        self.stream.push_back(s);
    }

    /// The scheduled faults.
    pub fn faults(&self) -> FaultPlan {
        self.faults
    }

    /// Replaces the scheduled faults (read counts go on: schedule from
    /// [`World::sensor_reads`] / [`World::arm_reads`] for "from now").
    pub fn set_faults(&mut self, faults: FaultPlan) {
        self.faults = faults;
    }

    /// Sensor readings taken so far (the fault schedule's count).
    pub fn sensor_reads(&self) -> u64 {
        self.sensor_reads
    }

    /// Arm reads so far (the fault schedule's count).
    pub fn arm_reads(&self) -> u64 {
        self.arm_reads
    }

    /// Readings dropped from a full stream queue.
    pub fn stream_overruns(&self) -> u64 {
        self.stream_overruns
    }

    /// Puts the arm at `q` (rad) at time `t_s` (s) — the world follows joints moved by
    /// something else (simulated PowerCube modules on a bus) instead of its own plant: the
    /// tool pose, its velocity (by difference from the last pose), the contact and hand
    /// forces and the clock follow. The plant is left as it is.
    ///
    /// # Errors
    /// [`SimError::Invalid`] for a wrong length or a non-finite value.
    pub fn follow(&mut self, q: &[f64], t_s: f64) -> Result<(), SimError> {
        if q.len() != self.chain.dof() || !q.iter().all(|x| x.is_finite()) || !t_s.is_finite() {
            return Err(SimError::Invalid {
                setting: "followed joints",
                requirement: "one finite value per joint and a finite time",
            });
        }
        let before = self.tool.translation;
        self.tool = *forward_kinematics(&self.chain, &mut self.kin, q);
        let dt = t_s - self.t;
        if dt > 0.0 {
            self.tool_velocity = (self.tool.translation - before) / dt;
            self.t = t_s;
        }
        self.update_forces();
        self.sync_clock();
        Ok(())
    }

    /// One sensor reading at the world's present state (what the F/T controller would
    /// send), sensor frame; counted like every reading for the fault schedule.
    ///
    /// # Errors
    /// A scheduled sensor fault.
    pub fn sensor_reading(&mut self) -> Result<WrenchSample, ErrorKind> {
        self.read_sensor()
    }

    /// One sensor reading (what the F/T controller would send), sensor frame.
    fn read_sensor(&mut self) -> Result<WrenchSample, ErrorKind> {
        self.sensor_reads += 1;
        let n = self.sensor_reads;
        if self.faults.sensor_fault_from.is_some_and(|k| n >= k) {
            return Err(ErrorKind::DeviceFault);
        }
        if self.faults.sensor_stale_from.is_some_and(|k| n >= k)
            && let Some(s) = self.last_sample
        {
            return Ok(s);
        }
        if self.faults.sensor_garbled_at == Some(n)
            || self.faults.sensor_garbled_from.is_some_and(|k| n >= k)
        {
            return Err(ErrorKind::Protocol);
        }
        if self.faults.sensor_nan_at == Some(n) {
            return Ok(
                WrenchSample::new(Wrench::from_vector(&Vector6::repeat(f64::NAN)), n)
                    .at(self.clock.now()),
            );
        }
        let r_sb = self.tool.rotation * self.sensor.tool_from_sensor.rotation;
        let rt = r_sb.inverse();
        let w = self.external_wrench();
        let f = rt * Vector3::new(w[0], w[1], w[2]);
        let t = rt * Vector3::new(w[3], w[4], w[5]);
        let weight = self
            .sensor
            .tool_load()
            .gravity_wrench(&r_sb, self.chain.gravity());
        let (g, tg) = (weight.force, weight.torque);
        let mut v = Vector6::new(
            f.x + g.x,
            f.y + g.y,
            f.z + g.z,
            t.x + tg.x,
            t.y + tg.y,
            t.z + tg.z,
        ) + self.sensor.bias;
        if self.sensor.snr.is_finite() || self.sensor.noise_floor > 0.0 {
            for i in 0..6 {
                let floor = if i < 3 {
                    self.sensor.noise_floor
                } else {
                    self.sensor.noise_floor * 0.05
                };
                let sigma = v[i].abs() / self.sensor.snr + floor;
                v[i] += sigma * self.rng.gaussian();
            }
        }
        let mut s = WrenchSample::new(Wrench::from_vector(&v), n).at(self.clock.now());
        if let Some(cap) = self.sensor.capacity {
            for i in 0..6 {
                if v[i].abs() >= cap[i] {
                    v[i] = cap[i].copysign(v[i]);
                    s.status.insert(StatusFlags::SATURATED);
                }
            }
            s.wrench = Wrench::from_vector(&v);
        }
        self.last_sample = Some(s);
        Ok(s)
    }
}

/// Readings a simulated sensor's stream queue holds ([`World::stream_sample`]).
pub const STREAM_QUEUE_LEN: usize = 256;

/// A shared handle to a world.
pub type SharedWorld = Rc<RefCell<World>>;

/// The simulated F/T sensor: implements [`ForceTorqueSensor`] over a world. Each read is a
/// new sample (sequence number = read count) unless a fault is scheduled.
#[derive(Debug, Clone)]
pub struct SimFtSensor(pub SharedWorld);

impl ErrorType for SimFtSensor {
    type Error = ErrorKind;
}

impl ForceTorqueSensor for SimFtSensor {
    /// A reading taken now.
    fn read(&mut self) -> Result<WrenchSample, ErrorKind> {
        self.0.borrow_mut().read_sensor()
    }

    /// The oldest streamed reading ([`World::stream_sample`]), if any.
    fn try_read(&mut self) -> Result<Option<WrenchSample>, ErrorKind> {
        self.0.borrow_mut().stream.pop_front().transpose()
    }
}

/// The simulated arm: implements [`Arm`] over a world. Position, velocity and effort
/// commands set the plant's joint targets; non-finite values never exist (checked
/// [`fmc_devices::JointCommand`]s).
#[derive(Debug, Clone)]
pub struct WorldArm(pub SharedWorld);

impl ErrorType for WorldArm {
    type Error = ErrorKind;
}

impl Arm for WorldArm {
    fn dof(&self) -> usize {
        self.0.borrow().chain.dof()
    }

    fn read(&mut self, states: &mut JointStates) -> Result<(), ErrorKind> {
        let mut w = self.0.borrow_mut();
        w.arm_reads += 1;
        if w.faults.arm_fault_from.is_some_and(|k| w.arm_reads >= k) {
            return Err(ErrorKind::DeviceFault);
        }
        if states.len() != w.chain.dof() {
            return Err(ErrorKind::InvalidCommand);
        }
        let (q, qd) = (w.plant.q(), w.plant.qd());
        for (i, s) in states.as_mut_slice().iter_mut().enumerate() {
            s.position = q[i];
            s.velocity = qd[i];
            s.effort = 0.0;
        }
        Ok(())
    }

    fn write(&mut self, commands: &JointCommands) -> Result<(), ErrorKind> {
        let mut w = self.0.borrow_mut();
        if commands.len() != w.chain.dof() {
            return Err(ErrorKind::InvalidCommand);
        }
        if w.faults.arm_fault_from.is_some_and(|k| w.arm_reads >= k) {
            return Err(ErrorKind::DeviceFault);
        }
        for (i, c) in commands.as_slice().iter().enumerate() {
            let Some(c) = c else { continue };
            let t = match c.setpoint() {
                JointSetpoint::Position {
                    position,
                    max_velocity,
                } => JointTarget::Position(position, max_velocity),
                JointSetpoint::Velocity(v) => JointTarget::Velocity(v),
                JointSetpoint::Effort(e) => JointTarget::Effort(e),
            };
            w.plant.set_target(i, t);
        }
        Ok(())
    }
}

/// A world with its two device handles.
#[derive(Debug, Clone)]
pub struct Testbed {
    /// The world.
    pub world: SharedWorld,
}

impl Testbed {
    /// Wraps a world.
    pub fn new(world: World) -> Self {
        Self {
            world: Rc::new(RefCell::new(world)),
        }
    }

    /// A sensor handle.
    pub fn sensor(&self) -> SimFtSensor {
        SimFtSensor(self.world.clone())
    }

    /// An arm handle.
    pub fn arm(&self) -> WorldArm {
        WorldArm(self.world.clone())
    }

    /// Advances the world by `dt`.
    ///
    /// # Errors
    /// As [`World::advance`].
    pub fn advance(&self, dt: f64) -> Result<(), SimError> {
        self.world.borrow_mut().advance(dt)
    }

    /// The world's clock ([`World::clock`]).
    pub fn clock(&self) -> SimClock {
        self.world.borrow().clock().clone()
    }
}

impl Clock for Testbed {
    fn now(&self) -> Timestamp {
        self.world.borrow().clock().now()
    }
}

impl ErrorType for Testbed {
    type Error = SimError;
}

impl Pacer for Testbed {
    /// Advances the world to the deadline (in substeps); a deadline less than a
    /// microsecond ahead is taken as reached, so rounding of the schedule to nanoseconds
    /// never adds a sliver of a step.
    fn wait_until(&mut self, deadline: Timestamp) -> Result<(), SimError> {
        let now = self.now();
        let ahead = deadline - now;
        if ahead > std::time::Duration::from_micros(1) {
            self.advance(ahead.as_secs_f64())?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::ContactPlane;

    fn world(sensor: SensorModel, contacts: Vec<ContactPlane>) -> World {
        let model =
            fmc_model::load(std::path::Path::new("../../fixtures/robots/powercube.toml")).unwrap();
        let chain = Arc::new(Chain::from_model(&model));
        World::new(
            chain,
            WorldConfig {
                q0: nominal_q().to_vec(),
                fidelity: Fidelity::PositionServo(ServoParams::default()),
                substep: 1e-3,
                contacts,
                sensor,
                faults: FaultPlan::default(),
            },
        )
        .unwrap()
    }

    #[test]
    fn sensor_reads_tool_weight_bias_and_seeded_noise() {
        let mount = Pose::rot_z(-core::f64::consts::FRAC_PI_2) * Pose::rot_x(core::f64::consts::PI);
        let model = SensorModel::thesis(mount, 7);
        let mut a = world(model.clone(), vec![]);
        let mut b = world(model.clone(), vec![]);
        let n = 4000;
        let mut sum = Vector6::zeros();
        let mut samples = Vec::new();
        for _ in 0..n {
            let s = a.read_sensor().unwrap();
            assert_eq!(
                s.wrench,
                b.read_sensor().unwrap().wrench,
                "same seed, same noise"
            );
            sum += s.wrench.to_vector();
            samples.push(s.wrench.to_vector());
        }
        let mean = sum / n as f64;
        // Expected: tool weight in the sensor frame plus the bias.
        let r_sb = a.tool_pose().rotation * mount.rotation;
        let g = r_sb.inverse() * (a.chain().gravity() * model.tool_mass);
        let expect_f = g + Vector3::new(model.bias[0], model.bias[1], model.bias[2]);
        for i in 0..3 {
            assert!(
                (mean[i] - expect_f[i]).abs() < 0.01,
                "axis {i}: {} vs {}",
                mean[i],
                expect_f[i]
            );
        }
        // Noise: |signal| / 75 + floor.
        let var = samples
            .iter()
            .map(|v| (v[2] - mean[2]).powi(2))
            .sum::<f64>()
            / n as f64;
        let sigma = expect_f[2].abs() / 75.0 + model.noise_floor;
        assert!(
            (var.sqrt() / sigma - 1.0).abs() < 0.1,
            "{} vs {sigma}",
            var.sqrt()
        );
    }

    #[test]
    fn a_load_beyond_capacity_is_clipped_and_flagged_saturated() {
        let cap = 1334.0;
        let mut w = world(
            SensorModel::ideal(Pose::IDENTITY).with_capacity(667.0, cap, 34.0),
            vec![],
        );
        // 3.2 kN up on the tool (a surface above it), 2.4 times the axial capacity.
        w.set_hand(Some(Box::new(|_: f64, _: &Pose| {
            Vector6::new(0.0, 0.0, 3200.0, 0.0, 0.0, 0.0)
        })));
        let s = w.sensor_reading().unwrap();
        let v = s.wrench.to_vector();
        let worst = (0..3).map(|i| v[i].abs()).fold(0.0, f64::max);
        assert_eq!(worst, cap, "clipped at the axial capacity: {v}");
        assert!(s.status.contains(StatusFlags::SATURATED));
        assert!(!s.is_healthy());
        // Within capacity: unflagged, unclipped.
        w.set_hand(Some(Box::new(|_: f64, _: &Pose| {
            Vector6::new(0.0, 0.0, 100.0, 0.0, 0.0, 0.0)
        })));
        let s = w.sensor_reading().unwrap();
        assert!(s.status.is_empty());
        assert!((s.wrench.to_vector().fixed_rows::<3>(0).norm() - 100.0).abs() < 1e-9);
    }

    #[test]
    fn tilted_planes_push_along_their_normal() {
        let mut w = world(SensorModel::ideal(Pose::IDENTITY), vec![]);
        let p = w.tool_pose().translation;
        let n = Vector3::new(1.0, 0.0, 1.0).normalize();
        w.contacts_mut()
            .push(ContactPlane::new(p + n * 0.001, n, 1000.0, 0.0, 0.0).unwrap());
        w.advance(0.001).unwrap();
        let f = w.contact_force();
        assert!((f - n * 1.0).norm() < 1e-6, "{f}");
        assert_eq!(w.external_wrench()[0], f.x);
    }
}
