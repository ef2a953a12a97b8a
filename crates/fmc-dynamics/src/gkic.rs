//! The Thomas-Tesar generalized-kinematic-influence-coefficient (GKIC) form of the
//! dynamics (thesis section 2.1.2), built on the g- and h-functions of `fmc-kinematics`.
//!
//! For link `b` with mass `M_b`, global inertia `Π_b = R_b I_b R_bᵀ` (about its centre of
//! mass, base axes), translational g-functions of its centre of mass `G^c_b` (3 × N) and
//! rotational g-functions `G^ω_b` (3 × N), and the matching h-functions `H^c_b`, `H^ω_b`
//! (`H(j, k) = ∂G_j/∂q_k`):
//!
//! * effective inertia (eq. 2-13): `I* = Σ_b M_b G^cᵀ G^c + G^ωᵀ Π G^ω`;
//! * inertia power array (eq. 2-14):
//!   `P*_ijk = Σ_b M_b G^c_i·H^c(j,k) + G^ω_i·Π H^ω(j,k) + G^ω_i·(G^ω_j × Π G^ω_k)`, so
//!   that the velocity-product torque is `c_i = Σ_jk P*_ijk q̇_j q̇_k`;
//! * joint torque (eq. 2-15): `τ = I* q̈ + q̇ᵀP*q̇ + Σ_b G^cᵀ L_g + G^eᵀ L_e`.

use fmc_kinematics::{Chain, Frame, forward_kinematics, point_hessian, point_jacobian};
use fmc_math::Wrench;
use nalgebra::{DMatrix, DVector, Vector3};

use crate::data::DynamicsData;

/// A load at an arbitrary point: the `L_e` of eq. 2-15.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointLoad {
    /// Link the point is fixed to (`1..=N`).
    pub body: usize,
    /// The point in that link's frame, m.
    pub point: Vector3<f64>,
    /// The wrench the arm exerts on the environment at the point (base-frame components,
    /// moment about the point).
    pub wrench: Wrench,
}

/// Fills the g- and h-functions of every link's centre of mass.
fn com_coefficients(chain: &Chain, data: &mut DynamicsData, q: &[f64], with_hessians: bool) {
    data.check(chain);
    if with_hessians {
        data.check_influence();
    }
    let n = chain.dof();
    assert_eq!(q.len(), n, "q must have one value per joint");
    forward_kinematics(chain, &mut data.kinematics, q);
    for b in 0..n {
        let com = chain.links()[b].com;
        point_jacobian(
            chain,
            &data.kinematics,
            b + 1,
            &com,
            Frame::Base,
            &mut data.g_com[b],
        );
        if with_hessians {
            point_hessian(chain, &data.kinematics, b + 1, &com, &mut data.h_com[b]);
        }
        let rot = data.kinematics.frame(b + 1).rotation;
        let rm = rot.matrix();
        data.inertia_world[b] = rm * chain.links()[b].inertia * rm.transpose();
    }
}

/// The effective inertia `I*` of eq. 2-13 from the g-functions of every link, kept in
/// `data` and returned. Equal to the CRBA mass matrix. Allocates nothing.
#[track_caller]
pub fn effective_inertia<'a>(
    chain: &Chain,
    data: &'a mut DynamicsData,
    q: &[f64],
) -> &'a DMatrix<f64> {
    com_coefficients(chain, data, q, false);
    fill_effective_inertia(chain, data);
    &data.effective_inertia
}

fn fill_effective_inertia(chain: &Chain, data: &mut DynamicsData) {
    let n = chain.dof();
    data.effective_inertia.fill(0.0);
    for b in 0..n {
        let m = chain.links()[b].mass;
        let g = &data.g_com[b];
        let pi = data.inertia_world[b];
        // Columns beyond link b are zero.
        for i in 0..=b {
            let vi = g.fixed_view::<3, 1>(0, i);
            let wi = g.fixed_view::<3, 1>(3, i);
            let piw = pi * wi;
            for j in 0..=i {
                let vj = g.fixed_view::<3, 1>(0, j);
                let wj = g.fixed_view::<3, 1>(3, j);
                let e = m * vi.dot(&vj) + wj.dot(&piw);
                data.effective_inertia[(i, j)] += e;
                if i != j {
                    data.effective_inertia[(j, i)] += e;
                }
            }
        }
    }
}

/// The inertia power array `P*` of eq. 2-14 (N × N × N, read with
/// [`DynamicsData::inertia_power`]) from the g- and h-functions of every link; also
/// fills `I*`. Allocates nothing.
///
/// # Panics
/// If `data` was made without [`DynamicsData::with_influence_coefficients`].
#[track_caller]
pub fn inertia_power(chain: &Chain, data: &mut DynamicsData, q: &[f64]) {
    com_coefficients(chain, data, q, true);
    fill_effective_inertia(chain, data);
    let n = chain.dof();
    data.power.iter_mut().for_each(|x| *x = 0.0);
    for b in 0..n {
        let m = chain.links()[b].mass;
        let g = &data.g_com[b];
        let h = &data.h_com[b];
        let pi = data.inertia_world[b];
        for j in 0..=b {
            let wj = g.fixed_view::<3, 1>(3, j).into_owned();
            for k in 0..=b {
                let hv = h.get(j, k);
                let hc = Vector3::new(hv[0], hv[1], hv[2]);
                let hw = Vector3::new(hv[3], hv[4], hv[5]);
                let wk = g.fixed_view::<3, 1>(3, k).into_owned();
                let rot_part = pi * hw + wj.cross(&(pi * wk));
                for i in 0..=b {
                    let vi = g.fixed_view::<3, 1>(0, i);
                    let wi = g.fixed_view::<3, 1>(3, i);
                    data.power[(i * n + j) * n + k] += m * vi.dot(&hc) + wi.dot(&rot_part);
                }
            }
        }
    }
}

/// A Coriolis matrix `C(q, q̇)` with `C q̇ = q̇ᵀP*q̇` for which `Ṁ − 2C` is skew-symmetric
/// (the passivity property controllers rely on), kept in `data` and returned:
///
/// `C = Σ_b M_b G^cᵀ Ġ^c + G^ωᵀ Π Ġ^ω + G^ωᵀ [ω_b]× Π G^ω`, with `Ġ = Σ_k H(·, k) q̇_k`
/// from the h-functions and `ω_b = G^ω q̇`. Allocates nothing.
///
/// # Panics
/// If `data` was made without [`DynamicsData::with_influence_coefficients`].
#[track_caller]
pub fn coriolis_matrix<'a>(
    chain: &Chain,
    data: &'a mut DynamicsData,
    q: &[f64],
    qd: &[f64],
) -> &'a DMatrix<f64> {
    let n = chain.dof();
    assert_eq!(qd.len(), n, "qd must have one value per joint");
    com_coefficients(chain, data, q, true);
    data.coriolis_matrix.fill(0.0);
    for b in 0..n {
        let m = chain.links()[b].mass;
        let pi = data.inertia_world[b];
        // Ġ column by column.
        for c in 0..n {
            let mut col = nalgebra::Vector6::zeros();
            for k in 0..n {
                col += data.h_com[b].get(c, k) * qd[k];
            }
            data.gdot.set_column(c, &col);
        }
        let g = &data.g_com[b];
        let mut omega = Vector3::zeros();
        for k in 0..n {
            omega += g.fixed_view::<3, 1>(3, k) * qd[k];
        }
        for k in 0..n {
            let gdv = data.gdot.fixed_view::<3, 1>(0, k);
            let gdw = data.gdot.fixed_view::<3, 1>(3, k);
            let wk = g.fixed_view::<3, 1>(3, k).into_owned();
            let rot_part = pi * gdw + omega.cross(&(pi * wk));
            for i in 0..n {
                let vi = g.fixed_view::<3, 1>(0, i);
                let wi = g.fixed_view::<3, 1>(3, i);
                data.coriolis_matrix[(i, k)] += m * vi.dot(&gdv) + wi.dot(&rot_part);
            }
        }
    }
    &data.coriolis_matrix
}

/// The joint torque of eq. 2-15 by the influence-coefficient route:
/// `τ = I* q̈ + q̇ᵀP*q̇ + Σ_b [G^c_b]ᵀ L_g,b + Σ_e [G^e]ᵀ L_e`, with the gravity load
/// `L_g,b = −M_b g` (the force that holds link `b` up against the model's gravity `g`) and
/// any number of point loads. Written into `tau`; allocates nothing.
///
/// This is an independent cross-check of [`crate::rnea`], not a fast path: it costs
/// `O(N⁴)` for the power array, and needs a workspace made by
/// [`DynamicsData::with_influence_coefficients`] (it panics otherwise).
#[track_caller]
pub fn gkic_torque(
    chain: &Chain,
    data: &mut DynamicsData,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    loads: &[PointLoad],
    tau: &mut DVector<f64>,
) {
    let n = chain.dof();
    assert!(
        qd.len() == n && qdd.len() == n && tau.len() == n,
        "lengths must equal the DOF"
    );
    inertia_power(chain, data, q);
    for i in 0..n {
        let mut t = 0.0;
        for j in 0..n {
            t += data.effective_inertia[(i, j)] * qdd[j];
            for k in 0..n {
                t += data.power[(i * n + j) * n + k] * qd[j] * qd[k];
            }
        }
        tau[i] = t;
    }
    let g = *chain.gravity();
    for b in 0..n {
        let lg = -g * chain.links()[b].mass;
        let gc = &data.g_com[b];
        for i in 0..n {
            tau[i] += gc.fixed_view::<3, 1>(0, i).dot(&lg);
        }
    }
    for load in loads {
        point_jacobian(
            chain,
            &data.kinematics,
            load.body,
            &load.point,
            Frame::Base,
            &mut data.g_scratch,
        );
        let w = load.wrench.to_vector();
        for i in 0..n {
            tau[i] += data.g_scratch.column(i).dot(&w);
        }
    }
}
