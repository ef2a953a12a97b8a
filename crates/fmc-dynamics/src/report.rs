//! Inverse dynamics at one state as a report: `τ = M(q) q̈ + c(q, q̇) + g(q)` (the thesis's
//! eq. 2-1 form of the equations of motion) with its three terms.

use std::fmt;

use fmc_kinematics::Chain;

use crate::crba::mass_matrix;
use crate::data::DynamicsData;
use crate::error::DynamicsError;
use crate::rnea::{coriolis_centrifugal, gravity_torques, rnea};

/// The joint torques at a state and the terms they are made of: the mass matrix, the
/// gravity torques and the Coriolis and centrifugal torques (SI: N·m for revolute
/// joints, N for prismatic ones; `M` in kg·m², kg·m or kg).
///
/// Text: the chain's name and one bracketed row per quantity; JSON (`serde` feature):
/// `tau_Nm`, `M_si` (rows), `g_Nm`, `c_Nm`.
#[derive(Debug, Clone, PartialEq)]
pub struct InverseDynamics {
    /// The chain's name.
    pub name: String,
    /// `τ = M q̈ + c + g`.
    pub tau: Vec<f64>,
    /// `M(q)`, row by row.
    pub mass_matrix: Vec<Vec<f64>>,
    /// `g(q)`.
    pub gravity: Vec<f64>,
    /// `c(q, q̇)`.
    pub coriolis: Vec<f64>,
}

fn check(what: &'static str, v: &[f64], n: usize) -> Result<(), DynamicsError> {
    if v.len() != n {
        return Err(DynamicsError::WrongLength {
            what,
            expected: n,
            got: v.len(),
        });
    }
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(DynamicsError::NotFinite { what, index }),
        None => Ok(()),
    }
}

impl InverseDynamics {
    /// The inverse dynamics of `chain` at `(q, q̇, q̈)` (RNEA for `τ`, `g` and `c`, CRBA
    /// for `M`).
    ///
    /// # Errors
    /// [`DynamicsError::WrongLength`] or [`DynamicsError::NotFinite`] for an input that
    /// does not fit the chain.
    ///
    /// ```
    /// use fmc_dynamics::InverseDynamics;
    /// use fmc_kinematics::Chain;
    /// let model = fmc_model::load(&fmc_testkit::fixture("robots/powercube.toml"))?;
    /// let chain = Chain::from_model(&model);
    /// let r = InverseDynamics::compute(&chain, &[0.1; 6], &[0.0; 6], &[0.0; 6])?;
    /// // At rest, the torques are the gravity torques.
    /// assert_eq!(r.tau, r.gravity);
    /// assert!(InverseDynamics::compute(&chain, &[0.1; 2], &[0.0; 6], &[0.0; 6]).is_err());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn compute(
        chain: &Chain,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
    ) -> Result<InverseDynamics, DynamicsError> {
        let n = chain.dof();
        check("q", q, n)?;
        check("qd", qd, n)?;
        check("qdd", qdd, n)?;
        let mut data = DynamicsData::new(chain);
        let tau = rnea(chain, &mut data, q, qd, qdd).iter().copied().collect();
        let m = mass_matrix(chain, &mut data, q);
        let mass_matrix = (0..n)
            .map(|i| (0..n).map(|j| m[(i, j)]).collect())
            .collect();
        let gravity = gravity_torques(chain, &mut data, q)
            .iter()
            .copied()
            .collect();
        let coriolis = coriolis_centrifugal(chain, &mut data, q, qd)
            .iter()
            .copied()
            .collect();
        Ok(InverseDynamics {
            name: chain.name().to_string(),
            tau,
            mass_matrix,
            gravity,
            coriolis,
        })
    }
}

impl fmt::Display for InverseDynamics {
    fn fmt(&self, out: &mut fmt::Formatter<'_>) -> fmt::Result {
        let list = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x:>11.5}"))
                .collect::<Vec<_>>()
                .join(" ")
        };
        writeln!(
            out,
            "{}: inverse dynamics (SI: N m for revolute joints, N for prismatic)",
            self.name
        )?;
        writeln!(out, "  tau = M qdd + c + g  [{}]", list(&self.tau))?;
        writeln!(out, "  g (gravity)          [{}]", list(&self.gravity))?;
        writeln!(out, "  c (Coriolis, centr.) [{}]", list(&self.coriolis))?;
        writeln!(out, "  M (mass matrix):")?;
        for r in &self.mass_matrix {
            writeln!(out, "    [{}]", list(r))?;
        }
        Ok(())
    }
}

#[cfg(feature = "serde")]
impl serde::Serialize for InverseDynamics {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut o = s.serialize_struct("InverseDynamics", 4)?;
        o.serialize_field("tau_Nm", &self.tau)?;
        o.serialize_field("M_si", &self.mass_matrix)?;
        o.serialize_field("g_Nm", &self.gravity)?;
        o.serialize_field("c_Nm", &self.coriolis)?;
        o.end()
    }
}
