//! The closed loop through `Arm::exchange` on the thesis's six-module arm
//! (`fmc_powercube::sim::SimArm::thesis`) on a simulated 1 Mbit/s virtual bus: frames per
//! cycle, bus time per exchange, the highest control rate the chain sustains
//! (1 / bus time per exchange) and its fraction of the bus-limited rate (the bit time of
//! exactly the frames the exchange put on the bus, back to back). For comparison, the
//! same loop through `write` then `read`, and a loop paced by the bus at 600 Hz.
//!
//! All figures are bus time: the bus runs in simulated (discrete-event) time, so they are
//! exact and do not depend on the machine.
//!
//! ```sh
//! cargo run -p fmc-powercube --example exchange_rate
//! ```
#![allow(clippy::print_stdout)] // an example that prints its figures

use std::error::Error;
use std::time::Duration;

use fmc_devices::{Arm, Clock, JointCommand, JointCommands, JointStates, Pacer};
use fmc_powercube::bus::{BitRate, ClockMode, CycleUsage, VirtualBus};
use fmc_powercube::sim::SimArm;
use fmc_powercube::{ChainConfig, PowerCubeChain};

const CYCLES: u64 = 2000;

/// A proportional velocity loop holding every joint at `target` rad, closed through the
/// states the previous cycle returned.
fn law(states: &JointStates, target: f64, cmd: &mut JointCommands) -> Result<(), Box<dyn Error>> {
    for (k, s) in states.as_slice().iter().enumerate() {
        let v = (4.0 * (target - s.position)).clamp(-0.5, 0.5);
        cmd.set(k, JointCommand::velocity(v)?)?;
    }
    Ok(())
}

fn print(what: &str, u: &CycleUsage) {
    println!(
        "{what:<14} {:>5.1} frames/cycle  {:>6.0} bits/cycle  {:>8.1} µs/cycle  {:>6.1} Hz sustained  \
         bus limit {:>6.1} µs = {:>6.1} Hz  fraction {:.4}",
        u.frames_per_cycle(),
        u.bits_per_cycle(),
        u.time_per_cycle().as_secs_f64() * 1e6,
        u.cycle_rate(),
        u.bus_limited_time_per_cycle().as_secs_f64() * 1e6,
        u.bus_limited_rate(),
        u.fraction_of_bus_limit(),
    );
}

fn main() -> Result<(), Box<dyn Error>> {
    let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
    let _arm = SimArm::thesis(&bus)?;
    let mut chain = PowerCubeChain::discover(bus.node(), ChainConfig::default())?;
    chain.home_all(Duration::from_secs(60))?;
    let n = chain.dof();
    let mut st = JointStates::new(n);
    let mut cmd = JointCommands::new(n);
    chain.read(&mut st)?;

    println!(
        "{n} modules, {} bit/s, {CYCLES} cycles of a proportional velocity loop (bus time)",
        bus.rate().bits_per_second()
    );
    let x = bus.measure(CYCLES, |_| {
        law(&st, 0.1, &mut cmd)?;
        chain.exchange(&cmd, &mut st)?;
        Ok::<(), Box<dyn Error>>(())
    })?;
    print("exchange", &x);
    let rw = bus.measure(CYCLES / 4, |_| {
        law(&st, -0.1, &mut cmd)?;
        chain.write(&cmd)?;
        chain.read(&mut st)?;
        Ok::<(), Box<dyn Error>>(())
    })?;
    print("write + read", &rw);

    // Paced by the bus: a pacer node sets the period in bus time.
    let mut pacer = bus.pacer();
    let period = Duration::from_nanos(1_666_667);
    let mut next = pacer.now();
    let mut late = 0u32;
    let paced = bus.measure(600, |_| {
        law(&st, 0.0, &mut cmd)?;
        chain.exchange(&cmd, &mut st)?;
        next += period;
        if pacer.now() > next {
            late += 1;
        }
        pacer.wait_until(next)?;
        Ok::<(), Box<dyn Error>>(())
    })?;
    println!(
        "paced at {:.1} Hz: {late} late cycles of 600, bus load {:.1} %, {} missed deadlines",
        1.0 / period.as_secs_f64(),
        100.0 * paced.bits as f64
            / f64::from(bus.rate().bits_per_second())
            / paced.elapsed.as_secs_f64(),
        chain.stats().missed
    );
    Ok(())
}
