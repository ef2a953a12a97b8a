//! Fidelity (b): the same force-control code on the rigid-body plant (joint torques from an
//! inner computed-torque loop, contact entering through Jᵀ W).
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use fmc_cell::{Rig, RigConfig};
use fmc_control::{CompliantControl, GuardedApproach, gains_mm_per_lbf};
use fmc_math::nalgebra::{Vector3, Vector6};
use fmc_math::units::lbf_to_n;
use fmc_sim::{Faults, Fidelity, nominal_q};

#[test]
fn compliant_regulation_on_the_rigid_body_plant() {
    let mut rig = Rig::new(
        &fmc_testkit::fixture("robots/powercube.toml"),
        RigConfig {
            q0: nominal_q().to_vec(),
            environment: Some(common::env("compliant-scale")),
            fidelity: Fidelity::RigidBody { omega: 40.0 },
            seed: Some(8),
            faults: Faults::default(),
            moving_average: 16,
            sensor_rate_hz: 240.0,
        },
    )
    .unwrap();
    let target = lbf_to_n(5.0);
    let law = CompliantControl::new(
        gains_mm_per_lbf([0.0, 0.0, 0.03]),
        Vector6::new(0.0, 0.0, target, 0.0, 0.0, 0.0),
    )
    .unwrap();
    let law = GuardedApproach::new(-Vector3::z(), 2.5e-3, lbf_to_n(0.25), law).unwrap();
    let mut ctl = common::controller(&rig, law, 15.0);
    let rec = rig.run(&mut ctl, 15 * 20, |_, _, _| {}).unwrap();
    assert!(rec.stop.is_none(), "{:?}", rec.stop);
    assert!(ctl.law().contact_cycle().is_some());
    let tail = &rec.records[rec.records.len() - 15..];
    let mean = tail.iter().map(|r| r.contact.z).sum::<f64>() / tail.len() as f64;
    assert!((mean - target).abs() < 0.05 * target, "{mean} N");
}
