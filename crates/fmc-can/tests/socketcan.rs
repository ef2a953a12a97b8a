//! Linux SocketCAN on a `vcan` interface, bus level: frames both ways, filters in the
//! kernel, the socket's clock, and the same through a `socketcan:vcan0` bus spec. Runs
//! when `vcan0` exists or can be created (`ip link add dev vcan0 type vcan`, as root);
//! otherwise prints why it did not run and passes.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)] // helpers outside #[test] fns
#![cfg(all(target_os = "linux", feature = "socketcan"))]

use std::time::Duration;

use fmc_can::{AcceptanceFilter, AnyBus, BusSpec, CanFilter, SocketCanBus};
use fmc_devices::{CanBus, CanFrame, CanId, Clock};

const IFACE: &str = "vcan0";

fn vcan() -> Result<(), String> {
    fmc_testkit::vcan(IFACE)
}

fn frame(id: u16, data: &[u8]) -> CanFrame {
    CanFrame::new(CanId::new(id).unwrap(), data).unwrap()
}

#[test]
fn frames_filters_and_clock_over_vcan() {
    if let Err(why) = vcan() {
        eprintln!("SKIPPED frames_filters_and_clock_over_vcan: {why}");
        return;
    }
    // Filters go to the kernel.
    let mut a = SocketCanBus::open(IFACE).unwrap();
    let mut b = SocketCanBus::open(IFACE).unwrap();
    b.set_filters(&[CanFilter::exact(0x0a1)]).unwrap();
    let t0 = b.now();
    a.send(&frame(0x0e1, &[1])).unwrap();
    a.send(&frame(0x0a1, &[2])).unwrap();
    let f = b.recv(Duration::from_secs(2)).unwrap().unwrap();
    assert_eq!((f.id().raw(), f.data()), (0x0a1, &[2u8][..]));
    assert!(b.recv(Duration::from_millis(50)).unwrap().is_none());
    assert!(b.now() >= t0 + Duration::from_millis(50));
    // No filters: everything.
    b.set_filters(&[]).unwrap();
    a.send(&frame(0x0e1, &[3])).unwrap();
    assert_eq!(
        b.recv(Duration::from_secs(2)).unwrap().unwrap().data(),
        &[3]
    );

    // The same through a bus spec.
    let spec: BusSpec = format!("socketcan:{IFACE}").parse().unwrap();
    let mut any = spec.open().unwrap();
    assert!(matches!(any, AnyBus::SocketCan(_)));
    a.send(&frame(0x123, &[4, 5])).unwrap();
    let t = any
        .recv_timestamped(Duration::from_secs(2))
        .unwrap()
        .unwrap();
    assert_eq!(t.frame.data(), &[4, 5]);
    assert!(t.at <= any.now());
    // A missing interface names itself.
    let e = "socketcan:nosuchcan9"
        .parse::<BusSpec>()
        .unwrap()
        .open()
        .unwrap_err();
    assert!(e.to_string().contains("nosuchcan9"), "{e}");
}
