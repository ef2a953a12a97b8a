//! `fmc fk`, `fmc jacobian`, `fmc ik`.

use std::io::Write;

use anyhow::{Result, bail};
use clap::{Args, ValueEnum};
use fmc_kinematics::{
    Chain, ChainData, IkOptions, PowerCubeIk, compute_jacobian, condition_number,
    forward_kinematics, manipulability, solve_ik,
};
use fmc_math::Pose;
use serde_json::json;

use crate::args::{
    Numbers, RobotArgs, finite, joint_values, number_list, warn_outside_limits, write_json,
};
use crate::output::with_schema;

/// Arguments of `fmc fk`.
#[derive(Debug, Args)]
pub struct FkArgs {
    #[command(flatten)]
    robot: RobotArgs,
    /// Joint values, comma-separated: rad (or deg with --deg) and m.
    #[arg(long, value_parser = number_list, allow_hyphen_values = true)]
    q: Numbers,
    /// Revolute joint values and printed angles are in degrees.
    #[arg(long)]
    deg: bool,
    /// Print `{"schema": "fmc/fk/v1", "T_si": [[...4 rows of 4...]], "xyz_m": [..],
    /// "rpy_rad": [..]}` (the homogeneous transform row-major, translation in m; the fixed
    /// X-Y-Z angles as `rpy_deg` with --deg).
    #[arg(long)]
    json: bool,
}

/// Arguments of `fmc jacobian`.
#[derive(Debug, Args)]
pub struct JacobianArgs {
    #[command(flatten)]
    robot: RobotArgs,
    /// Joint values, comma-separated: rad (or deg with --deg) and m.
    #[arg(long, value_parser = number_list, allow_hyphen_values = true)]
    q: Numbers,
    /// Revolute joint values are in degrees (the Jacobian stays per rad/s of joint rate).
    #[arg(long)]
    deg: bool,
    /// Print `{"schema": "fmc/jacobian/v1", "J_si": [[...6 rows of N...]]}` (SI: m/s and
    /// rad/s per rad/s or m/s of joint rate).
    #[arg(long)]
    json: bool,
}

/// Which inverse-kinematics solver to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Solver {
    /// The closed form when the geometry allows it, else damped least squares.
    Auto,
    /// The closed form for the PowerCube geometry (spherical wrist); error elsewhere.
    Analytic,
    /// Damped least squares with joint limits.
    Dls,
}

/// Arguments of `fmc ik`.
#[derive(Debug, Args)]
pub struct IkArgs {
    #[command(flatten)]
    robot: RobotArgs,
    /// Target pose of the end-effector in the base frame: X,Y,Z (m) and fixed X-Y-Z angles
    /// RX,RY,RZ (rad, or deg with --deg).
    #[arg(long, value_parser = number_list, allow_hyphen_values = true)]
    pose: Numbers,
    /// Starting joint values (default: the middle of each joint's range).
    #[arg(long, value_parser = number_list, allow_hyphen_values = true)]
    seed: Option<Numbers>,
    /// Angles (pose, seed and output) are in degrees.
    #[arg(long)]
    deg: bool,
    /// Solver.
    #[arg(long, value_enum, default_value_t = Solver::Auto)]
    solver: Solver,
    /// Print the result as JSON (`"schema": "fmc/ik/v1"`; `q_rad`, or `q_deg` with --deg,
    /// prismatic joints in m).
    #[arg(long)]
    json: bool,
}

fn prepare(
    robot: &RobotArgs,
    q: &[f64],
    deg: bool,
) -> Result<(fmc_model::RobotModel, Chain, Vec<f64>)> {
    let model = robot.load()?;
    let q = joint_values(&model, q, deg, "--q")?;
    warn_outside_limits(&model, &q);
    let chain = Chain::from_model(&model);
    Ok((model, chain, q))
}

fn angle(x: f64, deg: bool) -> f64 {
    if deg { x.to_degrees() } else { x }
}

/// `fmc fk`.
pub fn fk(a: FkArgs, out: &mut dyn Write) -> Result<()> {
    let (_model, chain, q) = prepare(&a.robot, &a.q.0, a.deg)?;
    let mut data = ChainData::new(&chain);
    let t = *forward_kinematics(&chain, &mut data, &q);
    let m = t.to_homogeneous();
    finite("the end-effector pose", m.iter())?;
    let u = t.to_fixed_angles();
    let unit = if a.deg { "deg" } else { "rad" };
    if a.json {
        let rows: Vec<Vec<f64>> = (0..4)
            .map(|r| (0..4).map(|c| m[(r, c)]).collect())
            .collect();
        let rpy: Vec<f64> = (3..6).map(|k| angle(u[k], a.deg)).collect();
        return write_json(
            out,
            &with_schema(
                "fk",
                json!({ "T_si": rows, "xyz_m": [u[0], u[1], u[2]], format!("rpy_{unit}"): rpy }),
            ),
        );
    }
    let frame = if chain.has_tool() {
        "tool frame".to_string()
    } else {
        format!("frame {}", chain.dof())
    };
    writeln!(
        out,
        "{} end-effector ({frame}) in the base frame:",
        chain.name()
    )?;
    writeln!(
        out,
        "  position        x = {:.6} m, y = {:.6} m, z = {:.6} m",
        u[0], u[1], u[2]
    )?;
    writeln!(
        out,
        "  fixed XYZ angles rx = {:.6}, ry = {:.6}, rz = {:.6} {unit}",
        angle(u[3], a.deg),
        angle(u[4], a.deg),
        angle(u[5], a.deg)
    )?;
    writeln!(out, "  homogeneous transform:")?;
    for r in 0..4 {
        writeln!(
            out,
            "    [{:>10.6} {:>10.6} {:>10.6} {:>10.6}]",
            m[(r, 0)],
            m[(r, 1)],
            m[(r, 2)],
            m[(r, 3)]
        )?;
    }
    Ok(())
}

/// `fmc jacobian`.
pub fn jacobian(a: JacobianArgs, out: &mut dyn Write) -> Result<()> {
    let (_model, chain, q) = prepare(&a.robot, &a.q.0, a.deg)?;
    let mut data = ChainData::new(&chain);
    let j = compute_jacobian(&chain, &mut data, &q).clone();
    finite("the Jacobian", j.iter())?;
    if a.json {
        let rows: Vec<Vec<f64>> = (0..6)
            .map(|r| (0..j.ncols()).map(|c| j[(r, c)]).collect())
            .collect();
        return write_json(out, &with_schema("jacobian", json!({ "J_si": rows })));
    }
    writeln!(
        out,
        "{}: Jacobian of the end-effector origin, base frame (rows vx vy vz [m/s], wx wy wz [rad/s] per unit joint rate):",
        chain.name()
    )?;
    let labels = ["vx", "vy", "vz", "wx", "wy", "wz"];
    for (r, label) in labels.iter().enumerate() {
        write!(out, "  {label} [")?;
        for c in 0..j.ncols() {
            write!(out, " {:>10.6}", j[(r, c)])?;
        }
        writeln!(out, " ]")?;
    }
    writeln!(
        out,
        "  manipulability sqrt(det(J J^T)) = {:.6e}",
        manipulability(&j)
    )?;
    // The condition number is infinite at a singular pose, by definition; that is printed
    // as `inf`, a meaningful value, not a failure.
    writeln!(out, "  condition number = {:.6e}", condition_number(&j))?;
    Ok(())
}

/// `fmc ik`.
pub fn ik(a: IkArgs, out: &mut dyn Write) -> Result<()> {
    let model = a.robot.load()?;
    let chain = Chain::from_model(&model);
    if a.pose.0.len() != 6 {
        crate::usage!(
            "--pose needs 6 values X,Y,Z,RX,RY,RZ, got {}",
            a.pose.0.len()
        );
    }
    let r = |x: f64| if a.deg { x.to_radians() } else { x };
    let p = &a.pose.0;
    let target = Pose::from_fixed_angles(p[0], p[1], p[2], r(p[3]), r(p[4]), r(p[5]));
    let seed = match &a.seed {
        Some(s) => joint_values(&model, &s.0, a.deg, "--seed")?,
        None => (0..chain.dof())
            .map(|i| {
                let (lo, hi) = chain.limits_of(i);
                if lo.is_finite() && hi.is_finite() {
                    0.5 * (lo + hi)
                } else {
                    0.0
                }
            })
            .collect(),
    };
    let mut data = ChainData::new(&chain);
    let analytic = PowerCubeIk::new(&chain);
    let (q, solver, iterations) = match (a.solver, &analytic) {
        (Solver::Analytic, Err(e)) => bail!("{e}"),
        (Solver::Analytic | Solver::Auto, Ok(ik)) => {
            let seed6: [f64; 6] = core::array::from_fn(|i| seed[i]);
            let q = ik.solve_nearest(&target, &seed6).map_err(|_| {
                anyhow::anyhow!(
                    "pose out of reach: no closed-form solution within the joint limits"
                )
            })?;
            (q.to_vec(), "analytic", 0)
        }
        (Solver::Auto, Err(_)) | (Solver::Dls, _) => {
            let sol = solve_ik(&chain, &mut data, &target, &seed, &IkOptions::default())?;
            (sol.q.iter().copied().collect(), "dls", sol.iterations)
        }
    };
    let reached = *forward_kinematics(&chain, &mut data, &q);
    let e = reached.error_to(&target);
    let (ep, eo) = (e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm());
    finite("the joint solution", &q)?;
    finite("the IK residual", &[ep, eo])?;
    let shown: Vec<f64> = q
        .iter()
        .zip(&model.joints)
        .map(|(v, j)| {
            if a.deg && j.kind == fmc_model::JointKind::Revolute {
                v.to_degrees()
            } else {
                *v
            }
        })
        .collect();
    let unit = if a.deg { "deg" } else { "rad" };
    if a.json {
        return write_json(
            out,
            &with_schema(
                "ik",
                json!({
                    format!("q_{unit}"): shown,
                    "solver": solver,
                    "iterations": iterations,
                    "position_error_m": ep,
                    format!("orientation_error_{unit}"): angle(eo, a.deg),
                }),
            ),
        );
    }
    writeln!(out, "{}: inverse kinematics ({solver})", chain.name())?;
    for (v, j) in shown.iter().zip(&model.joints) {
        let u = match j.kind {
            fmc_model::JointKind::Revolute => unit,
            fmc_model::JointKind::Prismatic => "m",
        };
        writeln!(out, "  {:<16} {:>12.6} {u}", j.name, v)?;
    }
    writeln!(
        out,
        "  residual: {ep:.3e} m, {:.3e} {unit}{}",
        angle(eo, a.deg),
        if solver == "dls" {
            format!(" after {iterations} iterations")
        } else {
            String::new()
        }
    )?;
    Ok(())
}
