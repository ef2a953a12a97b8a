//! `fmc fk`, `fmc jacobian`, `fmc ik`.

use std::io::Write;

use anyhow::Result;
use clap::{Args, ValueEnum};
use fmc_kinematics::{Chain, IkMethod, IkOptions, IkReport, JacobianReport, PoseReport, mid_range};
use fmc_math::Pose;

use crate::args::{Numbers, RobotArgs, finite, joint_values, number_list, warn_outside_limits};
use crate::output::print_report;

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

fn prepare(robot: &RobotArgs, q: &[f64], deg: bool) -> Result<(Chain, Vec<f64>)> {
    let model = robot.load()?;
    let q = joint_values(&model, q, deg, "--q")?;
    warn_outside_limits(&model, &q);
    Ok((Chain::from_model(&model), q))
}

/// `fmc fk`.
pub fn fk(a: FkArgs, out: &mut dyn Write) -> Result<()> {
    let (chain, q) = prepare(&a.robot, &a.q.0, a.deg)?;
    let mut report = PoseReport::compute(&chain, &q)?;
    finite("the end-effector pose", report.pose.to_homogeneous().iter())?;
    report.degrees = a.deg;
    print_report(out, a.json, "fk", &report)
}

/// `fmc jacobian`.
pub fn jacobian(a: JacobianArgs, out: &mut dyn Write) -> Result<()> {
    let (chain, q) = prepare(&a.robot, &a.q.0, a.deg)?;
    let report = JacobianReport::compute(&chain, &q)?;
    let rows = &report.rows;
    let by_column = (0..rows[0].len()).flat_map(|c| rows.iter().map(move |r| &r[c]));
    finite("the Jacobian", by_column)?;
    // The condition number is infinite at a singular pose, by definition; that is printed
    // as `inf`, a meaningful value, not a failure.
    print_report(out, a.json, "jacobian", &report)
}

/// `fmc ik`.
pub fn ik(a: IkArgs, out: &mut dyn Write) -> Result<()> {
    let model = a.robot.load()?;
    let chain = Chain::from_model(&model);
    let p = &a.pose.0;
    if p.len() != 6 {
        crate::usage!("--pose needs 6 values X,Y,Z,RX,RY,RZ, got {}", p.len());
    }
    let r = |x: f64| if a.deg { x.to_radians() } else { x };
    let target = Pose::from_fixed_angles(p[0], p[1], p[2], r(p[3]), r(p[4]), r(p[5]));
    let seed = match &a.seed {
        Some(s) => joint_values(&model, &s.0, a.deg, "--seed")?,
        None => mid_range(&chain),
    };
    let method = match a.solver {
        Solver::Auto => IkMethod::Auto,
        Solver::Analytic => IkMethod::Analytic,
        Solver::Dls => IkMethod::Dls,
    };
    let mut report = IkReport::solve(&chain, &target, &seed, method, &IkOptions::default())?;
    finite("the joint solution", &report.q)?;
    finite(
        "the IK residual",
        &[report.position_error, report.orientation_error],
    )?;
    report.degrees = a.deg;
    print_report(out, a.json, "ik", &report)
}
