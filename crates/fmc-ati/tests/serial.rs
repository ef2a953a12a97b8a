//! The serial driver against the simulated controller through a real pseudo-terminal:
//! ASCII and binary records, polled and streamed, device bias, and injected faults.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // helpers outside #[test] fns

use std::time::{Duration, Instant};

use fmc_ati::serial::PollCommand;
use fmc_ati::serial::codec::Checksum;
use fmc_ati::sim::ConstantWrench;
use fmc_ati::{Calibration, SerialConfig, SerialFt, SerialSimConfig, SerialSimulator};
use fmc_devices::{Error, ErrorKind, ForceTorqueSensor, FtPipeline};
use fmc_math::Wrench;
use fmc_math::nalgebra::Vector3;

const BAUD: u32 = 230_400;

fn load() -> Wrench {
    Wrench::new(
        Vector3::new(12.0, -30.0, 150.0),
        Vector3::new(1.5, -0.8, 3.0),
    )
}

fn sim_config() -> SerialSimConfig {
    SerialSimConfig {
        snr: f64::INFINITY,
        baud: BAUD,
        sample_rate_hz: 1000.0,
        ..SerialSimConfig::thesis()
    }
}

fn driver_config() -> SerialConfig {
    let mut c = SerialConfig::new(Calibration::serial_simulator_default());
    c.timeout = Duration::from_millis(800);
    c
}

/// Quantisation of the simulator's calibration: 1/80 lbf and 1/40 lbf·in.
fn close(a: &Wrench, b: &Wrench) -> bool {
    (a.force - b.force).amax() < 0.06 && (a.torque - b.torque).amax() < 0.006
}

#[test]
fn ascii_query_through_the_pty_path() {
    let sim = SerialSimulator::spawn(sim_config(), ConstantWrench(load())).unwrap();
    let mut ft = SerialFt::open(sim.path(), BAUD, driver_config()).unwrap();
    for i in 1..=5 {
        let s = ft.read().unwrap();
        assert!(close(&s.wrench, &load()), "{:?}", s.wrench);
        assert_eq!(s.sequence, i);
    }
    assert_eq!(ft.stats().records, 5);
    // Text replies come back without echo and prompt.
    assert_eq!(ft.command_text("TT").unwrap(), "FT-SIM-0001");
    // An unknown command is an error reply.
    let e = ft.command_text("XX 1").unwrap();
    assert!(e.starts_with("Error"), "{e}");
}

#[test]
fn binary_query_with_checksum_and_ctrl_t() {
    let mut sim = SerialSimulator::spawn(sim_config(), ConstantWrench(load())).unwrap();
    let port = sim.take_port().unwrap();
    let mut cfg = driver_config().binary(Checksum::Sum8);
    let mut ft = SerialFt::from_port(Box::new(port), cfg.clone()).unwrap();
    for _ in 0..5 {
        assert!(close(&ft.read().unwrap().wrench, &load()));
    }
    drop(ft);
    cfg.poll = PollCommand::CtrlT;
    let port = serialport::new(sim.path(), BAUD)
        .timeout(Duration::from_millis(500))
        .open()
        .unwrap();
    let mut ft = SerialFt::from_port(port, cfg).unwrap();
    for _ in 0..5 {
        assert!(close(&ft.read().unwrap().wrench, &load()));
    }
}

#[test]
fn ascii_and_binary_streams_start_and_stop_cleanly() {
    let sim = SerialSimulator::spawn(sim_config(), ConstantWrench(load())).unwrap();
    for cfg in [
        driver_config(),
        driver_config().binary(Checksum::Sum8),
        driver_config().binary(Checksum::Off),
    ] {
        let ft = SerialFt::open(sim.path(), BAUD, cfg).unwrap();
        let mut stream = ft.start_stream().unwrap();
        let mut last = 0;
        for _ in 0..40 {
            let s = stream.read().unwrap();
            assert!(close(&s.wrench, &load()));
            assert!(s.sequence > last);
            last = s.sequence;
        }
        assert_eq!(
            stream.stats().invalid_records + stream.stats().checksum_errors,
            0
        );
        // After the stop the controller answers commands again.
        let mut ft = stream.stop().unwrap();
        assert!(close(&ft.read().unwrap().wrench, &load()));
    }
}

#[test]
fn device_bias_stack() {
    let sim = SerialSimulator::spawn(sim_config(), ConstantWrench(load())).unwrap();
    let mut ft = SerialFt::open(sim.path(), BAUD, driver_config()).unwrap();
    ft.device_bias().unwrap();
    assert!(ft.read().unwrap().wrench.to_vector().amax() < 0.06);
    ft.device_unbias().unwrap();
    assert!(close(&ft.read().unwrap().wrench, &load()));
    ft.device_bias().unwrap();
    ft.clear_device_bias().unwrap();
    assert!(close(&ft.read().unwrap().wrench, &load()));
}

#[test]
fn garbled_ascii_records_are_counted_drops_and_the_stream_recovers() {
    let sim = SerialSimulator::spawn(sim_config(), ConstantWrench(load())).unwrap();
    let faults = sim.faults();
    let ft = SerialFt::open(sim.path(), BAUD, driver_config()).unwrap();
    let mut stream = ft.start_stream().unwrap();
    stream.read().unwrap();
    faults.garble_next(3);
    for _ in 0..30 {
        assert!(close(&stream.read().unwrap().wrench, &load()));
    }
    assert_eq!(faults.injected().garbled, 3);
    assert_eq!(stream.stats().invalid_records, 3);
    stream.stop().unwrap();
}

#[test]
fn binary_garbage_and_bad_checksums_are_counted_and_resynchronised() {
    let sim = SerialSimulator::spawn(sim_config(), ConstantWrench(load())).unwrap();
    let faults = sim.faults();
    let ft = SerialFt::open(sim.path(), BAUD, driver_config().binary(Checksum::Sum8)).unwrap();
    let mut stream = ft.start_stream().unwrap();
    for round in 0..4 {
        if round % 2 == 0 {
            faults.garble_next(1);
        } else {
            faults.bad_checksum_next(1);
        }
        for _ in 0..15 {
            let s = stream.read().unwrap();
            assert!(close(&s.wrench, &load()), "{:?}", s.wrench);
        }
    }
    assert_eq!(
        faults.injected().garbled + faults.injected().bad_checksums,
        4
    );
    assert_eq!(stream.stats().checksum_errors, 4);
    stream.stop().unwrap();
}

#[test]
fn status_errors_and_saturation_are_typed() {
    let sim = SerialSimulator::spawn(sim_config(), ConstantWrench(load())).unwrap();
    let faults = sim.faults();
    let mut ft = SerialFt::open(sim.path(), BAUD, driver_config()).unwrap();
    faults.status_next(1, 0x04);
    let e = ft.read().unwrap_err();
    assert_eq!(e.kind(), ErrorKind::DeviceFault);
    assert!(ft.read().is_ok());
    // 2000 lbf on z is beyond the Gamma's 300 lbf rating.
    let over = Wrench::new(Vector3::new(0.0, 0.0, 9000.0), Vector3::zeros());
    let sim2 = SerialSimulator::spawn(sim_config(), ConstantWrench(over)).unwrap();
    let mut ft2 = SerialFt::open(sim2.path(), BAUD, driver_config()).unwrap();
    assert_eq!(ft2.read().unwrap_err().kind(), ErrorKind::Saturated);
}

#[test]
fn a_dropped_reply_is_a_typed_error_and_polling_recovers() {
    let sim = SerialSimulator::spawn(sim_config(), ConstantWrench(load())).unwrap();
    let faults = sim.faults();
    for cfg in [driver_config(), driver_config().binary(Checksum::Sum8)] {
        let mut ft = SerialFt::open(sim.path(), BAUD, cfg).unwrap();
        faults.drop_next(1);
        let e = ft.read().unwrap_err();
        assert!(
            matches!(e.kind(), ErrorKind::Protocol | ErrorKind::Timeout),
            "{e}"
        );
        assert!(close(&ft.read().unwrap().wrench, &load()));
    }
}

#[test]
fn a_stalled_stream_is_stale_and_then_recovers() {
    let sim = SerialSimulator::spawn(sim_config(), ConstantWrench(load())).unwrap();
    let faults = sim.faults();
    let mut cfg = driver_config();
    cfg.timeout = Duration::from_millis(100);
    let stream = SerialFt::open(sim.path(), BAUD, cfg)
        .unwrap()
        .start_stream()
        .unwrap();
    let mut ft = FtPipeline::new(stream);
    let deadline = Duration::from_millis(300);
    ft.set_stale_after(Some(deadline));
    for _ in 0..5 {
        ft.read().unwrap();
    }
    faults.stall(Duration::from_millis(2500));
    let start = Instant::now();
    let stale = loop {
        match ft.read() {
            Ok(_) => assert!(
                start.elapsed() < Duration::from_secs(2),
                "data during the stall"
            ),
            Err(e) if e.kind() == ErrorKind::Stale => break start.elapsed(),
            Err(e) => assert_eq!(e.kind(), ErrorKind::Timeout),
        }
    };
    // Reported before the stall ends (2.5 s), i.e. within the deadline plus driver timeouts.
    assert!(stale < Duration::from_millis(2400), "{stale:?}");
    let recovered = loop {
        if ft.read().is_ok() {
            break true;
        }
        if start.elapsed() > Duration::from_secs(15) {
            break false;
        }
    };
    assert!(recovered);
    assert_eq!(faults.injected().stalls, 1);
}
