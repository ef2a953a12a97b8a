//! The joint-torque regressor `Y(q, q̇, q̈)`: inverse dynamics written as a product
//! `τ = Y(q, q̇, q̈) θ` that is linear in the arm's dynamic parameters `θ`.
//!
//! # Parameters
//!
//! Link `j` contributes ten inertial parameters, in its own link frame (the frame of the
//! joint that moves it, `fmc_model::Link`'s frame), in this order:
//!
//! `θ_j = [m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]`
//!
//! with `c` the centre of mass and `I = I_c + m ([c]×)ᵀ [c]×` the inertia about the link
//! frame's **origin** (parallel-axis theorem), the order of Pinocchio's
//! `Inertia::toDynamicParameters`. After the `10 N` link parameters come the friction
//! coefficients of each joint ([`FrictionTerms`]: Coulomb `F_c`, viscous `b`, and the
//! drop `a` of the thesis's eq. 5-29 form at a known rate `c`), joint by joint.
//!
//! # Equations (Atkeson, An and Hollerbach 1986; Khalil and Dombre 2002, ch. 14)
//!
//! The outward pass is RNEA's own ([`fmc_dynamics::outward_pass`], base frame): angular
//! velocity `ω_j`, angular acceleration `ω̇_j` and the acceleration `a_j` of the frame
//! origin `o_j`, with gravity entering as an upward acceleration of the base. Rotated into link `j`'s frame
//! (`R_j`: link frame to base), with `ω, ω̇, a` now in link axes, the Newton-Euler wrench of
//! the link about its origin is linear in `θ_j`:
//!
//! * `f_j = m a + ([ω̇]× + [ω]×[ω]×) (m c)` — the `3 × 10` block `F_j`;
//! * `n_j = I ω̇ + ω × (I ω) − [a]× (m c)` — the `3 × 10` block `N_j`, with
//!   `I w = K(w) [I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]ᵀ`.
//!
//! Joint `i` transmits the wrench of every link `j ≥ i` beyond it, so for a revolute
//! joint with base-frame axis `z_i` at `o_i`
//! `τ_i = Σ_{j ≥ i} z_iᵀ R_j n_j + z_iᵀ ((o_j − o_i) × R_j f_j)`, i.e. the block
//! `Y_ij = (R_jᵀ z_i)ᵀ N_j + (R_jᵀ (z_i × (o_j − o_i)))ᵀ F_j`;
//! for a prismatic joint `Y_ij = (R_jᵀ z_i)ᵀ F_j`. `Y_ij = 0` for `j < i`.
//!
//! No allocation after [`RegressorData::new`].

use fmc_dynamics::{Friction, FrictionLaw, LinkMotion, outward_pass};
use fmc_kinematics::{Chain, ChainData, forward_kinematics};
use fmc_model::{JointKind, Link};
use nalgebra::{DMatrix, Matrix3, Matrix4, SMatrix, Vector3};

/// Number of inertial parameters per link.
pub const LINK_PARAMETERS: usize = 10;

/// Names of a link's ten inertial parameters, in the order of [`link_parameters`].
pub const LINK_PARAMETER_NAMES: [&str; LINK_PARAMETERS] = [
    "m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz",
];

/// Which friction terms each joint's model has, i.e. the friction columns of the
/// regressor: `F = F_c sgn(q̇) + b q̇ − a sgn(q̇) (1 − e^{−c|q̇|})` with the terms that are
/// switched on. The sign function is fmc-dynamics' smooth one, `tanh(q̇ / v_ε)`, so a
/// model identified with all three terms is exactly `FrictionLaw::ExponentialDrop`
/// (eq. 5-29's form) with `breakaway = F_c`, `viscous = b`, `drop = a`, `rate = c`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionTerms {
    /// A Coulomb column `sgn(q̇)` (coefficient `F_c`, N·m).
    pub coulomb: bool,
    /// A viscous column `q̇` (coefficient `b`, N·m·s/rad).
    pub viscous: bool,
    /// The eq. 5-29 drop column `−sgn(q̇)(1 − e^{−c|q̇|})` at this known rate `c` (s/rad);
    /// its coefficient is the drop `a`, N·m.
    pub exponential_drop: Option<f64>,
    /// Regularisation velocity `v_ε` of the smooth sign, rad/s.
    pub regularisation: f64,
}

impl FrictionTerms {
    /// No friction columns (rigid body only).
    pub fn none() -> FrictionTerms {
        FrictionTerms {
            coulomb: false,
            viscous: false,
            exponential_drop: None,
            regularisation: fmc_dynamics::friction::DEFAULT_REGULARISATION,
        }
    }

    /// Coulomb and viscous friction.
    pub fn coulomb_viscous() -> FrictionTerms {
        FrictionTerms {
            coulomb: true,
            viscous: true,
            ..FrictionTerms::none()
        }
    }

    /// The eq. 5-29 form: Coulomb, viscous and the exponential drop at rate `rate`.
    pub fn exponential_drop(rate: f64) -> FrictionTerms {
        FrictionTerms {
            exponential_drop: Some(rate),
            ..FrictionTerms::coulomb_viscous()
        }
    }

    /// Number of friction parameters per joint (0 to 3).
    pub fn count(&self) -> usize {
        usize::from(self.coulomb)
            + usize::from(self.viscous)
            + usize::from(self.exponential_drop.is_some())
    }

    /// Names of the per-joint friction parameters, in column order.
    pub fn names(&self) -> Vec<&'static str> {
        let mut v = Vec::new();
        if self.coulomb {
            v.push("Fc");
        }
        if self.viscous {
            v.push("Fv");
        }
        if self.exponential_drop.is_some() {
            v.push("Fdrop");
        }
        v
    }

    /// Writes the friction columns at velocity `v` into `out[..self.count()]`.
    #[inline]
    pub fn columns(&self, v: f64, out: &mut [f64]) {
        let s = (v / self.regularisation).tanh();
        let mut k = 0;
        if self.coulomb {
            out[k] = s;
            k += 1;
        }
        if self.viscous {
            out[k] = v;
            k += 1;
        }
        if let Some(c) = self.exponential_drop {
            out[k] = -s * (1.0 - (-c * v.abs()).exp());
        }
    }

    /// The fmc-dynamics friction model with coefficients `coeffs` (in column order).
    ///
    /// # Errors
    /// When a coefficient is negative or not finite (fmc-dynamics refuses such a law).
    pub fn friction(&self, coeffs: &[f64]) -> Result<Friction, fmc_dynamics::DynamicsError> {
        let mut k = 0;
        let mut take = |on: bool| {
            if on {
                k += 1;
                coeffs[k - 1]
            } else {
                0.0
            }
        };
        let coulomb = take(self.coulomb);
        let viscous = take(self.viscous);
        let drop = take(self.exponential_drop.is_some());
        let law = match self.exponential_drop {
            Some(rate) => FrictionLaw::ExponentialDrop {
                breakaway: coulomb,
                viscous,
                drop,
                rate,
            },
            None if self.count() == 0 => FrictionLaw::None,
            None => FrictionLaw::CoulombViscous { coulomb, viscous },
        };
        Friction::new(law)?.with_regularisation(self.regularisation)
    }
}

/// The ten inertial parameters of `link` (see the module documentation), in its link frame.
pub fn link_parameters(link: &Link) -> [f64; LINK_PARAMETERS] {
    let m = link.mass;
    let c = link.com;
    let io = link.inertia + (Matrix3::identity() * c.dot(&c) - c * c.transpose()) * m;
    [
        m,
        m * c.x,
        m * c.y,
        m * c.z,
        io[(0, 0)],
        io[(0, 1)],
        io[(1, 1)],
        io[(0, 2)],
        io[(1, 2)],
        io[(2, 2)],
    ]
}

/// The link (mass, centre of mass, inertia about the centre of mass) of ten inertial
/// parameters, the inverse of [`link_parameters`]. A non-positive mass gives a centre of
/// mass at the origin and the inertia about the origin.
pub fn link_from_parameters(name: &str, p: &[f64]) -> Link {
    let m = p[0];
    let h = Vector3::new(p[1], p[2], p[3]);
    let io = rotational_inertia(p);
    let (com, inertia) = if m > 0.0 {
        let c = h / m;
        (
            c,
            io - (Matrix3::identity() * c.dot(&c) - c * c.transpose()) * m,
        )
    } else {
        (Vector3::zeros(), io)
    };
    Link {
        name: name.to_string(),
        mass: m,
        com,
        inertia,
    }
}

/// The inertia about the link origin of a parameter block.
fn rotational_inertia(p: &[f64]) -> Matrix3<f64> {
    Matrix3::new(p[4], p[5], p[7], p[5], p[6], p[8], p[7], p[8], p[9])
}

/// The pseudo-inertia matrix `J = [[½ tr(I) 1 − I, m c], [(m c)ᵀ, m]]` of a parameter
/// block (Wensing, Kim and Slotine 2017): the parameters are those of a physical body
/// (a non-negative mass distribution) exactly when `J ⪰ 0`.
pub fn pseudo_inertia(p: &[f64]) -> Matrix4<f64> {
    let io = rotational_inertia(p);
    let sigma = Matrix3::identity() * (0.5 * io.trace()) - io;
    let mut j = Matrix4::zeros();
    j.fixed_view_mut::<3, 3>(0, 0).copy_from(&sigma);
    for k in 0..3 {
        j[(k, 3)] = p[1 + k];
        j[(3, k)] = p[1 + k];
    }
    j[(3, 3)] = p[0];
    j
}

/// How a parameter block fails to be physical, if it does: `None` when the mass is
/// positive and the pseudo-inertia positive semi-definite (to `tol` times its largest
/// eigenvalue).
pub fn physical_inconsistency(p: &[f64], tol: f64) -> Option<String> {
    if p[0].is_nan() || p[0] <= 0.0 {
        return Some(format!("mass {} is not positive", p[0]));
    }
    let eig = pseudo_inertia(p).symmetric_eigenvalues();
    let max = eig.amax();
    let min = eig.min();
    if min < -tol * max {
        return Some(format!(
            "the pseudo-inertia has a negative eigenvalue {min:.3e} (largest {max:.3e})"
        ));
    }
    None
}

/// The full parameter vector `θ` of a chain (its links' inertial parameters, then
/// `friction` joint by joint, each with `terms.count()` coefficients).
///
/// # Panics
/// If `friction.len()` is not `chain.dof() · terms.count()`.
pub fn chain_parameters(chain: &Chain, terms: &FrictionTerms, friction: &[f64]) -> Vec<f64> {
    let n = chain.dof();
    assert_eq!(
        friction.len(),
        n * terms.count(),
        "friction coefficients per joint"
    );
    let mut theta: Vec<f64> = chain.links().iter().flat_map(link_parameters).collect();
    theta.extend_from_slice(friction);
    theta
}

/// Names of the full parameter vector's entries, e.g. `"link3.mcx"`, `"joint2.Fv"`.
pub fn parameter_names(chain: &Chain, terms: &FrictionTerms) -> Vec<String> {
    let mut names = Vec::new();
    for link in chain.links() {
        for p in LINK_PARAMETER_NAMES {
            names.push(format!("{}.{p}", link.name));
        }
    }
    for joint in chain.joints() {
        for p in terms.names() {
            names.push(format!("{}.{p}", joint.name));
        }
    }
    names
}

/// The workspace of [`joint_torque_regressor`] for one chain and friction model: the
/// kinematic workspace, the per-link motion of the outward pass, the per-link wrench
/// blocks and the `N × P` regressor
/// (`P = 10 N + N · terms.count()`). Sized once; the regressor allocates nothing after.
#[derive(Debug, Clone)]
pub struct RegressorData {
    n: usize,
    terms: FrictionTerms,
    /// Frames and joint axes of the last call (base frame).
    kinematics: ChainData,
    /// Per link: `ω`, `ω̇` and the origin's acceleration (base axes) of the last call.
    motion: Vec<LinkMotion>,
    /// Per link: the force block `F_j` (link axes, N per parameter unit).
    force: Vec<SMatrix<f64, 3, LINK_PARAMETERS>>,
    /// Per link: the moment block `N_j` about the link origin (link axes).
    moment: Vec<SMatrix<f64, 3, LINK_PARAMETERS>>,
    /// The regressor `Y`, `N × P`.
    y: DMatrix<f64>,
}

impl RegressorData {
    /// A workspace for `chain` with the friction columns of `terms`.
    pub fn new(chain: &Chain, terms: FrictionTerms) -> RegressorData {
        let n = chain.dof();
        RegressorData {
            n,
            terms,
            kinematics: ChainData::new(chain),
            motion: vec![LinkMotion::default(); n],
            force: vec![SMatrix::zeros(); n],
            moment: vec![SMatrix::zeros(); n],
            y: DMatrix::zeros(n, n * (LINK_PARAMETERS + terms.count())),
        }
    }

    /// Number of parameters `P` (columns of the regressor).
    pub fn parameters(&self) -> usize {
        self.y.ncols()
    }

    /// The friction terms of the columns after the link parameters.
    pub fn terms(&self) -> &FrictionTerms {
        &self.terms
    }

    /// The regressor of the last [`joint_torque_regressor`] call.
    pub fn regressor(&self) -> &DMatrix<f64> {
        &self.y
    }
}

/// `[w]×`.
#[inline]
fn skew(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
}

/// `K(w)` with `I w = K(w) [I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]ᵀ`.
#[inline]
fn inertia_map(w: &Vector3<f64>) -> SMatrix<f64, 3, 6> {
    SMatrix::<f64, 3, 6>::from_row_slice(&[
        w.x, w.y, 0.0, w.z, 0.0, 0.0, //
        0.0, w.x, w.y, 0.0, w.z, 0.0, //
        0.0, 0.0, 0.0, w.x, w.y, w.z,
    ])
}

/// The joint-torque regressor `Y(q, q̇, q̈)` (`N × P`, see the module documentation):
/// `Y θ` is the inverse dynamics `M(q) q̈ + C(q, q̇) q̇ + g(q)` plus joint friction for the
/// parameters `θ` ([`chain_parameters`]). Only the chain's geometry and gravity are used,
/// never its inertias. Allocates nothing.
///
/// # Panics
/// If a slice or `data` does not match the chain's DOF (a programming error).
///
/// ```
/// use fmc_ident::{FrictionTerms, RegressorData, chain_parameters, joint_torque_regressor};
/// let model = fmc_model::load(std::path::Path::new("../../fixtures/robots/powercube.toml"))?;
/// let chain = fmc_kinematics::Chain::from_model(&model);
/// let mut data = RegressorData::new(&chain, FrictionTerms::none());
/// let (q, qd, qdd) = ([0.3, -0.4, 0.9, 0.2, 0.7, -0.5], [0.5; 6], [1.0; 6]);
/// let theta = nalgebra::DVector::from_vec(chain_parameters(&chain, &FrictionTerms::none(), &[]));
/// let tau = joint_torque_regressor(&chain, &mut data, &q, &qd, &qdd) * &theta;
/// let mut dynamics = fmc_dynamics::DynamicsData::new(&chain);
/// let rnea = fmc_dynamics::rnea(&chain, &mut dynamics, &q, &qd, &qdd);
/// assert!((tau - rnea).amax() < 1e-10);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[track_caller]
pub fn joint_torque_regressor<'a>(
    chain: &Chain,
    data: &'a mut RegressorData,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
) -> &'a DMatrix<f64> {
    let n = chain.dof();
    assert_eq!(data.n, n, "RegressorData was made for another chain");
    assert!(
        q.len() == n && qd.len() == n && qdd.len() == n,
        "q, qd and qdd must have one value per joint"
    );
    forward_kinematics(chain, &mut data.kinematics, q);
    let joints = chain.joints();

    // RNEA's outward pass, then each link's wrench blocks in its own axes.
    outward_pass(
        chain,
        &data.kinematics,
        qd,
        qdd,
        &(-chain.gravity()),
        &mut data.motion,
    );
    for (j, motion) in data.motion.iter().enumerate() {
        let rot = data.kinematics.frame(j + 1).rotation.matrix();
        let w = rot.tr_mul(&motion.omega);
        let wd = rot.tr_mul(&motion.omega_dot);
        let al = rot.tr_mul(&motion.acc_origin);
        let sw = skew(&w);
        let f = &mut data.force[j];
        let nm = &mut data.moment[j];
        f.set_column(0, &al);
        f.fixed_view_mut::<3, 3>(0, 1)
            .copy_from(&(skew(&wd) + sw * sw));
        f.fixed_view_mut::<3, 6>(0, 4).fill(0.0);
        nm.set_column(0, &Vector3::zeros());
        nm.fixed_view_mut::<3, 3>(0, 1).copy_from(&(-skew(&al)));
        nm.fixed_view_mut::<3, 6>(0, 4)
            .copy_from(&(inertia_map(&wd) + sw * inertia_map(&w)));
    }

    // Joint i carries every link j >= i.
    let y = &mut data.y;
    for i in 0..n {
        let zi = *data.kinematics.joint_axis(i);
        let oi = data.kinematics.frame(i + 1).translation;
        for jl in 0..i {
            for k in 0..LINK_PARAMETERS {
                y[(i, jl * LINK_PARAMETERS + k)] = 0.0;
            }
        }
        for jl in i..n {
            let frame = data.kinematics.frame(jl + 1);
            let rot = frame.rotation.matrix();
            let col0 = jl * LINK_PARAMETERS;
            match joints[i].kind {
                JointKind::Revolute => {
                    let u = rot.tr_mul(&zi);
                    let v = rot.tr_mul(&zi.cross(&(frame.translation - oi)));
                    let row = u.transpose() * data.moment[jl] + v.transpose() * data.force[jl];
                    for k in 0..LINK_PARAMETERS {
                        y[(i, col0 + k)] = row[k];
                    }
                }
                JointKind::Prismatic => {
                    let u = rot.tr_mul(&zi);
                    let row = u.transpose() * data.force[jl];
                    for k in 0..LINK_PARAMETERS {
                        y[(i, col0 + k)] = row[k];
                    }
                }
            }
        }
    }

    // Friction: joint i's own columns.
    let nf = data.terms.count();
    if nf > 0 {
        let base = n * LINK_PARAMETERS;
        let mut cols = [0.0; 3];
        for i in 0..n {
            data.terms.columns(qd[i], &mut cols);
            for r in 0..n {
                for k in 0..nf {
                    y[(r, base + i * nf + k)] = if r == i { cols[k] } else { 0.0 };
                }
            }
        }
    }
    &data.y
}
