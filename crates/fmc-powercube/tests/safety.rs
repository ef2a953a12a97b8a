//! Motion safety and recovery, driver ↔ simulated modules on the virtual bus: the motion
//! guard on every way out (finish, error, panic, stop signal), the comm watchdog when the
//! host goes silent, wire values checked before anything is sent, recovery after a
//! soft-limit overrun, and the checked scan on a quiet and on a flooded bus.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::print_stderr
)] // helpers outside #[test] fns; the watchdog test prints its time

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use fmc_devices::{
    Arm, CanBus, CanFrame, CanId, Error, ErrorKind, JointCommand, JointCommands, JointStates,
};
use fmc_powercube::bus::{BitRate, ClockMode, VirtualBus, VirtualNode};
use fmc_powercube::codec::{ModuleId, ParamId, ParamValue};
use fmc_powercube::guard::{MotionGuard, StopCause, StopSignal, Supervised};
use fmc_powercube::link::{M5Link, ScanOptions, ScanVerdict, install_ack_filter};
use fmc_powercube::sim::{SOFT_LIMIT_MARGIN, SimArm};
use fmc_powercube::{
    ChainConfig, ConfigWord, CubeState, Fault, ModuleConfig, PowerCube, PowerCubeChain,
    PowerCubeError, RecoverOptions,
};

const LONG: Duration = Duration::from_secs(60);

fn id(n: u8) -> ModuleId {
    ModuleId::new(n).unwrap()
}

/// One homed PR 110 (soft limits ±3.05 rad) in simulated time.
fn homed_module() -> (VirtualBus, SimArm, PowerCube<VirtualNode>) {
    let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
    let sim = SimArm::first_n(&bus, 1).unwrap();
    let mut m = PowerCube::open(bus.node(), id(1), ModuleConfig::default()).unwrap();
    m.home_and_wait(LONG).unwrap();
    (bus, sim, m)
}

fn sim_state(sim: &SimArm) -> (f64, f64, CubeState) {
    sim.with_module(id(1), |s| (s.position(), s.velocity(), s.state()))
        .unwrap()
}

fn config_of(m: &mut PowerCube<VirtualNode>) -> ConfigWord {
    match m.get_param(ParamId::Config).unwrap() {
        ParamValue::U32(c) => ConfigWord(c),
        v => panic!("{v:?}"),
    }
}

fn keep_going(m: &mut PowerCube<VirtualNode>) -> Result<bool, PowerCubeError> {
    m.check_moving().map(|_| false)
}

#[test]
fn finish_holds_the_joint_still_and_turns_the_watchdog_off() {
    let (_bus, sim, m) = homed_module();
    let mut g = MotionGuard::new(m).unwrap();
    g.set_velocity(0.3).unwrap();
    // A second of streaming: the guard keeps the 100 ms watchdog fed.
    let r = g
        .supervise(Some(Duration::from_secs(1)), &StopSignal::new(), keep_going)
        .unwrap();
    assert_eq!(r, Supervised::Elapsed);
    let (_, v, s) = sim_state(&sim);
    assert!(
        (v - 0.3).abs() < 0.01 && !s.contains(CubeState::COMM_ERROR),
        "{v} {s}"
    );
    let mut m = g.finish().unwrap();
    m.link_mut().sleep(Duration::from_millis(1000)).unwrap();
    // Stopped (a stick-slip of the servo settling moves it by a fraction of a mrad).
    let (p0, v, s) = sim_state(&sim);
    assert!(v.abs() < 0.01, "stopped: {v}");
    assert!(
        !s.intersects(CubeState::HALTED | CubeState::ERROR),
        "held, not halted: {s}"
    );
    assert!(!config_of(&mut m).contains(ConfigWord::WATCHDOG_ENABLE));
    // Nobody refreshes now, and nothing happens: the watchdog is off.
    m.link_mut().sleep(Duration::from_millis(500)).unwrap();
    let (p1, _, s) = sim_state(&sim);
    assert!(
        !s.contains(CubeState::COMM_ERROR) && (p1 - p0).abs() < 2e-3,
        "{s}"
    );
}

fn fails_midway(m: &mut PowerCube<VirtualNode>) -> Result<(), PowerCubeError> {
    let mut g = MotionGuard::new(m)?;
    g.set_velocity(0.3)?;
    g.supervise(Some(Duration::from_millis(200)), &StopSignal::new(), |m| {
        m.check_moving().map(|_| false)
    })?;
    g.move_ramp(99.0, None, None)?; // outside the soft limits: an error
    g.finish()?;
    Ok(())
}

#[test]
fn an_error_or_a_panic_while_moving_halts_the_module() {
    let (_bus, sim, mut m) = homed_module();
    let e = fails_midway(&mut m).unwrap_err();
    assert!(matches!(e, PowerCubeError::OutOfLimits { .. }), "{e}");
    let (_, v, s) = sim_state(&sim);
    assert!(s.contains(CubeState::HALTED) && v.abs() < 1e-3, "{s} {v}");
    assert!(!config_of(&mut m).contains(ConfigWord::WATCHDOG_ENABLE));

    m.reset().unwrap();
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let mut g = MotionGuard::new(&mut m).unwrap();
        g.set_current(2.0).unwrap();
        panic!("a bug in the control loop");
    }));
    assert!(r.is_err());
    let (_, v, s) = sim_state(&sim);
    assert!(s.contains(CubeState::HALTED) && v.abs() < 1e-3, "{s} {v}");
    assert!(!config_of(&mut m).contains(ConfigWord::WATCHDOG_ENABLE));
}

#[test]
fn a_stop_signal_ends_supervision_and_the_joint_is_held() {
    let (_bus, sim, m) = homed_module();
    let stop = StopSignal::new();
    let mut g = MotionGuard::new(m).unwrap();
    g.set_velocity(-0.2).unwrap();
    let mut polls = 0;
    let r = g
        .supervise(None, &stop, |m| {
            polls += 1;
            if polls == 30 {
                stop.raise(); // as SIGINT would, from a handler
            }
            m.check_moving().map(|_| false)
        })
        .unwrap();
    assert_eq!(r, Supervised::Stopped(StopCause::Requested));
    let mut m = g.finish().unwrap();
    m.link_mut().sleep(Duration::from_millis(300)).unwrap();
    let (_, v, s) = sim_state(&sim);
    assert!(v.abs() < 1e-3 && !s.contains(CubeState::HALTED), "{v} {s}");
}

#[test]
fn a_host_that_goes_silent_is_stopped_by_the_watchdog_within_its_time_out() {
    let (_bus, sim, mut m) = homed_module();
    let mut g = MotionGuard::new(&mut m).unwrap();
    g.set_velocity(0.4).unwrap();
    g.supervise(Some(Duration::from_millis(500)), &StopSignal::new(), |m| {
        m.check_moving().map(|_| false)
    })
    .unwrap();
    // The host dies here: no destructor runs, nothing more is sent.
    std::mem::forget(g);
    let dead = m.link().now();
    let (_, v, _) = sim_state(&sim);
    assert!((v - 0.4).abs() < 0.01, "{v}");
    let stopped_after = loop {
        m.link_mut().sleep(Duration::from_millis(1)).unwrap();
        let (_, v, s) = sim_state(&sim);
        let t = m.link().now().saturating_duration_since(dead);
        if s.contains(CubeState::COMM_ERROR | CubeState::HALTED) && v.abs() < 1e-6 {
            break t;
        }
        assert!(t < Duration::from_secs(1), "still moving after {t:?}: {s}");
    };
    eprintln!("watchdog stop, bus time: {stopped_after:?} after the host went silent");
    // The last refresh was at most one period (40 ms) before the host died: the module
    // stops 60..100 ms later (plus the 1 ms polling here), in bus time.
    assert!(
        stopped_after >= Duration::from_millis(59) && stopped_after <= Duration::from_millis(102),
        "stopped {stopped_after:?} after the host went silent"
    );
    // The way back: the watchdog off and RESET (what `recover` does).
    let r = m.recover(RecoverOptions::default()).unwrap();
    assert!(r.watchdog_disarmed && r.ready(), "{r:?}");
    m.link_mut().sleep(Duration::from_millis(300)).unwrap();
    assert!(!sim_state(&sim).2.contains(CubeState::COMM_ERROR));
}

#[test]
fn values_that_are_not_finite_as_f32_are_refused_before_anything_is_sent() {
    let (bus, _sim, mut m) = homed_module();
    let frames = |m: &mut PowerCube<VirtualNode>| {
        m.link_mut().sleep(Duration::from_millis(5)).unwrap();
        bus.stats().frames
    };
    let before = frames(&mut m);
    for e in [
        m.set_velocity(1e300).unwrap_err(),
        m.set_velocity(f64::NAN).unwrap_err(),
        m.set_current(1e39).unwrap_err(),
        m.move_ramp(0.1, Some(1e300), None).unwrap_err(),
        m.move_ramp(0.1, Some(0.5), Some(f64::INFINITY))
            .unwrap_err(),
        m.set_max_velocity(1e40).unwrap_err(),
    ] {
        assert!(matches!(e, PowerCubeError::NotWireValue { .. }), "{e}");
        assert_eq!(e.kind(), ErrorKind::InvalidCommand);
    }
    assert_eq!(frames(&mut m), before, "something was sent");
    let e = m.set_velocity(1e300).unwrap_err();
    assert!(e.to_string().contains("1e300"), "{e}");

    // The chain: a JointCommand is finite as f64, but 1e300 rad/s is +inf as f32; and a
    // ramp-velocity write for joint 1 is not sent when joint 2's target is refused.
    let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
    let _arm = SimArm::first_n(&bus, 2).unwrap();
    let mut chain = PowerCubeChain::discover(bus.node(), ChainConfig::default()).unwrap();
    chain.home_all(LONG).unwrap();
    let mut st = JointStates::new(2);
    chain.link_mut().sleep(Duration::from_millis(5)).unwrap();
    let before = bus.stats().frames;
    let mut cmd = JointCommands::new(2);
    cmd.set(0, JointCommand::velocity(1e300).unwrap()).unwrap();
    let e = chain.cycle(&cmd, &mut st).unwrap_err();
    assert!(
        matches!(
            e,
            PowerCubeError::NotWireValue {
                what: "velocity",
                ..
            }
        ),
        "{e}"
    );
    let mut cmd = JointCommands::new(2);
    cmd.set(0, JointCommand::position_with_speed(0.2, 0.33).unwrap())
        .unwrap();
    cmd.set(1, JointCommand::position(99.0).unwrap()).unwrap();
    let e = chain.write(&cmd).unwrap_err();
    assert!(matches!(e, PowerCubeError::OutOfLimits { .. }), "{e}");
    chain.link_mut().sleep(Duration::from_millis(5)).unwrap();
    assert_eq!(bus.stats().frames, before, "something was sent");
}

/// Drives the homed module past MaxPos in current mode until it stops itself.
fn overrun(m: &mut PowerCube<VirtualNode>, sim: &SimArm) -> f64 {
    m.move_ramp(2.9, Some(1.0), None).unwrap();
    m.wait_motion(LONG).unwrap();
    m.set_current(2.5).unwrap();
    let end = m.link().now() + Duration::from_secs(5);
    let e = loop {
        match m.check_moving() {
            Ok(_) => m.link_mut().sleep(Duration::from_millis(5)).unwrap(),
            Err(e) => break e,
        }
        assert!(m.link().now() < end, "no overrun: {:?}", sim_state(sim));
    };
    assert!(
        matches!(
            e,
            PowerCubeError::Fault {
                fault: Fault::Limit,
                ..
            }
        ),
        "{e}"
    );
    let (p, v, s) = sim_state(sim);
    assert!(s.contains(CubeState::BEYOND_SOFT | CubeState::ERROR) && v.abs() < 1e-6);
    let max = m.info().limits.1;
    assert!(p > max + SOFT_LIMIT_MARGIN, "past the margin: {p}");
    p
}

#[test]
fn after_a_soft_limit_overrun_reset_allows_motion_back_and_refuses_motion_further_out() {
    let (_bus, sim, mut m) = homed_module();
    let p = overrun(&mut m, &sim);
    // Before RESET everything is refused.
    assert!(m.set_velocity(-0.1).is_err());
    m.reset().unwrap();
    let s = m.status().unwrap();
    assert!(
        s.state.fault().is_none(),
        "RESET clears BEYOND_SOFT: {}",
        s.state
    );
    assert!(s.state.contains(CubeState::HOME_OK));
    // Holding out there is fine ...
    m.link_mut().sleep(Duration::from_millis(200)).unwrap();
    assert!(m.status().unwrap().state.fault().is_none());
    // ... moving further out is refused (the module stops again) ...
    for e in [m.set_velocity(0.1).unwrap_err(), {
        m.reset().unwrap();
        m.set_current(1.5).unwrap_err()
    }] {
        assert!(
            matches!(
                e,
                PowerCubeError::Fault {
                    fault: Fault::Limit,
                    ..
                }
            ),
            "{e}"
        );
    }
    let (p_now, _, _) = sim_state(&sim);
    assert!((p_now - p).abs() < 1e-3, "did not move out: {p} -> {p_now}");
    // ... and moving back is allowed: velocity toward the range.
    m.reset().unwrap();
    m.set_velocity(-0.1).unwrap();
    m.link_mut().sleep(Duration::from_millis(500)).unwrap();
    let back = m.check_moving().unwrap();
    assert!(back < p - 0.03, "moved back: {p} -> {back}");
    m.set_velocity(0.0).unwrap();
    // A ramp (targets are inside the limits) and homing work too.
    let _ = overrun(&mut m, &sim);
    m.reset().unwrap();
    m.move_ramp(1.0, Some(1.0), None).unwrap();
    let s = m.wait_motion(LONG).unwrap();
    assert!((s.position - 1.0).abs() < 3e-3, "{s:?}");
    let _ = overrun(&mut m, &sim);
    m.reset().unwrap();
    let s = m.home_and_wait(LONG).unwrap();
    assert!(s.state.contains(CubeState::HOME_OK) && s.state.fault().is_none());
}

#[test]
fn recover_brings_an_overrun_module_back_inside_its_limits() {
    let (_bus, sim, mut m) = homed_module();
    let p = overrun(&mut m, &sim);
    let r = m.recover(RecoverOptions::default()).unwrap();
    let max = m.info().limits.1;
    assert!(r.before.state.contains(CubeState::BEYOND_SOFT), "{r:?}");
    assert_eq!(
        r.moved_back_to.map(|t| (t - (max - 0.02)).abs() < 1e-9),
        Some(true),
        "{r:?}"
    );
    assert!(r.ready(), "{r:?}");
    assert!(r.after.position <= max && r.after.position < p, "{r:?}");
    assert!((r.after.position - (max - 0.02)).abs() < 3e-3, "{r:?}");
    // It moves normally again.
    m.move_ramp(0.0, Some(1.0), None).unwrap();
    assert!(m.wait_motion(LONG).unwrap().position.abs() < 3e-3);
    // An already healthy module: RESET only, no move.
    let r = m.recover(RecoverOptions::default()).unwrap();
    assert!(
        r.ready() && r.moved_back_to.is_none() && !r.watchdog_disarmed,
        "{r:?}"
    );
    // Bad options are refused before anything is sent.
    let bad = RecoverOptions {
        velocity: Some(1e300),
        ..RecoverOptions::default()
    };
    assert!(matches!(
        m.recover(bad),
        Err(PowerCubeError::NotWireValue { .. })
    ));
}

#[test]
fn a_guarded_chain_is_held_on_finish_and_halted_when_dropped() {
    let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
    let sim = SimArm::thesis(&bus).unwrap();
    let mut chain = PowerCubeChain::discover(bus.node(), ChainConfig::default()).unwrap();
    chain.home_all(LONG).unwrap();
    let mut cmd = JointCommands::new(6);
    for k in 0..6 {
        cmd.set(k, JointCommand::velocity(0.1).unwrap()).unwrap();
    }
    let mut st = JointStates::new(6);
    let mut g = MotionGuard::new(&mut chain).unwrap();
    for _ in 0..20 {
        g.exchange(&cmd, &mut st).unwrap();
        g.link_mut().sleep(Duration::from_millis(20)).unwrap();
        g.keep_alive().unwrap();
    }
    g.finish().unwrap();
    chain.link_mut().sleep(Duration::from_millis(500)).unwrap();
    for k in 1..=6u8 {
        let (v, s) = sim
            .with_module(id(k), |m| (m.velocity(), m.state()))
            .unwrap();
        assert!(
            v.abs() < 1e-3 && !s.intersects(CubeState::HALTED | CubeState::COMM_ERROR),
            "{k}: {v} {s}"
        );
    }
    {
        let mut g = MotionGuard::new(&mut chain).unwrap();
        g.exchange(&cmd, &mut st).unwrap();
    } // dropped unfinished
    chain.link_mut().sleep(Duration::from_millis(300)).unwrap();
    for k in 1..=6u8 {
        let s = sim.with_module(id(k), |m| m.state()).unwrap();
        assert!(
            s.contains(CubeState::HALTED) && !s.contains(CubeState::COMM_ERROR),
            "{k}: {s}"
        );
    }
}

#[test]
fn a_checked_scan_on_a_quiet_bus_finds_every_module_in_one_round() {
    let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
    let _arm = SimArm::thesis(&bus).unwrap();
    let mut node = bus.node();
    install_ack_filter(&mut node).unwrap();
    let mut link = M5Link::new(node);
    let r = link
        .scan_checked(ScanOptions::new(Duration::from_millis(50)))
        .unwrap();
    assert_eq!(r.found.len(), 6, "{r:?}");
    assert_eq!((r.rounds, r.verdict), (1, ScanVerdict::Complete), "{r:?}");
    let mut opts = ScanOptions::new(Duration::from_millis(50));
    opts.expect = Some(7);
    let r = link.scan_checked(opts).unwrap();
    assert_eq!(
        r.verdict,
        ScanVerdict::CountMismatch {
            expected: 7,
            found: 6
        },
        "{r:?}"
    );
    assert_eq!(r.rounds, opts.max_rounds);
    assert!(
        r.problem()
            .unwrap()
            .contains("6 module(s) answered, 7 expected")
    );
}

#[test]
fn a_checked_scan_shares_the_bus_with_another_host_streaming() {
    let bus = VirtualBus::new(BitRate::M1, ClockMode::Paced);
    let _arm = SimArm::thesis(&bus).unwrap();
    // Another host streams the arm at 100 Hz (12 frames a cycle: 1200 frames/s).
    let stop = Arc::new(AtomicBool::new(false));
    let cycles = Arc::new(std::sync::atomic::AtomicU64::new(0));
    let other = {
        let (stop, cycles) = (Arc::clone(&stop), Arc::clone(&cycles));
        let node = bus.node();
        std::thread::spawn(move || {
            let mut chain = PowerCubeChain::discover(node, ChainConfig::default()).unwrap();
            let mut st = JointStates::new(6);
            let cmd = JointCommands::new(6); // PosStateDio reads
            while !stop.load(Ordering::SeqCst) {
                chain.cycle(&cmd, &mut st).unwrap();
                chain.link_mut().sleep(Duration::from_millis(10)).unwrap();
                cycles.fetch_add(1, Ordering::SeqCst);
            }
        })
    };
    let end = Instant::now() + Duration::from_secs(10);
    while cycles.load(Ordering::SeqCst) < 5 {
        assert!(Instant::now() < end, "the other host never streamed");
        std::thread::sleep(Duration::from_millis(5));
    }
    let mut node = bus.node();
    install_ack_filter(&mut node).unwrap();
    let mut link = M5Link::new(node);
    let before = cycles.load(Ordering::SeqCst);
    let r = link
        .scan_checked(ScanOptions::new(Duration::from_millis(100)))
        .unwrap();
    let during = cycles.load(Ordering::SeqCst) - before;
    stop.store(true, Ordering::SeqCst);
    other.join().unwrap();
    assert!(during >= 5, "it streamed during the scan: {during} cycles");
    assert!(r.other_frames > 0 && r.foreign_frames == 0, "{r:?}");
    assert_eq!(
        (r.found.len(), r.verdict),
        (6, ScanVerdict::Complete),
        "{r:?}"
    );
}

/// Floods a paced bus with `id` frames from another node until dropped.
struct Flood {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<u64>>,
}

impl Flood {
    fn start(bus: &VirtualBus, id: u16) -> Flood {
        let mut node = bus.unclocked_node();
        let stop = Arc::new(AtomicBool::new(false));
        let s = Arc::clone(&stop);
        let thread = std::thread::spawn(move || {
            let f = CanFrame::new(CanId::new(id).unwrap(), &[0xff; 8]).unwrap();
            let mut sent = 0;
            while !s.load(Ordering::SeqCst) {
                if node.send(&f).is_ok() {
                    sent += 1;
                } else {
                    std::thread::yield_now();
                }
            }
            sent
        });
        Flood {
            stop,
            thread: Some(thread),
        }
    }
}

impl Drop for Flood {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[test]
fn a_checked_scan_under_a_frame_flood_finds_every_module_or_says_it_could_not() {
    let bus = VirtualBus::new(BitRate::M1, ClockMode::Paced);
    let _arm = SimArm::thesis(&bus).unwrap();
    // A high-priority flood (it wins every arbitration) and a low-priority one.
    for flood_id in [0x001u16, 0x7ff] {
        let flood = Flood::start(&bus, flood_id);
        std::thread::sleep(Duration::from_millis(50));
        let mut node = bus.node();
        install_ack_filter(&mut node).unwrap();
        let t0 = Instant::now();
        // A scan says it could not either with its verdict or with an error (a
        // high-priority flood can keep even the probes from leaving: transmit queue full).
        let mut link = M5Link::new(node);
        match link.scan_checked(ScanOptions::new(Duration::from_millis(50))) {
            Ok(r) => {
                assert!(r.foreign_frames > 0, "{r:?}");
                assert_ne!(
                    r.verdict,
                    ScanVerdict::Complete,
                    "flood 0x{flood_id:03x}: {r:?}"
                );
                assert!(
                    r.problem().unwrap().contains("could not make sure"),
                    "{r:?}"
                );
            }
            Err(e) => assert_ne!(e.kind(), ErrorKind::InvalidCommand, "{e}"),
        }
        assert!(t0.elapsed() < Duration::from_secs(5));
        // Told how many to expect, it retries the silent addresses: complete exactly
        // when all six answered.
        let mut node = bus.node();
        install_ack_filter(&mut node).unwrap();
        let mut link = M5Link::new(node);
        let mut opts = ScanOptions::new(Duration::from_millis(50));
        opts.expect = Some(6);
        opts.max_rounds = 8;
        match link.scan_checked(opts) {
            Ok(r) => {
                assert!(
                    matches!(
                        r.verdict,
                        ScanVerdict::Complete | ScanVerdict::CountMismatch { .. }
                    ),
                    "{r:?}"
                );
                assert_eq!(
                    r.verdict == ScanVerdict::Complete,
                    r.found.len() == 6,
                    "{r:?}"
                );
                if flood_id == 0x7ff {
                    // Replies win arbitration over a low-priority flood.
                    assert_eq!(r.verdict, ScanVerdict::Complete, "{r:?}");
                }
            }
            Err(e) => assert!(flood_id == 0x001, "{e}"),
        }
        drop(flood);
    }
    // The flood gone, the same link scans clean again.
    std::thread::sleep(Duration::from_millis(100));
    let mut node = bus.node();
    install_ack_filter(&mut node).unwrap();
    let mut link = M5Link::new(node);
    let r = link
        .scan_checked(ScanOptions::new(Duration::from_millis(50)))
        .unwrap();
    assert_eq!(
        (r.found.len(), r.verdict),
        (6, ScanVerdict::Complete),
        "{r:?}"
    );
}

#[test]
fn a_guard_ended_gives_the_chain_back_held_or_halted() {
    let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
    let sim = SimArm::thesis(&bus).unwrap();
    let mut chain = PowerCubeChain::discover(bus.node(), ChainConfig::default()).unwrap();
    chain.home_all(LONG).unwrap();
    let mut cmd = JointCommands::new(6);
    for k in 0..6 {
        cmd.set(k, JointCommand::velocity(0.1).unwrap()).unwrap();
    }
    let mut st = JointStates::new(6);
    let watchdog_on = |sim: &SimArm| {
        (1..=6u8)
            .filter(|k| {
                sim.with_module(id(*k), |m| m.watchdog_deadline().is_some())
                    .unwrap()
            })
            .count()
    };
    for hold in [true, false] {
        let mut g = MotionGuard::try_new(chain).map_err(|(e, _)| e).unwrap();
        assert_eq!(watchdog_on(&sim), 6, "armed while guarded");
        g.exchange(&cmd, &mut st).unwrap();
        let (back, ended) = g.end(hold);
        ended.unwrap();
        chain = back;
        chain.link_mut().sleep(Duration::from_millis(300)).unwrap();
        assert_eq!(watchdog_on(&sim), 0, "released at the end");
        for k in 1..=6u8 {
            let (v, s) = sim
                .with_module(id(k), |m| (m.velocity(), m.state()))
                .unwrap();
            assert!(v.abs() < 1e-3, "{k}: {v}");
            assert_eq!(s.contains(CubeState::HALTED), !hold, "{k}: {s}");
        }
        if !hold {
            // The chain given back still drives its modules.
            chain.reset_all().unwrap();
        }
    }
}
