//! The experiment rig: the PowerCube fixture, an environment, the sensor pipeline as the
//! thesis set it up (auto-bias over 100 readings, 16-point moving average, eq. 4-1
//! transform to the base-aligned frame), and a loop that runs any position-based controller
//! on simulated time and records what happened.

use std::ops::ControlFlow;
use std::path::Path;
use std::sync::Arc;

use fmc_control::{CartesianLaw, CycleStats, LoopRunner, PositionForceController, StopReason};
use fmc_devices::{
    AnyClock, ForceTorqueSensor, FtPipeline, Smoothing, WrenchFrame, WrenchProcessor,
};
use fmc_kinematics::Chain;
use fmc_math::Pose;
use fmc_math::nalgebra::{Vector3, Vector6};
use fmc_model::{LoadOptions, RobotModel};

use fmc_sim::{
    EnvironmentFile, Faults, Fidelity, SensorModel, SimArm, SimError, SimFtSensor, Testbed, World,
    WorldConfig, nominal_q,
};

/// How to build a rig.
#[derive(Debug, Clone)]
pub struct RigConfig {
    /// Initial joints, rad; empty: the joints that put the tool at the experiments'
    /// nominal tool pose ([`nominal_start`]).
    pub q0: Vec<f64>,
    /// Contact environment (none: free space).
    pub environment: Option<EnvironmentFile>,
    /// Plant fidelity.
    pub fidelity: Fidelity,
    /// Noise seed; `None` for the ideal (noiseless, bias-free, weightless) sensor.
    pub seed: Option<u64>,
    /// Scheduled faults.
    pub faults: Faults,
    /// Moving-average length of the pipeline (the thesis's 16; 0 or 1 = none).
    pub moving_average: usize,
    /// Rate at which the sensor streams samples into the pipeline, Hz (0: one sample per
    /// control cycle). fmc reads the thesis's "16-point moving average" as running over the
    /// F/T controller's stream, not over control cycles: at 240 Hz the 16 points span one
    /// 15 Hz control period. Between two control cycles the rig advances the world in
    /// `round(rate · T)` pieces and pushes one reading through the pipeline after each.
    pub sensor_rate_hz: f64,
}

/// The tool point of the experiments' nominal pose, base frame, m: where the PowerCube's
/// [`nominal_q`] puts it, above the scale of `fixtures/environments/`.
pub const NOMINAL_TOOL_POSITION_M: [f64; 3] = [0.28, 0.0, -0.229_496_732_002_876_18];

/// The joints of the experiments' start on `chain`: the PowerCube's [`nominal_q`] when it
/// puts this chain's tool at the nominal tool pose (the PowerCube itself), else the joints
/// that do — [`NOMINAL_TOOL_POSITION_M`], the tool pointing down — by inverse kinematics
/// within the joint limits, seeded at the zero pose clipped into the limits. So an
/// experiment on another arm starts where it starts on the PowerCube, over the same
/// surface.
///
/// # Errors
/// [`SimError::Setup`] when the arm cannot reach the nominal tool pose.
pub fn nominal_start(chain: &Chain) -> Result<Vec<f64>, SimError> {
    use fmc_kinematics::{ChainData, IkOptions, forward_kinematics, solve_ik};
    let target = Pose {
        rotation: fmc_math::nalgebra::Rotation3::from_euler_angles(core::f64::consts::PI, 0.0, 0.0),
        translation: Vector3::from(NOMINAL_TOOL_POSITION_M),
    };
    let mut data = ChainData::new(chain);
    let close = |p: &Pose| {
        (p.translation - target.translation).norm() < 1e-9
            && (p.rotation.inverse() * target.rotation).angle() < 1e-9
    };
    let n = chain.dof();
    if n == 6 {
        let q = nominal_q();
        if close(forward_kinematics(chain, &mut data, &q)) {
            return Ok(q.to_vec());
        }
    }
    let seed: Vec<f64> = (0..n)
        .map(|i| {
            let (lo, hi) = chain.limits_of(i);
            0.0f64.clamp(lo, hi)
        })
        .collect();
    let options = IkOptions {
        position_tolerance: 1e-9,
        orientation_tolerance: 1e-9,
        ..Default::default()
    };
    let sol = solve_ik(chain, &mut data, &target, &seed, &options).map_err(|e| {
        SimError::setup(
            format!(
                "the experiments' nominal tool pose ({}, {}, {}) m, pointing down",
                NOMINAL_TOOL_POSITION_M[0], NOMINAL_TOOL_POSITION_M[1], NOMINAL_TOOL_POSITION_M[2]
            ),
            e,
        )
    })?;
    Ok(sol.q.as_slice().to_vec())
}

/// One recorded control cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Record {
    /// Time at the start of the cycle, s.
    pub t: f64,
    /// The processed wrench the controller saw (base-aligned, N / N·m).
    pub measured: Vector6<f64>,
    /// The true contact force (base frame), N.
    pub contact: Vector3<f64>,
    /// The true hand wrench.
    pub hand: Vector6<f64>,
    /// The true tool position, m.
    pub position: Vector3<f64>,
    /// The true tool velocity averaged over the previous control period, m/s (the
    /// instantaneous velocity of a position servo fed a staircase varies within a period).
    pub velocity: Vector3<f64>,
    /// The displacement commanded this cycle.
    pub du: Vector6<f64>,
}

/// The result of a run.
#[derive(Debug, Clone)]
pub struct RunRecord {
    /// One record per completed cycle.
    pub records: Vec<Record>,
    /// Why it stopped early, if it did.
    pub stop: Option<StopReason>,
    /// The cycle (0-based) at which it stopped.
    pub stop_cycle: Option<u64>,
    /// Loop statistics.
    pub stats: CycleStats,
}

/// The rig.
#[derive(Debug)]
pub struct Rig {
    /// The world and its device handles.
    pub bed: Testbed,
    /// The sensor pipeline over the simulated sensor.
    pub ft: FtPipeline<SimFtSensor>,
    /// The simulated arm.
    pub arm: SimArm,
    /// The chain.
    pub chain: Arc<Chain>,
    /// The robot model (for its `[ft_sensor]`).
    pub model: RobotModel,
    /// See [`RigConfig::sensor_rate_hz`].
    pub sensor_rate_hz: f64,
}

impl Rig {
    /// Loads the robot file (with the default load options: its one candidate tip, joints
    /// off the chain at 0) and builds the rig.
    ///
    /// # Errors
    /// [`SimError`] for unreadable files or invalid settings.
    pub fn new(robot: &Path, config: RigConfig) -> Result<Self, SimError> {
        Self::with_options(robot, &LoadOptions::default(), config)
    }

    /// As [`Rig::new`], with the robot file read with `robot_options`: the tip link and
    /// the locked joints of a URDF (`docs/model-format.md`, "Your robot's URDF").
    ///
    /// # Errors
    /// As [`Rig::new`]; [`SimError::Model`] also for options that do not fit the file.
    pub fn with_options(
        robot: &Path,
        robot_options: &LoadOptions,
        config: RigConfig,
    ) -> Result<Self, SimError> {
        let model = fmc_model::load_with(robot, robot_options)?;
        let chain = Arc::new(Chain::from_model(&model));
        let q0 = if config.q0.is_empty() {
            nominal_start(&chain)?
        } else {
            config.q0.clone()
        };
        let mount = model
            .ft_sensor
            .as_ref()
            .map_or(Pose::IDENTITY, |s| s.tool_from_sensor);
        let k_sensor = model
            .ft_sensor
            .as_ref()
            .and_then(|s| s.stiffness)
            .map_or(f64::INFINITY, |k| k[2]);
        let contacts = match &config.environment {
            Some(e) => e.planes(k_sensor)?,
            None => Vec::new(),
        };
        let sensor = match config.seed {
            Some(seed) => SensorModel::thesis(mount, seed),
            None => SensorModel::ideal(mount),
        };
        let world = World::new(
            chain.clone(),
            WorldConfig {
                q0,
                fidelity: config.fidelity,
                substep: 1e-3,
                contacts,
                sensor,
                faults: config.faults,
            },
        )?;
        let tool = world.tool_pose();
        let bed = Testbed::new(world);
        let mut ft = FtPipeline::with_clock(
            bed.sensor(),
            WrenchProcessor::new(),
            AnyClock::Sim(bed.clock()),
        );
        let cfg = |e: fmc_devices::ConfigError| SimError::setup("sensor pipeline", e);
        ft.processor_mut()
            .set_spatial_transform(mount)
            .map_err(cfg)?;
        ft.processor_mut().apply_transform(WrenchFrame::BaseAligned);
        ft.processor_mut()
            .set_tool_orientation(tool.rotation)
            .map_err(cfg)?;
        // Section 3.1.2.2: the bias is the mean of about 100 readings at rest (it absorbs
        // the tool weight at this orientation).
        if config.faults == Faults::default() {
            ft.auto_bias(100)
                .map_err(|e| SimError::setup("auto-bias", e))?;
        }
        if config.moving_average > 1 {
            ft.processor_mut()
                .set_smoothing(Smoothing::MovingAverage {
                    points: config.moving_average,
                })
                .map_err(cfg)?;
        }
        let arm = bed.arm();
        Ok(Self {
            bed,
            ft,
            arm,
            chain,
            model,
            sensor_rate_hz: config.sensor_rate_hz,
        })
    }

    /// The joint limits of the chain.
    pub fn joint_limits(&self) -> Vec<(f64, f64)> {
        (0..self.chain.dof())
            .map(|i| self.chain.limits_of(i))
            .collect()
    }

    /// The true tool pose now.
    pub fn tool_pose(&self) -> Pose {
        self.bed.world.borrow().tool_pose()
    }

    /// Runs `ctl` for at most `cycles` cycles on simulated time at its period; before each
    /// cycle `before(ctl, k, t)` may change references. Stops early at a safe stop.
    ///
    /// # Errors
    /// [`SimError`] if the world fails to advance.
    pub fn run<L: CartesianLaw>(
        &mut self,
        ctl: &mut PositionForceController<L>,
        cycles: u64,
        mut before: impl FnMut(&mut PositionForceController<L>, u64, f64),
    ) -> Result<RunRecord, SimError> {
        let dt = ctl.dt();
        let sensor_rate = self.sensor_rate_hz;
        let mut runner =
            LoopRunner::new(1.0 / dt).map_err(|e| SimError::setup("control loop", e))?;
        // The world advances inside the cycle (in sensor-rate pieces); the runner's pacer
        // is the world itself, already at each deadline when it is asked.
        let mut pacer = self.bed.clone();
        let mut records = Vec::with_capacity(cycles as usize);
        let mut stop = None;
        let mut stop_cycle = None;
        let mut err = None;
        let mut prev = self.tool_pose().translation;
        runner.run(&mut pacer, cycles, |k, t| {
            before(ctl, k, t);
            match ctl.step(&mut self.ft, &mut self.arm) {
                Ok(rep) => {
                    let w = self.bed.world.borrow();
                    let pos = w.tool_pose().translation;
                    let velocity = (pos - prev) / dt;
                    prev = pos;
                    records.push(Record {
                        t,
                        measured: rep.wrench,
                        contact: w.contact_force(),
                        hand: w.hand_wrench(),
                        position: pos,
                        velocity,
                        du: rep.du,
                    });
                }
                Err(r) => {
                    stop = Some(r);
                    stop_cycle = Some(k);
                }
            }
            let pieces = (sensor_rate * dt).round().max(1.0) as usize;
            for i in 0..pieces {
                if let Err(e) = self.bed.advance(dt / pieces as f64) {
                    err = Some(e);
                    return ControlFlow::Break(());
                }
                if sensor_rate > 0.0 && i + 1 < pieces {
                    // Intermediate stream samples feed the filter; errors surface at the
                    // controller's own read.
                    let _ = self.ft.read();
                }
            }
            if stop.is_some() {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        })?;
        if let Some(e) = err {
            return Err(e);
        }
        Ok(RunRecord {
            records,
            stop,
            stop_cycle,
            stats: runner.stats(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(dof: usize) -> RigConfig {
        RigConfig {
            q0: vec![0.3; dof],
            environment: None,
            fidelity: Fidelity::PositionServo(fmc_sim::ServoParams::default()),
            seed: None,
            faults: Faults::default(),
            moving_average: 0,
            sensor_rate_hz: 0.0,
        }
    }

    #[test]
    fn the_rig_reads_the_robot_with_its_tip_and_locks() {
        let robot = fmc_testkit::fixture("robots/gripper7.urdf");
        let e = Rig::new(&robot, config(7)).unwrap_err().to_string();
        assert!(e.contains("no tip link was given"), "{e}");
        let to = |tip: &str| LoadOptions::default().with_tip(tip);
        let rig = Rig::with_options(&robot, &to("tcp"), config(7)).unwrap();
        assert_eq!(rig.chain.dof(), 7);
        let rig = Rig::with_options(&robot, &to("link_6"), config(6)).unwrap();
        assert_eq!(rig.chain.dof(), 6);
        // The locked fingers' mass rides on the last link: link_7 (0.3 kg), the flange
        // (0.25 kg) and the two fingers (0.1 kg each) of the fixture.
        let arm = Rig::with_options(&robot, &to("tool0"), config(7)).unwrap();
        assert!((arm.model.links[6].mass - 0.75).abs() < 1e-12);
        let e = Rig::with_options(
            &robot,
            &to("tcp").with_lock("finger_left_joint", 1.0),
            config(7),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("outside the joint's limits"), "{e}");
    }

    #[test]
    fn the_nominal_start_is_the_powercubes_pose_and_the_same_tool_pose_on_other_arms() {
        let load = |f: &str| Chain::from_model(&fmc_model::load(&fmc_testkit::fixture(f)).unwrap());
        let pc = load("robots/powercube.toml");
        assert_eq!(nominal_start(&pc).unwrap(), nominal_q().to_vec());
        let mut data = fmc_kinematics::ChainData::new(&pc);
        let at = *fmc_kinematics::forward_kinematics(&pc, &mut data, &nominal_q());
        let arm = load("robots/redundant7.urdf");
        let q = nominal_start(&arm).unwrap();
        for (i, v) in q.iter().enumerate() {
            let (lo, hi) = arm.limits_of(i);
            assert!((lo..=hi).contains(v), "joint {} at {v}", i + 1);
        }
        let mut data = fmc_kinematics::ChainData::new(&arm);
        let p = *fmc_kinematics::forward_kinematics(&arm, &mut data, &q);
        assert!(
            (p.translation - at.translation).norm() < 1e-8,
            "{p:?} vs {at:?}"
        );
        assert!((p.rotation.inverse() * at.rotation).angle() < 1e-8);
        assert!(
            (at.translation - Vector3::from(NOMINAL_TOOL_POSITION_M)).norm() < 1e-12,
            "the constant is where nominal_q puts the PowerCube's tool"
        );
    }
}
