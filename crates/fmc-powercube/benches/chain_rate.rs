//! The chain driver's full-arm update rate on the virtual bus, in **bus time**: the bus
//! runs in simulated time (it models every frame's worst-case bit time at 1 Mbit/s and
//! advances only when every node waits), so `iter_custom` reports the bus time per
//! streaming cycle (six FVEL_EXT commands and six extended acks). The bound from the frame
//! lengths is 6 × (115 + 135) bits = 1500 µs per cycle, 666.7 Hz; the report states the
//! ratio (`cargo bench -p fmc-powercube --bench chain_rate`).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stdout)] // a bench binary

use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use fmc_devices::{Arm, JointCommand, JointCommands, JointStates};
use fmc_powercube::bus::timing::cycle_rate;
use fmc_powercube::bus::{BitRate, ClockMode, VirtualBus};
use fmc_powercube::sim::SimArm;
use fmc_powercube::{ChainConfig, PowerCubeChain, ReadMode};

fn bench(c: &mut Criterion) {
    let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
    let _sim = SimArm::thesis(&bus).unwrap();
    let mut chain = PowerCubeChain::discover(bus.node(), ChainConfig::default()).unwrap();
    chain.home_all(Duration::from_secs(60)).unwrap();
    // Zero-velocity set-points: the same frames as any other FVEL_EXT, and the joints
    // stay inside their limits however long criterion runs.
    let mut cmd = JointCommands::new(6);
    for k in 0..6 {
        cmd.set(k, JointCommand::velocity(0.0).unwrap()).unwrap();
    }
    let mut st = JointStates::new(6);
    let bound = cycle_rate(&[6, 8].repeat(6), BitRate::M1);

    let mut g = c.benchmark_group("chain_6_modules_1M_bus_time");
    g.bench_function("cycle (command + ext ack per module)", |b| {
        b.iter_custom(|iters| {
            let t0 = chain.link_mut().now();
            for _ in 0..iters {
                chain.cycle(&cmd, &mut st).unwrap();
            }
            chain.link_mut().now() - t0
        })
    });
    g.bench_function("read (fast) + write", |b| {
        b.iter_custom(|iters| {
            let t0 = chain.link_mut().now();
            for _ in 0..iters {
                chain.read(&mut st).unwrap();
                chain.write(&cmd).unwrap();
            }
            chain.link_mut().now() - t0
        })
    });
    g.finish();

    // The headline numbers, measured once over 2000 cycles.
    let n = 2000u32;
    let t0 = chain.link_mut().now();
    for _ in 0..n {
        chain.cycle(&cmd, &mut st).unwrap();
    }
    let rate = f64::from(n) / (chain.link_mut().now() - t0).as_secs_f64();
    chain.set_read_mode(ReadMode::Fast);
    // read: GET 0x62 (2 bytes) → 8-byte reply, GET Cur (2) → 6; write: FVEL_EXT (6) → 8.
    let rw_bound = cycle_rate(&[2, 8, 2, 6, 6, 8].repeat(6), BitRate::M1);
    let t0 = chain.link_mut().now();
    for _ in 0..n / 4 {
        chain.read(&mut st).unwrap();
        chain.write(&cmd).unwrap();
    }
    let rw = f64::from(n / 4) / (chain.link_mut().now() - t0).as_secs_f64();
    println!(
        "cycle: {rate:.1} Hz of the {bound:.1} Hz bus limit ({:.1} %); read+write: {rw:.1} Hz of {rw_bound:.1} Hz ({:.1} %)",
        100.0 * rate / bound,
        100.0 * rw / rw_bound
    );
    assert!(rate >= 0.9 * bound, "below 90 % of the bus limit");
}

criterion_group!(benches, bench);
criterion_main!(benches);
