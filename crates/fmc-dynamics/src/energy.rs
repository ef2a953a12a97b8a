//! Kinetic and potential energy of the arm.

use fmc_kinematics::{Chain, forward_kinematics};

use crate::crba::mass_matrix;
use crate::data::DynamicsData;

/// Kinetic energy `½ q̇ᵀ M(q) q̇`, J (eq. 2-12). Recomputes the mass matrix.
#[track_caller]
pub fn kinetic_energy(chain: &Chain, data: &mut DynamicsData, q: &[f64], qd: &[f64]) -> f64 {
    let n = chain.dof();
    assert_eq!(qd.len(), n, "qd must have one value per joint");
    let m = mass_matrix(chain, data, q);
    let mut e = 0.0;
    for i in 0..n {
        for j in 0..n {
            e += qd[i] * m[(i, j)] * qd[j];
        }
    }
    0.5 * e
}

/// Gravitational potential energy `−Σ_b m_b g · c_b`, J, relative to the base origin.
#[track_caller]
pub fn potential_energy(chain: &Chain, data: &mut DynamicsData, q: &[f64]) -> f64 {
    data.check(chain);
    forward_kinematics(chain, &mut data.kinematics, q);
    let g = chain.gravity();
    chain
        .links()
        .iter()
        .enumerate()
        .map(|(b, link)| {
            let c = data.kinematics.frame(b + 1).transform_point(&link.com);
            -link.mass * g.dot(&c)
        })
        .sum()
}
