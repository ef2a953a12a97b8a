//! Running simulated modules on a bus: [`SimRunner`] serves modules on any
//! [`CanBus`] + [`Clock`] (a virtual-bus node, a socketcand client, a SocketCAN
//! socket) in a thread; [`SimArm`] puts one module per node on a [`VirtualBus`], each in
//! a thread of its own ([`SimArm::spawn`]) or run by the bus in lock step with bus time
//! ([`SimArm::lock_step`], no thread: the same frames at the same times under any load);
//! [`open_bus`] opens a [`BusSpec`] with the simulated arm a `sim[:N]` spec asks for.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::Duration;

use fmc_devices::{CanBus, CanFrame, Clock, Error, ErrorKind, Timestamp};
use thiserror::Error;

use super::module::{Injection, SimModule};
use super::spec::{ModuleSpec, SpecError};
use crate::bus::{AnyBus, BusDevice, BusSpec, DeviceHandle, OpenError, Outbox, VirtualBus};
use crate::codec::ModuleId;

/// How long a runner waits for a frame before it advances its modules anyway (bus time);
/// it wakes earlier for a module's comm-watchdog deadline
/// ([`SimModule::watchdog_deadline`]), so an expired watchdog stops the joint on time.
pub const IDLE_TICK: Duration = Duration::from_millis(10);

/// How far past a comm-watchdog deadline a module is woken: the module's test is
/// `elapsed > timeout`.
const WATCHDOG_MARGIN: Duration = Duration::from_micros(300);

/// How long to wait for the next frame: [`IDLE_TICK`], or until just past the earliest
/// watchdog deadline if that comes sooner.
fn next_wait(modules: &[SharedModule], now: Timestamp) -> Duration {
    let mut wait = IDLE_TICK;
    for m in modules {
        if let Some(d) = lock(m).watchdog_deadline() {
            let due = d.saturating_duration_since(now) + WATCHDOG_MARGIN;
            wait = wait.min(due);
        }
    }
    wait
}

/// A simulated module shared between its runner thread and the test or tool that
/// inspects it or injects faults.
pub type SharedModule = Arc<Mutex<SimModule>>;

/// A simulator could not be started.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum SimulatorError {
    /// A module specification is invalid.
    #[error(transparent)]
    Spec(#[from] SpecError),
    /// The thread could not be started.
    #[error("simulator thread: {0}")]
    Thread(#[from] std::io::Error),
    /// Two modules with one address.
    #[error("{0} appears twice")]
    DuplicateId(ModuleId),
    /// More simulated modules than the M5 protocol has addresses.
    #[error("{0} simulated modules asked for; the bus has addresses 1..=31")]
    TooManyModules(usize),
    /// The bus of a spec could not be opened.
    #[error(transparent)]
    Open(#[from] OpenError),
    /// A module of a served arm stopped serving ([`SimArm::serve_until`]).
    #[error("a simulated module stopped")]
    Stopped,
}

impl Error for SimulatorError {
    fn kind(&self) -> ErrorKind {
        match self {
            SimulatorError::Open(e) => e.kind(),
            SimulatorError::Stopped => ErrorKind::Disconnected,
            _ => ErrorKind::Configuration,
        }
    }
}

/// Simulated modules a plain `sim` spec puts on the bus: the thesis's six-module arm.
pub const DEFAULT_SIM_MODULES: usize = 6;

/// Opens the bus a spec names ([`BusSpec::open`]) and, for `sim[:N]`, starts `N`
/// simulated modules on it ([`SimArm::first_n`]: the thesis's arm for the first six;
/// [`DEFAULT_SIM_MODULES`] for plain `sim`). Keep the returned arm alive while the bus is
/// used: its modules answer only while it exists.
///
/// ```
/// use fmc_powercube::bus::BusSpec;
/// use fmc_powercube::link::{M5Link, SCAN_TIMEOUT};
/// use fmc_powercube::sim::open_bus;
///
/// let (bus, arm) = open_bus(&"sim:3".parse::<BusSpec>()?)?;
/// assert_eq!(arm.as_ref().map(|a| a.ids().len()), Some(3));
/// let found = M5Link::new(bus).scan(SCAN_TIMEOUT)?;
/// assert_eq!(found.len(), 3);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// [`SimulatorError::Open`] if the bus cannot be opened, [`SimulatorError::TooManyModules`] for
/// `sim:N` with `N > 31`, or the modules' start-up errors.
pub fn open_bus(spec: &BusSpec) -> Result<(AnyBus, Option<SimArm>), SimulatorError> {
    let n = match spec {
        BusSpec::Sim { devices } => Some(devices.unwrap_or(DEFAULT_SIM_MODULES)),
        _ => None,
    };
    if let Some(n) = n
        && n > 31
    {
        return Err(SimulatorError::TooManyModules(n));
    }
    let bus = spec.open()?;
    let arm = match (n, bus.virtual_bus()) {
        (Some(n), Some(vb)) => Some(SimArm::first_n(&vb, n)?),
        _ => None,
    };
    Ok((bus, arm))
}

fn lock(m: &SharedModule) -> MutexGuard<'_, SimModule> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// Modules served on one bus endpoint by one thread, until dropped.
pub struct SimRunner {
    stop: Arc<AtomicBool>,
    closer: Option<Box<dyn Fn() + Send>>,
    thread: Option<JoinHandle<()>>,
    modules: Vec<SharedModule>,
}

impl core::fmt::Debug for SimRunner {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("SimRunner")
            .field("modules", &self.modules.len())
            .finish_non_exhaustive()
    }
}

impl SimRunner {
    /// Serves `modules` on `bus` in a new thread. `closer` (if given) interrupts a
    /// blocked `recv` when the runner is dropped (needed for a clocked node on a
    /// simulated bus, whose timeouts pass in bus time).
    ///
    /// # Errors
    /// The thread could not be started.
    pub fn spawn<B>(
        mut bus: B,
        modules: Vec<SimModule>,
        closer: Option<Box<dyn Fn() + Send>>,
    ) -> Result<SimRunner, SimulatorError>
    where
        B: CanBus + Clock + Send + 'static,
    {
        let modules: Vec<SharedModule> = modules
            .into_iter()
            .map(|m| Arc::new(Mutex::new(m)))
            .collect();
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let modules = modules.clone();
            let stop = Arc::clone(&stop);
            std::thread::Builder::new()
                .name("powercube-sim".into())
                .spawn(move || serve(&mut bus, &modules, &stop))?
        };
        Ok(SimRunner {
            stop,
            closer,
            thread: Some(thread),
            modules,
        })
    }

    /// The served modules.
    pub fn modules(&self) -> &[SharedModule] {
        &self.modules
    }

    /// Whether the thread is still serving.
    pub fn is_running(&self) -> bool {
        self.thread.as_ref().is_some_and(|t| !t.is_finished())
    }
}

fn serve<B: CanBus + Clock>(bus: &mut B, modules: &[SharedModule], stop: &AtomicBool) {
    let mut replies = Vec::with_capacity(modules.len());
    while !stop.load(Ordering::SeqCst) {
        let wait = next_wait(modules, bus.now());
        match bus.recv(wait) {
            Ok(Some(frame)) => {
                let now = bus.now();
                replies.clear();
                for m in modules {
                    if let Some(r) = lock(m).handle(now, &frame) {
                        replies.push(r);
                    }
                }
                for r in &replies {
                    if let Err(e) = bus.send(r) {
                        tracing::warn!(error = %e, "simulated module could not reply");
                    }
                }
            }
            Ok(None) => {
                let now = bus.now();
                for m in modules {
                    lock(m).advance_to(now);
                }
            }
            Err(e) if e.kind() == ErrorKind::Disconnected => break,
            Err(e) => {
                tracing::warn!(error = %e, "simulator bus error");
                std::thread::sleep(Duration::from_millis(1));
            }
        }
    }
}

impl Drop for SimRunner {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(c) = &self.closer {
            c();
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// One simulated module run by a [`VirtualBus`] itself ([`BusDevice`]): it handles each
/// frame at the instant its last bit arrives and queues the reply then; it is woken just
/// past its comm-watchdog deadline, so an expired watchdog stops the joint on time on a
/// quiet bus (between frames the plant is advanced when asked: a frame, a wake-up, or
/// whoever holds the [`SharedModule`]).
struct ModuleDevice {
    module: SharedModule,
}

impl BusDevice for ModuleDevice {
    fn on_frame(&mut self, now: Timestamp, frame: &CanFrame, out: &mut Outbox<'_>) {
        let reply = lock(&self.module).handle(now, frame);
        if let Some(r) = reply
            && let Err(e) = out.send(&r)
        {
            tracing::warn!(error = %e, "simulated module could not reply");
        }
    }

    fn next_wake(&self) -> Option<Timestamp> {
        lock(&self.module)
            .watchdog_deadline()
            .map(|d| d + WATCHDOG_MARGIN)
    }

    fn on_wake(&mut self, now: Timestamp, _: &mut Outbox<'_>) {
        lock(&self.module).advance_to(now);
    }
}

/// How a [`SimArm`] serves one module.
enum Member {
    /// A node and a thread of its own.
    Thread(SimRunner),
    /// Run by the bus ([`ModuleDevice`]).
    Device(SharedModule, DeviceHandle),
}

impl core::fmt::Debug for Member {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Member::Thread(r) => r.fmt(f),
            Member::Device(_, d) => d.fmt(f),
        }
    }
}

/// Simulated modules on a [`VirtualBus`], one bus node per module (so their replies
/// arbitrate as separate CAN nodes do): each served by a thread of its own
/// ([`SimArm::spawn`], for any bus and any clock), or run by the bus in lock step with bus
/// time ([`SimArm::lock_step`], for a simulated bus whose results must not depend on
/// scheduling).
///
/// ```
/// use fmc_powercube::bus::{BitRate, ClockMode, VirtualBus};
/// use fmc_powercube::sim::SimArm;
/// let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
/// let arm = SimArm::thesis(&bus)?; // ids 1..=6: PR 110 ×2, PR 090 ×2, PW 090 ×2
/// assert_eq!(arm.ids().len(), 6);
/// # Ok::<(), fmc_powercube::sim::SimulatorError>(())
/// ```
#[derive(Debug)]
pub struct SimArm {
    runners: Vec<(ModuleId, Member)>,
}

impl SimArm {
    /// Modules `(id, spec)` on `bus`, each served by a thread of its own on a node of its
    /// own.
    ///
    /// # Errors
    /// [`SimulatorError`] for an invalid spec, a duplicate id, or a thread that cannot start.
    pub fn spawn(
        bus: &VirtualBus,
        modules: Vec<(ModuleId, ModuleSpec)>,
    ) -> Result<SimArm, SimulatorError> {
        SimArm::make(modules, |m| {
            let node = bus.node();
            let closer = node.closer();
            let r = SimRunner::spawn(node, vec![m], Some(Box::new(move || closer.close())))?;
            Ok(Member::Thread(r))
        })
    }

    /// Modules `(id, spec)` on `bus`, run by the bus itself in lock step with bus time
    /// ([`VirtualBus::device`]): no threads, each module handles a frame at the instant
    /// its last bit arrives (on the thread that moved bus time there) and its reply
    /// arbitrates at once. On a simulated bus the same requests give the same replies at
    /// the same bus times, bit for bit, on an idle or a loaded machine. Bus time moves
    /// only while the host waits on a clocked node ([`VirtualBus::node`]), so a host on an
    /// unclocked node needs [`SimArm::spawn`].
    ///
    /// ```
    /// use std::time::Duration;
    /// use fmc_powercube::bus::{BitRate, ClockMode, VirtualBus};
    /// use fmc_powercube::link::M5Link;
    /// use fmc_powercube::sim::SimArm;
    ///
    /// let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
    /// let arm = SimArm::lock_step(&bus, SimArm::thesis_specs()?)?;
    /// let found = M5Link::new(bus.node()).scan(Duration::from_millis(5))?;
    /// assert_eq!(found.len(), 6);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    ///
    /// # Errors
    /// [`SimulatorError`] for an invalid spec or a duplicate id.
    pub fn lock_step(
        bus: &VirtualBus,
        modules: Vec<(ModuleId, ModuleSpec)>,
    ) -> Result<SimArm, SimulatorError> {
        SimArm::make(modules, |m| {
            let module: SharedModule = Arc::new(Mutex::new(m));
            let device = bus.device(
                &[],
                ModuleDevice {
                    module: Arc::clone(&module),
                },
            );
            Ok(Member::Device(module, device))
        })
    }

    fn make(
        modules: Vec<(ModuleId, ModuleSpec)>,
        mut serve: impl FnMut(SimModule) -> Result<Member, SimulatorError>,
    ) -> Result<SimArm, SimulatorError> {
        let mut runners: Vec<(ModuleId, Member)> = Vec::with_capacity(modules.len());
        for (id, spec) in modules {
            if runners.iter().any(|(i, _)| *i == id) {
                return Err(SimulatorError::DuplicateId(id));
            }
            let m = SimModule::new(id, spec)?;
            runners.push((id, serve(m)?));
        }
        Ok(SimArm { runners })
    }

    /// The thesis's arm (section 3.1.1) at addresses 1..=6: PR 110, PR 110, PR 090,
    /// PR 090, PW 090 (two axes).
    ///
    /// # Errors
    /// [`SimulatorError`].
    pub fn thesis(bus: &VirtualBus) -> Result<SimArm, SimulatorError> {
        SimArm::first_n(bus, 6)
    }

    /// `n` modules (1..=31) at addresses 1..=n: the thesis's arm for the first six, PR 090
    /// modules beyond.
    ///
    /// # Errors
    /// [`SimulatorError`].
    pub fn first_n(bus: &VirtualBus, n: usize) -> Result<SimArm, SimulatorError> {
        SimArm::spawn(bus, SimArm::first_n_specs(n)?)
    }

    /// The modules of [`SimArm::thesis`], for [`SimArm::spawn`] or [`SimArm::lock_step`].
    ///
    /// # Errors
    /// [`SimulatorError`].
    pub fn thesis_specs() -> Result<Vec<(ModuleId, ModuleSpec)>, SimulatorError> {
        SimArm::first_n_specs(6)
    }

    /// The modules of [`SimArm::first_n`].
    fn first_n_specs(n: usize) -> Result<Vec<(ModuleId, ModuleSpec)>, SimulatorError> {
        let arm = ModuleSpec::thesis_arm()?;
        let mut modules = Vec::with_capacity(n);
        for (k, id) in ModuleId::all().take(n.min(31)).enumerate() {
            let spec = match arm.get(k) {
                Some(s) => s.clone(),
                None => ModuleSpec::pr090()?,
            };
            modules.push((id, spec));
        }
        Ok(modules)
    }

    /// The addresses, in order.
    pub fn ids(&self) -> Vec<ModuleId> {
        self.runners.iter().map(|(i, _)| *i).collect()
    }

    /// The module at `id`.
    pub fn module(&self, id: ModuleId) -> Option<&SharedModule> {
        self.runners
            .iter()
            .find(|(i, _)| *i == id)
            .and_then(|(_, r)| match r {
                Member::Thread(r) => r.modules().first(),
                Member::Device(m, _) => Some(m),
            })
    }

    /// Runs `f` on the module at `id` (locked).
    pub fn with_module<R>(&self, id: ModuleId, f: impl FnOnce(&mut SimModule) -> R) -> Option<R> {
        self.module(id).map(|m| f(&mut lock(m)))
    }

    /// Injects a fault into module `id`; `false` if there is no such module.
    pub fn inject(&self, id: ModuleId, what: Injection) -> bool {
        self.with_module(id, |m| m.inject(what)).is_some()
    }

    /// Hangs the current–torque rig of thesis section 3.1.1.1 on module `id`: the bar
    /// and weight of `moment` N·m with the vertical at `vertical_at`
    /// ([`Injection::GravityLoad`]), and its angle read with a reading error of
    /// `angle_noise_rad` seeded by `seed` ([`Injection::AngleNoise`]; 0: exact); `false`
    /// if there is no such module.
    pub fn hang_bar(
        &self,
        id: ModuleId,
        moment: f64,
        vertical_at: f64,
        angle_noise_rad: f64,
        seed: u64,
    ) -> bool {
        let load = Injection::GravityLoad {
            moment,
            vertical_at,
        };
        let noise = Injection::AngleNoise {
            sigma_rad: angle_noise_rad,
            seed,
        };
        self.inject(id, load) && self.inject(id, noise)
    }

    /// Whether every module thread is still serving (a module run by the bus always is).
    pub fn is_running(&self) -> bool {
        self.runners.iter().all(|(_, r)| match r {
            Member::Thread(r) => r.is_running(),
            Member::Device(..) => true,
        })
    }

    /// Keeps serving until `end` (wall time; `None`: until the process ends), checking
    /// every 50 ms that every module still serves ([`SimArm::is_running`]).
    ///
    /// # Errors
    /// [`SimulatorError::Stopped`] when a module stops serving.
    pub fn serve_until(&self, end: Option<std::time::Instant>) -> Result<(), SimulatorError> {
        while end.is_none_or(|e| std::time::Instant::now() < e) {
            if !self.is_running() {
                return Err(SimulatorError::Stopped);
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        Ok(())
    }
}

#[cfg(test)]
mod serve_tests {
    use super::*;
    use crate::bus::{BitRate, ClockMode};

    #[test]
    fn a_running_arm_serves_until_the_end_it_is_given() {
        let bus = VirtualBus::new(BitRate::M1, ClockMode::Paced);
        let arm = SimArm::first_n(&bus, 2).expect("arm");
        let t0 = std::time::Instant::now();
        let end = t0 + Duration::from_millis(120);
        arm.serve_until(Some(end)).expect("served");
        assert!(std::time::Instant::now() >= end);
        assert_eq!(SimulatorError::Stopped.kind(), ErrorKind::Disconnected);
    }
}
