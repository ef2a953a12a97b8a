//! A chain streaming cycle (and a read and a write) allocates nothing on the host thread
//! once warmed up: a counting global allocator proves it.

use std::time::Duration;

use fmc_devices::{Arm, JointCommand, JointCommands, JointStates};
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
    // Warm up: queues reach their working size.
    for _ in 0..50 {
        chain.cycle(&cmd, &mut st)?;
        chain.read(&mut st)?;
        chain.write(&cmd)?;
    }
    let mut result = Ok(());
    let n = fmc_testkit::allocations_in(|| {
        for _ in 0..200 {
            if let Err(e) = chain
                .cycle(&cmd, &mut st)
                .and_then(|()| chain.read(&mut st))
                .and_then(|()| chain.write(&cmd))
            {
                result = Err(e);
                break;
            }
        }
    });
    result?;
    assert_eq!(n, 0, "{n} allocations in 200 cycles");
    Ok(())
}
