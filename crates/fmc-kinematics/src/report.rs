//! Kinematics at one configuration as reports with a text form (`Display`) and a JSON
//! form (`Serialize`, the unit in every key): the end-effector pose ([`PoseReport`],
//! eq. 2-1's forward kinematics), the Jacobian ([`JacobianReport`], the g-functions of
//! eq. 2-5) and an inverse-kinematics solution ([`IkReport`], by the closed form or by
//! damped least squares).

use std::fmt;

use fmc_math::Pose;
use fmc_model::JointKind;
use serde::Serialize;
use serde::ser::{SerializeMap, Serializer};

use crate::analytic::PowerCubeIk;
use crate::chain::Chain;
use crate::data::ChainData;
use crate::error::{AnalyticIkError, IkError};
use crate::fk::forward_kinematics;
use crate::ik::{IkOptions, solve_ik};
use crate::jacobian::compute_jacobian;
use crate::manipulability::{condition_number, manipulability};

fn angle(x: f64, degrees: bool) -> f64 {
    if degrees { x.to_degrees() } else { x }
}

fn angle_unit(degrees: bool) -> &'static str {
    if degrees { "deg" } else { "rad" }
}

fn check_q(chain: &Chain, q: &[f64]) -> Result<(), IkError> {
    if q.len() != chain.dof() {
        return Err(IkError::WrongLength {
            what: "q",
            expected: chain.dof(),
            got: q.len(),
        });
    }
    if q.iter().any(|x| !x.is_finite()) {
        return Err(IkError::NotFinite { what: "q" });
    }
    Ok(())
}

/// The end-effector pose in the base frame at joint values `q`. Text: position, fixed
/// X-Y-Z angles and the homogeneous transform; JSON: `T_si` (4 rows of 4, translation
/// in m), `xyz_m` and `rpy_rad` (`rpy_deg` with [`PoseReport::degrees`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PoseReport {
    /// The chain's name.
    pub name: String,
    /// The end-effector frame in words: `tool frame` or `frame N`.
    pub frame: String,
    /// The pose.
    pub pose: Pose,
    /// Show the angles in degrees.
    pub degrees: bool,
}

impl PoseReport {
    /// The forward kinematics of `chain` at `q`.
    ///
    /// # Errors
    /// [`IkError::WrongLength`] or [`IkError::NotFinite`] for `q` that does not fit.
    pub fn compute(chain: &Chain, q: &[f64]) -> Result<PoseReport, IkError> {
        check_q(chain, q)?;
        let mut data = ChainData::new(chain);
        let pose = *forward_kinematics(chain, &mut data, q);
        let frame = if chain.has_tool() {
            "tool frame".to_string()
        } else {
            format!("frame {}", chain.dof())
        };
        Ok(PoseReport {
            name: chain.name().to_string(),
            frame,
            pose,
            degrees: false,
        })
    }

    /// The homogeneous transform, row by row.
    pub fn rows(&self) -> [[f64; 4]; 4] {
        let m = self.pose.to_homogeneous();
        core::array::from_fn(|r| core::array::from_fn(|c| m[(r, c)]))
    }
}

impl fmt::Display for PoseReport {
    fn fmt(&self, out: &mut fmt::Formatter<'_>) -> fmt::Result {
        let u = self.pose.to_fixed_angles();
        let (d, unit) = (self.degrees, angle_unit(self.degrees));
        writeln!(
            out,
            "{} end-effector ({}) in the base frame:",
            self.name, self.frame
        )?;
        writeln!(
            out,
            "  position        x = {:.6} m, y = {:.6} m, z = {:.6} m",
            u[0], u[1], u[2]
        )?;
        writeln!(
            out,
            "  fixed XYZ angles rx = {:.6}, ry = {:.6}, rz = {:.6} {unit}",
            angle(u[3], d),
            angle(u[4], d),
            angle(u[5], d)
        )?;
        writeln!(out, "  homogeneous transform:")?;
        for r in self.rows() {
            writeln!(
                out,
                "    [{:>10.6} {:>10.6} {:>10.6} {:>10.6}]",
                r[0], r[1], r[2], r[3]
            )?;
        }
        Ok(())
    }
}

impl Serialize for PoseReport {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let u = self.pose.to_fixed_angles();
        let rpy: Vec<f64> = (3..6).map(|k| angle(u[k], self.degrees)).collect();
        let mut o = s.serialize_map(Some(3))?;
        o.serialize_entry("T_si", &self.rows())?;
        o.serialize_entry("xyz_m", &[u[0], u[1], u[2]])?;
        o.serialize_entry(&format!("rpy_{}", angle_unit(self.degrees)), &rpy)?;
        o.end()
    }
}

/// The 6 × N Jacobian of the end-effector origin in the base frame (linear rows first;
/// SI: m/s and rad/s per rad/s or m/s of joint rate), with its manipulability and
/// condition number. Text: the rows, labelled; JSON: `J_si` (6 rows of N).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JacobianReport {
    /// The chain's name.
    #[serde(skip)]
    pub name: String,
    /// The Jacobian, row by row.
    #[serde(rename = "J_si")]
    pub rows: Vec<Vec<f64>>,
    /// `sqrt(det(J Jᵀ))`.
    #[serde(skip)]
    pub manipulability: f64,
    /// The condition number (infinite at a singular pose, by definition).
    #[serde(skip)]
    pub condition_number: f64,
}

impl JacobianReport {
    /// The Jacobian of `chain` at `q`.
    ///
    /// # Errors
    /// [`IkError::WrongLength`] or [`IkError::NotFinite`] for `q` that does not fit.
    pub fn compute(chain: &Chain, q: &[f64]) -> Result<JacobianReport, IkError> {
        check_q(chain, q)?;
        let mut data = ChainData::new(chain);
        let j = compute_jacobian(chain, &mut data, q);
        Ok(JacobianReport {
            name: chain.name().to_string(),
            rows: (0..6)
                .map(|r| (0..j.ncols()).map(|c| j[(r, c)]).collect())
                .collect(),
            manipulability: manipulability(j),
            condition_number: condition_number(j),
        })
    }
}

impl fmt::Display for JacobianReport {
    fn fmt(&self, out: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            out,
            "{}: Jacobian of the end-effector origin, base frame (rows vx vy vz [m/s], wx wy wz [rad/s] per unit joint rate):",
            self.name
        )?;
        let labels = ["vx", "vy", "vz", "wx", "wy", "wz"];
        for (row, label) in self.rows.iter().zip(labels) {
            write!(out, "  {label} [")?;
            for x in row {
                write!(out, " {x:>10.6}")?;
            }
            writeln!(out, " ]")?;
        }
        writeln!(
            out,
            "  manipulability sqrt(det(J J^T)) = {:.6e}",
            self.manipulability
        )?;
        writeln!(out, "  condition number = {:.6e}", self.condition_number)
    }
}

/// Which inverse-kinematics solver [`IkReport::solve`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IkMethod {
    /// The closed form when the geometry allows it, else damped least squares.
    Auto,
    /// The closed form for the PowerCube geometry ([`PowerCubeIk`]).
    Analytic,
    /// Damped least squares with joint limits ([`solve_ik`]).
    Dls,
}

/// Why [`IkReport::solve`] found no solution.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PoseIkError {
    /// The closed form was asked for and does not apply to the chain.
    #[error(transparent)]
    NotApplicable(#[from] AnalyticIkError),
    /// The closed form has no solution within the joint limits.
    #[error("pose out of reach: no closed-form solution within the joint limits")]
    NoClosedForm,
    /// Damped least squares failed, or an input does not fit.
    #[error(transparent)]
    Ik(#[from] IkError),
}

/// An inverse-kinematics solution and its residual. Text: each joint's value and the
/// residual; JSON: `q_rad` (`q_deg` with [`IkReport::degrees`]; prismatic joints in m),
/// `solver`, `iterations`, `position_error_m`, `orientation_error_rad` (or `_deg`).
#[derive(Debug, Clone, PartialEq)]
pub struct IkReport {
    /// The chain's name.
    pub name: String,
    /// Each joint's name and kind.
    pub joints: Vec<(String, JointKind)>,
    /// The joint values, rad or m.
    pub q: Vec<f64>,
    /// `analytic` or `dls`.
    pub solver: &'static str,
    /// Damped-least-squares iterations (0 for the closed form).
    pub iterations: usize,
    /// Distance of the reached tool origin from the target, m.
    pub position_error: f64,
    /// Rotation angle between the reached and the target orientation, rad.
    pub orientation_error: f64,
    /// Show the angles in degrees.
    pub degrees: bool,
}

/// The middle of each joint's range, 0 for a joint without finite limits: a seed for
/// [`IkReport::solve`].
pub fn mid_range(chain: &Chain) -> Vec<f64> {
    (0..chain.dof())
        .map(|i| {
            let (lo, hi) = chain.limits_of(i);
            if lo.is_finite() && hi.is_finite() {
                0.5 * (lo + hi)
            } else {
                0.0
            }
        })
        .collect()
}

impl IkReport {
    /// Joint values of `chain` that put the tool frame at `target`, starting from `seed`
    /// (the closed form takes the solution nearest to it), and the residual reached.
    ///
    /// # Errors
    /// [`PoseIkError`]: the closed form asked for on a chain it does not apply to, no
    /// solution, or a seed that does not fit the chain.
    pub fn solve(
        chain: &Chain,
        target: &Pose,
        seed: &[f64],
        method: IkMethod,
        options: &IkOptions,
    ) -> Result<IkReport, PoseIkError> {
        check_q(chain, seed)?;
        let mut data = ChainData::new(chain);
        let (q, solver, iterations) = match (method, PowerCubeIk::new(chain)) {
            (IkMethod::Analytic, Err(e)) => return Err(e.into()),
            (IkMethod::Analytic | IkMethod::Auto, Ok(ik)) => {
                let seed6: [f64; 6] = core::array::from_fn(|i| seed.get(i).copied().unwrap_or(0.0));
                let q = ik
                    .solve_nearest(target, &seed6)
                    .map_err(|_| PoseIkError::NoClosedForm)?;
                (q.to_vec(), "analytic", 0)
            }
            (IkMethod::Auto, Err(_)) | (IkMethod::Dls, _) => {
                let sol = solve_ik(chain, &mut data, target, seed, options)?;
                (sol.q.iter().copied().collect(), "dls", sol.iterations)
            }
        };
        let e = forward_kinematics(chain, &mut data, &q).error_to(target);
        Ok(IkReport {
            name: chain.name().to_string(),
            joints: chain
                .joints()
                .iter()
                .map(|j| (j.name.clone(), j.kind))
                .collect(),
            q,
            solver,
            iterations,
            position_error: e.fixed_rows::<3>(0).norm(),
            orientation_error: e.fixed_rows::<3>(3).norm(),
            degrees: false,
        })
    }

    /// The joint values as shown: revolute ones in degrees with [`IkReport::degrees`].
    pub fn shown(&self) -> Vec<f64> {
        self.q
            .iter()
            .zip(&self.joints)
            .map(|(v, (_, k))| match k {
                JointKind::Revolute => angle(*v, self.degrees),
                JointKind::Prismatic => *v,
            })
            .collect()
    }
}

impl fmt::Display for IkReport {
    fn fmt(&self, out: &mut fmt::Formatter<'_>) -> fmt::Result {
        let unit = angle_unit(self.degrees);
        writeln!(out, "{}: inverse kinematics ({})", self.name, self.solver)?;
        for (v, (name, kind)) in self.shown().iter().zip(&self.joints) {
            let u = match kind {
                JointKind::Revolute => unit,
                JointKind::Prismatic => "m",
            };
            writeln!(out, "  {name:<16} {v:>12.6} {u}")?;
        }
        writeln!(
            out,
            "  residual: {:.3e} m, {:.3e} {unit}{}",
            self.position_error,
            angle(self.orientation_error, self.degrees),
            if self.solver == "dls" {
                format!(" after {} iterations", self.iterations)
            } else {
                String::new()
            }
        )
    }
}

impl Serialize for IkReport {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let unit = angle_unit(self.degrees);
        let mut o = s.serialize_map(Some(5))?;
        o.serialize_entry(&format!("q_{unit}"), &self.shown())?;
        o.serialize_entry("solver", self.solver)?;
        o.serialize_entry("iterations", &self.iterations)?;
        o.serialize_entry("position_error_m", &self.position_error)?;
        let eo = angle(self.orientation_error, self.degrees);
        o.serialize_entry(&format!("orientation_error_{unit}"), &eo)?;
        o.end()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chain(name: &str) -> Chain {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../fixtures/robots")
            .join(name);
        Chain::from_model(&fmc_model::load(&path).unwrap())
    }

    #[test]
    fn ik_reaches_what_fk_reports_with_both_solvers() {
        let c = chain("powercube.toml");
        let q = [0.1, 0.4, -0.6, 0.3, 0.7, -0.2];
        let target = PoseReport::compute(&c, &q).unwrap().pose;
        let seed = mid_range(&c);
        for (method, solver) in [(IkMethod::Auto, "analytic"), (IkMethod::Dls, "dls")] {
            let r = IkReport::solve(&c, &target, &seed, method, &IkOptions::default()).unwrap();
            assert_eq!(r.solver, solver);
            assert!(
                r.position_error < 1e-8 && r.orientation_error < 1e-8,
                "{r:?}"
            );
            let v = serde_json::to_value(&r).unwrap();
            assert_eq!(v["q_rad"].as_array().map(Vec::len), Some(6));
        }
        let far = Pose::from_fixed_angles(3.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let e = IkReport::solve(&c, &far, &seed, IkMethod::Analytic, &IkOptions::default());
        assert_eq!(e, Err(PoseIkError::NoClosedForm));
    }

    #[test]
    fn the_closed_form_is_refused_where_it_does_not_apply() {
        let c = chain("redundant7.urdf");
        let target = PoseReport::compute(&c, &[0.1; 7]).unwrap().pose;
        let e = IkReport::solve(
            &c,
            &target,
            &[0.0; 7],
            IkMethod::Analytic,
            &IkOptions::default(),
        );
        assert!(matches!(e, Err(PoseIkError::NotApplicable(_))));
        assert!(matches!(
            PoseReport::compute(&c, &[0.0; 6]),
            Err(IkError::WrongLength { .. })
        ));
    }

    #[test]
    fn degrees_change_the_angle_keys() {
        let c = chain("powercube.toml");
        let mut p = PoseReport::compute(&c, &[0.0; 6]).unwrap();
        p.degrees = true;
        let v = serde_json::to_value(&p).unwrap();
        assert!(v["rpy_deg"].is_array() && v.get("rpy_rad").is_none());
        assert_eq!(v["T_si"][3][3], 1.0);
        assert!(p.to_string().contains(" deg\n"));
        let j = JacobianReport::compute(&c, &[0.1; 6]).unwrap();
        let v = serde_json::to_value(&j).unwrap();
        assert_eq!(v.as_object().map(|o| o.len()), Some(1));
        assert_eq!(v["J_si"].as_array().map(Vec::len), Some(6));
        assert!(j.to_string().contains("condition number = "));
    }
}
