//! Fidelity (b): the same force-control code on the rigid-body plant (joint torques from an
//! inner computed-torque loop, contact entering through Jᵀ W).
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use fmc_control::{CompliantControl, GuardedApproach, gains_mm_per_lbf};
use fmc_math::nalgebra::{Vector3, Vector6};
use fmc_math::units::lbf_to_n;

#[test]
fn compliant_regulation_on_the_rigid_body_plant() {
    let mut cell = common::cell_on(Some("compliant-scale"), 8, Some(40.0));
    let target = lbf_to_n(5.0);
    let law = CompliantControl::new(
        gains_mm_per_lbf([0.0, 0.0, 0.03]),
        Vector6::new(0.0, 0.0, target, 0.0, 0.0, 0.0),
    )
    .unwrap();
    let law = GuardedApproach::new(-Vector3::z(), 2.5e-3, lbf_to_n(0.25), law).unwrap();
    let mut ctl = common::controller(&cell, law, 15.0);
    let rec = common::run(&mut cell, &mut ctl, 15 * 20, |_| {});
    assert!(rec.run.stop.is_none(), "{:?}", rec.run.stop);
    assert!(ctl.law().contact_cycle().is_some());
    let tail = &rec.contact[rec.contact.len() - 15..];
    let mean = tail.iter().map(|c| c.z).sum::<f64>() / tail.len() as f64;
    assert!((mean - target).abs() < 0.05 * target, "{mean} N");
}
