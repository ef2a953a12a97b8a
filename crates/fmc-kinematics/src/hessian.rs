//! Second-order kinematic influence coefficients (h-functions, eq. 2-10 / 2-11).

use fmc_model::JointKind;
use nalgebra::{Vector3, Vector6};

use crate::chain::Chain;
use crate::data::{ChainData, Hessian};
use crate::jacobian::{column, compute_jacobian};

/// The h-functions of the tool-frame origin at `q` (forward kinematics and the Jacobian
/// are recomputed first); the result is kept in `data` ([`ChainData::hessian`]).
/// Allocates nothing.
#[track_caller]
pub fn compute_hessian<'a>(chain: &Chain, data: &'a mut ChainData, q: &[f64]) -> &'a Hessian {
    compute_jacobian(chain, data, q);
    let n = chain.dof();
    let p = data.tool.translation;
    let mut h = core::mem::replace(&mut data.hessian, Hessian::zeros(0));
    fill(chain, data, n, &p, &mut h);
    data.hessian = h;
    &data.hessian
}

/// The h-functions `H(i, j) = ∂G_i/∂q_j` of a point fixed on link `body` (given in that
/// link's frame), in base components, written into `out`; uses the frames of the last
/// forward kinematics. Entries involving joints downstream of the link are zero.
///
/// For the point `p` and joint axes `a` (base frame), with `G_i = [v_i; w_i]`:
///
/// * `j ≤ i`: a revolute joint `j` rotates column `i` rigidly, `H(i, j) = [a_j × v_i;
///   a_j × w_i]`; a prismatic joint `j` leaves it unchanged.
/// * `j > i`: joint `j` moves the point but not axis `i`, so for a revolute joint `i`
///   `H(i, j) = [a_i × v_j; 0]`, and zero for a prismatic joint `i`.
///
/// # Panics
/// If `body > N` or `out` is sized for another DOF.
#[track_caller]
pub fn point_hessian(
    chain: &Chain,
    data: &ChainData,
    body: usize,
    point_in_body: &Vector3<f64>,
    out: &mut Hessian,
) {
    data.check(chain);
    let n = chain.dof();
    assert!(body <= n, "body index {body} beyond the last link {n}");
    assert_eq!(out.dof(), n, "output Hessian must be sized for the chain");
    let p = data.frames[body].transform_point(point_in_body);
    fill(chain, data, body, &p, out);
}

fn fill(chain: &Chain, data: &ChainData, body: usize, p: &Vector3<f64>, out: &mut Hessian) {
    let n = chain.dof();
    let joints = chain.joints();
    for i in 0..n {
        for j in 0..n {
            let v = if i >= body || j >= body {
                Vector6::zeros()
            } else if j <= i {
                match joints[j].kind {
                    JointKind::Revolute => {
                        let aj = data.axes[j];
                        let (vi, wi) = column(chain, data, i, p);
                        let l = aj.cross(&vi);
                        let r = aj.cross(&wi);
                        Vector6::new(l.x, l.y, l.z, r.x, r.y, r.z)
                    }
                    JointKind::Prismatic => Vector6::zeros(),
                }
            } else {
                match joints[i].kind {
                    JointKind::Revolute => {
                        let ai = data.axes[i];
                        let (vj, _) = column(chain, data, j, p);
                        let l = ai.cross(&vj);
                        Vector6::new(l.x, l.y, l.z, 0.0, 0.0, 0.0)
                    }
                    JointKind::Prismatic => Vector6::zeros(),
                }
            };
            out.set(i, j, v);
        }
    }
}
