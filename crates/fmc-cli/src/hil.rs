//! `fmc run --backend hil`: the same task through the wire-level simulators — the six
//! PowerCube modules of `fmc-powercube` answering M5 frames on a virtual CAN bus (simulated
//! bus time), driven by `PowerCubeChain`, and the ATI Net F/T simulator of `fmc-ati` on UDP
//! loopback, read by the `NetFt` driver. The contact world (planes, series stiffness, tool
//! weight, bias, seeded 1/75 noise) is evaluated from the chain's measured joints every
//! 1/240 s of bus time and served as the simulator's wrench source.
//!
//! Differences from `--backend sim` (so metrics agree only within a tolerance): the modules
//! follow their own internal loops and limits instead of fmc-sim's servo model, the
//! contact force is sampled from measured joints at 240 Hz (not integrated at 1 kHz), and
//! each F/T reading is the simulator's latest UDP record.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use anyhow::{Context, Result, anyhow};
use fmc_ati::{NetFt, NetFtConfig, NetFtSimConfig, NetFtSimulator};
use fmc_control::{PositionForceController, Resolver, SafetyLimits, Supervisor};
use fmc_devices::{Arm, ForceTorqueSensor, FtPipeline, JointStates, Smoothing, WrenchFrame};
use fmc_kinematics::{Chain, ChainData, forward_kinematics};
use fmc_math::nalgebra::{Vector3, Vector6};
use fmc_math::{Pose, Wrench};
use fmc_powercube::bus::{BitRate, ClockMode, VirtualBus};
use fmc_powercube::{ChainConfig, PowerCubeChain};
use fmc_sim::{
    ContactMetrics, EnvironmentFile, Rng, SensorModel, TaskLaw, contact_metrics, nominal_q,
};
use fmc_task::{Profile, Task};

/// The true wrench on the sensor (sensor frame) from the tool pose and velocity.
struct WorldModel {
    planes: Vec<fmc_sim::ContactPlane>,
    sensor: SensorModel,
    gravity: Vector3<f64>,
    rng: Rng,
}

impl WorldModel {
    fn contact(&self, p: &Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
        self.planes.iter().map(|c| c.force(p, v)).sum()
    }

    fn sensor_wrench(&mut self, tool: &Pose, f: &Vector3<f64>) -> Wrench {
        let rt = (tool.rotation * self.sensor.tool_from_sensor.rotation).inverse();
        let fs = rt * f;
        let g = rt * (self.gravity * self.sensor.tool_mass);
        let tg = self.sensor.tool_com.cross(&g);
        let mut v =
            Vector6::new(fs.x + g.x, fs.y + g.y, fs.z + g.z, tg.x, tg.y, tg.z) + self.sensor.bias;
        for i in 0..6 {
            let floor = if i < 3 {
                self.sensor.noise_floor
            } else {
                self.sensor.noise_floor * 0.05
            };
            v[i] += (v[i].abs() / self.sensor.snr + floor) * self.rng.gaussian();
        }
        Wrench::from_vector(&v)
    }
}

/// The Net F/T driver polled one record at a time (RDT start-realtime with count 1), so
/// every read is a record made after the request: the simulator streams at up to 7 kHz in
/// wall-clock time while the loop runs on bus time, and a free-running stream would queue
/// stale records.
struct PolledNetFt(NetFt);

impl fmc_devices::ErrorType for PolledNetFt {
    type Error = fmc_ati::AtiError;
}

impl ForceTorqueSensor for PolledNetFt {
    fn read(&mut self) -> Result<fmc_devices::WrenchSample, fmc_ati::AtiError> {
        self.0.start_realtime(1)?;
        self.0.read_raw()
    }
}

/// Runs `task` over the wire-level simulators and returns its metrics.
pub fn run_task_hil(task: &Task) -> Result<ContactMetrics> {
    let model = fmc_model::load(&task.robot).context("loading the robot")?;
    let chain = Chain::from_model(&model);
    let mount = model
        .ft_sensor
        .as_ref()
        .map_or(Pose::IDENTITY, |s| s.tool_from_sensor);
    let k_sensor = model
        .ft_sensor
        .as_ref()
        .and_then(|s| s.stiffness)
        .map_or(f64::INFINITY, |k| k[2]);
    let planes = match &task.environment {
        Some(p) => EnvironmentFile::load(p)?.planes(k_sensor)?,
        None => Vec::new(),
    };

    // The arm: six simulated modules on a simulated 1 Mbit/s bus.
    let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
    let _modules = fmc_powercube::sim::SimArm::thesis(&bus).map_err(|e| anyhow!("{e}"))?;
    let mut arm = PowerCubeChain::discover(bus.node(), ChainConfig::default())
        .map_err(|e| anyhow!("PowerCube chain: {e}"))?;
    arm.home_all(Duration::from_secs(60))
        .map_err(|e| anyhow!("homing: {e}"))?;
    let mut cmd = fmc_devices::JointCommands::new(arm.dof());
    cmd.set_positions(&nominal_q())
        .map_err(|e| anyhow!("{e}"))?;
    arm.write(&cmd).map_err(|e| anyhow!("move to start: {e}"))?;
    arm.wait_all_motion(Duration::from_secs(60))
        .map_err(|e| anyhow!("move to start: {e}"))?;

    // The world and the F/T simulator serving it.
    let world = Arc::new(Mutex::new(WorldModel {
        planes,
        sensor: SensorModel::thesis(mount, task.seed),
        gravity: *chain.gravity(),
        rng: Rng::new(task.seed ^ 0x5eed),
    }));
    let current = Arc::new(Mutex::new(Wrench::ZERO));
    let mut kin = ChainData::new(&chain);
    let mut states = JointStates::new(arm.dof());
    let mut q = vec![0.0; arm.dof()];
    let mut sample_world = |arm: &mut PowerCubeChain<_>,
                            prev: &mut Option<Vector3<f64>>,
                            h: f64|
     -> Result<Vector3<f64>> {
        arm.read(&mut states)
            .map_err(|e| anyhow!("arm read: {e}"))?;
        states.positions_into(&mut q).map_err(|e| anyhow!("{e}"))?;
        let tool = *forward_kinematics(&chain, &mut kin, &q);
        let v = prev.map_or(Vector3::zeros(), |p| (tool.translation - p) / h);
        *prev = Some(tool.translation);
        let mut w = world.lock().map_err(|_| anyhow!("world lock"))?;
        let f = w.contact(&tool.translation, &v);
        let ws = w.sensor_wrench(&tool, &f);
        *current.lock().map_err(|_| anyhow!("wrench lock"))? = ws;
        Ok(f)
    };
    let mut prev = None;
    sample_world(&mut arm, &mut prev, 1.0)?;
    let source = {
        let current = current.clone();
        move |_t: f64| current.lock().map(|w| *w).unwrap_or(Wrench::ZERO)
    };
    let mut sim_cfg = NetFtSimConfig::new("127.0.0.1:0".parse()?);
    sim_cfg.http_bind = Some("127.0.0.1:0".parse()?);
    sim_cfg.snr = f64::INFINITY;
    let sim =
        NetFtSimulator::spawn(sim_cfg, source).map_err(|e| anyhow!("Net F/T simulator: {e}"))?;
    let mut cfg = NetFtConfig::new(sim.addr());
    let http = sim
        .http_addr()
        .ok_or_else(|| anyhow!("no HTTP side channel"))?;
    cfg.side_channel = fmc_ati::netft::SideChannel::Http { port: http.port() };
    let netft = NetFt::connect(cfg).map_err(|e| anyhow!("Net F/T: {e}"))?;
    let mut ft = FtPipeline::new(PolledNetFt(netft));
    let tool0 = *forward_kinematics(&chain, &mut ChainData::new(&chain), &nominal_q());
    ft.processor_mut().set_spatial_transform(mount)?;
    ft.processor_mut().apply_transform(WrenchFrame::BaseAligned);
    ft.processor_mut().set_tool_orientation(tool0.rotation)?;
    ft.auto_bias(100).map_err(|e| anyhow!("auto-bias: {e}"))?;
    ft.processor_mut()
        .set_smoothing(Smoothing::MovingAverage { points: 16 })?;

    // The controller: the same one as the sim backend.
    let law = TaskLaw::new(task)?;
    let dt = 1.0 / task.rate_hz;
    let limits: Vec<(f64, f64)> = (0..chain.dof()).map(|i| chain.limits_of(i)).collect();
    let sup = Supervisor::new(SafetyLimits::thesis_defaults(limits))?;
    let mut ctl = PositionForceController::new(
        chain.clone(),
        law,
        Resolver::dls_default(chain.dof()),
        sup,
        dt,
    )?;
    let cycles = (task.duration * task.rate_hz).round() as u64;
    let pieces = (240.0 * dt).round().max(1.0) as usize;
    let h = dt / pieces as f64;
    let mut series = Vec::with_capacity(cycles as usize);
    let mut stop = None;
    for k in 0..cycles {
        let t = k as f64 * dt;
        if let Err(r) = ctl.step(&mut ft, &mut arm) {
            stop = Some(r);
            break;
        }
        let mut f = Vector3::zeros();
        for i in 0..pieces {
            arm.link_mut()
                .sleep(Duration::from_secs_f64(h))
                .map_err(|e| anyhow!("bus: {e}"))?;
            f = sample_world(&mut arm, &mut prev, h)?;
            if i + 1 < pieces {
                let _ = ft.read();
            }
        }
        let d = task.approach_direction;
        series.push((t, -f.dot(&d), ctl.law().reference_at(t)));
    }
    let law = ctl.law();
    let series: Vec<(f64, f64, f64)> = series
        .into_iter()
        .map(|(t, f, _)| (t, f, law.reference_at(t)))
        .collect();
    let constant = match task.reference {
        Profile::Constant { value } => Some(value.max(task.dead_band)),
        _ => None,
    };
    let period = match task.reference {
        Profile::RectifiedSine { period, .. } => Some(period),
        _ => None,
    };
    Ok(contact_metrics(
        &series,
        law.contact_time(),
        constant,
        period,
        dt,
        stop,
    ))
}
