//! Driver ↔ simulated module over Linux SocketCAN on a `vcan` interface. Runs when
//! `vcan0` exists or can be created (`ip link add dev vcan0 type vcan`, as root);
//! otherwise prints why it did not run and passes.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)] // helpers outside #[test] fns
#![cfg(all(target_os = "linux", feature = "socketcan"))]

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use fmc_devices::JointModule;
use fmc_powercube::bus::SocketCanBus;
use fmc_powercube::codec::ModuleId;
use fmc_powercube::sim::{ModuleSpec, SimModule, SimRunner};
use fmc_powercube::{ModuleConfig, PowerCube};

const IFACE: &str = "vcan0";

/// `Ok(())` when `vcan0` is up, else why not.
fn vcan() -> Result<(), String> {
    let dev = format!("/sys/class/net/{IFACE}");
    if !Path::new(&dev).exists() {
        let add = Command::new("ip")
            .args(["link", "add", "dev", IFACE, "type", "vcan"])
            .output()
            .map_err(|e| format!("cannot run `ip`: {e}"))?;
        if !add.status.success() {
            return Err(format!(
                "`ip link add dev {IFACE} type vcan` failed: {} (no vcan module in this kernel, or not root)",
                String::from_utf8_lossy(&add.stderr).trim()
            ));
        }
    }
    let up = Command::new("ip")
        .args(["link", "set", "up", IFACE])
        .output()
        .map_err(|e| format!("cannot run `ip`: {e}"))?;
    if !up.status.success() {
        return Err(format!(
            "cannot bring {IFACE} up: {}",
            String::from_utf8_lossy(&up.stderr).trim()
        ));
    }
    Ok(())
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
