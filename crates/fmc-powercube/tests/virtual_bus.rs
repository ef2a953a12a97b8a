//! Driver ↔ simulated module over the in-process virtual bus in simulated time: every
//! command and mode, the chain, fault injection, the reference's homing → ramp →
//! streaming → halt → reset sequence on the thesis's six-module arm, deadlines and the
//! bus-limited rate.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // helpers outside #[test] fns

use std::time::Duration;

use fmc_devices::{Arm, Error, ErrorKind, JointCommand, JointCommands, JointModule, JointStates};
use fmc_powercube::bus::timing::cycle_rate;
use fmc_powercube::bus::{BitRate, ClockMode, VirtualBus, VirtualNode};
use fmc_powercube::codec::{
    BaudCode, BroadcastCommand, HostMessage, ModuleId, Motion, MotionValue, ParamId, ParamValue,
    RawCurrent, Reply, Request,
};
use fmc_powercube::sim::{Injection, SimArm};
use fmc_powercube::{
    ChainConfig, ConfigWord, CubeState, CurrentTorqueMap, Fault, ModuleConfig, PositionMode,
    PowerCube, PowerCubeChain, PowerCubeError, ReadMode,
};

const LONG: Duration = Duration::from_secs(60);

fn id(n: u8) -> ModuleId {
    ModuleId::new(n).unwrap()
}

fn one_module() -> (VirtualBus, SimArm, PowerCube<VirtualNode>) {
    let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
    let sim = SimArm::first_n(&bus, 1).unwrap();
    let m = PowerCube::open(bus.node(), id(1), ModuleConfig::default()).unwrap();
    (bus, sim, m)
}

fn thesis_arm(cfg: ChainConfig) -> (VirtualBus, SimArm, PowerCubeChain<VirtualNode>) {
    let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
    let sim = SimArm::thesis(&bus).unwrap();
    let chain = PowerCubeChain::discover(bus.node(), cfg).unwrap();
    (bus, sim, chain)
}

#[test]
fn module_identifies_homes_and_runs_every_mode() {
    let (_bus, sim, mut m) = one_module();
    let info = *m.info();
    assert_eq!(info.version, 0x4638);
    assert_eq!(info.serial, 110001);
    assert_eq!(info.gear_ratio, 160.0);
    assert!(!info.is_linear());
    assert_eq!(info.limits, (-3.05f32 as f64, 3.05f32 as f64));

    // Not homed: motion is refused with a typed error.
    let e = m.set_velocity(0.1).unwrap_err();
    assert!(matches!(e, PowerCubeError::NotHomed { .. }), "{e}");
    assert_eq!(e.kind(), ErrorKind::InvalidCommand);

    m.reset().unwrap();
    let s = m.home_and_wait(LONG).unwrap();
    assert!(s.state.contains(CubeState::HOME_OK));
    assert!(s.position.abs() < 0.05);

    // Ramp with ramp velocity / acceleration.
    let t0 = m.link_mut().now();
    m.move_ramp(1.0, Some(0.5), Some(1.0)).unwrap();
    let s = m.wait_motion(LONG).unwrap();
    assert!((s.position - 1.0).abs() < 1e-3, "{s:?}");
    let took = (m.link_mut().now() - t0).as_secs_f64();
    // Trapezoid: 1 rad at 0.5 rad/s with 1 rad/s² ramps: 2.5 s.
    assert!(took > 2.4 && took < 2.9, "{took}");

    // Step: 0.5 rad back in 800 ms.
    let t0 = m.link_mut().now();
    let fb = m.move_step(0.5, Duration::from_millis(800)).unwrap();
    assert!((fb.position - 1.0).abs() < 1e-3);
    let s = m.wait_motion(LONG).unwrap();
    assert!((s.position - 0.5).abs() < 2e-3, "{s:?}");
    let took = (m.link_mut().now() - t0).as_secs_f64();
    assert!(took > 0.75 && took < 1.1, "{took}");

    // Velocity.
    m.set_velocity(-0.3).unwrap();
    m.link_mut().sleep(Duration::from_secs(1)).unwrap();
    let s = m.status().unwrap();
    assert!((s.velocity + 0.3).abs() < 0.01, "{s:?}");
    assert!(s.state.contains(CubeState::MOTION));

    // Current below the PR 110's dead band: no torque, the joint stops.
    m.set_current(0.5).unwrap();
    m.link_mut().sleep(Duration::from_millis(500)).unwrap();
    let s = m.status().unwrap();
    assert!(s.velocity.abs() < 1e-3, "{s:?}");
    assert!((s.current - 0.5).abs() < 0.01);
    let before = sim.with_module(id(1), |s| s.position()).unwrap();
    // Above it the joint moves; an effort command adds the dead band (0x07 slope, no
    // dead band configured: the driver sends τ / k).
    m.set_effort(5.0).unwrap();
    m.link_mut().sleep(Duration::from_millis(300)).unwrap();
    let s = m.status().unwrap();
    assert!((s.current - 5.0 / 9.6).abs() < 0.01, "{s:?}");
    m.set_current(2.0).unwrap();
    m.link_mut().sleep(Duration::from_millis(300)).unwrap();
    let after = sim.with_module(id(1), |s| s.position()).unwrap();
    assert!(after > before + 0.01, "{before} -> {after}");

    // Halt: refuses motion until reset.
    m.halt().unwrap();
    let s = m.status().unwrap();
    assert!(s.state.contains(CubeState::HALTED | CubeState::BRAKEACTIVE));
    let e = m.set_velocity(0.1).unwrap_err();
    assert!(matches!(e, PowerCubeError::Halted { .. }), "{e}");
    m.reset().unwrap();
    m.move_ramp(0.0, None, None).unwrap();
    let s = m.wait_motion(LONG).unwrap();
    assert!(s.position.abs() < 1e-3);

    // The JointModule trait.
    m.command(JointCommand::position_with_speed(-0.4, 0.8).unwrap())
        .unwrap();
    m.wait_motion(LONG).unwrap();
    let js = m.state().unwrap();
    assert!((js.position + 0.4).abs() < 1e-3);
    m.command(JointCommand::velocity(0.2).unwrap()).unwrap();
    m.link_mut().sleep(Duration::from_millis(500)).unwrap();
    assert!((m.state().unwrap().velocity - 0.2).abs() < 0.01);
    m.command(JointCommand::effort(0.0).unwrap()).unwrap();
    JointModule::halt(&mut m).unwrap();
    m.reset().unwrap();
}

#[test]
fn parameters_read_write_and_refusals() {
    let (_bus, _sim, mut m) = one_module();
    m.set_limits(-1.0, 1.5).unwrap();
    assert_eq!(m.limits().unwrap(), (-1.0, 1.5));
    m.set_max_velocity(0.7).unwrap();
    assert!((m.max_velocity().unwrap() - 0.7).abs() < 1e-6);
    m.set_max_acceleration(1.25).unwrap();
    assert!((m.max_acceleration().unwrap() - 1.25).abs() < 1e-6);
    m.set_max_current(5.0).unwrap();
    assert_eq!(m.max_current().unwrap(), 5.0);
    m.set_home_offset(0.1).unwrap();
    assert!((m.home_offset().unwrap() - 0.1).abs() < 1e-6);
    assert!(m.set_limits(1.0, -1.0).is_err());
    assert!(m.set_max_velocity(f64::NAN).is_err());
    let e = m
        .set_param(ParamId::ActPos, ParamValue::F32(0.0))
        .unwrap_err();
    assert!(matches!(e, PowerCubeError::Access { write: true, .. }));
    let e = m.get_param(ParamId::TargetVel).unwrap_err();
    assert!(matches!(e, PowerCubeError::Access { write: false, .. }));
    let e = m.set_param(ParamId::MaxVel, ParamValue::U8(1)).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::InvalidCommand);
    // Home offset shifts the zero: after homing, the switch is at -offset.
    m.home_and_wait(LONG).unwrap();
    let p = m.status().unwrap().position;
    assert!((p + 0.1).abs() < 0.05, "{p}");
    // Targets outside the (new) soft limits are refused before sending.
    let e = m.move_ramp(2.0, None, None).unwrap_err();
    assert!(matches!(e, PowerCubeError::OutOfLimits { .. }), "{e}");
    // Max velocity caps velocity mode.
    m.set_velocity(5.0).unwrap();
    m.link_mut().sleep(Duration::from_secs(1)).unwrap();
    assert!((m.status().unwrap().velocity - 0.7).abs() < 0.01);
    // Velocity mode stops at the soft limit and reports it.
    m.link_mut().sleep(Duration::from_secs(4)).unwrap();
    let s = m.status().unwrap();
    assert!(s.state.contains(CubeState::BEYOND_SOFT), "{s:?}");
    let e = m.state().unwrap_err();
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
    assert_eq!(e.kind(), ErrorKind::Saturated);
    assert!(s.position <= 1.5 + 1e-3);
    m.reset().unwrap();
    m.move_ramp(0.0, None, None).unwrap();
    m.wait_motion(LONG).unwrap();
}

#[test]
fn integer_variants_plain_acks_and_broadcasts() {
    let (_bus, sim, mut m) = one_module();
    m.home_and_wait(LONG).unwrap();
    let ratio = m.info().inc_ratio;
    let link = m.link_mut();
    let one = id(1);
    // IRAMP with the extended ack: the position comes back in ticks.
    let r = link
        .request(
            one,
            Request::Motion(Motion::extended(MotionValue::IRamp((0.5 * ratio) as i32))),
        )
        .unwrap();
    assert!(matches!(
        r,
        Reply::MotionExtAck {
            kind: fmc_powercube::codec::MotionKind::IRamp,
            ..
        }
    ));
    link.sleep(Duration::from_secs(3)).unwrap();
    let p = link.get_f64(one, ParamId::ActPos).unwrap();
    assert!((p - 0.5).abs() < 1e-3, "{p}");
    let ticks = link.get(one, ParamId::ActPosInc).unwrap();
    assert_eq!(ticks, ParamValue::I32((p * ratio).round() as i32));
    // ISTEP, IVEL, ICUR (both widths) with plain acks.
    let r = link
        .request(
            one,
            Request::Motion(Motion::plain(MotionValue::IStep {
                position: 0,
                time_ms: 500,
            })),
        )
        .unwrap();
    assert!(matches!(r, Reply::MotionAck { .. }));
    link.sleep(Duration::from_secs(1)).unwrap();
    assert!(link.get_f64(one, ParamId::ActPos).unwrap().abs() < 2e-3);
    link.request(
        one,
        Request::Motion(Motion::plain(MotionValue::IVel((0.2 * ratio) as i32))),
    )
    .unwrap();
    link.sleep(Duration::from_secs(1)).unwrap();
    let v = link.get_f64(one, ParamId::ActVel).unwrap();
    assert!((v - 0.2).abs() < 0.01, "{v}");
    for raw in [RawCurrent::I16(50), RawCurrent::I32(50)] {
        link.request(one, Request::Motion(Motion::plain(MotionValue::ICur(raw))))
            .unwrap();
        link.sleep(Duration::from_millis(100)).unwrap();
        // 50 digits of ±500 = MaxCur / 10 = 1 A.
        let i = link.get_f64(one, ParamId::Cur).unwrap();
        assert!((i - 1.0).abs() < 0.01, "{i}");
    }
    // Broadcasts: SAVE POSITION, SET BAUD RATE, HALT, RESET (no replies).
    link.broadcast(BroadcastCommand::SavePosition).unwrap();
    link.sleep(Duration::from_millis(10)).unwrap();
    let saved = link.get_f64(one, ParamId::SavePos).unwrap();
    let now = sim.with_module(one, |s| s.position()).unwrap();
    assert!((saved - now).abs() < 0.01);
    link.broadcast(BroadcastCommand::SetBaudRate(BaudCode::K500))
        .unwrap();
    link.sleep(Duration::from_millis(10)).unwrap();
    assert_eq!(
        link.get(one, ParamId::DefCanBaudRate).unwrap(),
        ParamValue::U8(2)
    );
    link.send(HostMessage::Broadcast {
        command: BroadcastCommand::Halt,
        padded: true,
    })
    .unwrap();
    link.sleep(Duration::from_millis(10)).unwrap();
    let s = sim.with_module(one, |s| s.state()).unwrap();
    assert!(s.contains(CubeState::HALTED));
    link.broadcast(BroadcastCommand::Reset).unwrap();
    link.sleep(Duration::from_millis(10)).unwrap();
    assert!(
        !sim.with_module(one, |s| s.state())
            .unwrap()
            .contains(CubeState::HALTED)
    );
    // RECALC PID and SAVE PARAMETERS are acknowledged.
    link.request(
        one,
        Request::Simple(fmc_powercube::codec::Command::RecalcPid),
    )
    .unwrap();
    link.request(
        one,
        Request::Simple(fmc_powercube::codec::Command::SaveParameters),
    )
    .unwrap();
    assert_eq!(
        link.get(one, ParamId::DefBurnCount).unwrap(),
        ParamValue::U8(1)
    );
    // DISABLE_ACK: writes are no longer acknowledged (the driver times out).
    let cfg = ConfigWord::DISABLE_ACK.0 | 0x0000_0118;
    link.set(one, ParamId::Config, ParamValue::U32(cfg))
        .unwrap();
    let e = link
        .set(one, ParamId::MaxVel, ParamValue::F32(1.0))
        .unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Timeout);
    assert_eq!(e.module(), Some(one));
}

#[test]
fn discover_finds_the_thesis_arm() {
    let (_bus, _sim, chain) = thesis_arm(ChainConfig::default());
    assert_eq!(chain.dof(), 6);
    let serials: Vec<u32> = chain.infos().iter().map(|i| i.serial).collect();
    // Each module its own serial number: the module file's plus the address minus one.
    assert_eq!(serials, [110001, 110002, 90003, 90004, 90505, 90506]);
    let ids: Vec<u8> = chain.ids().iter().map(|i| i.get()).collect();
    assert_eq!(ids, [1, 2, 3, 4, 5, 6]);
    // A chain of a missing module fails naming it.
    let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
    let _sim = SimArm::first_n(&bus, 2).unwrap();
    let e = PowerCubeChain::new(bus.node(), &[id(1), id(7)], ChainConfig::default()).unwrap_err();
    assert!(
        matches!(e, PowerCubeError::NotFound(m) if m == id(7)),
        "{e}"
    );
}

fn home_and_stream(chain: &mut PowerCubeChain<VirtualNode>, cycles: usize) -> JointStates {
    let mut cmd = JointCommands::new(6);
    for k in 0..6 {
        cmd.set(k, JointCommand::velocity(0.05).unwrap()).unwrap();
    }
    let mut st = JointStates::new(6);
    for _ in 0..cycles {
        chain.cycle(&cmd, &mut st).unwrap();
        chain.link_mut().sleep(Duration::from_millis(5)).unwrap();
    }
    st
}

#[test]
fn the_reference_sequence_on_the_six_module_arm() {
    // Homing → ramp move (synchronised) → velocity streaming → halt → reset.
    let cfg = ChainConfig {
        sync_motion: true,
        ..ChainConfig::default()
    };
    let (_bus, sim, mut chain) = thesis_arm(cfg);
    chain.reset_all().unwrap();
    chain.home_all(LONG).unwrap();
    for k in 1..=6 {
        let s = sim.with_module(id(k), |s| s.state()).unwrap();
        assert!(s.contains(CubeState::HOME_OK), "module {k}: {s}");
    }

    // Ramp move, all joints start on one broadcast.
    let target = [0.4, -0.3, 0.5, -0.6, 0.7, -0.2];
    let mut cmd = JointCommands::new(6);
    for (k, q) in target.iter().enumerate() {
        cmd.set(k, JointCommand::position_with_speed(*q, 0.5).unwrap())
            .unwrap();
    }
    chain.write(&cmd).unwrap();
    chain.wait_all_motion(LONG).unwrap();
    let mut st = JointStates::new(6);
    chain.read(&mut st).unwrap();
    for (k, q) in target.iter().enumerate() {
        // Within 3 mrad: the joint sticks (Karnopp friction) near the target.
        assert!(
            (st.as_slice()[k].position - q).abs() < 3e-3,
            "joint {k}: {:?}",
            st.as_slice()[k]
        );
    }

    // Velocity streaming: 200 cycles of one command + one extended ack per module.
    chain.set_sync_motion(false).unwrap();
    let mut cmd = JointCommands::new(6);
    let v = [0.1, -0.1, 0.2, -0.2, 0.3, -0.3];
    for (k, x) in v.iter().enumerate() {
        cmd.set(k, JointCommand::velocity(*x).unwrap()).unwrap();
    }
    let t0 = chain.link_mut().now();
    for _ in 0..200 {
        chain.cycle(&cmd, &mut st).unwrap();
        chain.link_mut().sleep(Duration::from_millis(5)).unwrap();
    }
    let dt = (chain.link_mut().now() - t0).as_secs_f64();
    for (k, x) in v.iter().enumerate() {
        let s = st.as_slice()[k];
        assert!((s.velocity - x).abs() < 0.02, "joint {k}: {s:?}");
        let moved = s.position - target[k];
        assert!(
            (moved - x * dt).abs() < 0.1,
            "joint {k}: moved {moved} in {dt} s"
        );
    }

    // Halt (broadcast): every module halted, streaming refused.
    chain.halt_all().unwrap();
    chain.link_mut().sleep(Duration::from_millis(10)).unwrap();
    for s in chain.read_states().unwrap() {
        assert!(
            s.contains(CubeState::HALTED | CubeState::BRAKEACTIVE),
            "{s}"
        );
    }
    let e = chain.cycle(&cmd, &mut st).unwrap_err();
    assert!(
        matches!(e, PowerCubeError::Halted { module } if module == id(1)),
        "{e}"
    );

    // Reset: works again, still homed.
    chain.reset_all().unwrap();
    let st = home_and_stream(&mut chain, 20);
    assert!(st.as_slice().iter().all(|s| s.velocity > 0.0));
}

#[test]
fn sync_motion_starts_every_module_on_the_broadcast() {
    let (_bus, sim, mut chain) = thesis_arm(ChainConfig::default());
    chain.home_all(LONG).unwrap();
    chain.set_sync_motion(true).unwrap();
    let before: Vec<f64> = (1..=6)
        .map(|k| sim.with_module(id(k), |s| s.position()).unwrap())
        .collect();
    let link = chain.link_mut();
    for k in 1..=6 {
        link.request(
            id(k),
            Request::Motion(Motion::plain(MotionValue::velocity(0.2).unwrap())),
        )
        .unwrap();
    }
    link.sleep(Duration::from_millis(500)).unwrap();
    for k in 1..=6u8 {
        let p = sim.with_module(id(k), |s| s.position()).unwrap();
        // Settling after homing only (a fraction of a milliradian).
        assert!(
            (p - before[usize::from(k) - 1]).abs() < 2e-3,
            "module {k} moved before START"
        );
    }
    link.broadcast(BroadcastCommand::StartMotion).unwrap();
    link.sleep(Duration::from_millis(500)).unwrap();
    for k in 1..=6u8 {
        let p = sim.with_module(id(k), |s| s.position()).unwrap();
        assert!(
            p - before[usize::from(k) - 1] > 0.03,
            "module {k} did not start"
        );
    }
}

fn fault_case(inject: Injection, expected: ErrorKind, check: impl Fn(&PowerCubeError) -> bool) {
    let (_bus, sim, mut chain) = thesis_arm(ChainConfig::default());
    chain.home_all(LONG).unwrap();
    home_and_stream(&mut chain, 5);
    let victim = id(3);
    assert!(sim.inject(victim, inject));
    let mut cmd = JointCommands::new(6);
    for k in 0..6 {
        cmd.set(k, JointCommand::velocity(0.05).unwrap()).unwrap();
    }
    let mut st = JointStates::new(6);
    // The very next cycle reports it.
    let e = chain.cycle(&cmd, &mut st).unwrap_err();
    assert_eq!(e.kind(), expected, "{inject:?}: {e}");
    assert_eq!(e.module(), Some(victim), "{inject:?}: {e}");
    assert!(check(&e), "{inject:?}: {e}");
    // Halt + reset: the arm works again.
    chain.halt_all().unwrap();
    chain.reset_all().unwrap();
    let st = home_and_stream(&mut chain, 20);
    assert!(
        st.as_slice()
            .iter()
            .all(|s| (s.velocity - 0.05).abs() < 0.02),
        "{st:?}"
    );
}

#[test]
fn over_temperature_is_a_device_fault() {
    fault_case(
        Injection::OverTemperature,
        ErrorKind::DeviceFault,
        |e| matches!(e, PowerCubeError::Fault { fault: Fault::Power, state, .. } if state.contains(CubeState::POW_WDG_TEMP)),
    );
}

#[test]
fn following_error_is_a_device_fault() {
    fault_case(Injection::FollowingError, ErrorKind::DeviceFault, |e| {
        matches!(
            e,
            PowerCubeError::Fault {
                fault: Fault::FollowingError,
                ..
            }
        )
    });
}

#[test]
fn power_fault_is_a_device_fault() {
    fault_case(
        Injection::PowerFault,
        ErrorKind::DeviceFault,
        |e| matches!(e, PowerCubeError::Fault { fault: Fault::Power, state, .. } if state.contains(CubeState::POW_VOLT_ERR)),
    );
}

#[test]
fn watchdog_timeout_is_a_disconnection() {
    fault_case(Injection::WatchdogTimeout, ErrorKind::Disconnected, |e| {
        matches!(
            e,
            PowerCubeError::Fault {
                fault: Fault::Communication,
                ..
            }
        )
    });
}

#[test]
fn lost_replies_are_a_timeout_naming_the_module() {
    fault_case(Injection::LoseReplies(1), ErrorKind::Timeout, |e| {
        matches!(e, PowerCubeError::DeadlineMissed { .. })
    });
}

#[test]
fn a_jammed_joint_builds_a_following_error() {
    let (_bus, sim, mut chain) = thesis_arm(ChainConfig::default());
    chain.home_all(LONG).unwrap();
    sim.inject(id(2), Injection::Jam(true));
    let mut cmd = JointCommands::new(6);
    cmd.set(1, JointCommand::velocity(0.5).unwrap()).unwrap();
    let mut st = JointStates::new(6);
    let mut err = None;
    for _ in 0..200 {
        if let Err(e) = chain.cycle(&cmd, &mut st) {
            err = Some(e);
            break;
        }
        chain.link_mut().sleep(Duration::from_millis(5)).unwrap();
    }
    let e = err.expect("a following error");
    assert!(
        matches!(e, PowerCubeError::Fault { module, fault: Fault::FollowingError, .. } if module == id(2)),
        "{e}"
    );
    sim.inject(id(2), Injection::Jam(false));
    chain.reset_all().unwrap();
    chain.cycle(&cmd, &mut st).unwrap();
}

#[test]
fn the_comm_watchdog_halts_modules_the_host_stops_refreshing() {
    let cfg = ChainConfig {
        watchdog: true,
        ..ChainConfig::default()
    };
    let (_bus, _sim, mut chain) = thesis_arm(cfg);
    chain.home_all(LONG).unwrap();
    // Cycles refresh the watchdog: a second of streaming is fine.
    home_and_stream(&mut chain, 100);
    // Stop cycling for longer than the 100 ms time-out.
    chain.link_mut().sleep(Duration::from_millis(300)).unwrap();
    let mut st = JointStates::new(6);
    let e = chain.read(&mut st).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Disconnected, "{e}");
    assert!(matches!(
        e,
        PowerCubeError::Fault {
            fault: Fault::Communication,
            ..
        }
    ));
    chain.refresh_watchdog().unwrap();
    chain.reset_all().unwrap();
    home_and_stream(&mut chain, 10);
}

#[test]
fn a_missed_cycle_deadline_names_the_late_module() {
    let (_bus, _sim, mut chain) = thesis_arm(ChainConfig::default());
    chain.home_all(LONG).unwrap();
    // Six commands and six acks need 1.5 ms at 1 Mbit/s; 1 ms cannot hold them.
    chain.set_cycle_deadline(Duration::from_millis(1));
    let mut cmd = JointCommands::new(6);
    for k in 0..6 {
        cmd.set(k, JointCommand::velocity(0.0).unwrap()).unwrap();
    }
    let mut st = JointStates::new(6);
    let e = chain.cycle(&cmd, &mut st).unwrap_err();
    let PowerCubeError::DeadlineMissed { module, deadline } = e else {
        panic!("{e}")
    };
    assert_eq!(deadline, Duration::from_millis(1));
    // Replies arbitrate by identifier, so the highest address is the one that is late.
    assert!(module.get() >= 4, "{module}");
    assert!(chain.stats().missed >= 1);
    // Late replies are discarded; with room the next cycle works.
    chain.set_cycle_deadline(Duration::from_millis(20));
    chain.cycle(&cmd, &mut st).unwrap();
}

#[test]
fn read_modes_and_step_streaming_and_effort() {
    let maps = vec![
        Some(CurrentTorqueMap {
            dead_band: 0.8,
            torque_per_amp: 9.6,
        }),
        Some(CurrentTorqueMap {
            dead_band: 0.8,
            torque_per_amp: 9.6,
        }),
    ];
    let bus = VirtualBus::new(BitRate::K500, ClockMode::Simulated);
    let sim = SimArm::first_n(&bus, 2).unwrap();
    let cfg = ChainConfig {
        torque_maps: maps,
        position_mode: PositionMode::Step(Duration::from_millis(50)),
        ..ChainConfig::default()
    };
    let mut chain = PowerCubeChain::new(bus.node(), &[id(1), id(2)], cfg).unwrap();
    chain.home_all(LONG).unwrap();
    // Step streaming: a new target every 20 ms, 50 ms horizon (as COB streams).
    let mut cmd = JointCommands::new(2);
    let mut st = JointStates::new(2);
    for k in 0..100 {
        let q = 0.002 * f64::from(k);
        cmd.set_positions(&[q, -q]).unwrap();
        chain.cycle(&cmd, &mut st).unwrap();
        chain.link_mut().sleep(Duration::from_millis(20)).unwrap();
    }
    chain.link_mut().sleep(Duration::from_millis(200)).unwrap();
    chain.set_read_mode(ReadMode::Full);
    chain.read(&mut st).unwrap();
    assert!((st.as_slice()[0].position - 0.198).abs() < 2e-3, "{st:?}");
    assert!((st.as_slice()[1].position + 0.198).abs() < 2e-3, "{st:?}");
    // Effort through the dead-band map: 4.8 N·m → 0.8 + 0.5 A = 1.3 A.
    cmd.set(0, JointCommand::effort(4.8).unwrap()).unwrap();
    cmd.set(1, JointCommand::effort(0.0).unwrap()).unwrap();
    chain.write(&cmd).unwrap();
    chain.link_mut().sleep(Duration::from_millis(100)).unwrap();
    let i = sim.with_module(id(1), |s| s.current()).unwrap();
    assert!((i - 1.3).abs() < 0.01, "{i}");
    chain.set_read_mode(ReadMode::Fast);
    chain.read(&mut st).unwrap();
    assert!((st.as_slice()[0].effort - 4.8).abs() < 0.1, "{st:?}");
    // Wrong lengths are refused.
    let e = chain.read(&mut JointStates::new(3)).unwrap_err();
    assert!(matches!(
        e,
        PowerCubeError::WrongLength {
            expected: 2,
            got: 3
        }
    ));
}

#[test]
fn the_chain_reaches_the_bus_limited_rate() {
    // Bound at 1 Mbit/s: per module FVEL_EXT (6 bytes, 115 bits) + ext ack (8 bytes,
    // 135 bits); six modules: 1500 bits, 666.7 Hz.
    let bound = cycle_rate(&[6, 8].repeat(6), BitRate::M1);
    assert!((bound - 666.67).abs() < 0.01);
    let (bus, _sim, mut chain) = thesis_arm(ChainConfig::default());
    chain.home_all(LONG).unwrap();
    let mut cmd = JointCommands::new(6);
    for k in 0..6 {
        cmd.set(k, JointCommand::velocity(0.01).unwrap()).unwrap();
    }
    let mut st = JointStates::new(6);
    let n: u32 = 1000;
    let t0 = chain.link_mut().now();
    let s0 = bus.stats();
    for _ in 0..n {
        chain.cycle(&cmd, &mut st).unwrap();
    }
    let dt = (chain.link_mut().now() - t0).as_secs_f64();
    let rate = f64::from(n) / dt;
    let s1 = bus.stats();
    assert_eq!(s1.frames - s0.frames, 12 * u64::from(n));
    assert!(rate >= 0.9 * bound, "{rate} Hz of {bound} Hz");
    assert!(rate <= bound * 1.0001, "faster than the bus: {rate}");
}

#[test]
fn bus_specs_open_with_the_simulated_arm_they_ask_for() {
    use fmc_powercube::bus::BusSpec;
    use fmc_powercube::sim::{DEFAULT_SIM_MODULES, SimulatorError, open_bus};
    let spec = |s: &str| s.parse::<BusSpec>().unwrap();
    let (bus, arm) = open_bus(&spec("sim")).unwrap();
    let arm = arm.expect("a simulated arm");
    assert_eq!(arm.ids().len(), DEFAULT_SIM_MODULES);
    let mut chain = PowerCubeChain::discover(bus, ChainConfig::default()).unwrap();
    assert_eq!(chain.dof(), 6);
    chain.home_all(LONG).unwrap();
    // `virtual`: the bus alone.
    let (bus, arm) = open_bus(&spec("virtual")).unwrap();
    assert!(arm.is_none());
    assert!(bus.virtual_bus().is_some());
    let e = PowerCubeChain::discover(bus, ChainConfig::default()).unwrap_err();
    assert!(matches!(e, PowerCubeError::Config(_)), "{e}");
    // More modules than addresses.
    let e = open_bus(&spec("sim:32")).unwrap_err();
    assert!(matches!(e, SimulatorError::TooManyModules(32)), "{e}");
    assert_eq!(e.kind(), ErrorKind::Configuration);
}
