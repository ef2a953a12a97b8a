//! Per-sample cost of the Net F/T path: parse an RDT datagram, and receive one over real
//! UDP loopback, parse it and run the full pipeline (bias, 16-point moving average,
//! capacity check, base-aligned transform, dead band, tool gravity compensation).
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use std::net::UdpSocket;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use fmc_ati::netft::codec::{RdtRecord, parse_datagram};
use fmc_ati::{Calibration, NetFt, NetFtConfig};
use fmc_devices::{
    ForceTorqueSensor, FtPipeline, SensorCapacity, Smoothing, ToolLoad, WrenchFrame,
};
use fmc_math::nalgebra::Vector3;
use fmc_math::{Pose, Wrench};
use fmc_signal::{DeadBand6, DeadBandMode};

fn bench(c: &mut Criterion) {
    let rec = RdtRecord {
        rdt_sequence: 1,
        ft_sequence: 1,
        status: 0,
        counts: [1000, -2000, 30_000_000, 400, -500, 600],
    };
    let bytes = rec.encode();
    c.bench_function("rdt_parse_datagram", |b| {
        b.iter(|| parse_datagram(std::hint::black_box(&bytes)).map(|mut i| i.next()))
    });

    // A fake box: a plain UDP socket the bench writes datagrams from.
    let device = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut cfg = NetFtConfig::new(device.local_addr().unwrap())
        .with_calibration(Calibration::netft_default());
    cfg.timeout = Duration::from_secs(1);
    cfg.start_attempts = 1;
    let ft = NetFt::connect(cfg).unwrap();
    let host = ft.local_addr().unwrap();
    let mut p = FtPipeline::new(ft);
    {
        let pr = p.processor_mut();
        pr.set_bias(Wrench::new(Vector3::new(0.1, 0.2, 0.3), Vector3::zeros()))
            .unwrap();
        pr.set_smoothing(Smoothing::MovingAverage { points: 16 })
            .unwrap();
        pr.set_capacity(Some(SensorCapacity::thesis_gamma()));
        pr.set_spatial_transform(
            Pose::rot_z(-std::f64::consts::PI / 2.0) * Pose::rot_x(std::f64::consts::PI),
        )
        .unwrap();
        pr.set_tool_orientation(Pose::from_fixed_angles(0.0, 0.0, 0.0, 0.3, 0.2, 0.1).rotation)
            .unwrap();
        pr.set_tool_load(Some(
            ToolLoad::new(1.0, Vector3::new(0.0, 0.0, 0.05)).unwrap(),
        ));
        pr.set_dead_band(Some(
            DeadBand6::wrench(1.112, 0.0, DeadBandMode::PassThrough).unwrap(),
        ));
        pr.apply_transform(WrenchFrame::BaseAligned);
    }
    // Start: the driver sends a request; answer it with the first datagram.
    let mut seq = 1u32;
    let mut req = [0u8; 8];
    let send = |seq: u32| {
        let r = RdtRecord {
            rdt_sequence: seq,
            ft_sequence: seq,
            ..rec
        };
        device.send_to(&r.encode(), host).unwrap();
    };
    std::thread::scope(|s| {
        s.spawn(|| {
            let _ = device.recv_from(&mut req);
            send(seq);
        });
        p.sensor_mut().start_realtime(0).unwrap();
    });
    p.read().unwrap();
    c.bench_function("rdt_udp_receive_parse_pipeline", |b| {
        b.iter(|| {
            seq = seq.wrapping_add(1);
            send(seq);
            p.read().unwrap()
        })
    });
    assert_eq!(p.sensor().stats().lost_packets, 0);
}

criterion_group!(benches, bench);
criterion_main!(benches);
