//! The `sim` backend: fmc-sim's plant (position servo or rigid body) and simulated
//! sensor, on the world's simulated clock, with the sensor streaming at its rate while the
//! pacer advances the world.

use std::time::Duration;

use fmc_devices::{AnyClock, Clock, ErrorType, Pacer, Timestamp};
use fmc_kinematics::Chain;
use fmc_math::Pose;
use fmc_math::nalgebra::Vector3;
use fmc_model::RobotModel;
use fmc_sim::{Fidelity, SensorModel, ServoParams, SimError, Testbed, World, WorldConfig};

use super::Parts;
use crate::cell::{Backend, GroundTruth, SimWorld};
use crate::erased::Erased;
use crate::error::CellError;

/// Advances a simulated world to each deadline, taking one streamed sensor reading at
/// every multiple of the stream period on the way (reading `n` at `round(n / rate)` s of
/// the world's clock, so a control period that is a multiple of the stream period
/// always ends on a reading).
#[derive(Debug)]
pub struct PlantPacer {
    bed: Testbed,
    rate_hz: f64,
    origin: Timestamp,
    next: u64,
}

impl PlantPacer {
    /// A pacer over `bed` streaming at `rate_hz` (> 0) from the world's time now.
    pub fn new(bed: Testbed, rate_hz: f64) -> PlantPacer {
        let origin = bed.now();
        PlantPacer {
            bed,
            rate_hz,
            origin,
            next: 1,
        }
    }

    fn sample_time(&self, n: u64) -> Timestamp {
        self.origin + Duration::from_nanos((n as f64 / self.rate_hz * 1e9).round() as u64)
    }

    fn advance_to(&mut self, t: Timestamp) -> Result<(), SimError> {
        let ahead = t - self.bed.now();
        if ahead > Duration::from_micros(1) {
            self.bed.advance(ahead.as_secs_f64())?;
        }
        Ok(())
    }
}

impl Clock for PlantPacer {
    fn now(&self) -> Timestamp {
        self.bed.now()
    }
}

impl ErrorType for PlantPacer {
    type Error = SimError;
}

impl Pacer for PlantPacer {
    fn wait_until(&mut self, deadline: Timestamp) -> Result<(), SimError> {
        loop {
            let ts = self.sample_time(self.next);
            if ts > deadline {
                break;
            }
            self.advance_to(ts)?;
            self.bed.world.borrow_mut().stream_sample();
            self.next += 1;
        }
        self.advance_to(deadline)
    }
}

/// The true state of a simulated world, its hand pushes, and the world time at which the
/// run began, s.
struct WorldTruth(Testbed, Vec<fmc_sim::HandSpec>, f64);

impl GroundTruth for WorldTruth {
    fn contact_force(&self) -> Vector3<f64> {
        self.0.world.borrow().contact_force()
    }
    fn tool_position(&self) -> Vector3<f64> {
        self.0.world.borrow().tool_pose().translation
    }
    fn begin_run(&mut self) {
        let mut w = self.0.world.borrow_mut();
        self.2 = w.time();
        start_hands(&mut w, &self.1);
    }
    fn hand_wrench(&self) -> fmc_math::nalgebra::Vector6<f64> {
        self.0.world.borrow().hand_wrench()
    }
    fn set_hand(&mut self, hand: Option<crate::observe::HandPush>) -> bool {
        let t0 = self.2;
        self.0.world.borrow_mut().set_hand(hand.map(|mut f| {
            Box::new(move |t: f64, p: &Pose| f(t - t0, p)) as Box<dyn fmc_sim::ExternalForce>
        }));
        true
    }
}

/// Starts the environment's hand pushes in `world`, timed from its time now (the pushes
/// were checked when the environment file was read).
pub(crate) fn start_hands(world: &mut World, hands: &[fmc_sim::HandSpec]) {
    if hands.is_empty() {
        return;
    }
    match fmc_sim::HandPushes::new(hands.to_vec(), world.time()) {
        Ok(h) => world.set_hand(Some(Box::new(h))),
        Err(e) => tracing::warn!(error = %e, "hand pushes refused"),
    }
}

/// The hand pushes of a simulated world's environment.
pub(crate) fn hands(world: &SimWorld) -> Vec<fmc_sim::HandSpec> {
    world
        .environment
        .as_ref()
        .map_or_else(Vec::new, |e| e.hand.clone())
}

/// The contact planes of an environment for this robot (the sensor's series stiffness,
/// eq. 3-9, from the robot file).
pub(crate) fn planes(
    model: &RobotModel,
    world: &SimWorld,
) -> Result<Vec<fmc_sim::ContactPlane>, CellError> {
    let k_sensor = model
        .ft_sensor
        .as_ref()
        .and_then(|s| s.stiffness)
        .map_or(f64::INFINITY, |k| k[2]);
    Ok(match &world.environment {
        Some(e) => e.planes(k_sensor)?,
        None => Vec::new(),
    })
}

/// The simulated sensor of the thesis's testbed for this robot.
/// The sensor saturates at the robot file's `[ft_sensor] capacity` (none given: never).
pub(crate) fn sensor_model(model: &RobotModel, seed: u64) -> SensorModel {
    let mount = model
        .ft_sensor
        .as_ref()
        .map_or(Pose::IDENTITY, |s| s.tool_from_sensor);
    let s = SensorModel::thesis(mount, seed);
    match model.ft_sensor.as_ref().and_then(|s| s.capacity) {
        Some(c) => s.with_capacity(c.transverse_force, c.axial_force, c.torque),
        None => s,
    }
}

/// The fault injector of a simulated world (the faults fmc-sim models).
pub(crate) fn injector(bed: Testbed) -> super::Injector {
    use crate::cell::InjectedFault as F;
    Box::new(move |f| {
        let mut w = bed.world.borrow_mut();
        let mut faults = w.faults();
        let next = w.sensor_reads() + 1;
        let arm_next = w.arm_reads() + 1;
        match f {
            F::SensorStale => faults.sensor_stale_from = Some(next),
            F::SensorGarbled => faults.sensor_garbled_from = Some(next),
            F::SensorNan => faults.sensor_nan_at = Some(next),
            F::SensorSaturated => {
                w.set_hand(Some(Box::new(super::overload)));
                return true;
            }
            F::ModuleFault | F::Watchdog => faults.arm_fault_from = Some(arm_next),
            F::ContactLost => {
                w.contacts_mut().clear();
                return true;
            }
            _ => return false,
        }
        w.set_faults(faults);
        true
    })
}

/// Builds the `sim` backend.
pub(crate) fn build(
    model: &RobotModel,
    chain: &Chain,
    start_q: &[f64],
    fidelity: Fidelity,
    rate_hz: f64,
    world: &SimWorld,
) -> Result<Parts, CellError> {
    let w = World::new(
        std::sync::Arc::new(chain.clone()),
        WorldConfig {
            q0: start_q.to_vec(),
            fidelity,
            substep: 1e-3,
            contacts: planes(model, world)?,
            sensor: sensor_model(model, world.seed),
            faults: Default::default(),
        },
    )?;
    let bed = Testbed::new(w);
    let clock = AnyClock::Sim(bed.clock());
    let inject = Some(injector(bed.clone()));
    Ok(Parts {
        backend: Backend::Sim,
        sensor: Box::new(Erased(bed.sensor())),
        arm: crate::backend::CellArm::Any(Box::new(Erased(bed.arm()))),
        pacer: Box::new(Erased(PlantPacer::new(bed.clone(), rate_hz))),
        clock,
        truth: Some(Box::new(WorldTruth(bed, hands(world), 0.0))),
        keep: Vec::new(),
        inject,
    })
}

/// The plant fidelity of a cell's arm.
pub(crate) fn servo() -> Fidelity {
    Fidelity::PositionServo(ServoParams::default())
}
