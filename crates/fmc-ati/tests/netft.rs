//! The Net F/T driver against the simulated box over real UDP on loopback (real-time and
//! buffered), its HTTP and TCP side channels, injected faults, the 7000 samples/s rate,
//! and gravity compensation / tool identification through the whole pipeline.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // helpers outside #[test] fns

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use fmc_ati::netft::SideChannel;
use fmc_ati::netft::side_channel;
use fmc_ati::sim::{ConstantWrench, SplitMix64};
use fmc_ati::{Calibration, NetFt, NetFtConfig, NetFtSimConfig, NetFtSimulator};
use fmc_devices::{
    Error, ErrorKind, ForceTorqueSensor, FtPipeline, SensorCapacity, Smoothing, ToolLoad,
    WrenchFrame, identify_tool,
};
use fmc_math::nalgebra::{Rotation3, Vector3};
use fmc_math::{Pose, Wrench};

fn load() -> Wrench {
    Wrench::new(Vector3::new(3.0, -4.5, 60.0), Vector3::new(0.25, -0.1, 1.2))
}

fn sim_config(rate: u32) -> NetFtSimConfig {
    let mut c = NetFtSimConfig::new("127.0.0.1:0".parse().unwrap());
    c.http_bind = Some("127.0.0.1:0".parse().unwrap());
    c.calinfo_bind = Some("127.0.0.1:0".parse().unwrap());
    c.snr = f64::INFINITY;
    c.rate_hz = rate;
    c.buffer_records = 10;
    c
}

fn driver(sim: &NetFtSimulator) -> NetFt {
    let mut cfg = NetFtConfig::new(sim.addr());
    cfg.side_channel = SideChannel::Http {
        port: sim.http_addr().unwrap().port(),
    };
    cfg.timeout = Duration::from_millis(200);
    NetFt::connect(cfg).unwrap()
}

fn close(a: &Wrench, b: &Wrench) -> bool {
    (a.to_vector() - b.to_vector()).amax() < 1e-5
}

#[test]
fn realtime_stream_with_calibration_over_http() {
    let mut c = sim_config(2000);
    c.calibration = Calibration::new(
        1_000_000.0,
        250_000.0,
        fmc_ati::ForceUnit::Newton,
        fmc_ati::TorqueUnit::NewtonMetre,
    )
    .unwrap();
    let sim = NetFtSimulator::spawn(c, ConstantWrench(load())).unwrap();
    let mut ft = driver(&sim);
    assert_eq!(ft.calibration().counts_per_torque, 250_000.0);
    ft.start_realtime(0).unwrap();
    let mut last = None;
    for _ in 0..200 {
        let s = ft.read().unwrap();
        assert!(close(&s.wrench, &load()), "{:?}", s.wrench);
        if let Some(l) = last {
            assert_eq!(s.sequence, l + 1);
        }
        last = Some(s.sequence);
    }
    let st = ft.stats();
    assert_eq!(st.lost_packets + st.out_of_order + st.bad_length, 0);
    ft.stop().unwrap();
}

#[test]
fn buffered_stream_and_sample_counts() {
    let sim = NetFtSimulator::spawn(sim_config(2000), ConstantWrench(load())).unwrap();
    let mut ft = driver(&sim);
    ft.start_buffered(0).unwrap();
    for _ in 0..300 {
        assert!(close(&ft.read().unwrap().wrench, &load()));
    }
    let st = ft.stats();
    assert_eq!(st.records, 300);
    assert!(st.packets >= 30 && st.packets <= 31, "{st:?}");
    assert_eq!(st.lost_packets, 0);
    // A count of 70,000 needs the full 32 bits (a 16-bit packer would send 4464).
    ft.start_realtime(70_000).unwrap();
    ft.read().unwrap();
    // A finite count: exactly N records, then silence.
    ft.start_realtime(25).unwrap();
    for _ in 0..25 {
        ft.read().unwrap();
    }
    assert_eq!(ft.read().unwrap_err().kind(), ErrorKind::Timeout);
}

#[test]
fn calibration_from_readcalinfo_and_fallback_to_configuration() {
    let sim = NetFtSimulator::spawn(sim_config(1000), ConstantWrench(load())).unwrap();
    let mut cfg = NetFtConfig::new(sim.addr());
    cfg.side_channel = SideChannel::CalInfo {
        port: sim.calinfo_addr().unwrap().port(),
    };
    let mut ft = NetFt::connect(cfg).unwrap();
    assert_eq!(*ft.calibration(), Calibration::netft_default());
    assert!(close(&ft.read().unwrap().wrench, &load()));
    // Nothing listens on port 9: fall back to the configured calibration, or fail typed.
    let mut bad = NetFtConfig::new(sim.addr());
    bad.side_channel = SideChannel::Http { port: 9 };
    assert_eq!(
        NetFt::connect(bad.clone()).unwrap_err().kind(),
        ErrorKind::Configuration
    );
    bad.calibration = Some(Calibration::netft_default());
    assert!(NetFt::connect(bad).is_ok());
    // The RDT rate setter answers 302 and the box changes rate.
    side_channel::set_rdt_rate(sim.http_addr().unwrap(), 500, Duration::from_secs(2)).unwrap();
    assert_eq!(sim.rate_hz(), 500);
    assert!(
        side_channel::set_rdt_rate(sim.http_addr().unwrap(), 8000, Duration::from_secs(2)).is_err()
    );
}

#[test]
fn device_bias_command() {
    let sim = NetFtSimulator::spawn(sim_config(1000), ConstantWrench(load())).unwrap();
    let mut ft = driver(&sim);
    ft.read().unwrap();
    ft.bias().unwrap();
    let start = Instant::now();
    while ft.read().unwrap().wrench.to_vector().amax() > 1e-5 {
        assert!(
            start.elapsed() < Duration::from_secs(5),
            "bias never applied"
        );
    }
}

#[test]
fn injected_faults_are_counted_or_typed_and_the_stream_recovers() {
    let sim = NetFtSimulator::spawn(sim_config(2000), ConstantWrench(load())).unwrap();
    let f = sim.faults();
    let mut ft = driver(&sim);
    ft.start_realtime(0).unwrap();
    for _ in 0..20 {
        ft.read().unwrap();
    }
    f.drop_next(3);
    f.garble_next(2);
    f.duplicate_next(2);
    for _ in 0..100 {
        assert!(close(&ft.read().unwrap().wrench, &load()));
    }
    let st = ft.stats();
    assert_eq!(f.injected().dropped, 3);
    assert_eq!(st.bad_length, 2);
    assert_eq!(st.out_of_order, 2);
    // Two garbled datagrams are lost datagrams too: 3 + 2 gaps.
    assert_eq!(st.lost_packets, 5, "{st:?}");
    // Status errors: a device fault, then saturation; then healthy again.
    f.status_next(1, 0x8000_0200);
    let e = loop {
        match ft.read() {
            Ok(_) => continue,
            Err(e) => break e,
        }
    };
    assert_eq!(e.kind(), ErrorKind::DeviceFault);
    f.status_next(1, 0x8002_0000);
    let e = loop {
        if let Err(e) = ft.read() {
            break e;
        }
    };
    assert_eq!(e.kind(), ErrorKind::Saturated);
    assert!(ft.read().is_ok());
    // A stall: stale in the pipeline within the deadline, then data again.
    let mut p = FtPipeline::new(ft);
    p.set_stale_after(Some(Duration::from_millis(300)));
    p.read().unwrap();
    f.stall(Duration::from_millis(2000));
    let t0 = Instant::now();
    loop {
        match p.read() {
            Ok(_) => assert!(
                t0.elapsed() < Duration::from_millis(1500),
                "data during the stall"
            ),
            Err(e) if e.kind() == ErrorKind::Stale => break,
            Err(e) => assert_eq!(e.kind(), ErrorKind::Timeout),
        }
    }
    assert!(t0.elapsed() < Duration::from_millis(1900));
    let t1 = Instant::now();
    while p.read().is_err() {
        assert!(t1.elapsed() < Duration::from_secs(10), "no recovery");
    }
}

#[test]
fn saturation_beyond_rated_capacity() {
    let mut c = sim_config(1000);
    c.capacity = SensorCapacity::new(Vector3::repeat(50.0), Vector3::repeat(5.0)).unwrap();
    let sim = NetFtSimulator::spawn(c, ConstantWrench(load())).unwrap(); // Fz = 60 N > 50 N
    let mut ft = driver(&sim);
    let e = ft.read().unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Saturated);
}

/// CPU time of the calling thread (user + system), from /proc (Linux).
fn thread_cpu() -> Option<Duration> {
    let stat = std::fs::read_to_string("/proc/thread-self/stat").ok()?;
    let after = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = after.split_whitespace().collect();
    let ticks: u64 = f.get(11)?.parse::<u64>().ok()? + f.get(12)?.parse::<u64>().ok()?;
    Some(Duration::from_millis(ticks * 10)) // USER_HZ = 100
}

#[test]
fn keeps_up_with_7000_samples_per_second_without_drops() {
    let mut c = sim_config(7000);
    c.snr = 75.0;
    let sim = NetFtSimulator::spawn(c, ConstantWrench(load())).unwrap();
    let mut cfg = NetFtConfig::new(sim.addr()).with_calibration(Calibration::netft_default());
    cfg.timeout = Duration::from_millis(500);
    let ft = NetFt::connect(cfg).unwrap();
    let mut p = FtPipeline::new(ft);
    p.processor_mut()
        .set_smoothing(Smoothing::MovingAverage { points: 16 })
        .unwrap();
    p.processor_mut()
        .set_capacity(Some(SensorCapacity::thesis_gamma()));
    p.processor_mut().apply_transform(WrenchFrame::Tool);
    p.sensor_mut().start_realtime(0).unwrap();
    let n = 21_000;
    let cpu0 = thread_cpu();
    let t0 = Instant::now();
    for _ in 0..n {
        p.read().unwrap();
    }
    let wall = t0.elapsed();
    let st = p.sensor().stats();
    if let (Some(a), Some(b)) = (cpu0, thread_cpu()) {
        eprintln!(
            "7000/s: {n} samples in {wall:?}, driver thread CPU {:?} = {:.1} % of one core",
            b - a,
            100.0 * (b - a).as_secs_f64() / wall.as_secs_f64()
        );
    }
    assert_eq!(st.lost_packets, 0, "{st:?}");
    assert_eq!(st.out_of_order + st.bad_length, 0, "{st:?}");
    // Every record the box sent was delivered: the read count plus any still buffered.
    assert!(st.records >= n as u64, "{st:?}");
}

#[test]
fn gravity_compensation_in_ten_random_orientations_reads_zero_within_the_noise() {
    let tool = ToolLoad::new(2.0, Vector3::new(0.01, -0.02, 0.08)).unwrap();
    let offset = Wrench::new(
        Vector3::new(2.0, -1.0, 5.0),
        Vector3::new(0.05, 0.02, -0.03),
    );
    let g = Vector3::new(0.0, 0.0, -9.80665);
    let orientation = Arc::new(Mutex::new(Rotation3::identity()));
    let o2 = orientation.clone();
    let source = move |_t: f64| {
        let r = *o2.lock().unwrap();
        offset + tool.gravity_wrench(&r, &g)
    };
    let mut c = sim_config(2000);
    c.capacity = SensorCapacity::new(Vector3::repeat(150.0), Vector3::repeat(15.0)).unwrap();
    c.snr = 75.0; // σ = 2 N, 0.2 N·m
    let sim = NetFtSimulator::spawn(c, source).unwrap();
    let mut p = FtPipeline::new(driver(&sim));
    let points = 256;
    p.processor_mut()
        .set_smoothing(Smoothing::MovingAverage { points })
        .unwrap();
    p.processor_mut().set_bias(offset).unwrap();
    p.processor_mut().set_tool_load(Some(tool));
    p.processor_mut().apply_transform(WrenchFrame::BaseAligned);
    let mut rng = SplitMix64::new(2024);
    let sigma_mean_f = 2.0 / (points as f64).sqrt();
    let sigma_mean_t = 0.2 / (points as f64).sqrt();
    for _ in 0..10 {
        let a = [0, 1, 2].map(|_| (rng.uniform() * 2.0 - 1.0) * std::f64::consts::PI);
        let r = Pose::from_fixed_angles(0.0, 0.0, 0.0, a[0], a[1] / 2.0, a[2]).rotation;
        *orientation.lock().unwrap() = r;
        p.processor_mut().set_tool_orientation(r).unwrap(); // identity mount: R_S^B = R_T^B
        // Restart the stream so no datagram from before the move is used; fill the average.
        p.sensor_mut().start_realtime(0).unwrap();
        for _ in 0..20 + points {
            p.read().unwrap();
        }
        let out = p.read().unwrap().wrench;
        assert!(out.force.amax() < 5.0 * sigma_mean_f, "{:?}", out.force);
        assert!(out.torque.amax() < 5.0 * sigma_mean_t, "{:?}", out.torque);
    }
    // Without compensation the same pipeline reads the tool's weight.
    p.processor_mut().set_tool_load(None);
    for _ in 0..points + 1 {
        p.read().unwrap();
    }
    assert!((p.read().unwrap().wrench.force.norm() - 2.0 * 9.80665).abs() < 1.0);
}

#[test]
fn tool_identification_through_the_simulator_recovers_mass_and_com() {
    let tool = ToolLoad::new(1.2, Vector3::new(-0.015, 0.01, 0.06)).unwrap();
    let offset = Wrench::new(
        Vector3::new(-3.0, 1.0, 2.5),
        Vector3::new(0.02, -0.04, 0.01),
    );
    let g = Vector3::new(0.0, 0.0, -9.80665);
    let orientation = Arc::new(Mutex::new(Rotation3::identity()));
    let o2 = orientation.clone();
    let source = move |_t: f64| offset + tool.gravity_wrench(&o2.lock().unwrap(), &g);
    let mut c = sim_config(2000);
    c.capacity = SensorCapacity::new(Vector3::repeat(150.0), Vector3::repeat(15.0)).unwrap();
    c.snr = 75.0;
    let sim = NetFtSimulator::spawn(c, source).unwrap();
    let mut p = FtPipeline::new(driver(&sim));
    let mount = Pose::rot_z(-std::f64::consts::PI / 2.0) * Pose::rot_x(std::f64::consts::PI);
    p.processor_mut().set_spatial_transform(mount).unwrap();
    let mut obs = Vec::new();
    for (rx, ry) in [
        (0.0, 0.0),
        (1.5, 0.0),
        (-1.5, 0.0),
        (0.0, 1.5),
        (0.0, -1.5),
        (3.0, 0.0),
        (0.8, 0.8),
    ] {
        let tool_in_base = Pose::from_fixed_angles(0.0, 0.0, 0.0, rx, ry, 0.2).rotation;
        *orientation.lock().unwrap() = tool_in_base * mount.rotation;
        p.processor_mut()
            .set_tool_orientation(tool_in_base)
            .unwrap();
        // Restart the stream so no datagram from the previous orientation is averaged.
        p.sensor_mut().start_realtime(0).unwrap();
        for _ in 0..20 {
            p.read().unwrap();
        }
        obs.push(p.observe_tool(1000).unwrap());
    }
    let id = identify_tool(&obs, &g).unwrap();
    assert!((id.load.mass - 1.2).abs() < 0.02, "{}", id.load.mass);
    assert!((id.load.com - tool.com).norm() < 0.004, "{:?}", id.load.com);
    assert!((id.offset.force - offset.force).norm() < 0.3);
}

#[test]
fn a_stalled_simulator_can_still_be_dropped() {
    let sim = NetFtSimulator::spawn(sim_config(1000), ConstantWrench(load())).unwrap();
    let f = sim.faults();
    let mut ft = driver(&sim);
    ft.start_realtime(0).unwrap();
    ft.read().unwrap();
    f.stall(Duration::from_secs(3600));
    // The stall is taken by the streaming thread before its next datagram.
    let t0 = Instant::now();
    while f.injected().stalls == 0 {
        assert!(
            t0.elapsed() < Duration::from_secs(5),
            "the stall was never taken"
        );
        let _ = ft.read();
    }
    let t1 = Instant::now();
    drop(sim);
    assert!(
        t1.elapsed() < Duration::from_secs(2),
        "dropping a stalled simulator took {:?}",
        t1.elapsed()
    );
}
