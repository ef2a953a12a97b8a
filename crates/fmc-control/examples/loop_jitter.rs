//! A 1 kHz wall-clock control loop running the full position-based force-control cycle on
//! the 6-DOF PowerCube (the cycle of `benches/cycle.rs`), reporting the start-to-start
//! jitter of the loop runner as p50 / p99 / max and the overruns.
//!
//! `cargo run --release -p fmc-control --example loop_jitter [SECONDS]` (default 5 s).
#![allow(
    missing_docs,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::print_stdout
)]

#[path = "../tests/common/mod.rs"]
mod common;

use std::ops::ControlFlow;
use std::time::Instant;

use fmc_control::LoopRunner;
use fmc_devices::WallClock;
use fmc_math::Wrench;
use fmc_math::nalgebra::Vector3;

fn main() {
    let seconds: f64 = std::env::args()
        .nth(1)
        .map(|s| s.parse().expect("SECONDS must be a number"))
        .unwrap_or(5.0);
    let rate = 1000.0;
    let cycles = (seconds * rate) as u64;
    let (mut ctl, mut ft, mut arm) = common::compliant_cycle(
        rate,
        Wrench::new(Vector3::new(0.0, 0.0, 22.0), Vector3::zeros()),
    );
    let mut starts: Vec<Instant> = Vec::with_capacity(cycles as usize);
    let mut runner = LoopRunner::new(rate).unwrap();
    let mut clock = WallClock::new();
    let _ = runner.run(&mut clock, cycles, |_k, _t| {
        starts.push(Instant::now());
        arm.q.copy_from_slice(&common::CYCLE_POSE);
        std::hint::black_box(ctl.step(&mut ft, &mut arm).unwrap());
        ControlFlow::<()>::Continue(())
    });
    let period = 1.0 / rate;
    let mut jitter: Vec<f64> = starts
        .windows(2)
        .map(|w| ((w[1] - w[0]).as_secs_f64() - period).abs())
        .collect();
    jitter.sort_by(f64::total_cmp);
    let pick = |p: f64| jitter[((jitter.len() - 1) as f64 * p).round() as usize];
    let stats = runner.stats();
    println!(
        "{} cycles at {rate} Hz (wall clock): jitter p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs; \
         overruns {}; cycle body mean {:.2} µs, max {:.1} µs",
        stats.cycles,
        pick(0.5) * 1e6,
        pick(0.99) * 1e6,
        jitter.last().copied().unwrap_or(0.0) * 1e6,
        stats.overruns,
        stats.mean_busy_s * 1e6,
        stats.max_busy_s * 1e6,
    );
}
