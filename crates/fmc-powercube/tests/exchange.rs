//! `Arm::exchange` on the PowerCube chain, on the virtual bus in simulated time: one
//! pipelined round per call (a command and an extended acknowledge per module), the same
//! positions as `write` then `read` at a third of the frames, and a closed loop through it
//! at the bus-limited rate (`examples/exchange_rate.rs` prints the same figures).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // helpers outside #[test] fns

use std::time::Duration;

use fmc_devices::{Arm, Clock, JointCommand, JointCommands, JointStates, Pacer};
use fmc_powercube::bus::{BitRate, ClockMode, VirtualBus, VirtualNode};
use fmc_powercube::sim::SimArm;
use fmc_powercube::{ChainConfig, PowerCubeChain};

const LONG: Duration = Duration::from_secs(60);

fn thesis_arm() -> (VirtualBus, SimArm, PowerCubeChain<VirtualNode>) {
    let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
    let sim = SimArm::thesis(&bus).unwrap();
    let mut chain = PowerCubeChain::discover(bus.node(), ChainConfig::default()).unwrap();
    chain.home_all(LONG).unwrap();
    (bus, sim, chain)
}

/// Through the trait, as a controller calls it.
fn exchange<A: Arm>(
    arm: &mut A,
    cmd: &JointCommands,
    st: &mut JointStates,
) -> Result<(), A::Error> {
    arm.exchange(cmd, st)
}

fn velocities(v: f64) -> JointCommands {
    let mut cmd = JointCommands::new(6);
    for k in 0..6 {
        cmd.set(k, JointCommand::velocity(v).unwrap()).unwrap();
    }
    cmd
}

#[test]
fn exchange_is_one_round_with_the_positions_of_write_then_read() {
    let (bus, _sim, mut chain) = thesis_arm();
    let q0 = [0.2, -0.1, 0.3, -0.2, 0.1, -0.3];
    let mut hold = JointCommands::new(6);
    hold.set_positions(&q0).unwrap();
    chain.write(&hold).unwrap();
    chain.wait_all_motion(LONG).unwrap();

    // At rest, holding the pose: exchange and write + read see the same positions; the
    // exchange costs 12 frames, write + read 36 (write: command + ack per module; read:
    // PosStateDio and current requests and replies).
    let mut sx = JointStates::new(6);
    let mut sr = JointStates::new(6);
    let s0 = bus.stats();
    exchange(&mut chain, &hold, &mut sx).unwrap();
    let s1 = bus.stats();
    chain.write(&hold).unwrap();
    chain.read(&mut sr).unwrap();
    let s2 = bus.stats();
    assert_eq!(s1.frames - s0.frames, 12);
    assert_eq!(s2.frames - s1.frames, 36);
    for k in 0..6 {
        let (x, r) = (sx.as_slice()[k].position, sr.as_slice()[k].position);
        assert!((x - q0[k]).abs() < 3e-3, "joint {k}: {x} for {}", q0[k]);
        assert!((x - r).abs() < 1e-6, "joint {k}: exchange {x}, read {r}");
    }

    // Moving at 0.2 rad/s: the exchange's positions are those of the moment its commands
    // arrived; a read after it sees them advanced by the velocity times the bus time in
    // between, never by more or less.
    let v = 0.2;
    let run = velocities(v);
    for _ in 0..200 {
        exchange(&mut chain, &run, &mut sx).unwrap();
    }
    // Exchange positions are sampled in [ta, tb], read positions in [tb, tc].
    let ta = chain.link_mut().now();
    exchange(&mut chain, &run, &mut sx).unwrap();
    chain.read(&mut sr).unwrap();
    let tc = chain.link_mut().now();
    let (lo, hi) = (0.0, v * (tc - ta).as_secs_f64());
    for k in 0..6 {
        let x = sx.as_slice()[k];
        let r = sr.as_slice()[k];
        let d = r.position - x.position;
        assert!(
            d >= lo - 1e-4 && d <= hi * 1.1 + 1e-4,
            "joint {k}: read − exchange = {d} rad, expected within [{lo}, {hi}]"
        );
        // Velocity by differencing acknowledged positions over bus time.
        assert!((x.velocity - v).abs() < 0.02, "joint {k}: {x:?}");
    }
    assert_eq!(chain.stats().missed, 0);
}

#[test]
fn the_closed_loop_through_exchange_runs_at_the_bus_limited_rate() {
    let (bus, sim, mut chain) = thesis_arm();
    let mut st = JointStates::new(6);
    let mut cmd = velocities(0.0);
    exchange(&mut chain, &cmd, &mut st).unwrap();
    // A proportional velocity loop holding every joint at 0.1 rad, closed through the
    // states each exchange returns.
    let target = 0.1;
    let usage = bus
        .measure(2000, |_| {
            for k in 0..6 {
                let e = target - st.as_slice()[k].position;
                cmd.set(k, JointCommand::velocity((4.0 * e).clamp(-0.5, 0.5))?)?;
            }
            exchange(&mut chain, &cmd, &mut st).map_err(Into::into)
        })
        .map_err(|e: Box<dyn std::error::Error>| e.to_string())
        .unwrap();
    // FVEL_EXT (6 bytes, 115 bits) and its extended ack (8 bytes, 135 bits) per module.
    assert_eq!(usage.frames_per_cycle(), 12.0);
    assert_eq!(usage.bits_per_cycle(), 1500.0);
    assert_eq!(
        usage.bus_limited_time_per_cycle(),
        Duration::from_micros(1500)
    );
    let fraction = usage.fraction_of_bus_limit();
    assert!(
        fraction >= 0.9,
        "{:.1} Hz of the {:.1} Hz bus limit ({fraction:.3})",
        usage.cycle_rate(),
        usage.bus_limited_rate()
    );
    assert!(fraction <= 1.0 + 1e-9, "faster than the bus: {fraction}");
    // The loop did its job: every joint is at the target.
    for k in 0..6 {
        assert!((st.as_slice()[k].position - target).abs() < 2e-3, "{st:?}");
        let truth = sim
            .with_module(fmc_powercube::ModuleId::new(k as u8 + 1).unwrap(), |m| {
                m.position()
            })
            .unwrap();
        assert!((truth - target).abs() < 2e-3, "joint {k}: {truth}");
    }
    assert_eq!(chain.stats().missed, 0);
}

#[test]
fn a_loop_paced_by_the_simulated_bus_keeps_its_period() {
    let (bus, _sim, mut chain) = thesis_arm();
    let mut pacer = bus.pacer();
    let mut st = JointStates::new(6);
    let cmd = velocities(0.05);
    // 600 Hz: above 90 % of the 666.7 Hz the exchange allows.
    let period = Duration::from_nanos(1_666_667);
    let mut next = pacer.now();
    let mut late = 0;
    let t0 = next;
    for _ in 0..600 {
        exchange(&mut chain, &cmd, &mut st).unwrap();
        next += period;
        if pacer.now() > next {
            late += 1;
        }
        pacer.wait_until(next).unwrap();
    }
    assert_eq!(late, 0);
    // 600 periods of bus time, exactly: the pacer sets the rate, not the machine.
    assert_eq!(pacer.now() - t0, period * 600);
    assert_eq!(bus.clock().now(), pacer.now());
    assert!((st.as_slice()[0].velocity - 0.05).abs() < 0.01, "{st:?}");
}

/// A closed velocity loop through `exchange` on lock-step modules (no module threads):
/// every state as bits, and the bus time and frame count at the end.
fn lock_step_loop(cycles: usize) -> (Vec<u64>, Duration, u64) {
    let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
    let _sim = SimArm::lock_step(&bus, SimArm::thesis_specs().unwrap()).unwrap();
    let mut chain = PowerCubeChain::discover(bus.node(), ChainConfig::default()).unwrap();
    chain.home_all(LONG).unwrap();
    let mut pacer = bus.pacer();
    let mut st = JointStates::new(6);
    let mut bits = Vec::new();
    let t0 = bus.now();
    for k in 0..cycles {
        // Toward 0.3 rad on every joint, proportionally.
        let mut cmd = JointCommands::new(6);
        for j in 0..6 {
            let v = (2.0 * (0.3 - st.as_slice()[j].position)).clamp(-0.5, 0.5);
            cmd.set(j, JointCommand::velocity(v).unwrap()).unwrap();
        }
        exchange(&mut chain, &cmd, &mut st).unwrap();
        bits.extend(
            st.as_slice()
                .iter()
                .flat_map(|s| [s.position.to_bits(), s.velocity.to_bits()]),
        );
        pacer
            .wait_until(t0 + Duration::from_millis(2 * (k as u64 + 1)))
            .unwrap();
    }
    (bits, bus.now() - t0, bus.stats().frames)
}

#[test]
fn lock_step_modules_answer_the_same_bit_for_bit_beside_busy_threads() {
    let quiet = lock_step_loop(300);
    // Two loops at once, beside threads that keep the cores busy.
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let burners: Vec<_> = (0..4)
        .map(|_| {
            let stop = std::sync::Arc::clone(&stop);
            std::thread::spawn(move || {
                let mut x = 1u64;
                while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                    x = x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
                }
                x
            })
        })
        .collect();
    let other = std::thread::spawn(|| lock_step_loop(300));
    let loaded = lock_step_loop(300);
    let other = other.join().unwrap();
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    for b in burners {
        b.join().unwrap();
    }
    // 300 cycles of 2 ms in bus time, 12 frames each after discovery and homing.
    assert_eq!(quiet.1, Duration::from_millis(600));
    assert!(quiet.0.iter().any(|b| f64::from_bits(*b) > 0.25));
    assert_eq!(loaded, quiet);
    assert_eq!(other, quiet);
}
