//! Inverse dynamics by the recursive Newton-Euler algorithm.

use fmc_kinematics::{Chain, ChainData, forward_kinematics};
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

/// The motion of one body from the outward pass of RNEA ([`outward_pass`]), base axes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LinkMotion {
    /// Angular velocity `ω_j` of the body, base axes, rad/s.
    pub omega: Vector3<f64>,
    /// Angular acceleration `ω̇_j` of the body, base axes, rad/s².
    pub omega_dot: Vector3<f64>,
    /// Linear acceleration `a_j` of the body's frame origin `o_j` (the origin of frame
    /// `j`, on the joint's axis), base axes, m/s², including the base acceleration the
    /// pass started from (`−g` for inverse dynamics under gravity).
    pub acc_origin: Vector3<f64>,
}

/// The outward pass of the recursive Newton-Euler algorithm (base-frame formulation): the
/// angular velocity, angular acceleration and frame-origin acceleration of every body,
/// from the base (at rest, accelerating at `base_acceleration`, m/s², base axes) out to
/// the tool, into `motion[j]` for body `j + 1`. Per joint `j` with base-frame axis `z_j`
/// at `o_j`, from the previous body's `ω, ω̇, a` at `o_{j−1}`:
///
/// * the previous body's point at `o_j`: `a_j = a + ω̇ × r + ω × (ω × r)`, `r = o_j − o_{j−1}`;
/// * revolute: `ω_j = ω + z_j q̇_j`, `ω̇_j = ω̇ + z_j q̈_j + ω × z_j q̇_j`;
/// * prismatic: `ω_j = ω`, `ω̇_j = ω̇`, `a_j += 2 q̇_j ω × z_j + z_j q̈_j`.
///
/// This is the one velocity/acceleration recursion of the workspace: [`rnea`] and its
/// variants (start `−g` or zero) and the joint-torque regressor of `fmc-ident` both run
/// it. Frames and axes come from `kinematics`, which must hold a
/// [`forward_kinematics`] of this chain at the state's `q`. Allocates nothing.
///
/// # Panics
/// If `kinematics`, `qd`, `qdd` or `motion` does not match the chain's DOF (a programming
/// error).
///
/// ```
/// use fmc_dynamics::{LinkMotion, outward_pass};
/// use fmc_kinematics::{Chain, ChainData, forward_kinematics};
/// let model = fmc_model::load(std::path::Path::new("../../fixtures/robots/powercube.toml"))?;
/// let chain = Chain::from_model(&model);
/// let mut kinematics = ChainData::new(&chain);
/// let q = [0.1, -0.4, 0.8, 0.0, 0.5, 0.0];
/// forward_kinematics(&chain, &mut kinematics, &q);
/// let mut motion = vec![LinkMotion::default(); chain.dof()];
/// let qd = [0.5, 0.0, 0.0, 0.0, 0.0, 0.0];
/// let at_rest = nalgebra::Vector3::zeros();
/// outward_pass(&chain, &kinematics, &qd, &[0.0; 6], &at_rest, &mut motion);
/// // Only joint 1 turns: every body spins at 0.5 rad/s about its axis.
/// let w = kinematics.joint_axis(0) * 0.5;
/// assert!(motion.iter().all(|m| (m.omega - w).norm() < 1e-15));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[track_caller]
pub fn outward_pass(
    chain: &Chain,
    kinematics: &ChainData,
    qd: &[f64],
    qdd: &[f64],
    base_acceleration: &Vector3<f64>,
    motion: &mut [LinkMotion],
) {
    let n = chain.dof();
    assert_eq!(
        kinematics.dof(),
        n,
        "ChainData was made for a chain with a different number of joints"
    );
    assert!(
        qd.len() == n && qdd.len() == n,
        "qd and qdd must have one value per joint"
    );
    assert_eq!(motion.len(), n, "motion must have one entry per body");
    let mut omega = Vector3::zeros();
    let mut omega_dot = Vector3::zeros();
    let mut acc = *base_acceleration;
    let mut origin = Vector3::zeros();
    for (j, (joint, out)) in chain.joints().iter().zip(motion.iter_mut()).enumerate() {
        let o = kinematics.frame(j + 1).translation;
        let z = *kinematics.joint_axis(j);
        let r = o - origin;
        // Acceleration of the body-(j) point at o.
        let mut a = acc + omega_dot.cross(&r) + omega.cross(&omega.cross(&r));
        match joint.kind {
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
        *out = LinkMotion {
            omega,
            omega_dot,
            acc_origin: acc,
        };
    }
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
    let links = chain.links();
    let joints = chain.joints();

    // Outward pass (which checks the slices' lengths). The base is at rest; gravity enters as an upward acceleration of the
    // base (so every body feels −g). Then each body's Newton-Euler force and moment.
    let base_acceleration = if opts.gravity {
        -chain.gravity()
    } else {
        Vector3::zeros()
    };
    outward_pass(
        chain,
        &data.kinematics,
        qd,
        qdd,
        &base_acceleration,
        &mut data.motion,
    );
    for (j, link) in links.iter().enumerate() {
        let LinkMotion {
            omega,
            omega_dot,
            acc_origin,
        } = data.motion[j];
        let rc = data.com_world[j];
        let iw = data.inertia_world[j];
        let a_com = acc_origin + omega_dot.cross(&rc) + omega.cross(&omega.cross(&rc));
        data.force[j] = a_com * link.mass;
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
