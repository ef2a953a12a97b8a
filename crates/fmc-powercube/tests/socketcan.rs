//! Driver ↔ simulated module over Linux SocketCAN on a `vcan` interface. Runs when
//! `vcan0` exists or can be created (`ip link add dev vcan0 type vcan`, as root);
//! otherwise prints why it did not run and passes.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)] // helpers outside #[test] fns
#![cfg(all(target_os = "linux", feature = "socketcan"))]

use std::time::Duration;

use fmc_devices::JointModule;
use fmc_powercube::bus::SocketCanBus;
use fmc_powercube::codec::ModuleId;
use fmc_powercube::sim::{ModuleSpec, SimModule, SimRunner};
use fmc_powercube::{ModuleConfig, PowerCube};

const IFACE: &str = "vcan0";

fn vcan() -> Result<(), String> {
    fmc_testkit::vcan(IFACE)
}

#[test]
fn driver_and_simulator_over_vcan() {
    if let Err(why) = vcan() {
        eprintln!("SKIPPED driver_and_simulator_over_vcan: {why}");
        return;
    }
    // (Frames, filters and the socket's clock are tested in fmc-can.)
    let id = ModuleId::new(1).unwrap();
    let sim = SimModule::new(id, ModuleSpec::pr090().unwrap()).unwrap();
    let _runner = SimRunner::spawn(SocketCanBus::open(IFACE).unwrap(), vec![sim], None).unwrap();
    let cfg = ModuleConfig {
        reply_timeout: Duration::from_secs(1),
        ..ModuleConfig::default()
    };
    let mut m = PowerCube::open(SocketCanBus::open(IFACE).unwrap(), id, cfg).unwrap();
    m.home_and_wait(Duration::from_secs(30)).unwrap();
    m.move_ramp(0.2, Some(1.0), Some(3.0)).unwrap();
    let s = m.wait_motion(Duration::from_secs(30)).unwrap();
    assert!((s.position - 0.2).abs() < 3e-3);
    m.set_velocity(0.1).unwrap();
    std::thread::sleep(Duration::from_millis(500));
    assert!((m.state().unwrap().velocity - 0.1).abs() < 0.02);
    JointModule::halt(&mut m).unwrap();
    m.reset().unwrap();
}
