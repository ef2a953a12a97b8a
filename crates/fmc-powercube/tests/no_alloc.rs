//! A chain streaming cycle (`cycle`, `Arm::exchange`, a read and a write) and a wait on a
//! bus pacer allocate nothing on the host thread once warmed up: a counting global
//! allocator proves it.

use std::time::Duration;

use fmc_devices::{Arm, Clock, JointCommand, JointCommands, JointStates, Pacer};
use fmc_powercube::bus::{BitRate, ClockMode, VirtualBus};
use fmc_powercube::sim::SimArm;
use fmc_powercube::{ChainConfig, PowerCubeChain};

#[global_allocator]
static GLOBAL: fmc_testkit::CountingAllocator = fmc_testkit::CountingAllocator;

#[test]
fn chain_cycles_allocate_nothing() -> Result<(), Box<dyn std::error::Error>> {
    fmc_testkit::assert_counting();
    let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
    let _sim = SimArm::thesis(&bus)?;
    let cfg = ChainConfig {
        watchdog: true,
        ..ChainConfig::default()
    };
    let mut chain = PowerCubeChain::discover(bus.node(), cfg)?;
    chain.home_all(Duration::from_secs(60))?;
    let mut cmd = JointCommands::new(6);
    for k in 0..6 {
        cmd.set(k, JointCommand::velocity(0.05)?)?;
    }
    let mut st = JointStates::new(6);
    let mut pacer = bus.pacer();
    let period = Duration::from_millis(5);
    let mut cycle = |chain: &mut PowerCubeChain<_>, st: &mut JointStates| {
        chain.cycle(&cmd, st)?;
        chain.exchange(&cmd, st)?;
        chain.read(st)?;
        chain.write(&cmd)?;
        let next = pacer.now() + period;
        pacer.wait_until(next)?;
        Ok::<(), Box<dyn std::error::Error>>(())
    };
    // Warm up: queues reach their working size.
    for _ in 0..50 {
        cycle(&mut chain, &mut st)?;
    }
    let mut result = Ok(());
    let n = fmc_testkit::allocations_in(|| {
        for _ in 0..200 {
            if let Err(e) = cycle(&mut chain, &mut st) {
                result = Err(e);
                break;
            }
        }
    });
    result?;
    assert_eq!(n, 0, "{n} allocations in 200 cycles");
    Ok(())
}
