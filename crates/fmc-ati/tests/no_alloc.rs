//! The receive paths allocate nothing after connect (DESIGN.md: nothing allocates on the
//! hot path), counted on the reading thread by a counting global allocator: `NetFt::read`
//! and `try_read` over UDP loopback, the control-loop read (`FtPipeline::read_latest`)
//! over the simulated-time Net F/T, records made by the box included, and the serial
//! stream's `read` and `try_read` on a pseudo-terminal.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::net::UdpSocket;
use std::time::Duration;

use fmc_ati::netft::codec::RdtRecord;
use fmc_ati::{Calibration, NetFt, NetFtConfig};
use fmc_devices::{ForceTorqueSensor, FtPipeline, Smoothing};

#[global_allocator]
static GLOBAL: fmc_testkit::CountingAllocator = fmc_testkit::CountingAllocator;

/// A buffered datagram of `n` records starting at `seq`.
fn datagram(rdt: u32, seq: u32, n: usize, out: &mut [u8]) -> usize {
    for i in 0..n {
        let rec = RdtRecord {
            rdt_sequence: rdt,
            ft_sequence: seq + i as u32,
            status: 0,
            counts: [1000, -2000, 30_000_000, 400, -500, 600],
        };
        out[36 * i..36 * (i + 1)].copy_from_slice(&rec.encode());
    }
    36 * n
}

#[test]
fn netft_read_and_try_read_over_udp_do_not_allocate() {
    fmc_testkit::assert_counting();
    let device = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut cfg = NetFtConfig::new(device.local_addr().unwrap())
        .with_calibration(Calibration::netft_default());
    cfg.timeout = Duration::from_secs(2);
    cfg.start_wait = Duration::from_secs(2);
    cfg.start_attempts = 1;
    let ft = NetFt::connect(cfg).unwrap();
    let mut p = FtPipeline::new(ft);
    p.processor_mut()
        .set_smoothing(Smoothing::MovingAverage { points: 16 })
        .unwrap();
    let mut buf = vec![0u8; 36 * 10];
    // The start handshake: the device answers the request with the first datagram.
    std::thread::scope(|s| {
        s.spawn(|| {
            let mut req = [0u8; 8];
            let (_, from) = device.recv_from(&mut req).unwrap();
            device.connect(from).unwrap();
            let mut first = [0u8; 36];
            let n = datagram(1, 1, 1, &mut first);
            device.send(&first[..n]).unwrap();
        });
        p.sensor_mut().start_realtime(0).unwrap();
    });
    p.read().unwrap();
    let mut rdt = 1;
    let mut seq = 2;
    let count = fmc_testkit::allocations_in(|| {
        for _ in 0..200 {
            // Real time: one record a datagram, blocking read.
            rdt += 1;
            let n = datagram(rdt, seq, 1, &mut buf);
            seq += 1;
            device.send(&buf[..n]).unwrap();
            p.read().unwrap();
            // Buffered: ten records in one datagram, drained by try_read.
            rdt += 1;
            let n = datagram(rdt, seq, 10, &mut buf);
            seq += 10;
            device.send(&buf[..n]).unwrap();
            assert!(
                p.sensor_mut()
                    .transport_mut()
                    .wait_readable(Duration::from_secs(5))
                    .unwrap()
            );
            let s = p.read_latest().unwrap();
            assert_eq!(s.sequence, u64::from(seq - 1));
        }
    });
    assert_eq!(count, 0, "the UDP receive path allocated");
    assert_eq!(p.sensor().stats().lost_packets, 0);
    assert_eq!(p.stats().delivered, 1 + 200 * 11);
}

#[cfg(feature = "sim")]
#[test]
fn the_simulated_time_control_read_does_not_allocate() {
    use fmc_ati::{NetFtSimConfig, SimTimeNetFtSimulator};
    use fmc_devices::{SimClock, Timestamp, WrenchProcessor};
    use fmc_math::Wrench;
    use fmc_math::nalgebra::Vector3;

    fmc_testkit::assert_counting();
    for buffered in [false, true] {
        let clock = SimClock::new();
        let cfg = NetFtSimConfig {
            buffer_records: 7,
            ..NetFtSimConfig::default()
        };
        let source = |t: f64| Wrench::new(Vector3::new(t.sin(), 0.0, 20.0), Vector3::zeros());
        let sim = SimTimeNetFtSimulator::new(cfg, clock.clone(), source).unwrap();
        let faults = sim.faults();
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
        let count = fmc_testkit::allocations_in(|| {
            for cycle in 1..=1000u64 {
                if cycle == 500 {
                    faults.drop_next(1);
                    faults.duplicate_next(1);
                    faults.garble_next(1);
                }
                clock.advance_to(Timestamp::from_millis(2 * cycle));
                p.read_latest().unwrap();
            }
        });
        assert_eq!(
            count, 0,
            "the simulated-time read allocated (buffered: {buffered})"
        );
        assert_eq!(p.sensor().stats().lost_packets, 2);
    }
}

#[cfg(feature = "sim")]
#[test]
fn the_serial_stream_does_not_allocate() {
    use fmc_ati::sim::ConstantWrench;
    use fmc_ati::{SerialConfig, SerialFt, SerialSimConfig, SerialSimulator};
    use fmc_math::Wrench;

    fmc_testkit::assert_counting();
    let sim_cfg = SerialSimConfig {
        baud: 230_400,
        sample_rate_hz: 1000.0,
        ..SerialSimConfig::thesis()
    };
    let mut sim = SerialSimulator::spawn(sim_cfg, ConstantWrench(Wrench::ZERO)).unwrap();
    let port = sim.take_port().unwrap();
    let mut cfg = SerialConfig::new(Calibration::serial_simulator_default());
    cfg.timeout = Duration::from_secs(1);
    let mut stream = SerialFt::from_port(Box::new(port), cfg)
        .unwrap()
        .start_stream()
        .unwrap();
    stream.read().unwrap();
    let mut drained = 0;
    let count = fmc_testkit::allocations_in(|| {
        for _ in 0..50 {
            stream.read().unwrap();
            std::thread::sleep(Duration::from_millis(3));
            while stream.try_read().unwrap().is_some() {
                drained += 1;
            }
        }
    });
    assert_eq!(count, 0, "the serial stream allocated");
    assert!(drained > 0, "try_read never found a queued record");
}
