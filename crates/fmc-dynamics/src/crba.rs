//! The joint-space mass matrix by the composite rigid body algorithm.

use fmc_kinematics::Chain;
use fmc_model::JointKind;
use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::data::DynamicsData;
use crate::rnea::prepare;

/// The joint-space mass matrix `M(q)` (kg·m², kg, kg·m for mixed entries) by the
/// composite rigid body algorithm, kept in `data` and returned. Allocates nothing.
///
/// Each composite body `i` (links `i..N` welded together) is summarised by its mass `m`,
/// first moment `h = Σ m c` and rotational inertia `Ī` about the base origin; with joint
/// `j`'s motion `S_j = [z_j; o_j × z_j]` (a spatial motion vector at the base origin) the
/// entries are `M_ij = S_jᵀ I^c_i S_i` for `j ≤ i`, where
/// `I^c S = [Ī ω + h × v; m v + ω × h]` for `S = [ω; v]`. This is the same matrix as the
/// effective inertia `I*` of eq. 2-13 ([`crate::effective_inertia`]).
///
/// # Panics
/// If `q` or `data` does not match the chain.
#[track_caller]
pub fn mass_matrix<'a>(chain: &Chain, data: &'a mut DynamicsData, q: &[f64]) -> &'a DMatrix<f64> {
    prepare(chain, data, q);
    mass_matrix_prepared(chain, data);
    &data.mass
}

/// CRBA on the frames and link quantities of a previous [`prepare`].
pub(crate) fn mass_matrix_prepared(chain: &Chain, data: &mut DynamicsData) {
    let n = chain.dof();
    let links = chain.links();
    // Composite bodies from the tip inward.
    let mut m = 0.0;
    let mut h = Vector3::zeros();
    let mut ibar = Matrix3::zeros();
    for j in (0..n).rev() {
        let link = &links[j];
        let c = data.kinematics.frame(j + 1).translation + data.com_world[j];
        let iw = data.inertia_world[j];
        // Parallel-axis theorem about the base origin: m (|c|² I − c cᵀ).
        let cc = c.dot(&c);
        ibar += iw + (Matrix3::identity() * cc - c * c.transpose()) * link.mass;
        h += c * link.mass;
        m += link.mass;
        data.comp_mass[j] = m;
        data.comp_h[j] = h;
        data.comp_inertia[j] = ibar;
    }
    let joints = chain.joints();
    for i in 0..n {
        let (w_i, v_i) = motion(joints[i].kind, data, i);
        // F = I^c_i S_i
        let (mi, hi, ii) = (data.comp_mass[i], data.comp_h[i], data.comp_inertia[i]);
        let f_ang = ii * w_i + hi.cross(&v_i);
        let f_lin = v_i * mi + w_i.cross(&hi);
        for j in 0..=i {
            let (w_j, v_j) = motion(joints[j].kind, data, j);
            let mij = w_j.dot(&f_ang) + v_j.dot(&f_lin);
            data.mass[(i, j)] = mij;
            data.mass[(j, i)] = mij;
        }
    }
}

/// Joint `j`'s motion subspace at the base origin, `[ω; v_O]`.
#[inline]
fn motion(kind: JointKind, data: &DynamicsData, j: usize) -> (Vector3<f64>, Vector3<f64>) {
    let z = *data.kinematics.joint_axis(j);
    match kind {
        JointKind::Revolute => {
            let o = data.kinematics.frame(j + 1).translation;
            (z, o.cross(&z))
        }
        JointKind::Prismatic => (Vector3::zeros(), z),
    }
}
