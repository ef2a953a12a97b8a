//! Driver ↔ simulated module over the socketcand backend on TCP loopback: the driver is
//! a socketcand client of fmc-can's server, which serves a paced virtual bus; the
//! simulated modules are on the bus directly or themselves socketcand clients. (The
//! server's protocol as raw TCP clients see it is tested in fmc-can.)
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // helpers outside #[test] fns

use std::time::Duration;

use fmc_devices::{Arm, Error, ErrorKind, JointCommand, JointCommands, JointModule, JointStates};
use fmc_powercube::bus::{BitRate, ClockMode, SocketcandClient, SocketcandServer, VirtualBus};
use fmc_powercube::codec::{ModuleId, ParamId, ParamValue};
use fmc_powercube::sim::{Injection, ModuleSpec, SimArm, SimModule, SimRunner};
use fmc_powercube::{
    ChainConfig, CubeState, ModuleConfig, PowerCube, PowerCubeChain, PowerCubeError,
};

const LONG: Duration = Duration::from_secs(60);
const TCP: Duration = Duration::from_secs(10);

fn id(n: u8) -> ModuleId {
    ModuleId::new(n).unwrap()
}

fn server() -> (VirtualBus, SocketcandServer) {
    let bus = VirtualBus::new(BitRate::M1, ClockMode::Paced);
    let srv = SocketcandServer::spawn("127.0.0.1:0".parse().unwrap(), bus.clone(), "can0").unwrap();
    (bus, srv)
}

fn client(srv: &SocketcandServer) -> SocketcandClient {
    SocketcandClient::connect(srv.addr(), "can0", TCP).unwrap()
}

#[test]
fn module_commands_over_socketcand_with_the_simulator_as_a_client_too() {
    let (_bus, srv) = server();
    // The simulated module reaches the bus through its own socketcand connection.
    let sim_module = SimModule::new(id(5), ModuleSpec::pw090().unwrap()).unwrap();
    let runner = SimRunner::spawn(client(&srv), vec![sim_module], None).unwrap();
    let cfg = ModuleConfig {
        reply_timeout: Duration::from_secs(2),
        ..ModuleConfig::default()
    };
    let mut m = PowerCube::open(client(&srv), id(5), cfg).unwrap();
    assert_eq!(m.info().serial, 90505);
    m.reset().unwrap();
    m.home_and_wait(LONG).unwrap();
    m.move_ramp(0.3, Some(1.0), Some(4.0)).unwrap();
    let s = m.wait_motion(LONG).unwrap();
    assert!((s.position - 0.3).abs() < 3e-3, "{s:?}");
    m.move_step(0.1, Duration::from_millis(300)).unwrap();
    let s = m.wait_motion(LONG).unwrap();
    assert!((s.position - 0.1).abs() < 3e-3, "{s:?}");
    m.set_velocity(0.2).unwrap();
    std::thread::sleep(Duration::from_millis(600));
    let v = m.status().unwrap().velocity;
    assert!((v - 0.2).abs() < 0.02, "{v}");
    m.set_current(0.3).unwrap(); // inside the dead band: stops
    std::thread::sleep(Duration::from_millis(300));
    let s = m.status().unwrap();
    assert!(
        s.velocity.abs() < 1e-3 && (s.current - 0.3).abs() < 0.01,
        "{s:?}"
    );
    m.set_max_velocity(1.5).unwrap();
    assert!((m.max_velocity().unwrap() - 1.5).abs() < 1e-6);
    m.halt().unwrap();
    assert!(m.status().unwrap().state.contains(CubeState::HALTED));
    assert!(matches!(
        m.set_velocity(0.1),
        Err(PowerCubeError::Halted { .. })
    ));
    m.reset().unwrap();
    m.command(JointCommand::position(0.0).unwrap()).unwrap();
    m.wait_motion(LONG).unwrap();
    assert!(m.state().unwrap().position.abs() < 3e-3);
    // Injected lost replies time out naming the module.
    runner.modules()[0]
        .lock()
        .unwrap()
        .inject(Injection::LoseReplies(1));
    let e = m.status().unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Timeout);
    assert_eq!(e.module(), Some(id(5)));
    m.status().unwrap();
}

#[test]
fn the_six_module_arm_over_socketcand() {
    let (bus, srv) = server();
    let sim = SimArm::thesis(&bus).unwrap();
    let cfg = ChainConfig {
        reply_timeout: Duration::from_secs(2),
        cycle_deadline: Duration::from_secs(2),
        sync_motion: true,
        ..ChainConfig::default()
    };
    let mut chain = PowerCubeChain::discover(client(&srv), cfg).unwrap();
    assert_eq!(chain.dof(), 6);
    chain.reset_all().unwrap();
    chain.home_all(LONG).unwrap();
    let mut cmd = JointCommands::new(6);
    cmd.set_positions(&[0.1, -0.1, 0.1, -0.1, 0.1, -0.1])
        .unwrap();
    chain.write(&cmd).unwrap();
    chain.wait_all_motion(LONG).unwrap();
    let mut st = JointStates::new(6);
    chain.read(&mut st).unwrap();
    for (k, s) in st.as_slice().iter().enumerate() {
        let want = if k % 2 == 0 { 0.1 } else { -0.1 };
        assert!((s.position - want).abs() < 3e-3, "joint {k}: {s:?}");
    }
    chain.set_sync_motion(false).unwrap();
    for k in 0..6 {
        cmd.set(k, JointCommand::velocity(0.1).unwrap()).unwrap();
    }
    for _ in 0..50 {
        chain.cycle(&cmd, &mut st).unwrap();
        std::thread::sleep(Duration::from_millis(5));
    }
    sim.inject(id(4), Injection::OverTemperature);
    let e = chain.cycle(&cmd, &mut st).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::DeviceFault, "{e}");
    assert_eq!(e.module(), Some(id(4)));
    chain.halt_all().unwrap();
    chain.reset_all().unwrap();
    chain.cycle(&cmd, &mut st).unwrap();
    assert!(bus.stats().frames > 500);
}

#[test]
fn a_driver_borrowing_a_client_reaches_a_module_on_the_served_bus() {
    let (bus, srv) = server();
    let _sim = SimArm::first_n(&bus, 1).unwrap();
    let mut c = client(&srv);
    let cfg = ModuleConfig {
        reply_timeout: Duration::from_secs(2),
        ..ModuleConfig::default()
    };
    let mut m = PowerCube::open(&mut c, id(1), cfg).unwrap();
    assert_eq!(m.get_param(ParamId::DefAddress).unwrap(), ParamValue::U8(1));
    assert_eq!(
        m.get_param(ParamId::DefVersion).unwrap(),
        ParamValue::U16(0x4638)
    );
    assert_eq!(srv.sessions(), 1);
}
