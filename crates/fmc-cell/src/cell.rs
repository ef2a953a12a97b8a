//! [`Cell`]: a built, running cell — the robot model and chain, the sensor pipeline over
//! the cell's sensor, the arm, the pacer and clock, and (for simulated cells) the ground
//! truth of the simulated world.

use std::any::Any;
use std::path::{Path, PathBuf};
use std::time::Duration;

use fmc_devices::{
    AnyClock, Arm, Clock, FtPipeline, JointCommands, JointStates, Pacer, Smoothing, WrenchFrame,
    WrenchProcessor,
};
use fmc_kinematics::{Chain, ChainData, forward_kinematics};
use fmc_math::Pose;
use fmc_math::nalgebra::Vector3;
use fmc_model::RobotModel;
use fmc_signal::{BiasEstimator6, BiasProgress};

use crate::erased::{DynPacer, DynSensor};
use crate::error::{BiasError, CellError, StartError, StartOrigin, Unsupported};
use crate::file::CellSpec;

/// What a simulated cell knows that a controller does not: the true contact force and
/// tool position of the simulated world, for a run's metrics.
pub trait GroundTruth {
    /// The true contact force on the tool, N, base frame.
    fn contact_force(&self) -> Vector3<f64>;
    /// The true tool position, m, base frame.
    fn tool_position(&self) -> Vector3<f64>;
    /// The run begins now: the world's scheduled events (the environment's hand pushes)
    /// are timed from here.
    fn begin_run(&mut self) {}
    /// The true wrench a hand applies to the tool now (base frame, N / N·m; zero when no
    /// hand pushes).
    fn hand_wrench(&self) -> fmc_math::nalgebra::Vector6<f64> {
        fmc_math::nalgebra::Vector6::zeros()
    }
    /// Replaces the world's hand push by `hand` (`None`: no push), its time counted from
    /// the start of the run ([`GroundTruth::begin_run`]); `false` when this world takes no
    /// hand pushes.
    fn set_hand(&mut self, _hand: Option<crate::observe::HandPush>) -> bool {
        false
    }
}

/// The backend a cell runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    /// Simulated plant and sensor (fmc-sim), simulated time.
    Sim,
    /// Simulated devices over their wire protocols, simulated time.
    Hil,
    /// Devices on real channels (hardware, or simulators served as hardware), wall clock.
    Hardware,
}

impl Backend {
    /// The name printed in reports (`sim`, `hil`, `hardware`).
    pub fn name(self) -> &'static str {
        match self {
            Backend::Sim => "sim",
            Backend::Hil => "hil",
            Backend::Hardware => "hardware",
        }
    }
}

/// A fault injected into a simulated cell's devices during a run
/// ([`Cell::schedule_fault`]; the fault matrix of `docs/reliability.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum InjectedFault {
    /// The sensor stream stalls (sim: repeats its last sample; hil: the Net F/T stops sending).
    SensorStale,
    /// From now on no sensor record decodes (sim: every read fails as undecodable; hil:
    /// every Net F/T datagram has a wrong length).
    SensorGarbled,
    /// 3.2 kN on the tool: beyond the sensor's rated capacity.
    SensorSaturated,
    /// One sensor reading is NaN on every axis (sim only: RDT records are integer counts).
    SensorNan,
    /// The sensor reports an error in its status (hil: Net F/T status bit 20).
    SensorFault,
    /// A module fault (hil: over-temperature on joint 3, brake on; sim: the arm faults).
    ModuleFault,
    /// A joint held as by a brake (hil: joint 3 mechanically blocked).
    Brake,
    /// The module's comm watchdog expires (hil: joint 3; sim: the arm faults).
    Watchdog,
    /// A module stops answering (hil: joint 3 loses its next 3 replies).
    DroppedFrames,
    /// The work piece is taken away (every contact surface removed).
    ContactLost,
    /// A node floods the CAN bus (hil: frames of identifier 0 with 8 data bytes back to
    /// back from now on; they win every arbitration, so no command or reply gets through).
    BusFlood,
}

impl InjectedFault {
    /// Every fault, in the order of the matrix.
    pub const ALL: [InjectedFault; 11] = [
        Self::SensorStale,
        Self::SensorGarbled,
        Self::SensorSaturated,
        Self::SensorNan,
        Self::SensorFault,
        Self::ModuleFault,
        Self::Brake,
        Self::Watchdog,
        Self::DroppedFrames,
        Self::ContactLost,
        Self::BusFlood,
    ];

    /// A short stable name (`sensor-stale`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Self::SensorStale => "sensor-stale",
            Self::SensorGarbled => "sensor-garbled",
            Self::SensorSaturated => "sensor-saturated",
            Self::SensorNan => "sensor-nan",
            Self::SensorFault => "sensor-fault",
            Self::ModuleFault => "module-fault",
            Self::Brake => "brake",
            Self::Watchdog => "watchdog",
            Self::DroppedFrames => "dropped-frames",
            Self::ContactLost => "contact-lost",
            Self::BusFlood => "bus-flood",
        }
    }
}

/// The largest mean reading beyond the tool's weight that the bias accepts, as a fraction
/// of the sensor's rated capacity on each axis (docs/control.md, "Loaded at bias").
pub const BIAS_LOAD_FRACTION: f64 = 0.05;

/// The simulated world of a simulated cell: what the contact environment is and the seed
/// of the sensor's noise. Hardware cells ignore it (their world is physical); a build
/// without the `sim` feature has the seed only.
#[derive(Debug, Clone, Default)]
pub struct SimWorld {
    /// The contact environment (`None`: free space).
    #[cfg(feature = "sim")]
    pub environment: Option<fmc_sim::EnvironmentFile>,
    /// Noise seed.
    pub seed: u64,
}

/// A running cell. Build one with [`Cell::build`]; run a task on it with
/// [`Cell::run`].
pub struct Cell {
    pub(crate) spec: CellSpec,
    pub(crate) backend: Backend,
    pub(crate) robot: PathBuf,
    pub(crate) model: RobotModel,
    pub(crate) chain: Chain,
    pub(crate) ft: FtPipeline<DynSensor>,
    pub(crate) arm: crate::backend::CellArm,
    pub(crate) pacer: DynPacer,
    pub(crate) clock: AnyClock,
    pub(crate) truth: Option<Box<dyn GroundTruth>>,
    pub(crate) start_q: Vec<f64>,
    /// The start pose is wherever the arm is when the next run prepares (a hardware cell
    /// without `start_deg`, until a task sets one).
    pub(crate) start_from_arm: bool,
    pub(crate) inject: Option<crate::backend::Injector>,
    pub(crate) scheduled: Vec<(u64, InjectedFault)>,
    /// Simulators and servers that must live as long as the cell.
    pub(crate) _keep: Vec<Box<dyn Any>>,
    /// Raised: the hardware run in progress stops ([`Cell::stop_signal`]).
    pub(crate) stop: fmc_rt::StopSignal,
}

/// The tool point of the simulated testbed's start pose, base frame, m: where the thesis's
/// experiment pose `q = (0, −30, −60, 0, 90, 0)°` puts the PowerCube's tool, above the
/// surfaces of `fixtures/environments/`.
pub const NOMINAL_TOOL_POSITION_M: [f64; 3] = [0.28, 0.0, -0.229_496_732_002_876_18];

/// The simulated testbed's start pose: the tool at [`NOMINAL_TOOL_POSITION_M`], pointing
/// down (its z axis along the base's −z).
pub fn nominal_tool_pose() -> Pose {
    Pose {
        rotation: fmc_math::nalgebra::Rotation3::from_euler_angles(core::f64::consts::PI, 0.0, 0.0),
        translation: Vector3::from(NOMINAL_TOOL_POSITION_M),
    }
}

/// The joints where a cell's runs start before a task's own start pose applies: the cell
/// file's `start_deg`; else, on a simulated cell, the cell's start tool pose (the
/// presets': [`nominal_tool_pose`]) by inverse kinematics within the joint limits, seeded
/// at the zero pose clipped into the limits — or that seed itself when the arm cannot
/// reach the pose (a task's start pose then decides). A hardware cell without `start_deg`
/// starts where its arm is (read once it is connected).
fn start_joints(spec: &CellSpec, chain: &Chain) -> Result<Vec<f64>, CellError> {
    let n = chain.dof();
    let seed: Vec<f64> = (0..n)
        .map(|i| {
            let (lo, hi) = chain.limits_of(i);
            0.0f64.clamp(lo, hi)
        })
        .collect();
    let q = match (&spec.start_q, &spec.start_pose) {
        (Some(q), _) if q.len() != n => {
            return Err(StartError::JointCount {
                origin: StartOrigin::Cell,
                given: q.len(),
                expected: n,
            }
            .into());
        }
        (Some(q), _) => q.clone(),
        (None, Some(pose)) => {
            let mut data = ChainData::new(chain);
            let options = fmc_kinematics::IkOptions {
                position_tolerance: 1e-9,
                orientation_tolerance: 1e-9,
                ..Default::default()
            };
            match fmc_kinematics::solve_ik(chain, &mut data, pose, &seed, &options) {
                Ok(sol) => sol.q.as_slice().to_vec(),
                Err(e) => {
                    tracing::debug!(error = %e, "the cell's start tool pose is out of reach; starting at the zero pose");
                    seed
                }
            }
        }
        (None, None) => seed,
    };
    for (i, v) in q.iter().enumerate() {
        let (lo, hi) = chain.limits_of(i);
        if !(lo..=hi).contains(v) {
            return Err(StartError::OutsideLimits {
                origin: StartOrigin::Cell,
                joint: i + 1,
                value_rad: *v,
                lower_rad: lo,
                upper_rad: hi,
            }
            .into());
        }
    }
    Ok(q)
}

impl core::fmt::Debug for Cell {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Cell")
            .field("name", &self.spec.name)
            .field("backend", &self.backend)
            .field("robot", &self.robot)
            .field("dof", &self.chain.dof())
            .finish_non_exhaustive()
    }
}

impl Cell {
    /// Builds the cell `spec` describes: loads the robot (the cell's, else `robot`),
    /// starts the simulators of a simulated cell, connects the devices of a hardware cell
    /// (scan, home), and sets up the sensor pipeline (appendix-E mount, base-aligned
    /// output, the cell's smoothing and staleness). The arm is not moved and the sensor
    /// not biased until a run starts ([`Cell::prepare`]).
    ///
    /// # Errors
    /// [`CellError`] naming what failed: the robot file, a device that does not answer,
    /// an environment file.
    pub fn build(spec: &CellSpec, robot: &Path, world: &SimWorld) -> Result<Cell, CellError> {
        let robot = spec.robot.clone().unwrap_or_else(|| robot.to_path_buf());
        let model = fmc_model::load_with(&robot, &spec.robot_options)?;
        let chain = Chain::from_model(&model);
        let start_q = start_joints(spec, &chain)?;
        let parts = crate::backend::build(spec, &model, &chain, &start_q, world)?;
        // A hardware cell without a start pose starts where the arm is (read when a run
        // prepares).
        let start_from_arm = !spec.is_simulated() && spec.start_q.is_none();
        let mut ft =
            FtPipeline::with_clock(parts.sensor, WrenchProcessor::new(), parts.clock.clone());
        let mount = model
            .ft_sensor
            .as_ref()
            .map_or(Pose::IDENTITY, |s| s.tool_from_sensor);
        ft.processor_mut().set_spatial_transform(mount)?;
        ft.processor_mut().apply_transform(WrenchFrame::BaseAligned);
        ft.set_stale_after(spec.processing.stale_after);
        // The rated capacity: a reading at it is saturated, and the stop names the axis,
        // the value and the capacity.
        if let Some(c) = model.ft_sensor.as_ref().and_then(|s| s.capacity) {
            let cap = fmc_devices::SensorCapacity::new(
                Vector3::new(c.transverse_force, c.transverse_force, c.axial_force),
                Vector3::repeat(c.torque),
            )?;
            ft.processor_mut().set_capacity(Some(cap));
        }
        Ok(Cell {
            spec: spec.clone(),
            backend: parts.backend,
            robot,
            model,
            chain,
            ft,
            arm: parts.arm,
            pacer: parts.pacer,
            clock: parts.clock,
            truth: parts.truth,
            start_q,
            start_from_arm,
            inject: parts.inject,
            scheduled: Vec::new(),
            _keep: parts.keep,
            stop: fmc_rt::StopSignal::new(),
        })
    }

    /// A handle that stops this cell's hardware runs: raised (from any thread), the run in
    /// progress ends at its next cycle with [`fmc_control::StopReason::Requested`] — as
    /// SIGINT / SIGTERM do — and the modules are stopped by the run's motion guard. It
    /// stays raised: every later run of the cell stops at its first cycle. Simulated cells
    /// ignore it (their runs are unguarded, on simulated time).
    pub fn stop_signal(&self) -> fmc_rt::StopSignal {
        self.stop.clone()
    }

    /// The cell's description.
    pub fn spec(&self) -> &CellSpec {
        &self.spec
    }

    /// The backend.
    pub fn backend(&self) -> Backend {
        self.backend
    }

    /// The robot file.
    pub fn robot(&self) -> &Path {
        &self.robot
    }

    /// The robot model.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The kinematic chain.
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// The cell's clock (simulated time for simulated cells).
    pub fn clock(&self) -> &AnyClock {
        &self.clock
    }

    /// The start pose, rad.
    pub fn start_q(&self) -> &[f64] {
        &self.start_q
    }

    /// The sensor pipeline.
    pub fn sensor(&mut self) -> &mut FtPipeline<DynSensor> {
        &mut self.ft
    }

    /// The arm.
    pub fn arm(&mut self) -> &mut dyn fmc_devices::Arm<Error = crate::erased::DeviceError> {
        &mut self.arm
    }

    /// The ground truth of a simulated world (`None` on hardware).
    pub fn truth(&self) -> Option<&dyn GroundTruth> {
        self.truth.as_deref()
    }

    /// Waits on the cell's pacer until `d` from now (simulated cells: advances the
    /// simulation).
    ///
    /// # Errors
    /// The pacer's error.
    pub fn wait(&mut self, d: Duration) -> Result<(), CellError> {
        let t = self.pacer.now() + d;
        self.pacer.wait_until(t).map_err(|e| CellError::Device {
            what: "waiting".into(),
            source: e,
        })
    }

    /// Sets the start pose of the next run: joint values, or a tool pose solved by inverse
    /// kinematics (damped least squares with joint limits, seeded at the cell's current
    /// start pose; the orientation, when not given, is the one at that pose).
    ///
    /// # Errors
    /// [`CellError::Start`]: [`StartError::JointCount`] for the wrong number of joints,
    /// [`StartError::OutsideLimits`] for a joint outside its limits, or
    /// [`StartError::Unreachable`] for a tool pose the arm cannot reach.
    pub fn set_start(&mut self, start: &fmc_task::StartPose) -> Result<(), CellError> {
        let n = self.chain.dof();
        let q = match start {
            fmc_task::StartPose::Joints(q) => {
                if q.len() != n {
                    return Err(StartError::JointCount {
                        origin: StartOrigin::Task,
                        given: q.len(),
                        expected: n,
                    }
                    .into());
                }
                q.clone()
            }
            fmc_task::StartPose::Tool {
                position,
                orientation,
            } => {
                let mut data = ChainData::new(&self.chain);
                let here = *forward_kinematics(&self.chain, &mut data, &self.start_q);
                let target = Pose {
                    rotation: orientation.unwrap_or(here.rotation),
                    translation: *position,
                };
                let options = fmc_kinematics::IkOptions {
                    position_tolerance: 1e-9,
                    orientation_tolerance: 1e-9,
                    ..Default::default()
                };
                let sol = fmc_kinematics::solve_ik(
                    &self.chain,
                    &mut data,
                    &target,
                    &self.start_q,
                    &options,
                )
                .map_err(|e| StartError::Unreachable {
                    position_m: *position,
                    source: e,
                })?;
                sol.q.as_slice().to_vec()
            }
        };
        for (i, v) in q.iter().enumerate() {
            let (lo, hi) = self.chain.limits_of(i);
            if !(v.is_finite() && (lo..=hi).contains(v)) {
                return Err(StartError::OutsideLimits {
                    origin: StartOrigin::Task,
                    joint: i + 1,
                    value_rad: *v,
                    lower_rad: lo,
                    upper_rad: hi,
                }
                .into());
            }
        }
        self.start_q = q;
        self.start_from_arm = false;
        Ok(())
    }

    /// Schedules `fault` at the start of control cycle `cycle` (0-based) of the next runs
    /// of this cell (simulated cells; the faults each backend can inject are in
    /// `docs/reliability.md`).
    ///
    /// # Errors
    /// [`CellError::Unsupported`] ([`Unsupported::NoFaultInjection`]) on a hardware cell.
    pub fn schedule_fault(&mut self, cycle: u64, fault: InjectedFault) -> Result<(), CellError> {
        if self.inject.is_none() {
            return Err(Unsupported::NoFaultInjection {
                cell: self.spec.name.clone(),
                backend: self.backend.name(),
            }
            .into());
        }
        self.scheduled.push((cycle, fault));
        Ok(())
    }

    /// Injects `fault` now; `false` if this backend cannot inject it.
    pub fn inject(&mut self, fault: InjectedFault) -> bool {
        self.inject.as_mut().is_some_and(|f| f(fault))
    }

    /// The safety limits of this cell: the cell's own (its `[safety]`, else the thesis's
    /// defaults), with every force and moment limit no higher than the sensor's rated
    /// capacity (the robot file's `[ft_sensor] capacity`: transverse on x and y, axial on
    /// z, as for a tool along ±z).
    pub fn limits(&self) -> fmc_control::SafetyLimits {
        let mut l = self.spec.safety.limits(
            (0..self.chain.dof())
                .map(|i| self.chain.limits_of(i))
                .collect(),
        );
        if let Some(c) = self.model.ft_sensor.as_ref().and_then(|s| s.capacity) {
            let cap = [
                c.transverse_force,
                c.transverse_force,
                c.axial_force,
                c.torque,
                c.torque,
                c.torque,
            ];
            for (w, c) in l.wrench.iter_mut().zip(cap) {
                *w = w.min(c);
            }
        }
        l
    }

    /// The tool pose of the start pose (forward kinematics of [`Cell::start_q`]).
    pub fn start_tool_pose(&self) -> Pose {
        let mut data = ChainData::new(&self.chain);
        *forward_kinematics(&self.chain, &mut data, &self.start_q)
    }

    /// The safety limits of a run of `task` on this cell: [`Cell::limits`], and the
    /// task's limits where they are tighter.
    pub fn limits_for(&self, task: &fmc_task::Task) -> fmc_control::SafetyLimits {
        let mut l = self.limits();
        let t = &task.limits;
        if let Some(f) = t.max_force_n {
            for k in 0..3 {
                l.wrench[k] = l.wrench[k].min(f[k]);
            }
        }
        if let Some(m) = t.max_moment_nm {
            for k in 0..3 {
                l.wrench[3 + k] = l.wrench[3 + k].min(m[k]);
            }
        }
        if let Some(v) = t.max_speed_m_per_s {
            l.max_linear_speed = l.max_linear_speed.min(v);
        }
        if let Some((lo, hi)) = t.workspace_m {
            let (lo, hi) = (Vector3::from(lo), Vector3::from(hi));
            l.workspace = Some(match l.workspace {
                Some((a, b)) => (a.sup(&lo), b.inf(&hi)),
                None => (lo, hi),
            });
        }
        if let Some(e) = t.following_error_rad {
            l.following_error = Some(l.following_error.map_or(e, |c| c.min(e)));
        }
        if let (Some(s), Some(st)) = (t.contact_timeout_s, l.stability.as_mut()) {
            st.regain_contact_s = st.regain_contact_s.min(s);
        }
        l
    }

    /// Brings the cell to the start of a run (thesis section 3.1.2.2): moves the arm to
    /// the start pose and waits until it is there and still, sets the tool orientation,
    /// biases the sensor over the cell's number of readings (mean minus the tool's
    /// gravity wrench) and switches the smoothing on.
    ///
    /// # Errors
    /// [`StartError::Timeout`] if the arm does not reach the start pose within `timeout`
    /// (on the cell's clock); [`CellError::Device`] if a device fails; [`CellError::Bias`]
    /// if the sensor is loaded at the bias ([`BiasError::Loaded`]), reads a non-finite
    /// value or gives no bias in time.
    pub fn prepare(&mut self, timeout: Duration) -> Result<(), CellError> {
        match self.prepare_checked(timeout)? {
            None => Ok(()),
            Some(r) => Err(BiasError::Loaded(r).into()),
        }
    }

    /// [`Cell::prepare`], with a sensor loaded at bias a safe stop rather than an error:
    /// `Some(StopReason::LoadedAtBias | StopReason::SensorSaturated)` and the bias not set.
    pub(crate) fn prepare_checked(
        &mut self,
        timeout: Duration,
    ) -> Result<Option<fmc_control::StopReason>, CellError> {
        // A hardware arm moves to the start pose under its motion guard, which ends
        // holding (or halting, on an error).
        self.arm.guard()?;
        let moved = self.move_to_start(timeout);
        let ended = self.arm.unguard(moved.is_ok());
        if let Some(stop) = moved? {
            if let Err(e) = ended {
                tracing::error!(error = %e, "holding the arm after the stop");
            }
            return Ok(Some(stop));
        }
        ended?;
        let mut kin = ChainData::new(&self.chain);
        let tool = *forward_kinematics(&self.chain, &mut kin, &self.start_q);
        self.ft.set_tool_orientation(tool.rotation)?;
        self.ft.processor_mut().set_smoothing(Smoothing::None)?;
        // Readings queued while the arm moved are not at rest: drop them.
        let mut dropped = 0u64;
        while self
            .ft
            .sensor_mut()
            .try_read()
            .map_err(|e| CellError::Device {
                what: "flushing the sensor".into(),
                source: e,
            })?
            .is_some()
        {
            dropped += 1;
        }
        tracing::debug!(dropped, "readings queued during the move to the start pose");
        if let Some(stop) = self.bias(self.spec.processing.bias_samples)? {
            return Ok(Some(stop));
        }
        let n = self.spec.processing.moving_average;
        if n > 1 {
            self.ft
                .processor_mut()
                .set_smoothing(Smoothing::MovingAverage { points: n })?;
        }
        Ok(None)
    }

    /// Whether the mean reading of the bias window (sensor frame) is explained by the
    /// tool's weight: a saturated reading, or a mean beyond the tool's gravity wrench by
    /// more than [`BIAS_LOAD_FRACTION`] of the rated capacity on any axis, is a sensor
    /// loaded by something else — the arm started in contact. What a real cell knows is
    /// the sensor, the tool's load (the pipeline's gravity compensation) and the rated
    /// capacity; the transducer's own offset is unknown, but an ATI transducer's is a
    /// small fraction of its range, and the sensor's offset is what the bias removes.
    fn bias_load(
        &self,
        mean: &fmc_math::nalgebra::Vector6<f64>,
    ) -> Option<fmc_control::StopReason> {
        let cap = self.ft.processor().capacity()?.as_vector();
        let weight = self.ft.processor().tool_gravity_wrench().to_vector();
        let beyond = mean - weight;
        let axis = (0..6).fold(0, |b, i| {
            if beyond[i].abs() / cap[i] > beyond[b].abs() / cap[b] {
                i
            } else {
                b
            }
        });
        let limit = BIAS_LOAD_FRACTION * cap[axis];
        (beyond[axis].abs() > limit).then_some(fmc_control::StopReason::LoadedAtBias {
            axis,
            value: beyond[axis],
            limit,
        })
    }

    /// Moves the arm to the start pose and waits until it is there (every joint within
    /// 0.2° and at rest), up to `timeout`.
    ///
    /// On a hardware cell a stop request (SIGINT / SIGTERM / SIGHUP, [`Cell::stop_signal`])
    /// ends the move where the arm is: the joints are told to hold still and the run stops
    /// [`fmc_control::StopReason::Requested`] before its first cycle.
    fn move_to_start(
        &mut self,
        timeout: Duration,
    ) -> Result<Option<fmc_control::StopReason>, CellError> {
        let hardware = self.arm.is_hardware();
        if hardware {
            crate::backend::hardware::termination();
        }
        let n = self.chain.dof();
        let mut states = JointStates::new(n);
        let dev = |what: &str| {
            let what = what.to_string();
            move |e: crate::erased::DeviceError| CellError::Device { what, source: e }
        };
        self.arm.read(&mut states).map_err(dev("reading the arm"))?;
        if self.start_from_arm {
            self.start_q = states.as_slice().iter().map(|s| s.position).collect();
        }
        let mut cmd = JointCommands::new(n);
        cmd.set_positions(&self.start_q)
            .map_err(StartError::Command)?;
        self.arm
            .write(&cmd)
            .map_err(dev("moving to the start pose"))?;
        let t_end = self.pacer.now() + timeout;
        let tol = 0.2f64.to_radians();
        loop {
            let t = self.pacer.now() + Duration::from_millis(20);
            self.pacer
                .wait_until(t)
                .map_err(dev("waiting for the start pose"))?;
            if hardware && let Some(cause) = crate::backend::hardware::stop_requested(&self.stop) {
                tracing::warn!(%cause, "stop requested during the move to the start pose");
                self.arm.hold_still()?;
                return Ok(Some(fmc_control::StopReason::Requested));
            }
            self.arm.read(&mut states).map_err(dev("reading the arm"))?;
            let there = states
                .as_slice()
                .iter()
                .zip(&self.start_q)
                .all(|(s, q)| (s.position - q).abs() < tol && s.velocity.abs() < 1e-3);
            if there {
                return Ok(None);
            }
            if self.pacer.now() > t_end {
                let (worst_joint, worst_rad) = states
                    .as_slice()
                    .iter()
                    .zip(&self.start_q)
                    .map(|(s, q)| (s.position - q).abs())
                    .enumerate()
                    .fold(
                        (1, 0.0),
                        |(j, w), (i, d)| {
                            if d > w { (i + 1, d) } else { (j, w) }
                        },
                    );
                return Err(StartError::Timeout {
                    timeout,
                    worst_joint,
                    worst_rad,
                }
                .into());
            }
        }
    }

    /// Sets the sensor bias from `samples` raw readings at rest (the thesis averages about
    /// 100), pacing the cell while a streaming sensor has none queued.
    fn bias(&mut self, samples: usize) -> Result<Option<fmc_control::StopReason>, CellError> {
        let mut est = BiasEstimator6::new(samples).map_err(BiasError::Estimator)?;
        let dev = |e: crate::erased::DeviceError| CellError::Device {
            what: "biasing the sensor".into(),
            source: e,
        };
        let poll = Duration::from_millis(1);
        let within = Duration::from_secs(10);
        let deadline = self.pacer.now() + within;
        loop {
            // A streaming sensor's queued samples first; while none is queued, the cell
            // paces (1 ms steps) so the stream runs on. A sensor that has queued nothing
            // for 20 ms makes samples on demand, or has not started streaming: its
            // blocking read gives (or starts) them.
            let mut idle = 0;
            let s = loop {
                if let Some(s) = self.ft.sensor_mut().try_read().map_err(dev)? {
                    break s;
                }
                if idle == 20 {
                    break self.ft.sensor_mut().read().map_err(dev)?;
                }
                idle += 1;
                let t = self.pacer.now() + poll;
                self.pacer.wait_until(t).map_err(dev)?;
            };
            if self.pacer.now() > deadline {
                return Err(BiasError::Timeout { within }.into());
            }
            let v = s.wrench.to_vector();
            if s.status.contains(fmc_devices::StatusFlags::SATURATED) {
                let cap = self.ft.processor().capacity().map(|c| c.as_vector());
                return Ok(Some(fmc_control::saturated(&s, cap.as_ref())));
            }
            if !v.iter().all(|x| x.is_finite()) {
                return Err(BiasError::NotFinite.into());
            }
            match est.push(v).map_err(BiasError::Estimator)? {
                BiasProgress::Complete(e) => {
                    if let Some(stop) = self.bias_load(&e.mean) {
                        return Ok(Some(stop));
                    }
                    let bias = self
                        .ft
                        .set_bias_from_mean(fmc_math::Wrench::from_vector(&e.mean))?;
                    tracing::info!(samples, ?bias, "sensor biased");
                    return Ok(None);
                }
                BiasProgress::Collecting { .. } => {}
            }
        }
    }
}

#[cfg(test)]
#[cfg(feature = "sim")]
mod tests {
    use super::*;

    fn chain(file: &str) -> Chain {
        Chain::from_model(&fmc_model::load(&fmc_testkit::fixture(file)).unwrap())
    }

    #[test]
    fn a_simulated_cell_starts_at_the_testbeds_tool_pose_on_any_arm() {
        let spec = CellSpec::preset("sim").unwrap();
        // On the PowerCube, inverse kinematics from the zero pose finds the thesis's
        // experiment pose q = (0, −30, −60, 0, 90, 0)°.
        let pc = chain("robots/powercube.toml");
        let q = start_joints(&spec, &pc).unwrap();
        let thesis = [0.0, -30.0, -60.0, 0.0, 90.0, 0.0].map(f64::to_radians);
        for (a, b) in q.iter().zip(thesis) {
            assert!((a - b).abs() < 1e-7, "{q:?}");
        }
        for robot in ["robots/powercube.toml", "robots/redundant7.urdf"] {
            let c = chain(robot);
            let q = start_joints(&spec, &c).unwrap();
            let mut data = ChainData::new(&c);
            let p = *forward_kinematics(&c, &mut data, &q);
            let want = nominal_tool_pose();
            assert!((p.translation - want.translation).norm() < 1e-8, "{robot}");
            assert!(
                (p.rotation.inverse() * want.rotation).angle() < 1e-8,
                "{robot}"
            );
            for (i, v) in q.iter().enumerate() {
                let (lo, hi) = c.limits_of(i);
                assert!((lo..=hi).contains(v), "{robot}: joint {}", i + 1);
            }
        }
    }

    #[test]
    fn a_cell_files_start_joints_win_and_must_fit_the_arm() {
        let mut spec = CellSpec::preset("sim").unwrap();
        let pc = chain("robots/powercube.toml");
        spec.start_q = Some(vec![0.1, -0.5, -1.0, 0.0, 1.2, 0.0]);
        assert_eq!(
            start_joints(&spec, &pc).unwrap(),
            spec.start_q.clone().unwrap()
        );
        spec.start_q = Some(vec![0.0; 5]);
        let e = start_joints(&spec, &pc).unwrap_err().to_string();
        assert!(e.contains("5 values") && e.contains("6 joints"), "{e}");
        spec.start_q = Some(vec![0.0, 0.0, 0.0, 0.0, 0.0, 100.0]);
        let e = start_joints(&spec, &pc).unwrap_err().to_string();
        assert!(e.contains("joint 6"), "{e}");
    }
}
