//! Generalized inverses of the arms' own Jacobians at random joint values: `G G⁺ = I`,
//! the null-space projector `I − G⁺G` is idempotent and `G (I − G⁺G) = 0` (eq. 5-18, 5-19,
//! 5-34), and the wrench/twist duality of eq. 2-5 / 2-6 survives a change of frame (X of
//! eq. 3-8).

mod common;

use fmc_kinematics::{ChainData, compute_jacobian};
use fmc_math::linalg::{null_space_projector, right_pinv, weighted_right_pinv};
use fmc_math::{Pose, Twist, Wrench};
use nalgebra::{SMatrix, Vector6};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn redundant7_pseudo_inverses_and_projector(
        q in common::joints_within_limits(&common::redundant7(), 1e-3),
        w in prop::array::uniform7(0.2..5.0f64),
    ) {
        let chain = common::redundant7();
        let mut data = ChainData::new(&chain);
        let j = compute_jacobian(&chain, &mut data, &q).clone();
        let g = SMatrix::<f64, 6, 7>::from_fn(|r, c| j[(r, c)]);
        // Keep away from singular configurations: the closed forms lose about cond² ε.
        prop_assume!(fmc_kinematics::condition_number(&j) < 1e3);
        let weight = SMatrix::<f64, 7, 7>::from_diagonal(&w.into());
        for gp in [right_pinv(&g).unwrap(), weighted_right_pinv(&g, &weight).unwrap()] {
            prop_assert!((g * gp - SMatrix::<f64, 6, 6>::identity()).amax() < 1e-8);
            let n = null_space_projector(&g, &gp);
            prop_assert!((n * n - n).amax() < 1e-8);
            prop_assert!((g * n).amax() < 1e-8);
        }
    }

    #[test]
    fn powercube_square_jacobian_has_an_empty_null_space(
        q in common::joints_within_limits(&common::powercube(), 1e-3),
    ) {
        let chain = common::powercube();
        let mut data = ChainData::new(&chain);
        let j = compute_jacobian(&chain, &mut data, &q).clone();
        prop_assume!(fmc_kinematics::condition_number(&j) < 1e3);
        let g = SMatrix::<f64, 6, 6>::from_fn(|r, c| j[(r, c)]);
        let gp = right_pinv(&g).unwrap();
        prop_assert!((g * gp - SMatrix::<f64, 6, 6>::identity()).amax() < 1e-7);
        prop_assert!(null_space_projector(&g, &gp).amax() < 1e-7);
    }

    #[test]
    fn tool_power_is_frame_invariant(
        q in common::joints_within_limits(&common::powercube(), 1e-3),
        qd in prop::collection::vec(-2.0..2.0f64, 6),
        f in prop::array::uniform6(-10.0..10.0f64),
        frame in prop::array::uniform6(-1.0..1.0f64),
    ) {
        // The tool twist from eq. 2-5 and a tool wrench, both at the tool point in base
        // components, re-expressed in an arbitrary frame by X (eq. 3-8) and its dual.
        let chain = common::powercube();
        let mut data = ChainData::new(&chain);
        let j = compute_jacobian(&chain, &mut data, &q).clone();
        let tool = *data.tool_pose();
        let u = j * nalgebra::DVector::from_vec(qd);
        let twist_base = Twist::from_vector(&Vector6::from_fn(|i, _| u[i]));
        let wrench = Wrench::from_vector(&Vector6::from(f));
        // Move the reference point from the tool origin to the base origin, then to a
        // random frame F: the frame's pose in the base is `base_from_f`.
        let at_base = (twist_base.shifted(&-tool.translation), wrench.shifted(&-tool.translation));
        let base_from_f = Pose::from_fixed_angles(frame[0], frame[1], frame[2], frame[3], frame[4], frame[5]);
        let f_from_base = base_from_f.inverse();
        let p0 = twist_base.power(&wrench);
        let p1 = at_base.0.power(&at_base.1);
        let p2 = f_from_base.transform_twist(&at_base.0).power(&f_from_base.transform_wrench(&at_base.1));
        prop_assert!((p0 - p1).abs() < 1e-9 * (1.0 + p0.abs()));
        prop_assert!((p0 - p2).abs() < 1e-9 * (1.0 + p0.abs()));
    }
}
