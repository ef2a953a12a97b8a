//! Torque-level laws: computed-torque PD joint control (figure 3-13, OSCAR's
//! `RRCTPDJointControl`), Cartesian impedance and active stiffness.

use fmc_dynamics::{DynamicsData, coriolis_centrifugal, gravity_torques, mass_matrix};
use fmc_kinematics::Chain;
use fmc_math::Pose;
use fmc_math::nalgebra::{DVector, Matrix6xX, Vector6};

use crate::error::{ControlError, check_finite6, check_gain6};

fn finite(s: &[f64], what: &'static str) -> Result<(), ControlError> {
    if s.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(ControlError::NotFinite { what })
    }
}

/// Computed-torque PD joint control (figure 3-13):
///
/// `τ = M(q) (q̈_d + K_d (q̇_d − q̇) + K_p (q_d − q)) + c(q, q̇) + g(q)`
///
/// which, on a plant whose model matches, makes every joint error obey
/// `ë + K_d ė + K_p e = 0`. Owns its dynamics workspace; [`ComputedTorquePd::torques`]
/// allocates nothing.
#[derive(Debug, Clone)]
pub struct ComputedTorquePd {
    kp: Vec<f64>,
    kd: Vec<f64>,
    data: DynamicsData,
    a: DVector<f64>,
    tau: Vec<f64>,
}

impl ComputedTorquePd {
    /// Gains per joint (`K_p` in 1/s², `K_d` in 1/s, `>= 0`).
    ///
    /// # Errors
    /// [`ControlError::Dimension`] / [`ControlError::InvalidParameter`].
    pub fn new(chain: &Chain, kp: &[f64], kd: &[f64]) -> Result<Self, ControlError> {
        let n = chain.dof();
        if kp.len() != n || kd.len() != n {
            return Err(ControlError::Dimension {
                what: "one K_p and one K_d per joint",
            });
        }
        if kp.iter().chain(kd).any(|x| !x.is_finite() || *x < 0.0) {
            return Err(ControlError::InvalidParameter {
                what: "K_p, K_d",
                reason: "gains must be finite and >= 0",
            });
        }
        Ok(Self {
            kp: kp.to_vec(),
            kd: kd.to_vec(),
            data: DynamicsData::new(chain),
            a: DVector::zeros(n),
            tau: vec![0.0; n],
        })
    }

    /// Critically damped gains for a natural frequency `omega` (rad/s) on every joint.
    ///
    /// # Errors
    /// As [`ComputedTorquePd::new`].
    pub fn critically_damped(chain: &Chain, omega: f64) -> Result<Self, ControlError> {
        let n = chain.dof();
        Self::new(chain, &vec![omega * omega; n], &vec![2.0 * omega; n])
    }

    /// The control torques at state `(q, q̇)` for the desired `(q_d, q̇_d, q̈_d)`.
    ///
    /// # Errors
    /// [`ControlError::NotFinite`]; [`ControlError::Dimension`] for wrong slice lengths.
    pub fn torques(
        &mut self,
        chain: &Chain,
        q: &[f64],
        qd: &[f64],
        q_des: &[f64],
        qd_des: &[f64],
        qdd_des: &[f64],
    ) -> Result<&[f64], ControlError> {
        let n = chain.dof();
        if [q, qd, q_des, qd_des, qdd_des].iter().any(|s| s.len() != n) {
            return Err(ControlError::Dimension {
                what: "one value per joint",
            });
        }
        for s in [q, qd, q_des, qd_des, qdd_des] {
            finite(s, "joint state or reference")?;
        }
        for i in 0..n {
            self.a[i] =
                qdd_des[i] + self.kd[i] * (qd_des[i] - qd[i]) + self.kp[i] * (q_des[i] - q[i]);
        }
        let m = mass_matrix(chain, &mut self.data, q);
        for i in 0..n {
            let mut s = 0.0;
            for j in 0..n {
                s += m[(i, j)] * self.a[j];
            }
            self.tau[i] = s;
        }
        let c = coriolis_centrifugal(chain, &mut self.data, q, qd);
        for i in 0..n {
            self.tau[i] += c[i];
        }
        let g = gravity_torques(chain, &mut self.data, q);
        for i in 0..n {
            self.tau[i] += g[i];
        }
        Ok(&self.tau)
    }
}

fn jt_times(j: &Matrix6xX<f64>, f: &Vector6<f64>, out: &mut [f64]) {
    for (k, o) in out.iter_mut().enumerate() {
        *o = j.fixed_view::<6, 1>(0, k).dot(f);
    }
}

/// Cartesian impedance control at the torque level: the tool renders a spring-damper about
/// the desired pose, `F = K (u_d ⊖ u) + D (u̇_d − u̇)`, mapped to joints by the transpose of
/// the g-functions with gravity compensation, `τ = Jᵀ F + g(q)`. The apparent inertia is the
/// arm's own (shaping it needs force feedback: use [`crate::Admittance`] on a
/// position-servoed arm).
#[derive(Debug, Clone)]
pub struct Impedance {
    k: Vector6<f64>,
    d: Vector6<f64>,
    data: DynamicsData,
}

impl Impedance {
    /// Stiffness `K` (N/m, N·m/rad) and damping `D` (N·s/m, N·m·s/rad) per axis.
    ///
    /// # Errors
    /// [`ControlError::InvalidParameter`].
    pub fn new(chain: &Chain, k: Vector6<f64>, d: Vector6<f64>) -> Result<Self, ControlError> {
        check_gain6(&k, "K")?;
        check_gain6(&d, "D")?;
        Ok(Self {
            k,
            d,
            data: DynamicsData::new(chain),
        })
    }

    /// The Cartesian force `F = K (u_d ⊖ u) + D (u̇_d − u̇)` (base frame).
    pub fn wrench(
        &self,
        pose: &Pose,
        twist: &Vector6<f64>,
        desired: &Pose,
        desired_twist: &Vector6<f64>,
    ) -> Vector6<f64> {
        self.k.component_mul(&pose.error_to(desired))
            + self.d.component_mul(&(desired_twist - twist))
    }

    /// `τ = Jᵀ F + g(q)` written into `out`, with `J` the tool Jacobian at `q`.
    ///
    /// # Errors
    /// [`ControlError::NotFinite`], [`ControlError::Dimension`].
    #[allow(clippy::too_many_arguments)]
    pub fn torques(
        &mut self,
        chain: &Chain,
        q: &[f64],
        jacobian: &Matrix6xX<f64>,
        pose: &Pose,
        twist: &Vector6<f64>,
        desired: &Pose,
        desired_twist: &Vector6<f64>,
        out: &mut [f64],
    ) -> Result<(), ControlError> {
        if out.len() != chain.dof() || q.len() != chain.dof() || jacobian.ncols() != chain.dof() {
            return Err(ControlError::Dimension {
                what: "one torque per joint",
            });
        }
        finite(q, "q")?;
        check_finite6(twist, "twist")?;
        let f = self.wrench(pose, twist, desired, desired_twist);
        check_finite6(&f, "impedance wrench")?;
        jt_times(jacobian, &f, out);
        let g = gravity_torques(chain, &mut self.data, q);
        for (o, gi) in out.iter_mut().zip(g.iter()) {
            *o += gi;
        }
        Ok(())
    }
}

/// Active stiffness control (Salisbury): a Cartesian stiffness `K_x` is rendered through the
/// joint stiffness `K_θ = Jᵀ K_x J`, `τ = K_θ (q_d − q) − D_q q̇ + g(q)`; linear in the joint
/// error, so it is the small-motion form of [`Impedance`].
#[derive(Debug, Clone)]
pub struct ActiveStiffness {
    kx: Vector6<f64>,
    dq: Vec<f64>,
    data: DynamicsData,
    tmp: Vector6<f64>,
}

impl ActiveStiffness {
    /// Cartesian stiffness `K_x` per axis and joint damping `D_q` per joint.
    ///
    /// # Errors
    /// [`ControlError::InvalidParameter`], [`ControlError::Dimension`].
    pub fn new(chain: &Chain, kx: Vector6<f64>, dq: &[f64]) -> Result<Self, ControlError> {
        check_gain6(&kx, "K_x")?;
        if dq.len() != chain.dof() || dq.iter().any(|x| !x.is_finite() || *x < 0.0) {
            return Err(ControlError::InvalidParameter {
                what: "D_q",
                reason: "one finite damping >= 0 per joint",
            });
        }
        Ok(Self {
            kx,
            dq: dq.to_vec(),
            data: DynamicsData::new(chain),
            tmp: Vector6::zeros(),
        })
    }

    /// `τ = Jᵀ K_x J (q_d − q) − D_q q̇ + g(q)` into `out`.
    ///
    /// # Errors
    /// [`ControlError::NotFinite`], [`ControlError::Dimension`].
    pub fn torques(
        &mut self,
        chain: &Chain,
        jacobian: &Matrix6xX<f64>,
        q: &[f64],
        qd: &[f64],
        q_des: &[f64],
        out: &mut [f64],
    ) -> Result<(), ControlError> {
        let n = chain.dof();
        if [q, qd, q_des].iter().any(|s| s.len() != n) || out.len() != n || jacobian.ncols() != n {
            return Err(ControlError::Dimension {
                what: "one value per joint",
            });
        }
        for s in [q, qd, q_des] {
            finite(s, "joint state or reference")?;
        }
        self.tmp = Vector6::zeros();
        for k in 0..n {
            self.tmp += jacobian.fixed_view::<6, 1>(0, k) * (q_des[k] - q[k]);
        }
        let f = self.kx.component_mul(&self.tmp);
        jt_times(jacobian, &f, out);
        let g = gravity_torques(chain, &mut self.data, q);
        for i in 0..n {
            out[i] += g[i] - self.dq[i] * qd[i];
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fmc_dynamics::forward_dynamics;
    use fmc_kinematics::{ChainData, compute_jacobian};

    fn chain() -> Chain {
        let model =
            fmc_model::load(std::path::Path::new("../../fixtures/robots/powercube.toml")).unwrap();
        Chain::from_model(&model)
    }

    #[test]
    fn computed_torque_linearises_the_error_dynamics_fig_3_13() {
        let c = chain();
        let kp = [100.0, 90.0, 80.0, 70.0, 60.0, 50.0];
        let kd = [20.0, 19.0, 18.0, 17.0, 16.0, 15.0];
        let mut ct = ComputedTorquePd::new(&c, &kp, &kd).unwrap();
        let q = [0.1, -0.4, 0.8, 0.2, 0.5, -0.3];
        let qd = [0.3, -0.2, 0.1, 0.0, 0.4, -0.1];
        let q_des = [0.2, -0.3, 0.7, 0.1, 0.6, -0.2];
        let qd_des = [0.0; 6];
        let qdd_des = [0.5, 0.4, 0.3, 0.2, 0.1, 0.0];
        let tau = ct
            .torques(&c, &q, &qd, &q_des, &qd_des, &qdd_des)
            .unwrap()
            .to_vec();
        let mut data = DynamicsData::new(&c);
        let qdd = forward_dynamics(&c, &mut data, &q, &qd, &tau).unwrap();
        for i in 0..6 {
            let e = q_des[i] - q[i];
            let ed = qd_des[i] - qd[i];
            let expect = qdd_des[i] + kd[i] * ed + kp[i] * e;
            assert!((qdd[i] - expect).abs() < 1e-8, "joint {i}");
        }
        assert!(
            ct.torques(&c, &[f64::NAN; 6], &qd, &q_des, &qd_des, &qdd_des)
                .is_err()
        );
    }

    #[test]
    fn impedance_and_active_stiffness_are_jt_k_plus_gravity() {
        let c = chain();
        let mut kd = ChainData::new(&c);
        let q = [0.1, -0.4, 0.8, 0.2, 0.5, -0.3];
        let j = compute_jacobian(&c, &mut kd, &q).clone();
        let pose = *kd.tool_pose();
        let mut data = DynamicsData::new(&c);
        let g = gravity_torques(&c, &mut data, &q).clone();
        let k = Vector6::new(1000.0, 2000.0, 3000.0, 10.0, 20.0, 30.0);
        let mut imp = Impedance::new(&c, k, Vector6::zeros()).unwrap();
        let desired = pose.integrate(&Vector6::new(0.001, 0.0, 0.0, 0.0, 0.0, 0.0));
        let mut tau = [0.0; 6];
        imp.torques(
            &c,
            &q,
            &j,
            &pose,
            &Vector6::zeros(),
            &desired,
            &Vector6::zeros(),
            &mut tau,
        )
        .unwrap();
        for i in 0..6 {
            assert!((tau[i] - (j[(0, i)] * 1.0 - 0.0) - g[i]).abs() < 1e-9);
        }
        let mut act = ActiveStiffness::new(&c, k, &[0.0; 6]).unwrap();
        let mut q_des = q;
        q_des[2] += 1e-3;
        act.torques(&c, &j, &q, &[0.0; 6], &q_des, &mut tau)
            .unwrap();
        let du = j.column(2) * 1e-3;
        for i in 0..6 {
            let f = Vector6::from_fn(|r, _| k[r] * du[r]);
            assert!((tau[i] - j.column(i).dot(&f) - g[i]).abs() < 1e-9);
        }
    }
}
