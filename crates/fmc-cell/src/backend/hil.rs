//! The `hil` backend and the simulated world that moves with simulated PowerCube
//! modules.
//!
//! * **`hil` (simulated time).** The six simulated PowerCube modules of fmc-powercube on a
//!   virtual 1 Mbit/s CAN bus whose time is the cell's [`SimClock`], driven by the real
//!   [`PowerCubeChain`] over M5 frames; the Net F/T simulator of fmc-ati on the same
//!   clock, streaming RDT records to the real [`fmc_ati::NetFt`] driver through its
//!   in-process datagram link. The contact world (fmc-sim's [`World`]: planes with the
//!   series stiffness of eq. 3-9, tool weight, bias, seeded noise) follows the modules: at
//!   every instant of the sensor's stream period it is put at the modules' true joint
//!   angles and takes one sensor reading, which the Net F/T simulator sends in the record
//!   due at that time.
//!
//!   **Lock step, one thread.** The modules ([`SimArm::lock_step`]) and the world's
//!   sampler are devices the bus runs itself ([`fmc_can::BusDevice`]), in bus-time order:
//!   a module handles a frame the instant its last bit arrives, the sampler wakes at each
//!   stream instant — also those that fall inside the chain's exchange, while the control
//!   loop waits for replies. Everything runs on the control loop's thread, whose waits
//!   (on the chain's node and on the pacer node) are what move bus time, so the same seed
//!   gives the same frames at the same bus times, the same records and the same run, bit
//!   for bit, on an idle or a loaded machine. Nothing waits on the wall clock: a run is as
//!   fast as the CPU allows.
//! * **[`ModuleWorld`]** is that world, shared with the wall-clock server of
//!   [`crate::serve`] (`fmc sim cell`), where the Net F/T simulator asks for the wrench
//!   at the modules' positions of the moment.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use fmc_ati::{NetFtSimConfig, SimTimeNetFtSimulator};
use fmc_can::{BitRate, BusDevice, CanFilter, Outbox, VirtualBus, VirtualNode};
use fmc_devices::{AnyClock, CanFrame, Clock, ErrorType, Pacer, SimClock, Timestamp};
use fmc_kinematics::Chain;
use fmc_math::Wrench;
use fmc_math::nalgebra::Vector3;
use fmc_model::RobotModel;
use fmc_powercube::sim::{SharedModule, SimArm};
use fmc_powercube::{ChainConfig, PowerCubeChain};
use fmc_sim::{World, WorldConfig};

use super::Parts;
use super::sim::{planes, sensor_model, servo};
use crate::cell::{Backend, GroundTruth, SimWorld};
use crate::erased::{DeviceError, Erased};
use crate::error::{CellError, Unsupported};

/// The contact world of a simulated cell whose joints are simulated PowerCube modules: it
/// follows the modules' true angles ([`World::follow`]) and reads the simulated sensor
/// there.
#[derive(Clone)]
pub struct ModuleWorld {
    world: Arc<Mutex<World>>,
    modules: Vec<SharedModule>,
    q: Arc<Mutex<Vec<f64>>>,
    hands: Vec<fmc_sim::HandSpec>,
}

impl core::fmt::Debug for ModuleWorld {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("ModuleWorld").finish_non_exhaustive()
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl ModuleWorld {
    /// A world for `model` with the modules of `modules` as its joints (module `i + 1` is
    /// joint `i + 1`), starting at `q0`.
    ///
    /// # Errors
    /// [`CellError`] for an environment that does not load or a module count that does not
    /// match the robot.
    pub fn new(
        model: &RobotModel,
        chain: &Chain,
        arm: &SimArm,
        q0: &[f64],
        world: &SimWorld,
    ) -> Result<ModuleWorld, CellError> {
        let mut ids = arm.ids();
        ids.sort();
        let modules: Vec<SharedModule> = ids
            .iter()
            .filter_map(|id| arm.module(*id).cloned())
            .collect();
        if modules.len() != chain.dof() {
            return Err(Unsupported::ModuleCount {
                modules: modules.len(),
                joints: chain.dof(),
            }
            .into());
        }
        let w = World::new(
            Arc::new(chain.clone()),
            WorldConfig {
                q0: q0.to_vec(),
                fidelity: servo(),
                substep: 1e-3,
                contacts: planes(model, world)?,
                sensor: sensor_model(model, world.seed),
                faults: Default::default(),
            },
        )?;
        Ok(ModuleWorld {
            world: Arc::new(Mutex::new(w)),
            modules,
            q: Arc::new(Mutex::new(q0.to_vec())),
            hands: super::sim::hands(world),
        })
    }

    /// Moves the world to the modules' angles at bus time `t` and takes one sensor
    /// reading (sensor frame; a zero wrench if a sensor fault was scheduled, which this
    /// world never schedules).
    pub fn sample(&self, t: Timestamp) -> Wrench {
        let mut q = lock(&self.q);
        for (i, m) in self.modules.iter().enumerate() {
            let mut m = lock(m);
            m.advance_to(t);
            q[i] = m.position();
        }
        let mut w = lock(&self.world);
        if let Err(e) = w.follow(&q, t.as_secs_f64()) {
            tracing::warn!(error = %e, "the world cannot follow the modules");
        }
        w.sensor_reading().map(|s| s.wrench).unwrap_or(Wrench::ZERO)
    }
}

impl ModuleWorld {
    /// Injects a fault into simulated module `joint` (0-based); `false` if there is none.
    pub fn inject_module(&self, joint: usize, what: fmc_powercube::sim::Injection) -> bool {
        match self.modules.get(joint) {
            Some(m) => {
                lock(m).inject(what);
                true
            }
            None => false,
        }
    }

    /// Sets (or clears) an external force on the tool of the world.
    pub fn set_hand(&self, hand: Option<Box<dyn fmc_sim::ExternalForce>>) {
        lock(&self.world).set_hand(hand);
    }

    /// Removes every contact surface (the work piece taken away).
    pub fn clear_contacts(&self) {
        lock(&self.world).contacts_mut().clear();
    }
}

impl GroundTruth for ModuleWorld {
    fn contact_force(&self) -> Vector3<f64> {
        lock(&self.world).contact_force()
    }
    fn tool_position(&self) -> Vector3<f64> {
        lock(&self.world).tool_pose().translation
    }
    fn begin_run(&mut self) {
        super::sim::start_hands(&mut lock(&self.world), &self.hands);
    }
}

/// Readings of the world at the stream instants ([`Sampler`]), for the Net F/T simulator:
/// the record due at time t carries the reading nearest to t.
#[derive(Debug, Default)]
struct Readings {
    queue: VecDeque<(Timestamp, Wrench)>,
}

impl Readings {
    const LEN: usize = 64;

    fn push(&mut self, t: Timestamp, w: Wrench) {
        if self.queue.len() == Self::LEN {
            self.queue.pop_front();
        }
        self.queue.push_back((t, w));
    }

    fn at(&self, t: Timestamp) -> Wrench {
        self.queue
            .iter()
            .min_by_key(|(ts, _)| ts.as_nanos().abs_diff(t.as_nanos()))
            .map_or(Wrench::ZERO, |(_, w)| *w)
    }
}

/// The world's sampler, run by the bus ([`BusDevice`]): at each stream instant
/// `origin + k · period` it puts the world at the modules' angles and queues the reading
/// for the Net F/T simulator. It receives no frames and sends none.
struct Sampler {
    world: ModuleWorld,
    readings: Arc<Mutex<Readings>>,
    period_ns: f64,
    origin: Timestamp,
    next: u64,
}

impl Sampler {
    /// Stream instant `k`.
    fn instant(&self, k: u64) -> Timestamp {
        self.origin + Duration::from_nanos((k as f64 * self.period_ns) as u64)
    }
}

impl BusDevice for Sampler {
    fn on_frame(&mut self, _: Timestamp, _: &CanFrame, _: &mut Outbox<'_>) {}

    fn next_wake(&self) -> Option<Timestamp> {
        Some(self.instant(self.next))
    }

    fn on_wake(&mut self, now: Timestamp, _: &mut Outbox<'_>) {
        // Every instant due by now, each at its own time (the bus wakes the sampler at
        // each one, so this is one).
        while self.instant(self.next) <= now {
            let ts = self.instant(self.next);
            let w = self.world.sample(ts);
            lock(&self.readings).push(ts, w);
            self.next += 1;
        }
    }
}

/// The `hil` pacer: waits on a bus node in bus time (the bus runs the modules and the
/// world's sampler meanwhile).
struct HilPacer {
    node: VirtualNode,
}

impl Clock for HilPacer {
    fn now(&self) -> Timestamp {
        self.node.now()
    }
}

impl ErrorType for HilPacer {
    type Error = DeviceError;
}

impl Pacer for HilPacer {
    fn wait_until(&mut self, deadline: Timestamp) -> Result<(), DeviceError> {
        self.node.wait_until(deadline).map_err(DeviceError::new)
    }
}

/// Injects `fault` into the simulated devices of a cell of simulated PowerCube modules and
/// a Net F/T simulator (the `hil` backend, and the served cell of [`crate::serve`]): the
/// box's fault handle, the world, the modules (module `wrist + 1`), the bus. `false` if
/// these devices cannot have it.
pub(crate) fn inject(
    fault: crate::cell::InjectedFault,
    faults: &fmc_ati::sim::WireFaults,
    mw: &ModuleWorld,
    bus: &VirtualBus,
    wrist: usize,
) -> bool {
    use crate::cell::InjectedFault as F;
    use fmc_powercube::sim::Injection;
    match fault {
        // The box stops sending: the driver times out, as a stalled stream.
        F::SensorStale => faults.stall(Duration::from_secs(3600)),
        // Every datagram from now on (the driver's limit of undecodable datagrams in a
        // row makes it an error).
        F::SensorGarbled => faults.garble_next(u32::MAX / 2),
        // The Net F/T's status word bit 20 without saturation: an A/D error.
        F::SensorFault => faults.status_next(1, 1 << 20),
        F::SensorSaturated => mw.set_hand(Some(Box::new(super::overload))),
        F::ModuleFault => return mw.inject_module(wrist, Injection::OverTemperature),
        F::Brake => return mw.inject_module(wrist, Injection::Jam(true)),
        F::Watchdog => return mw.inject_module(wrist, Injection::WatchdogTimeout),
        F::DroppedFrames => return mw.inject_module(wrist, Injection::LoseReplies(3)),
        F::ContactLost => mw.clear_contacts(),
        // Identifier 0 wins every arbitration; 8 data bytes, the longest frame.
        F::BusFlood => match fmc_devices::CanId::new(0)
            .and_then(|id| fmc_devices::CanFrame::new(id, &[0; 8]))
        {
            Ok(frame) => bus.flood(frame, None),
            Err(_) => return false,
        },
        // RDT records are integer counts: a NaN cannot cross the wire.
        _ => return false,
    }
    true
}

/// Builds the `hil` backend.
pub(crate) fn build(
    model: &RobotModel,
    chain: &Chain,
    start_q: &[f64],
    rate_hz: f64,
    world: &SimWorld,
) -> Result<Parts, CellError> {
    let clock = SimClock::new();
    // The Net F/T first: its stream is started (the driver's handshake waits for the
    // first record, moving the clock by one record period) before any other participant
    // shares the clock, so that afterwards only the bus moves simulated time. The world's
    // readings reach the records through `readings`, filled by the sampler.
    let readings = Arc::new(Mutex::new(Readings::default()));
    // The world's sensor model adds the noise and the bias.
    let cfg = NetFtSimConfig {
        rate_hz: rate_hz.round().clamp(1.0, 7000.0) as u32,
        snr: f64::INFINITY,
        ..NetFtSimConfig::default()
    };
    let source = {
        let readings = readings.clone();
        move |t: f64| {
            let t = Timestamp::from_secs_f64(t).unwrap_or(Timestamp::ZERO);
            lock(&readings).at(t)
        }
    };
    let box_ = SimTimeNetFtSimulator::new(cfg, clock.clone(), source)
        .map_err(|e| CellError::device("the Net F/T simulator", e))?;
    let mut driver = box_
        .connect(box_.driver_config())
        .map_err(|e| CellError::device("the Net F/T driver", e))?;
    driver
        .start_realtime(0)
        .map_err(|e| CellError::device("starting the Net F/T stream", e))?;
    let bus = VirtualBus::simulated(BitRate::M1, clock.clone());
    let modules = SimArm::thesis_specs()
        .and_then(|specs| SimArm::lock_step(&bus, specs))
        .map_err(|e| CellError::device("starting the simulated modules", e))?;
    let mut arm = PowerCubeChain::discover(bus.node(), ChainConfig::default())
        .map_err(|e| CellError::device("PowerCube chain", e))?;
    arm.home_all(Duration::from_secs(60))
        .map_err(|e| CellError::device("homing", e))?;
    let mw = ModuleWorld::new(model, chain, &modules, start_q, world)?;
    let origin = bus.now();
    // The world starts where the modules are.
    let w0 = mw.sample(origin);
    lock(&readings).push(origin, w0);
    let sampler = bus.device(
        &[CanFilter::NONE],
        Sampler {
            world: mw.clone(),
            readings,
            period_ns: 1e9 / f64::from(cfg.rate_hz),
            origin,
            next: 1,
        },
    );
    let pacer = HilPacer { node: bus.pacer() };
    let inject = {
        let faults = box_.faults();
        let mw = mw.clone();
        let bus = bus.clone();
        let wrist = chain.dof().saturating_sub(1).min(2);
        Box::new(move |f| inject(f, &faults, &mw, &bus, wrist)) as super::Injector
    };
    Ok(Parts {
        backend: Backend::Hil,
        sensor: Box::new(Erased(driver)),
        arm: crate::backend::CellArm::Any(Box::new(Erased(arm))),
        pacer: Box::new(pacer),
        clock: AnyClock::Sim(clock),
        truth: Some(Box::new(mw)),
        // Dropped after the arm and the sensor (fields drop in order): the driver says
        // goodbye to modules that still run.
        keep: vec![
            Box::new(box_),
            Box::new(sampler),
            Box::new(modules),
            Box::new(bus),
        ],
        inject: Some(inject),
    })
}
