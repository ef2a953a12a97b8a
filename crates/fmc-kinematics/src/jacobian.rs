//! First-order kinematic influence coefficients (g-functions, eq. 2-5 / 2-9).

use fmc_model::JointKind;
use nalgebra::{Matrix3xX, Matrix6xX, Vector3};

use crate::chain::Chain;
use crate::data::ChainData;
use crate::fk::forward_kinematics;

/// The frame whose axes the components of a Jacobian are written in. The reference
/// point is the same in both cases: the point whose velocity the linear rows give.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Frame {
    /// Components along the base frame's axes (the thesis's `[G_θ^u]` of eq. 2-9).
    Base,
    /// Components along the axes of the link frame the point is fixed to.
    Local,
}

/// The 6 × N g-functions of the tool-frame origin in the base frame, after forward
/// kinematics at `q`; the result is kept in `data` ([`ChainData::jacobian`]).
///
/// Row order is `[ẋ ẏ ż ωx ωy ωz]` (eq. 2-9 with the angular rows as the angular
/// velocity), so that `u̇ = G q̇` (eq. 2-5) and `τ = Gᵀ F` for a wrench `F` at the tool
/// point in base components (eq. 2-6). Allocates nothing.
///
/// # Panics
/// If `q.len()` or `data` does not match the chain (a programming error).
#[track_caller]
pub fn compute_jacobian<'a>(
    chain: &Chain,
    data: &'a mut ChainData,
    q: &[f64],
) -> &'a Matrix6xX<f64> {
    forward_kinematics(chain, data, q);
    let n = chain.dof();
    let p = data.tool.translation;
    for j in 0..n {
        let (lin, ang) = column(chain, data, j, &p);
        let mut c = data.jacobian.column_mut(j);
        c.fixed_rows_mut::<3>(0).copy_from(&lin);
        c.fixed_rows_mut::<3>(3).copy_from(&ang);
    }
    &data.jacobian
}

/// Column `j` of the Jacobian of base-frame point `p` on a body downstream of joint `j`.
#[inline]
pub(crate) fn column(
    chain: &Chain,
    data: &ChainData,
    j: usize,
    p: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let a = data.axes[j];
    match chain.joints()[j].kind {
        JointKind::Revolute => (a.cross(&(p - data.frames[j + 1].translation)), a),
        JointKind::Prismatic => (a, Vector3::zeros()),
    }
}

/// The 6 × N g-functions of a reference point fixed on link `body` (`1 ≤ body ≤ N`; 0 is
/// the base, whose coefficients are all zero), given in that link's frame (m), written into
/// `out`. Columns of joints downstream of the link are zero.
///
/// Uses the frames of the last [`forward_kinematics`]: call it (or
/// [`compute_jacobian`]) at the configuration of interest first. With [`Frame::Local`]
/// both the linear and angular rows are written in the link frame's axes. Allocates
/// nothing.
///
/// # Panics
/// If `body > N` or `out` is not 6 × N.
#[track_caller]
pub fn point_jacobian(
    chain: &Chain,
    data: &ChainData,
    body: usize,
    point_in_body: &Vector3<f64>,
    frame: Frame,
    out: &mut Matrix6xX<f64>,
) {
    data.check(chain);
    let n = chain.dof();
    assert!(body <= n, "body index {body} beyond the last link {n}");
    assert_eq!(out.ncols(), n, "output Jacobian must have N columns");
    let pose = data.frames[body];
    let p = pose.transform_point(point_in_body);
    let rt = pose.rotation.inverse();
    for j in 0..n {
        let mut c = out.column_mut(j);
        if j >= body {
            c.fill(0.0);
            continue;
        }
        let (mut lin, mut ang) = column(chain, data, j, &p);
        if frame == Frame::Local {
            lin = rt * lin;
            ang = rt * ang;
        }
        c.fixed_rows_mut::<3>(0).copy_from(&lin);
        c.fixed_rows_mut::<3>(3).copy_from(&ang);
    }
}

/// The 3 × N translational g-functions `∂p/∂q` of a point fixed on link `body` (given in
/// that link's frame), in base components: `ṗ = G q̇`. The dynamics use these at each
/// link's centre of mass (`[ʲG_φ^c]` of eq. 2-12 / 2-13). Same preconditions as
/// [`point_jacobian`].
#[track_caller]
pub fn point_translational_jacobian(
    chain: &Chain,
    data: &ChainData,
    body: usize,
    point_in_body: &Vector3<f64>,
    out: &mut Matrix3xX<f64>,
) {
    data.check(chain);
    let n = chain.dof();
    assert!(body <= n, "body index {body} beyond the last link {n}");
    assert_eq!(out.ncols(), n, "output Jacobian must have N columns");
    let p = data.frames[body].transform_point(point_in_body);
    for j in 0..n {
        let mut c = out.column_mut(j);
        if j >= body {
            c.fill(0.0);
        } else {
            c.copy_from(&column(chain, data, j, &p).0);
        }
    }
}
