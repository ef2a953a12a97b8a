//! Cost of a control cycle on simulated time: a 500 Hz loop reading the simulated-time
//! Net F/T's 7 kHz stream (14 records a cycle, made by the box at their due times with
//! noise, encoded, decoded by the `NetFt` driver and filtered by a 16-point moving
//! average in `FtPipeline::read_latest`), in real-time and buffered mode.
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use fmc_ati::{NetFtSimConfig, SimTimeNetFtSimulator};
use fmc_devices::{FtPipeline, SimClock, Smoothing, WrenchProcessor};
use fmc_math::Wrench;
use fmc_math::nalgebra::Vector3;

fn bench(c: &mut Criterion) {
    for buffered in [false, true] {
        let clock = SimClock::new();
        let cfg = NetFtSimConfig {
            rate_hz: 7000,
            buffer_records: 7,
            ..NetFtSimConfig::default()
        };
        let source = |t: f64| Wrench::new(Vector3::new(t.sin(), 0.0, 20.0), Vector3::zeros());
        let sim = SimTimeNetFtSimulator::new(cfg, clock.clone(), source).unwrap();
        let ft = sim.connect(sim.driver_config()).unwrap();
        let mut p = FtPipeline::with_clock(ft, WrenchProcessor::new(), clock.clone().into());
        p.processor_mut()
            .set_smoothing(Smoothing::MovingAverage { points: 16 })
            .unwrap();
        if buffered {
            p.sensor_mut().start_buffered(0).unwrap();
        } else {
            p.sensor_mut().start_realtime(0).unwrap();
        }
        let name = if buffered {
            "sim_time_cycle_500hz_on_7khz_buffered"
        } else {
            "sim_time_cycle_500hz_on_7khz_realtime"
        };
        c.bench_function(name, |b| {
            b.iter(|| {
                clock.advance_by(Duration::from_millis(2));
                p.read_latest().unwrap()
            })
        });
        assert_eq!(p.sensor().stats().lost_packets, 0);
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
