//! The supervisor on the simulated testbed: every fault ends in a safe stop with its typed
//! reason, and the arm holds still afterwards (the whole fault matrix, on every backend, is
//! `crates/fmc-cell/tests/faults.rs`).
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::time::Duration;

use fmc_cell::{Cell, InjectedFault};
use fmc_control::{Accommodation, JointLimitPolicy, StopReason};
use fmc_devices::ErrorKind;
use fmc_math::nalgebra::Vector6;
use fmc_math::units::lbf_to_n;

fn x_push(lb: f64) -> Vector6<f64> {
    Vector6::new(lbf_to_n(lb), 0.0, 0.0, 0.0, 0.0, 0.0)
}

/// After a stop the arm comes to rest where it was measured and stays there.
fn assert_holds(cell: &mut Cell) {
    let before = common::joints(cell);
    cell.wait(Duration::from_secs(1)).unwrap();
    for (a, b) in before.iter().zip(common::joints(cell)) {
        assert!((a - b).abs() < 2e-3, "the arm kept moving after the stop");
    }
}

#[test]
fn stale_sensor_stops_within_two_cycles() {
    let mut cell = common::cell(None, 1);
    cell.schedule_fault(19, InjectedFault::SensorStale).unwrap();
    let mut limits = cell.limits();
    limits.stale_cycles = 2;
    let mut ctl = common::controller_with(&cell, Accommodation::thesis(), 15.0, limits);
    let rec = common::run(&mut cell, &mut ctl, 100, |c| {
        if c.k == 0 {
            common::push(c, x_push(0.5));
        }
    });
    assert_eq!(rec.run.stop, Some(StopReason::StaleSensor { cycles: 2 }));
    // Cycle 19 reads the first repeat; the stop comes at most 2 cycles later.
    let k = rec.run.stop_cycle.unwrap();
    assert!((19..=21).contains(&k), "stopped at cycle {k}");
    assert_holds(&mut cell);
}

#[test]
fn force_above_the_limit_stops() {
    let mut cell = common::cell(None, 1);
    let mut limits = cell.limits();
    limits.wrench[0] = lbf_to_n(2.0);
    let mut ctl = common::controller_with(&cell, Accommodation::thesis(), 15.0, limits);
    let rec = common::run(&mut cell, &mut ctl, 200, |c| match c.k {
        0 => common::push(c, x_push(0.5)),
        30 => common::push(c, x_push(3.0)),
        _ => {}
    });
    assert!(
        matches!(rec.run.stop, Some(StopReason::ForceLimit { axis: 0, .. })),
        "{:?}",
        rec.run.stop
    );
    assert!(rec.run.stop_cycle.unwrap() <= 33);
    assert_holds(&mut cell);
}

#[test]
fn nan_from_the_sensor_stops() {
    let mut cell = common::cell(None, 1);
    cell.schedule_fault(11, InjectedFault::SensorNan).unwrap();
    let mut ctl = common::controller(&cell, Accommodation::thesis(), 15.0);
    let rec = common::run(&mut cell, &mut ctl, 100, |_| {});
    assert_eq!(rec.run.stop, Some(StopReason::NonFinite { what: "wrench" }));
    // Injected before cycle 11 steps, the NaN is in the stream's next sample, which the
    // sensor sends in the following period: cycle 12 reads it.
    assert_eq!(rec.run.stop_cycle, Some(12));
    assert_holds(&mut cell);
}

#[test]
fn device_faults_stop_with_their_kind() {
    let mut cell = common::cell(None, 1);
    cell.schedule_fault(8, InjectedFault::ModuleFault).unwrap();
    let mut ctl = common::controller(&cell, Accommodation::thesis(), 15.0);
    let rec = common::run(&mut cell, &mut ctl, 100, |_| {});
    assert_eq!(
        rec.run.stop,
        Some(StopReason::ArmFault(ErrorKind::DeviceFault))
    );
    // The fault takes the next arm read: the exchange of cycle 8.
    assert_eq!(rec.run.stop_cycle, Some(8));

    let mut cell = common::cell(None, 1);
    cell.schedule_fault(8, InjectedFault::SensorGarbled)
        .unwrap();
    let mut ctl = common::controller(&cell, Accommodation::thesis(), 15.0);
    let rec = common::run(&mut cell, &mut ctl, 100, |_| {});
    let stop = rec.run.stop.unwrap();
    assert_eq!(stop.code(), "sensor-fault", "{stop:?}");
    assert_eq!(rec.run.stop_cycle, Some(9), "the next period's samples");
    assert_holds(&mut cell);
}

/// A push along y turns joint 1; its (narrowed) limit is approached. `Clamp` (the default)
/// holds the command at limit − margin and keeps running; `Refuse` stops.
#[test]
fn joint_limit_approach_is_clamped_or_refused() {
    for policy in [JointLimitPolicy::Clamp, JointLimitPolicy::Refuse] {
        let mut cell = common::cell(None, 1);
        let mut limits = cell.limits();
        limits.joint_limits[0] = (-0.05, 0.05);
        limits.joint_policy = policy;
        let margin = limits.joint_margin;
        let mut ctl = common::controller_with(&cell, Accommodation::thesis(), 15.0, limits);
        let rec = common::run(&mut cell, &mut ctl, 150, |c| {
            if c.k == 0 {
                common::push(c, Vector6::new(0.0, lbf_to_n(0.5), 0.0, 0.0, 0.0, 0.0));
            }
        });
        let q0 = common::joints(&mut cell)[0];
        match policy {
            JointLimitPolicy::Clamp => {
                assert!(rec.run.stop.is_none(), "{:?}", rec.run.stop);
                assert!(ctl.commanded()[0].abs() <= 0.05 - margin + 1e-12);
                assert!((q0.abs() - (0.05 - margin)).abs() < 1e-3, "joint 1 at {q0}");
                assert!(ctl.supervisor().clamped_joint_commands() > 0);
            }
            JointLimitPolicy::Refuse => {
                assert!(
                    matches!(rec.run.stop, Some(StopReason::JointLimit { joint: 0, .. })),
                    "{:?}",
                    rec.run.stop
                );
                assert!(q0.abs() <= 0.05);
                assert_holds(&mut cell);
            }
        }
    }
}
