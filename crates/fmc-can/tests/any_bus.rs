//! Bus specs opened as `AnyBus`: a virtual bus in simulated time (its own clock or a
//! shared one), a socketcand server on loopback, and the errors of specs that cannot be
//! opened. Through `AnyBus` every backend is a `CanBus + Clock + AcceptanceFilter + Pacer`.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // helpers outside #[test] fns

use std::time::Duration;

use fmc_can::{
    AcceptanceFilter, AnyBus, BitRate, BusSpec, CanFilter, ClockMode, OpenError, SocketcandServer,
    VirtualBus,
};
use fmc_devices::{
    AnyClock, CanBus, CanFrame, CanId, Clock, Error, ErrorKind, Pacer, SimClock, Timestamp,
};

fn frame(id: u16, data: &[u8]) -> CanFrame {
    CanFrame::new(CanId::new(id).unwrap(), data).unwrap()
}

/// Everything a driver asks of a bus.
fn round_trip<B: CanBus + Clock + AcceptanceFilter + Pacer>(bus: &mut B, peer: &mut impl CanBus) {
    bus.set_filters(&[CanFilter::exact(0x0a1)]).unwrap();
    peer.send(&frame(0x0e1, &[9])).unwrap(); // filtered out
    peer.send(&frame(0x0a1, &[1, 2])).unwrap();
    let f = bus.recv(Duration::from_secs(5)).unwrap().unwrap();
    assert_eq!((f.id().raw(), f.data()), (0x0a1, &[1u8, 2][..]));
    let t = bus.now() + Duration::from_millis(3);
    bus.wait_until(t).unwrap();
    assert!(bus.now() >= t);
    bus.send(&frame(0x0c1, &[3])).unwrap();
}

#[test]
fn a_virtual_spec_opens_a_node_on_a_simulated_bus() {
    let mut any = "virtual".parse::<BusSpec>().unwrap().open().unwrap();
    let vb = any.virtual_bus().expect("a virtual bus");
    assert_eq!(vb.mode(), ClockMode::Simulated);
    assert_eq!(vb.rate(), BitRate::M1);
    let mut peer = vb.unclocked_node();
    round_trip(&mut any, &mut peer);
    // Bus time, exactly: two frames (65 + 75 bits), then the 3 ms wait.
    assert_eq!(any.now(), Timestamp::from_micros(140 + 3000));
    // The frame just sent goes out once the clocked node waits (65 bits).
    assert!(peer.recv(Duration::ZERO).unwrap().is_none());
    any.wait_until(any.now() + Duration::from_millis(1))
        .unwrap();
    let got = peer.recv_timestamped(Duration::ZERO).unwrap().unwrap();
    assert_eq!(got.frame.data(), &[3]);
    assert_eq!(got.at, Timestamp::from_micros(3140 + 65));
    assert_eq!(vb.stats().frames, 3);
}

#[test]
fn a_sim_spec_can_share_the_cells_clock() {
    let clock = SimClock::new();
    let spec: BusSpec = "sim:2".parse().unwrap();
    assert_eq!(spec, BusSpec::Sim { devices: Some(2) });
    let mut any = spec.open_with_clock(clock.clone()).unwrap();
    let vb = any.virtual_bus().unwrap();
    assert!(matches!(vb.clock(), AnyClock::Sim(c) if c.same_as(&clock)));
    let mut peer = vb.unclocked_node();
    round_trip(&mut any, &mut peer);
    assert_eq!(clock.now(), any.now());
    assert_eq!(clock.now(), Timestamp::from_micros(3140));
    // Through a timestamped receive as well: the reply arbitrates ahead of the 0x0C1
    // frame still queued, and the shared clock follows.
    peer.send(&frame(0x0a1, &[7])).unwrap();
    let t = any
        .recv_timestamped(Duration::from_secs(1))
        .unwrap()
        .unwrap();
    assert_eq!(t.at, Timestamp::from_micros(3140 + 65));
    assert_eq!(clock.now(), t.at);
}

#[test]
fn a_socketcand_spec_connects_to_a_server() {
    let bus = VirtualBus::new(BitRate::M1, ClockMode::Paced);
    let srv = SocketcandServer::spawn("127.0.0.1:0".parse().unwrap(), bus.clone(), "can0").unwrap();
    let spec: BusSpec = format!("socketcand:{}/can0", srv.addr()).parse().unwrap();
    let mut any = spec.open().unwrap();
    assert!(matches!(any, AnyBus::Socketcand(_)));
    assert!(any.virtual_bus().is_none());
    // Past the server's RAW grace period before frames flow.
    std::thread::sleep(Duration::from_millis(100));
    let mut peer = bus.unclocked_node();
    round_trip(&mut any, &mut peer);
    let got = peer.recv(Duration::from_secs(5)).unwrap().unwrap();
    assert_eq!(got.data(), &[3]);

    // The wrong bus name: refused, naming server and bus.
    let e = format!("socketcand:{}/vcan7", srv.addr())
        .parse::<BusSpec>()
        .unwrap()
        .open()
        .unwrap_err();
    assert!(matches!(e, OpenError::Socketcand { .. }), "{e}");
    assert!(e.to_string().contains("vcan7"), "{e}");
    assert_eq!(e.kind(), ErrorKind::Configuration);
    // Nobody listening: a disconnection.
    let port = {
        let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        l.local_addr().unwrap().port()
    };
    let e = format!("socketcand:127.0.0.1:{port}/can0")
        .parse::<BusSpec>()
        .unwrap()
        .open()
        .unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Disconnected, "{e}");
}

#[cfg(not(all(target_os = "linux", feature = "socketcan")))]
#[test]
fn a_build_without_socketcan_says_so() {
    let e = "socketcan:can0"
        .parse::<BusSpec>()
        .unwrap()
        .open()
        .unwrap_err();
    assert!(matches!(e, OpenError::SocketCanUnavailable { .. }), "{e}");
    assert_eq!(e.kind(), ErrorKind::Configuration);
}
