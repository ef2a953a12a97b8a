//! The simulated-time Net F/T (`SimTimeNetFtSimulator`) read by the real `NetFt` driver
//! through the in-process link: exact record counts and values at the records' due times,
//! determinism (twice the same, faults and noise included), waiting in simulated time,
//! rate changes, bias, the link's bounded queue, and speed against real time.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // helpers outside #[test] fns

use std::f64::consts::TAU;
use std::time::{Duration, Instant};

use fmc_ati::netft::{InProcessLink, SideChannel};
use fmc_ati::{AtiError, Calibration, NetFt, NetFtSimConfig, SimTimeNetFtSimulator};
use fmc_devices::{
    Clock, Error, ErrorKind, ForceTorqueSensor, FtPipeline, SensorCapacity, SimClock, Smoothing,
    Timestamp, WrenchProcessor, WrenchSample,
};
use fmc_math::Wrench;
use fmc_math::nalgebra::Vector3;

/// A wrench that changes every record, so a record taken at the wrong time shows.
fn source(t: f64) -> Wrench {
    Wrench::new(
        Vector3::new(
            10.0 * (TAU * t).sin(),
            5.0 * (TAU * 0.5 * t).cos(),
            20.0 + t,
        ),
        Vector3::new(0.1 * t, -0.2, 0.01 * (3.0 * t).sin()),
    )
}

fn config(rate_hz: u32, snr: f64) -> NetFtSimConfig {
    NetFtSimConfig {
        rate_hz,
        snr,
        capacity: SensorCapacity::new(Vector3::repeat(200.0), Vector3::repeat(20.0)).unwrap(),
        ..NetFtSimConfig::default()
    }
}

fn pair(cfg: NetFtSimConfig) -> (SimClock, SimTimeNetFtSimulator, NetFt<InProcessLink>) {
    let clock = SimClock::new();
    let sim = SimTimeNetFtSimulator::new(cfg, clock.clone(), source).unwrap();
    let ft = sim.connect(sim.driver_config()).unwrap();
    (clock, sim, ft)
}

/// What a run gives, compared bit for bit between runs.
type Trace = Vec<(u64, [u64; 6], u64)>;

fn trace(s: &WrenchSample) -> (u64, [u64; 6], u64) {
    let v = s.wrench.to_vector();
    (
        s.sequence,
        core::array::from_fn(|i| v[i].to_bits()),
        s.timestamp.as_nanos(),
    )
}

/// 10 s of a 1 kHz stream read by a 250 Hz loop with `try_read`.
fn ten_seconds_at_1khz() -> (Trace, Duration) {
    let (clock, _sim, mut ft) = pair(config(1000, f64::INFINITY));
    let wall = Instant::now();
    ft.start_realtime(0).unwrap();
    // The handshake waited in simulated time for record 1, due at 1 ms.
    assert_eq!(clock.now(), Timestamp::from_millis(1));
    let mut out = Vec::with_capacity(10_000);
    for cycle in 1..=2500u64 {
        clock.advance_to(Timestamp::from_millis(4 * cycle));
        while let Some(s) = ft.try_read().unwrap() {
            // Stamped when the driver took it: at the cycle that read it.
            assert!(s.timestamp <= clock.now());
            out.push(s);
        }
    }
    let wall = wall.elapsed();
    assert_eq!(clock.now(), Timestamp::from_secs_f64(10.0).unwrap());
    let st = ft.stats();
    assert_eq!(
        st.lost_packets + st.out_of_order + st.bad_length + st.timeouts,
        0
    );
    assert_eq!(out.len(), 10_000);
    for (i, s) in out.iter().enumerate() {
        let k = i as u64 + 1;
        assert_eq!(s.sequence, k);
        let due = Timestamp::from_millis(k);
        assert!(s.timestamp >= due && s.timestamp < due + Duration::from_millis(4));
        let truth = source(due.as_secs_f64());
        // 1e6 counts per N and per N·m: half a count of quantisation.
        assert!(
            (s.wrench.to_vector() - truth.to_vector()).amax() <= 0.5e-6 + 1e-12,
            "record {k}: {:?} vs {:?}",
            s.wrench,
            truth
        );
    }
    (out.iter().map(trace).collect(), wall)
}

#[test]
fn a_1khz_stream_over_10_s_gives_exactly_10000_records_at_their_times_twice_identically() {
    let (a, wall_a) = ten_seconds_at_1khz();
    let (b, wall_b) = ten_seconds_at_1khz();
    eprintln!("10 s of simulated 1 kHz RDT: {wall_a:?} and {wall_b:?} of wall time");
    assert!(a == b, "two runs differ");
    assert!(wall_a < Duration::from_secs(1) && wall_b < Duration::from_secs(1));
}

/// A 15 Hz loop (the thesis's force-control rate) reading a noisy 7 kHz buffered stream
/// through a 16-point moving average, with every fault armed at fixed cycles.
fn faulty_run() -> (
    Trace,
    fmc_ati::NetFtStats,
    fmc_ati::netft::SimTimeStats,
    u64,
) {
    let mut cfg = config(7000, 75.0);
    cfg.buffer_records = 10;
    let (clock, sim, ft) = pair(cfg);
    let faults = sim.faults();
    let mut p = FtPipeline::with_clock(ft, WrenchProcessor::new(), clock.clone().into());
    p.processor_mut()
        .set_smoothing(Smoothing::MovingAverage { points: 16 })
        .unwrap();
    p.sensor_mut().start_buffered(0).unwrap();
    let mut out = Vec::new();
    let mut errors = 0;
    for cycle in 1..=150u64 {
        match cycle {
            20 => faults.drop_next(3),
            40 => faults.garble_next(2),
            60 => faults.duplicate_next(2),
            80 => faults.stall(Duration::from_millis(100)),
            100 => faults.status_next(1, 0x8000_0200),
            _ => {}
        }
        clock.advance_to(Timestamp::from_nanos(cycle * 1_000_000_000 / 15));
        match p.read_latest() {
            Ok(s) => out.push(trace(&s)),
            Err(e) => {
                assert_eq!(e.kind(), ErrorKind::DeviceFault, "{e}");
                errors += 1;
            }
        }
    }
    let ft = p.into_inner();
    (out, ft.stats(), sim.stats(), errors)
}

#[test]
fn noise_faults_and_buffered_mode_are_deterministic() {
    let (a, st_a, sim_a, err_a) = faulty_run();
    let (b, st_b, sim_b, err_b) = faulty_run();
    assert!(a == b, "two runs differ");
    assert_eq!((st_a, sim_a, err_a), (st_b, sim_b, err_b));
    // 10 s at 7 kHz in datagrams of 10; the faults show as designed.
    assert_eq!(st_a.lost_packets, 3 + 2, "{st_a:?}"); // dropped + garbled
    assert_eq!(st_a.bad_length, 2);
    assert_eq!(st_a.out_of_order, 2);
    assert_eq!(err_a, 1);
    // The 100 ms stall silenced 700 records; all others were made and delivered.
    assert_eq!(sim_a.stalled_records, 700, "{sim_a:?}");
    assert_eq!(sim_a.records + sim_a.stalled_records, 70_000);
    assert_eq!(st_a.records, sim_a.records - 5 * 10);
}

#[test]
fn a_500_hz_loop_on_a_7_khz_stream_runs_far_faster_than_real_time() {
    let (clock, _sim, ft) = pair(config(7000, 75.0));
    let mut p = FtPipeline::with_clock(ft, WrenchProcessor::new(), clock.clone().into());
    p.processor_mut()
        .set_smoothing(Smoothing::MovingAverage { points: 16 })
        .unwrap();
    p.sensor_mut().start_realtime(0).unwrap();
    let simulated = Duration::from_secs(60);
    let wall = Instant::now();
    let cycles = 500 * simulated.as_secs();
    for cycle in 1..=cycles {
        clock.advance_to(Timestamp::from_millis(2 * cycle));
        let s = p.read_latest().unwrap();
        assert_eq!(s.sequence, 14 * cycle);
    }
    let wall = wall.elapsed();
    assert_eq!(p.stats().delivered, 7000 * simulated.as_secs());
    let speed = simulated.as_secs_f64() / wall.as_secs_f64();
    eprintln!(
        "500 Hz loop on 7 kHz RDT: {} s simulated ({} records) in {wall:?}: {speed:.0}x real time",
        simulated.as_secs(),
        p.stats().delivered
    );
    assert!(speed > 10.0, "{speed}");
}

#[test]
fn blocking_reads_wait_in_simulated_time() {
    let (clock, _sim, mut ft) = pair(config(1000, f64::INFINITY));
    // read() starts the stream and waits 1 ms for record 1.
    assert_eq!(ft.read().unwrap().sequence, 1);
    assert_eq!(clock.now(), Timestamp::from_millis(1));
    // Nothing queued: try_read never moves the clock; read waits for the next record.
    assert!(ft.try_read().unwrap().is_none());
    assert_eq!(clock.now(), Timestamp::from_millis(1));
    assert_eq!(ft.read().unwrap().sequence, 2);
    assert_eq!(clock.now(), Timestamp::from_millis(2));
    // A counted stream: exactly 5 records, then a timeout after the whole timeout of
    // simulated time.
    ft.start_realtime(5).unwrap();
    let t0 = clock.now(); // record 1 of the new stream arrived with the handshake
    for _ in 0..5 {
        ft.read().unwrap();
    }
    assert_eq!(clock.now(), t0 + Duration::from_millis(4));
    let e = ft.read().unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Timeout);
    assert_eq!(
        clock.now(),
        t0 + Duration::from_millis(4) + ft.config().timeout
    );
    // After a stop nothing more comes: try_read has nothing and the clock stays.
    ft.stop().unwrap();
    let t1 = clock.now();
    assert!(ft.try_read().unwrap().is_none());
    assert_eq!(clock.now(), t1);
}

#[test]
fn read_latest_gives_the_newest_and_filters_every_record() {
    let (clock, _sim, ft) = pair(config(2000, f64::INFINITY));
    let mut p = FtPipeline::with_clock(ft, WrenchProcessor::new(), clock.clone().into());
    p.sensor_mut().start_realtime(0).unwrap(); // record 1 at 0.5 ms
    clock.advance_to(Timestamp::from_millis(50));
    let s = p.read_latest().unwrap();
    assert_eq!(s.sequence, 100);
    assert_eq!(p.stats().delivered, 100);
    let truth = source(0.050);
    assert!((s.wrench.to_vector() - truth.to_vector()).amax() < 1e-6);
    // Nothing new: read_latest falls back to a blocking read, which waits 0.5 ms.
    let s = p.read_latest().unwrap();
    assert_eq!(s.sequence, 101);
    assert_eq!(clock.now(), Timestamp::from_micros(50_500));
}

#[test]
fn rate_changes_bias_and_calibration_from_the_box() {
    let mut cfg = config(1000, f64::INFINITY);
    cfg.calibration = Calibration::new(
        500_000.0,
        2_000_000.0,
        fmc_ati::ForceUnit::Newton,
        fmc_ati::TorqueUnit::NewtonMetre,
    )
    .unwrap();
    let clock = SimClock::new();
    let sim = SimTimeNetFtSimulator::new(cfg, clock.clone(), source).unwrap();
    let mut ft = sim.connect(sim.driver_config()).unwrap();
    assert_eq!(ft.calibration().counts_per_torque, 2_000_000.0);
    // With no side channel the configured calibration is used, and it must be there.
    let mut none = sim.driver_config();
    none.side_channel = SideChannel::None;
    assert_eq!(
        sim.connect(none.clone()).unwrap_err().kind(),
        ErrorKind::Configuration
    );
    none.calibration = Some(Calibration::netft_default());
    assert_eq!(
        *sim.connect(none).unwrap().calibration(),
        Calibration::netft_default()
    );
    ft.start_realtime(0).unwrap();
    clock.advance_to(Timestamp::from_millis(10));
    while ft.try_read().unwrap().is_some() {}
    // 1 kHz until 10 ms, then 250 Hz: the next records are due at 14, 18, 22 ms.
    sim.set_rate_hz(250).unwrap();
    assert_eq!(sim.rate_hz(), 250);
    assert!(sim.set_rate_hz(7001).is_err());
    let s = ft.read().unwrap();
    assert_eq!((s.sequence, clock.now()), (11, Timestamp::from_millis(14)));
    let truth = source(0.014);
    assert!((s.wrench.to_vector() - truth.to_vector()).amax() < 4e-6);
    ft.read().unwrap();
    assert_eq!(clock.now(), Timestamp::from_millis(18));
    // The box's bias tares to the load at the time of the command.
    ft.bias().unwrap();
    let s = ft.read().unwrap();
    assert_eq!(clock.now(), Timestamp::from_millis(22));
    let expected = source(0.022).to_vector() - source(0.018).to_vector();
    assert!((s.wrench.to_vector() - expected).amax() < 4e-6);
}

#[test]
fn a_full_link_queue_drops_datagrams_as_a_full_socket_buffer_does() {
    let (clock, sim, _) = pair(config(7000, f64::INFINITY));
    let mut cfg = sim.driver_config();
    cfg.recv_buffer = 38 * 100; // asks for 100 real-time datagrams (36 bytes + 2 of length)
    let mut ft = sim.connect(cfg).unwrap();
    ft.start_realtime(0).unwrap();
    // One second without reading: 7000 records are due (record 1 was taken by the start
    // handshake); the smallest queue the link makes holds one 250-record datagram, 9002
    // bytes, so 236 real-time datagrams.
    clock.advance_to(Timestamp::from_millis(1000));
    let mut n = 0;
    while ft.try_read().unwrap().is_some() {
        n += 1;
    }
    let held = 9002 / 38;
    assert_eq!(n, 1 + held);
    assert_eq!(sim.stats().queue_overflows, 7000 - 1 - held as u64);
    // The next datagram that gets through shows the loss as a gap.
    ft.read().unwrap();
    assert_eq!(ft.stats().lost_packets, 7000 - 1 - held as u64);
}

#[test]
fn saturation_and_errors_are_typed_as_on_the_wire() {
    let mut cfg = config(1000, f64::INFINITY);
    cfg.capacity = SensorCapacity::new(Vector3::repeat(21.0), Vector3::repeat(5.0)).unwrap();
    let (clock, _sim, mut ft) = {
        let clock = SimClock::new();
        let sim = SimTimeNetFtSimulator::new(cfg, clock.clone(), source).unwrap();
        let ft = sim.connect(sim.driver_config()).unwrap();
        (clock, sim, ft)
    };
    // Fz = 20 + t N passes the 21 N capacity at t = 1 s.
    ft.start_realtime(0).unwrap();
    clock.advance_to(Timestamp::from_millis(999));
    let mut last = 0;
    while let Some(s) = ft.try_read().unwrap() {
        last = s.sequence;
    }
    assert_eq!(last, 999);
    clock.advance_to(Timestamp::from_millis(1000));
    match ft.try_read() {
        Err(AtiError::Status { sample }) => assert_eq!(sample.sequence, 1000),
        other => panic!("{other:?}"),
    }
    assert_eq!(ft.read().unwrap_err().kind(), ErrorKind::Saturated);
}

#[test]
fn a_stream_that_no_longer_decodes_is_an_error_and_a_few_bad_datagrams_are_not() {
    let (clock, sim, mut ft) = pair(config(1000, f64::INFINITY));
    ft.start_realtime(0).unwrap();
    let f = sim.faults();
    let read_all = |ft: &mut NetFt<InProcessLink>, to_ms: u64| {
        clock.advance_to(Timestamp::from_millis(to_ms));
        let mut n = 0;
        loop {
            match ft.try_read() {
                Ok(Some(_)) => n += 1,
                Ok(None) => return Ok(n),
                Err(e) => return Err(e),
            }
        }
    };
    assert!(read_all(&mut ft, 10).unwrap() > 0);
    // Two in a row: dropped and counted, the stream goes on.
    f.garble_next(2);
    assert!(read_all(&mut ft, 20).unwrap() > 0);
    assert_eq!(ft.stats().bad_length, 2);
    assert_eq!(ft.stats().garbled_run, 0);
    // Every datagram: the third in a row is an error, a protocol error.
    f.garble_next(1000);
    let e = read_all(&mut ft, 30).unwrap_err();
    assert!(
        matches!(
            e,
            AtiError::Garbled {
                datagrams: 3,
                limit: 3
            }
        ),
        "{e}"
    );
    assert_eq!(e.kind(), ErrorKind::Protocol);
    assert_eq!(
        ft.config().max_garbled,
        fmc_ati::NetFtConfig::DEFAULT_MAX_GARBLED
    );
    // And stays one while the stream does not decode.
    assert!(read_all(&mut ft, 40).is_err());
}
