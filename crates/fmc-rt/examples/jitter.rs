//! Wake-up lateness of a fixed-rate loop: `cargo run --release -p fmc-rt --example jitter
//! -- [--seconds S] [--rate HZ] [--rt] [--priority P] [--cpu C] [--lock] [--spin-us M]`.
//! Without `--rt` the loop sleeps with `std::thread::sleep` (the `WallClock` pacer the
//! cells use by default); with it, the settings are applied (policy ignore, reported) and
//! the loop paces with `DeadlinePacer`. Prints one JSON line: cycles, lateness p50 / p99 /
//! max (µs) and overruns (cycles woken more than a period late).
#![allow(clippy::print_stdout, clippy::unwrap_used, clippy::expect_used)]

use std::time::Duration;

use fmc_devices::{Clock, Pacer, WallClock};
use fmc_rt::{DeadlinePacer, RtConfig, RtPolicy, apply};

fn arg<T: std::str::FromStr>(args: &[String], name: &str, default: T) -> T {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seconds: f64 = arg(&args, "--seconds", 10.0);
    let rate: f64 = arg(&args, "--rate", 1000.0);
    let rt = args.iter().any(|a| a == "--rt");
    let period = Duration::from_secs_f64(1.0 / rate);
    let cycles = (seconds * rate).round() as usize;
    let mut late = Vec::with_capacity(cycles);
    let clock = WallClock::new();
    let report = if rt {
        let cfg = RtConfig {
            priority: Some(arg(&args, "--priority", 80)),
            lock_memory: args.iter().any(|a| a == "--lock"),
            cpu: args
                .iter()
                .position(|a| a == "--cpu")
                .and_then(|i| args.get(i + 1))
                .and_then(|v| v.parse().ok()),
            spin_margin: Duration::from_micros(arg(&args, "--spin-us", 100)),
            policy: RtPolicy::Ignore,
        };
        Some((apply(&cfg).unwrap(), cfg.spin_margin))
    } else {
        None
    };
    let mut deadline = clock.now() + period;
    match &report {
        Some((_, margin)) => {
            let mut p = DeadlinePacer::new(clock, *margin);
            for _ in 0..cycles {
                p.wait_until(deadline).unwrap();
                late.push(p.now().saturating_duration_since(deadline));
                deadline += period;
            }
        }
        None => {
            let mut p = clock;
            for _ in 0..cycles {
                p.wait_until(deadline).unwrap();
                late.push(p.now().saturating_duration_since(deadline));
                deadline += period;
            }
        }
    }
    late.sort();
    let us = |d: Duration| d.as_secs_f64() * 1e6;
    let q = |f: f64| us(late[((late.len() - 1) as f64 * f).round() as usize]);
    let overruns = late.iter().filter(|d| **d > period).count();
    let settings = report.map(|(r, m)| {
        format!(
            "{{\"priority\":\"{:?}\",\"lock_memory\":\"{:?}\",\"cpu\":\"{:?}\",\"spin_us\":{}}}",
            r.priority,
            r.lock_memory,
            r.cpu,
            m.as_micros()
        )
    });
    println!(
        "{{\"mode\":\"{}\",\"cycles\":{},\"p50_us\":{:.1},\"p99_us\":{:.1},\"max_us\":{:.1},\"overruns\":{},\"settings\":{}}}",
        if rt { "fmc-rt" } else { "std-sleep" },
        late.len(),
        q(0.5),
        q(0.99),
        us(*late.last().unwrap()),
        overruns,
        settings.unwrap_or_else(|| "null".into())
    );
}
