//! Inverse dynamics by the recursive Newton-Euler algorithm.

use fmc_kinematics::{Chain, forward_kinematics};
use fmc_math::Wrench;
use fmc_model::JointKind;
use nalgebra::{DVector, Matrix3, Vector3};

use crate::data::DynamicsData;

/// What the backward pass of RNEA adds at the tool.
#[derive(Clone, Copy)]
pub(crate) struct Options<'a> {
    pub gravity: bool,
    pub tool_load: Option<&'a Wrench>,
}

/// Inverse dynamics: the joint torques (N·m, or N for prismatic joints)
/// `τ = M(q) q̈ + C(q, q̇) q̇ + g(q)` that produce accelerations `q̈` at state `(q, q̇)`
/// under the model's gravity, by the recursive Newton-Euler algorithm (base-frame
/// formulation: an outward pass for link velocities and accelerations, an inward pass for
/// the forces and moments each joint transmits). Allocates nothing.
///
/// # Panics
/// If a slice or `data` does not match the chain's DOF (a programming error).
///
/// ```
/// use fmc_dynamics::{DynamicsData, rnea, gravity_torques};
/// let model = fmc_model::load(std::path::Path::new("../../fixtures/robots/powercube.toml"))?;
/// let chain = fmc_kinematics::Chain::from_model(&model);
/// let mut data = DynamicsData::new(&chain);
/// let q = [0.1, -0.4, 0.8, 0.0, 0.5, 0.0];
/// let g = gravity_torques(&chain, &mut data, &q).clone();
/// // At rest, inverse dynamics is just the gravity load.
/// let tau = rnea(&chain, &mut data, &q, &[0.0; 6], &[0.0; 6]);
/// assert!((tau - g).amax() < 1e-12);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[track_caller]
pub fn rnea<'a>(
    chain: &Chain,
    data: &'a mut DynamicsData,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
) -> &'a DVector<f64> {
    run(
        chain,
        data,
        q,
        qd,
        qdd,
        Options {
            gravity: true,
            tool_load: None,
        },
    );
    &data.tau
}

/// Inverse dynamics with a load at the tool: [`rnea`] plus the joint torques `Jᵀ W` needed
/// to exert `tool_wrench` on the environment.
///
/// `tool_wrench` is the wrench the tool applies **to** the environment (the load the arm
/// carries; the environment's reaction on the tool is its negative), in base-frame
/// components, with the moment about the tool-frame origin. This is the `L_e` of
/// eq. 2-15.
#[track_caller]
pub fn rnea_with_tool_load<'a>(
    chain: &Chain,
    data: &'a mut DynamicsData,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    tool_wrench: &Wrench,
) -> &'a DVector<f64> {
    run(
        chain,
        data,
        q,
        qd,
        qdd,
        Options {
            gravity: true,
            tool_load: Some(tool_wrench),
        },
    );
    &data.tau
}

/// The gravity torques `g(q)`: the joint torques that hold the arm still (the
/// `Σ [ʲG_φ^c]ᵀ ʲL_g` term of eq. 2-15).
#[track_caller]
pub fn gravity_torques<'a>(
    chain: &Chain,
    data: &'a mut DynamicsData,
    q: &[f64],
) -> &'a DVector<f64> {
    let zeros = core::mem::take(&mut data.zeros);
    run(
        chain,
        data,
        q,
        zeros.as_slice(),
        zeros.as_slice(),
        Options {
            gravity: true,
            tool_load: None,
        },
    );
    data.zeros = zeros;
    data.gravity.copy_from(&data.tau);
    &data.gravity
}

/// The velocity-product torques `c = C(q, q̇) q̇` (centrifugal and Coriolis; the
/// `q̇ᵀ P* q̇` of eq. 2-15), without gravity.
#[track_caller]
pub fn coriolis_centrifugal<'a>(
    chain: &Chain,
    data: &'a mut DynamicsData,
    q: &[f64],
    qd: &[f64],
) -> &'a DVector<f64> {
    let zeros = core::mem::take(&mut data.zeros);
    run(
        chain,
        data,
        q,
        qd,
        zeros.as_slice(),
        Options {
            gravity: false,
            tool_load: None,
        },
    );
    data.zeros = zeros;
    data.coriolis.copy_from(&data.tau);
    &data.coriolis
}

/// The bias torques `C(q, q̇) q̇ + g(q)` (inverse dynamics at `q̈ = 0`) on the frames of
/// a previous [`prepare`], into `data.tau`.
#[track_caller]
pub(crate) fn bias_prepared(chain: &Chain, data: &mut DynamicsData, qd: &[f64]) {
    let zeros = core::mem::take(&mut data.zeros);
    run_prepared(
        chain,
        data,
        qd,
        zeros.as_slice(),
        Options {
            gravity: true,
            tool_load: None,
        },
    );
    data.zeros = zeros;
}

#[track_caller]
pub(crate) fn run(
    chain: &Chain,
    data: &mut DynamicsData,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    opts: Options<'_>,
) {
    prepare(chain, data, q);
    run_prepared(chain, data, qd, qdd, opts);
}

/// Forward kinematics plus, for every link, its centre of mass relative to its frame
/// origin and its inertia about the centre of mass, both in base axes. Shared by RNEA and
/// CRBA so that forward dynamics computes them once.
#[track_caller]
pub(crate) fn prepare(chain: &Chain, data: &mut DynamicsData, q: &[f64]) {
    data.check(chain);
    assert_eq!(q.len(), chain.dof(), "q must have one value per joint");
    forward_kinematics(chain, &mut data.kinematics, q);
    for (j, link) in chain.links().iter().enumerate() {
        let rot = data.kinematics.frame(j + 1).rotation.matrix();
        data.com_world[j] = rot * link.com;
        data.inertia_world[j] = rotate_inertia(rot, &link.inertia);
    }
}

/// `R I Rᵀ`, with a cheaper path for the common diagonal inertia tensor.
#[inline]
pub(crate) fn rotate_inertia(r: &Matrix3<f64>, i: &Matrix3<f64>) -> Matrix3<f64> {
    let diagonal = i[(0, 1)] == 0.0
        && i[(0, 2)] == 0.0
        && i[(1, 2)] == 0.0
        && i[(1, 0)] == 0.0
        && i[(2, 0)] == 0.0
        && i[(2, 1)] == 0.0;
    if !diagonal {
        return r * i * r.transpose();
    }
    let (d0, d1, d2) = (i[(0, 0)], i[(1, 1)], i[(2, 2)]);
    let e = |a: usize, b: usize| {
        d0 * r[(a, 0)] * r[(b, 0)] + d1 * r[(a, 1)] * r[(b, 1)] + d2 * r[(a, 2)] * r[(b, 2)]
    };
    let (xx, yy, zz, xy, xz, yz) = (e(0, 0), e(1, 1), e(2, 2), e(0, 1), e(0, 2), e(1, 2));
    Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz)
}

/// The RNEA passes on frames and link quantities from [`prepare`].
#[track_caller]
pub(crate) fn run_prepared(
    chain: &Chain,
    data: &mut DynamicsData,
    qd: &[f64],
    qdd: &[f64],
    opts: Options<'_>,
) {
    let n = chain.dof();
    assert!(
        qd.len() == n && qdd.len() == n,
        "qd and qdd must have one value per joint"
    );
    let joints = chain.joints();
    let links = chain.links();

    // Outward pass. The base is at rest; gravity enters as an upward acceleration of the
    // base (so every body feels −g).
    let mut omega = Vector3::zeros();
    let mut omega_dot = Vector3::zeros();
    let mut acc = if opts.gravity {
        -chain.gravity()
    } else {
        Vector3::zeros()
    };
    let mut origin = Vector3::zeros();
    for j in 0..n {
        let frame = data.kinematics.frame(j + 1);
        let o = frame.translation;
        let z = *data.kinematics.joint_axis(j);
        let r = o - origin;
        // Acceleration of the body-(j) point at o.
        let mut a = acc + omega_dot.cross(&r) + omega.cross(&omega.cross(&r));
        match joints[j].kind {
            JointKind::Revolute => {
                let wz = z * qd[j];
                omega_dot += z * qdd[j] + omega.cross(&wz);
                omega += wz;
            }
            JointKind::Prismatic => {
                a += omega.cross(&z) * (2.0 * qd[j]) + z * qdd[j];
            }
        }
        acc = a;
        origin = o;
        let rc = data.com_world[j];
        let iw = data.inertia_world[j];
        let a_com = acc + omega_dot.cross(&rc) + omega.cross(&omega.cross(&rc));
        data.omega[j] = omega;
        data.omega_dot[j] = omega_dot;
        data.acc_origin[j] = acc;
        data.force[j] = a_com * links[j].mass;
        data.moment[j] = iw * omega_dot + omega.cross(&(iw * omega));
    }

    // Inward pass: force f and moment n (about the body's frame origin) that joint j
    // transmits from body j−1 to body j.
    let (mut f_next, mut n_next, mut o_next) = match opts.tool_load {
        Some(w) => (w.force, w.torque, data.kinematics.tool_pose().translation),
        None => (Vector3::zeros(), Vector3::zeros(), Vector3::zeros()),
    };
    for j in (0..n).rev() {
        let o = data.kinematics.frame(j + 1).translation;
        let f_body = data.force[j];
        let f = f_body + f_next;
        let nn = data.moment[j]
            + n_next
            + data.com_world[j].cross(&f_body)
            + (o_next - o).cross(&f_next);
        let z = data.kinematics.joint_axis(j);
        data.tau[j] = match joints[j].kind {
            JointKind::Revolute => z.dot(&nn),
            JointKind::Prismatic => z.dot(&f),
        };
        f_next = f;
        n_next = nn;
        o_next = o;
    }
}
