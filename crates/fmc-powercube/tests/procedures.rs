//! The library's motion procedures (`fmc_powercube::procedure`) and the motion guard as a
//! `JointModule` / `Arm`, driver ↔ simulated modules on the virtual bus in simulated
//! time: target selection, guarded homing, a waited and an unwaited move, a held
//! velocity and current, each stopped by a stop signal as SIGINT / SIGTERM would, and a
//! guarded module or chain driven through the device traits with its watchdog fed.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::time::Duration;

use fmc_devices::{Arm, JointCommand, JointCommands, JointModule, JointStates};
use fmc_powercube::bus::{BitRate, ClockMode, VirtualBus, VirtualNode};
use fmc_powercube::codec::{ModuleId, ParamId, ParamValue};
use fmc_powercube::guard::MotionGuard;
use fmc_powercube::procedure::{
    self, Ended, GuardedError, HoldEnd, MoveEnd, MoveSpec, Profile, Run, Setpoint, TargetScan,
};
use fmc_powercube::sim::SimArm;
use fmc_powercube::{
    ChainConfig, ConfigWord, CubeState, ModuleConfig, PowerCube, PowerCubeChain, PowerCubeError,
};
use fmc_rt::{StopCause, StopSignal};

fn id(n: u8) -> ModuleId {
    ModuleId::new(n).unwrap()
}

fn arm(n: usize) -> (VirtualBus, SimArm) {
    let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
    let sim = SimArm::first_n(&bus, n).unwrap();
    (bus, sim)
}

fn open(bus: &VirtualBus, n: u8) -> PowerCube<VirtualNode> {
    PowerCube::open(bus.node(), id(n), ModuleConfig::default()).unwrap()
}

fn sim_state(sim: &SimArm, n: u8) -> (f64, f64, CubeState) {
    sim.with_module(id(n), |s| (s.position(), s.velocity(), s.state()))
        .unwrap()
}

fn watchdog_on(m: &mut PowerCube<VirtualNode>) -> bool {
    match m.get_param(ParamId::Config).unwrap() {
        ParamValue::U32(c) => ConfigWord(c).contains(ConfigWord::WATCHDOG_ENABLE),
        v => panic!("{v:?}"),
    }
}

#[test]
fn targets_are_the_given_id_or_every_module_a_trusted_scan_finds() {
    let (bus, _sim) = arm(3);
    let mut node = bus.node();
    let all = procedure::select_targets(&mut node, None, TargetScan::default()).unwrap();
    assert_eq!(all, vec![id(1), id(2), id(3)]);
    let one = procedure::select_targets(&mut node, Some(id(2)), TargetScan::default()).unwrap();
    assert_eq!(one, vec![id(2)]);
    let scan = TargetScan {
        expect: Some(4),
        ..TargetScan::default()
    };
    let e = procedure::select_targets(&mut node, None, scan).unwrap_err();
    assert!(
        matches!(&e, PowerCubeError::ScanUntrusted(p) if p.contains("3 module(s) answered, 4 expected")),
        "{e}"
    );
    let empty = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
    let e = procedure::select_targets(empty.node(), None, TargetScan::default()).unwrap_err();
    assert!(matches!(e, PowerCubeError::NoModules), "{e}");
}

#[test]
fn homing_under_the_guard_ends_homed_with_the_watchdog_off() {
    let (bus, sim) = arm(1);
    let stop = StopSignal::new();
    match procedure::home_module(open(&bus, 1), Duration::from_secs(60), &stop).unwrap() {
        Ended::Done(s) => assert!(s.state.contains(CubeState::HOME_OK), "{}", s.state),
        e => panic!("{e:?}"),
    }
    let (_, v, s) = sim_state(&sim, 1);
    assert!(s.contains(CubeState::HOME_OK) && v.abs() < 1e-3, "{s} {v}");
    assert!(!watchdog_on(&mut open(&bus, 1)));
    // Too short a wait is an error naming the module, and the module is halted.
    let (bus, sim) = arm(1);
    let e = procedure::home_module(open(&bus, 1), Duration::from_millis(50), &stop).unwrap_err();
    assert!(
        matches!(e, PowerCubeError::NotFinished { what: "homing", .. }),
        "{e}"
    );
    assert!(sim_state(&sim, 1).2.contains(CubeState::HALTED));
}

#[test]
fn a_move_reaches_its_target_or_is_released_or_stopped() {
    let (bus, sim) = arm(1);
    let stop = StopSignal::new();
    let mut spec = MoveSpec {
        position: 0.4,
        profile: Profile::Ramp {
            velocity: Some(0.5),
            acceleration: None,
        },
        home: true,
        wait: true,
    };
    match procedure::move_to(open(&bus, 1), &spec, &stop).unwrap() {
        MoveEnd::Reached(s) => assert!((s.position - 0.4).abs() < 3e-3, "{}", s.position),
        e => panic!("{e:?}"),
    }
    // Outside the soft limits: refused before anything moves.
    spec.position = 99.0;
    let e = procedure::move_to(open(&bus, 1), &spec, &stop).unwrap_err();
    assert!(matches!(e, PowerCubeError::OutOfLimits { .. }), "{e}");
    // Not waited for: the module ramps on with the watchdog off.
    spec.position = -0.4;
    spec.home = false;
    spec.wait = false;
    spec.profile = Profile::Step(Duration::from_millis(2000));
    let MoveEnd::Released(_) = procedure::move_to(open(&bus, 1), &spec, &stop).unwrap() else {
        panic!("not released");
    };
    let mut m = open(&bus, 1);
    assert!(!watchdog_on(&mut m));
    m.wait_motion(Duration::from_secs(10)).unwrap();
    assert!((sim_state(&sim, 1).0 + 0.4).abs() < 3e-3);
    // A raised signal stops the move at once: velocity 0, not halted.
    stop.raise();
    spec.position = 2.0;
    spec.wait = true;
    match procedure::move_to(open(&bus, 1), &spec, &stop).unwrap() {
        MoveEnd::Stopped(s, StopCause::Requested) => assert!(s.position < 1.0),
        e => panic!("{e:?}"),
    }
    m.link_mut().sleep(Duration::from_millis(2500)).unwrap();
    let (p, v, s) = sim_state(&sim, 1);
    assert!(
        p < 1.5 && v.abs() < 1e-3 && !s.contains(CubeState::HALTED),
        "{p} {v} {s}"
    );
}

#[test]
fn a_held_velocity_runs_for_its_time_and_a_signal_ends_a_hold() {
    let (bus, sim) = arm(1);
    let stop = StopSignal::new();
    let run = Run::For(Duration::from_millis(500));
    let end = procedure::hold(open(&bus, 1), Setpoint::Velocity(0.2), true, run, &stop).unwrap();
    let HoldEnd::Held {
        status,
        ran,
        stopped: None,
    } = end
    else {
        panic!("{end:?}");
    };
    assert!((status.velocity - 0.2).abs() < 0.01, "{}", status.velocity);
    assert!(
        ran >= Duration::from_millis(500) && ran < Duration::from_millis(600),
        "{ran:?}"
    );
    let mut m = open(&bus, 1);
    m.link_mut().sleep(Duration::from_millis(500)).unwrap();
    let (_, v, s) = sim_state(&sim, 1);
    assert!(v.abs() < 0.01 && !s.contains(CubeState::HALTED), "{v} {s}");
    // Until stopped: a signal raised from another thread is the end.
    let raiser = {
        let stop = stop.clone();
        std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(50));
            stop.raise();
        })
    };
    let end = procedure::hold(
        open(&bus, 1),
        Setpoint::Current(0.5),
        false,
        Run::UntilStopped,
        &stop,
    )
    .unwrap();
    raiser.join().unwrap();
    assert!(
        matches!(
            end,
            HoldEnd::Held {
                stopped: Some(StopCause::Requested),
                ..
            }
        ),
        "{end:?}"
    );
    assert!(!watchdog_on(&mut open(&bus, 1)));
    // Not homed: refused, and nothing moved.
    let (bus, sim) = arm(1);
    let e = procedure::hold(
        open(&bus, 1),
        Setpoint::Velocity(0.2),
        false,
        Run::Momentary,
        &stop,
    )
    .unwrap_err();
    assert!(matches!(e, PowerCubeError::NotHomed { .. }), "{e}");
    assert!(sim_state(&sim, 1).1.abs() < 1e-6);
}

#[test]
fn a_guarded_body_runs_homed_and_ends_stopped_or_halted() {
    let (bus, sim) = arm(1);
    let stop = StopSignal::new();
    let v = procedure::guarded(open(&bus, 1), true, &stop, |g| {
        g.set_velocity(0.2)?;
        let run = Some(Duration::from_millis(300));
        g.supervise(run, &StopSignal::new(), |m| m.check_moving().map(|_| false))?;
        Ok::<_, PowerCubeError>(g.status()?.velocity)
    })
    .unwrap();
    assert!((v - 0.2).abs() < 0.01, "{v}");
    let mut m = open(&bus, 1);
    m.link_mut().sleep(Duration::from_millis(500)).unwrap();
    let (_, v, s) = sim_state(&sim, 1);
    assert!(s.contains(CubeState::HOME_OK), "{s}");
    assert!(v.abs() < 0.01 && !s.contains(CubeState::HALTED), "{v} {s}");
    assert!(!watchdog_on(&mut m));
    // The body's error is its own, and the module is halted.
    let e = procedure::guarded(open(&bus, 1), false, &stop, |g| {
        g.set_velocity(0.2).map_err(|e| e.to_string())?;
        Err::<(), _>("the body gave up".to_string())
    })
    .unwrap_err();
    assert!(
        matches!(&e, GuardedError::Body(m) if m == "the body gave up"),
        "{e:?}"
    );
    assert!(sim_state(&sim, 1).2.contains(CubeState::HALTED));
    // A signal before homing: stopped there, and the body never runs.
    let (bus, _sim) = arm(1);
    stop.raise();
    let e = procedure::guarded(
        open(&bus, 1),
        true,
        &stop,
        |_| -> Result<(), PowerCubeError> { panic!("the body ran after the signal") },
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            GuardedError::StoppedHoming {
                cause: StopCause::Requested,
                ..
            }
        ),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        "interrupted by a stop request while homing module 1: stopped"
    );
    // A module opened current-driven takes its efforts as currents.
    let m = procedure::open_current_driven(bus.node(), id(1), Duration::from_millis(200)).unwrap();
    assert_eq!(m.info().torque_map, procedure::CURRENT_AS_EFFORT);
}

#[test]
fn the_hung_bar_loads_the_simulated_module_and_blurs_its_angle() {
    let (bus, sim) = arm(1);
    let stop = StopSignal::new();
    procedure::home_module(open(&bus, 1), Duration::from_secs(60), &stop).unwrap();
    assert!(!sim.hang_bar(id(9), 10.0, 0.0, 0.0, 7), "no module 9");
    assert!(sim.hang_bar(id(1), 0.0, 0.0, 0.05, 7));
    let truth = sim_state(&sim, 1).0;
    let mut m = open(&bus, 1);
    let (a, b) = (m.status().unwrap().position, m.status().unwrap().position);
    assert!(a != b && (a - truth).abs() < 0.3, "{a} {b} {truth}");
    assert_eq!(sim_state(&sim, 1).0, truth, "the plant is untouched");
    // A moment on the output: the unbraked joint, held at zero current, sags.
    assert!(sim.hang_bar(id(1), 5.0, 0.5, 0.0, 7));
    m.set_current(0.0).unwrap();
    m.link_mut().sleep(Duration::from_millis(500)).unwrap();
    assert!(
        sim_state(&sim, 1).0 > truth + 0.01,
        "{}",
        sim_state(&sim, 1).0
    );
}

#[test]
fn a_guarded_module_is_a_joint_module_that_feeds_the_watchdog_and_obeys_its_signal() {
    let (bus, sim) = arm(1);
    let mut m = open(&bus, 1);
    m.home_and_wait(Duration::from_secs(60)).unwrap();
    let stop = StopSignal::new();
    let mut g = MotionGuard::new(m).unwrap().stop_on(stop.clone());
    g.command(JointCommand::velocity(0.1).unwrap()).unwrap();
    // Two seconds of reads every 20 ms and nothing else: the 100 ms watchdog stays fed.
    for k in 0..100 {
        g.link_mut().sleep(Duration::from_millis(20)).unwrap();
        let s = JointModule::state(&mut g).unwrap();
        assert!(k < 10 || s.velocity > 0.05, "{}", s.velocity);
    }
    assert!(!sim_state(&sim, 1).2.contains(CubeState::COMM_ERROR));
    stop.raise();
    let e = JointModule::state(&mut g).unwrap_err();
    assert!(
        matches!(e, PowerCubeError::Stopped(StopCause::Requested)),
        "{e}"
    );
    let e = g.command(JointCommand::velocity(0.3).unwrap()).unwrap_err();
    assert!(matches!(e, PowerCubeError::Stopped(_)), "{e}");
    let mut m = g.finish().unwrap();
    m.link_mut().sleep(Duration::from_millis(300)).unwrap();
    let (_, v, s) = sim_state(&sim, 1);
    assert!(v.abs() < 1e-3 && !s.contains(CubeState::HALTED), "{v} {s}");
}

#[test]
fn a_guarded_chain_is_an_arm() {
    let (bus, _sim) = arm(3);
    let mut chain = PowerCubeChain::discover(bus.node(), ChainConfig::default()).unwrap();
    chain.home_all(Duration::from_secs(60)).unwrap();
    let stop = StopSignal::new();
    let mut g = MotionGuard::new(chain).unwrap().stop_on(stop.clone());
    assert_eq!(Arm::dof(&g), 3);
    let mut cmd = JointCommands::new(3);
    cmd.set(1, JointCommand::velocity(-0.1).unwrap()).unwrap();
    let mut q = JointStates::new(3);
    for _ in 0..50 {
        g.exchange(&cmd, &mut q).unwrap();
        g.link_mut().sleep(Duration::from_millis(10)).unwrap();
    }
    assert!(q.as_slice()[1].velocity < -0.05, "{:?}", q.as_slice()[1]);
    stop.raise();
    let e = g.exchange(&cmd, &mut q).unwrap_err();
    assert!(matches!(e, PowerCubeError::Stopped(_)), "{e}");
    let mut chain = g.finish().unwrap();
    chain.link_mut().sleep(Duration::from_millis(500)).unwrap();
    chain.read(&mut q).unwrap();
    assert!(
        q.as_slice().iter().all(|s| s.velocity.abs() < 1e-2),
        "{:?}",
        q.as_slice()
    );
}
