//! The supervisor on the simulated testbed: every fault ends in a safe stop with its typed
//! reason, and the arm holds still afterwards.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use fmc_cell::Rig;
use fmc_control::{Accommodation, JointLimitPolicy, SafetyLimits, StopReason};
use fmc_devices::ErrorKind;
use fmc_math::nalgebra::Vector6;
use fmc_math::units::lbf_to_n;
use fmc_sim::Faults;

fn push(rig: &Rig, f: Vector6<f64>) {
    rig.bed
        .world
        .borrow_mut()
        .set_hand(Some(Box::new(move |_: f64, _: &fmc_math::Pose| f)));
}

fn x_push(lb: f64) -> Vector6<f64> {
    Vector6::new(lbf_to_n(lb), 0.0, 0.0, 0.0, 0.0, 0.0)
}

/// After a stop the arm comes to rest where it was measured and stays there.
fn assert_holds(rig: &mut Rig) {
    let q_before: Vec<f64> = rig.bed.world.borrow().q().to_vec();
    rig.bed.advance(1.0).unwrap();
    let w = rig.bed.world.borrow();
    for (a, b) in q_before.iter().zip(w.q()) {
        assert!((a - b).abs() < 2e-3, "the arm kept moving after the stop");
    }
}

#[test]
fn stale_sensor_stops_within_two_cycles() {
    let faults = Faults {
        sensor_stale_from: Some(20),
        ..Faults::default()
    };
    let mut rig = common::rig(None, None, faults);
    push(&rig, x_push(0.5));
    let mut limits = SafetyLimits::thesis_defaults(rig.joint_limits());
    limits.stale_cycles = 2;
    let mut ctl = common::controller_with(&rig, Accommodation::thesis(), 15.0, limits);
    let rec = rig.run(&mut ctl, 100, |_, _, _| {}).unwrap();
    assert_eq!(rec.stop, Some(StopReason::StaleSensor { cycles: 2 }));
    // Read 20 (cycle 19) is the first repeat; the stop comes at most 2 cycles later.
    let k = rec.stop_cycle.unwrap();
    assert!((19..=21).contains(&k), "stopped at cycle {k}");
    assert_holds(&mut rig);
}

#[test]
fn force_above_the_limit_stops() {
    let mut rig = common::rig(None, Some(1), Faults::default());
    push(&rig, x_push(0.5));
    let mut limits = SafetyLimits::thesis_defaults(rig.joint_limits());
    limits.wrench[0] = lbf_to_n(2.0);
    let mut ctl = common::controller_with(&rig, Accommodation::thesis(), 15.0, limits);
    let world = rig.bed.world.clone();
    let rec = rig
        .run(&mut ctl, 200, |_, k, _| {
            if k == 30 {
                let f = x_push(3.0);
                world
                    .borrow_mut()
                    .set_hand(Some(Box::new(move |_: f64, _: &fmc_math::Pose| f)));
            }
        })
        .unwrap();
    assert!(
        matches!(rec.stop, Some(StopReason::ForceLimit { axis: 0, .. })),
        "{:?}",
        rec.stop
    );
    assert!(rec.stop_cycle.unwrap() <= 33);
    assert_holds(&mut rig);
}

#[test]
fn nan_from_the_sensor_stops() {
    let faults = Faults {
        sensor_nan_at: Some(12),
        ..Faults::default()
    };
    let mut rig = common::rig(None, None, faults);
    push(&rig, x_push(0.5));
    let mut ctl = common::controller(&rig, Accommodation::thesis(), 15.0);
    let rec = rig.run(&mut ctl, 100, |_, _, _| {}).unwrap();
    assert_eq!(rec.stop, Some(StopReason::NonFinite { what: "wrench" }));
    assert_eq!(rec.stop_cycle, Some(11));
    assert_holds(&mut rig);
}

#[test]
fn device_faults_stop_with_their_kind() {
    let faults = Faults {
        arm_fault_from: Some(10),
        ..Faults::default()
    };
    let mut rig = common::rig(None, None, faults);
    push(&rig, x_push(0.5));
    let mut ctl = common::controller(&rig, Accommodation::thesis(), 15.0);
    let rec = rig.run(&mut ctl, 100, |_, _, _| {}).unwrap();
    assert_eq!(rec.stop, Some(StopReason::ArmFault(ErrorKind::DeviceFault)));
    // The fault counts arm reads: cycle 0 reads twice (the first read that initialises
    // the command, then its exchange), every later cycle once, so read 10 is cycle 8.
    assert_eq!(rec.stop_cycle, Some(8));

    let faults = Faults {
        sensor_fault_from: Some(10),
        ..Faults::default()
    };
    let mut rig = common::rig(None, None, faults);
    push(&rig, x_push(0.5));
    let mut ctl = common::controller(&rig, Accommodation::thesis(), 15.0);
    let rec = rig.run(&mut ctl, 100, |_, _, _| {}).unwrap();
    assert_eq!(
        rec.stop,
        Some(StopReason::SensorFault(ErrorKind::DeviceFault))
    );
    assert_eq!(rec.stop.unwrap().code(), "sensor-fault");
    assert_holds(&mut rig);
}

/// A push along y turns joint 1; its (narrowed) limit is approached. `Clamp` (the default)
/// holds the command at limit − margin and keeps running; `Refuse` stops.
#[test]
fn joint_limit_approach_is_clamped_or_refused() {
    for policy in [JointLimitPolicy::Clamp, JointLimitPolicy::Refuse] {
        let mut rig = common::rig(None, None, Faults::default());
        push(&rig, Vector6::new(0.0, lbf_to_n(0.5), 0.0, 0.0, 0.0, 0.0));
        let mut joint_limits = rig.joint_limits();
        joint_limits[0] = (-0.05, 0.05);
        let mut limits = SafetyLimits::thesis_defaults(joint_limits);
        limits.joint_policy = policy;
        let margin = limits.joint_margin;
        let mut ctl = common::controller_with(&rig, Accommodation::thesis(), 15.0, limits);
        let rec = rig.run(&mut ctl, 150, |_, _, _| {}).unwrap();
        let q0 = rig.bed.world.borrow().q()[0];
        match policy {
            JointLimitPolicy::Clamp => {
                assert!(rec.stop.is_none(), "{:?}", rec.stop);
                assert!(ctl.commanded()[0].abs() <= 0.05 - margin + 1e-12);
                assert!((q0.abs() - (0.05 - margin)).abs() < 1e-3, "joint 1 at {q0}");
                assert!(ctl.supervisor().clamped_joint_commands() > 0);
            }
            JointLimitPolicy::Refuse => {
                assert!(
                    matches!(rec.stop, Some(StopReason::JointLimit { joint: 0, .. })),
                    "{:?}",
                    rec.stop
                );
                assert!(q0.abs() <= 0.05);
                assert_holds(&mut rig);
            }
        }
    }
}
