//! Forward kinematics of every frame.

use fmc_math::Pose;
use fmc_model::JointKind;
use nalgebra::{Matrix3, Rotation3};

use crate::chain::Chain;
use crate::data::ChainData;

/// Forward kinematics: the pose of every link frame and of the tool frame in the base
/// frame for joint values `q` (rad or m), written to `data`; returns the tool pose.
///
/// Frame `i` is `frame(i−1) · fixed_i · Motion(axis_i, q_{i−1} + offset_i)` (for the
/// PowerCube, the modified-DH product of appendix A). Also records every joint axis in the
/// base frame, which the g- and h-functions use. Allocates nothing.
///
/// # Panics
/// If `q.len()` or `data` does not match the chain's DOF (a programming error).
///
/// ```
/// use fmc_kinematics::{Chain, ChainData, forward_kinematics};
/// let model = fmc_model::load(std::path::Path::new("../../fixtures/robots/powercube.toml"))?;
/// let chain = Chain::from_model(&model);
/// let mut data = ChainData::new(&chain);
/// let tool = forward_kinematics(&chain, &mut data, &[0.0; 6]);
/// // At q = 0 the PowerCube is folded: the forearm lies back over the upper arm and the
/// // wrist centre sits on axis 1, d_4 − a_2 = 0.1475 m above the base origin.
/// assert!(tool.translation.x.abs() < 1e-12 && tool.translation.y.abs() < 1e-12);
/// assert!((tool.translation.z - 0.1475).abs() < 1e-12);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[track_caller]
pub fn forward_kinematics<'a>(chain: &Chain, data: &'a mut ChainData, q: &[f64]) -> &'a Pose {
    data.check(chain);
    assert_eq!(q.len(), chain.dof(), "q must have one value per joint");
    for (j, joint) in chain.joints().iter().enumerate() {
        let v = q[j] + joint.offset;
        if let Some([ca, sa, a, d]) = joint.dh {
            // R_parent · RotX(α) mixes columns 1 and 2; RotZ(θ) then mixes 0 and 1.
            let parent = &data.frames[j];
            let r = parent.rotation.matrix();
            let (c0, c1, c2) = (r.column(0), r.column(1), r.column(2));
            let c1a = c1 * ca + c2 * sa;
            let c2a = c2 * ca - c1 * sa;
            let (s, c) = v.sin_cos();
            let m = Matrix3::from_columns(&[c0 * c + c1a * s, c1a * c - c0 * s, c2a]);
            let translation = parent.translation + c0 * a + c2a * d;
            data.frames[j + 1] = Pose::new(Rotation3::from_matrix_unchecked(m), translation);
            data.axes[j] = c2a;
            continue;
        }
        let a = data.frames[j].compose(&joint.fixed);
        let r = a.rotation.matrix();
        let (rotation, translation, axis) = match (joint.kind, joint.axis_is_z) {
            (JointKind::Revolute, true) => {
                let (s, c) = v.sin_cos();
                let c0 = r.column(0);
                let c1 = r.column(1);
                let c2 = r.column(2).into_owned();
                let m = Matrix3::from_columns(&[c0 * c + c1 * s, c1 * c - c0 * s, c2]);
                (Rotation3::from_matrix_unchecked(m), a.translation, c2)
            }
            (JointKind::Prismatic, true) => {
                let c2 = r.column(2).into_owned();
                (a.rotation, a.translation + c2 * v, c2)
            }
            (JointKind::Revolute, false) => {
                let axis = a.rotation * joint.axis.into_inner();
                (
                    a.rotation * Rotation3::from_axis_angle(&joint.axis, v),
                    a.translation,
                    axis,
                )
            }
            (JointKind::Prismatic, false) => {
                let axis = a.rotation * joint.axis.into_inner();
                (a.rotation, a.translation + axis * v, axis)
            }
        };
        data.frames[j + 1] = Pose::new(rotation, translation);
        data.axes[j] = axis;
    }
    data.tool = data.frames[chain.dof()].compose(chain.tool());
    &data.tool
}
