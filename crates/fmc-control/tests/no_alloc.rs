//! One full position-based force-control cycle allocates nothing (counting allocator).
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use fmc_math::Wrench;
use fmc_math::nalgebra::Vector3;

#[global_allocator]
static GLOBAL: fmc_testkit::CountingAllocator = fmc_testkit::CountingAllocator;

#[test]
fn one_control_cycle_allocates_nothing() {
    fmc_testkit::assert_counting();
    let (mut ctl, mut ft, mut arm) = common::compliant_cycle(
        15.0,
        Wrench::new(Vector3::new(1.0, -2.0, 3.0), Vector3::zeros()),
    );
    ctl.step(&mut ft, &mut arm).unwrap();
    let n = fmc_testkit::allocations_in(|| {
        for _ in 0..200 {
            ctl.step(&mut ft, &mut arm).unwrap();
        }
    });
    assert_eq!(n, 0, "a control cycle allocated");
}

#[test]
fn redundancy_resolution_with_table_5_5_criteria_allocates_nothing() {
    use fmc_control::{JointCriterion, Manipulability, Resolution, Resolver};
    use fmc_kinematics::{Chain, ChainData, compute_jacobian};
    use fmc_math::nalgebra::Vector6;
    use std::sync::Arc;

    fmc_testkit::assert_counting();
    let model = fmc_model::load(&fmc_testkit::fixture("robots/redundant7.urdf")).unwrap();
    let chain = Arc::new(Chain::from_model(&model));
    let limits: Vec<(f64, f64)> = (0..7).map(|i| chain.limits_of(i)).collect();
    let range = JointCriterion::<_, 7>::joint_range(&limits).unwrap();
    let mut data = ChainData::new(&chain);
    let mut q = [0.1, 0.2, 0.3, -1.2, 0.4, 0.5, 0.6];
    let mut dq = [0.0; 7];
    let du = Vector6::new(1e-4, 0.0, -1e-4, 0.0, 0.0, 0.0);
    for criterion in [
        Box::new(Manipulability::new(chain.clone())) as Box<dyn fmc_control::ArmCriterion>,
        Box::new(range),
    ] {
        let mut r = Resolver::new(
            Resolution::WeightedPinv {
                w_inv: vec![1.0; 7],
                lambda: 1e-6,
                gain: 0.01,
                criterion: Some(criterion),
            },
            7,
        )
        .unwrap();
        let n = fmc_testkit::allocations_in(|| {
            for _ in 0..50 {
                let j = compute_jacobian(&chain, &mut data, &q);
                r.resolve(j, &du, &q, &mut dq).unwrap();
                for (qi, d) in q.iter_mut().zip(&dq) {
                    *qi += d;
                }
            }
        });
        assert_eq!(n, 0, "a resolver cycle allocated");
    }
}

#[test]
fn a_task_law_allocates_nothing_in_its_phases_and_their_changes() {
    use fmc_control::{CartesianLaw, CartesianState, TaskLaw};
    use fmc_math::Pose;
    use fmc_math::nalgebra::Vector6;
    fmc_testkit::assert_counting();
    let task = fmc_task::Task::load(&fmc_testkit::fixture("tasks/surface-following.toml")).unwrap();
    let mut law = TaskLaw::new(&task).unwrap();
    let mut pose = Pose::from_translation(Vector3::new(0.28, 0.0, -0.2295));
    let mut phases_seen = 0;
    let n = fmc_testkit::allocations_in(|| {
        let mut last = usize::MAX;
        for k in 0..2000 {
            // Contact after 20 cycles, 10 N from then on, lost after 1500 cycles.
            let fz = if (20..1500).contains(&k) { 10.0 } else { 0.0 };
            let s = CartesianState {
                wrench: Vector6::new(0.0, 0.0, fz, 0.0, 0.0, 0.0),
                pose,
                dt: 0.02,
            };
            let du = law.step(&s).unwrap();
            pose = pose.integrate(&du);
            if law.phase() != last {
                last = law.phase();
                phases_seen += 1;
            }
        }
    });
    assert_eq!(n, 0, "the task law allocated");
    assert!(phases_seen >= 4, "{phases_seen} phases");
}
