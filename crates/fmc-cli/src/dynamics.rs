//! `fmc dynamics`, `fmc simulate`.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, ValueEnum};
use fmc_dynamics::InverseDynamics;
use fmc_dynamics::simulate::{ConstantTorque, JointFriction, SimulateError};
use fmc_kinematics::Chain;

use crate::args::{Numbers, RobotArgs, finite, joint_values, number_list};
use crate::output::print_report;

/// Arguments of `fmc dynamics`.
#[derive(Debug, Args)]
pub struct DynamicsArgs {
    #[command(flatten)]
    robot: RobotArgs,
    /// Joint positions: rad (or deg with --deg) and m.
    #[arg(long, value_parser = number_list, allow_hyphen_values = true)]
    q: Numbers,
    /// Joint velocities (default zero): rad/s (or deg/s) and m/s.
    #[arg(long, value_parser = number_list, allow_hyphen_values = true)]
    qd: Option<Numbers>,
    /// Joint accelerations (default zero): rad/s² (or deg/s²) and m/s².
    #[arg(long, value_parser = number_list, allow_hyphen_values = true)]
    qdd: Option<Numbers>,
    /// Revolute joint values are in degrees.
    #[arg(long)]
    deg: bool,
    /// Print `{"schema": "fmc/dynamics/v1", "tau_Nm": [..], "M_si": [[..]], "g_Nm": [..],
    /// "c_Nm": [..]}` (N for prismatic joints; `M_si` in kg·m², kg·m or kg).
    #[arg(long)]
    json: bool,
}

/// Integration scheme of `fmc simulate`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Integrator {
    /// Classic fourth-order Runge-Kutta.
    Rk4,
    /// Semi-implicit (symplectic) Euler.
    Euler,
}

/// Joint friction of `fmc simulate`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FrictionChoice {
    /// Frictionless joints.
    None,
    /// The thesis's harmonic-drive Stribeck model (eq. 5-29) on every joint.
    Eq529,
}

/// Arguments of `fmc simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    robot: RobotArgs,
    /// Constant joint torques, N·m (N for prismatic joints).
    #[arg(long, value_parser = number_list, allow_hyphen_values = true)]
    tau: Numbers,
    /// Initial joint positions (default zero): rad (or deg with --deg) and m.
    #[arg(long, value_parser = number_list, allow_hyphen_values = true)]
    q0: Option<Numbers>,
    /// Initial joint velocities (default zero).
    #[arg(long, value_parser = number_list, allow_hyphen_values = true)]
    qd0: Option<Numbers>,
    /// Simulated time, s.
    #[arg(long, allow_negative_numbers = true)]
    duration: f64,
    /// Fixed step, s.
    #[arg(long, default_value_t = 1e-3, allow_negative_numbers = true)]
    dt: f64,
    /// Integration scheme.
    #[arg(long, value_enum, default_value_t = Integrator::Rk4)]
    integrator: Integrator,
    /// Joint friction.
    #[arg(long, value_enum, default_value_t = FrictionChoice::None)]
    friction: FrictionChoice,
    /// Initial values and the printed joint angles and rates (text, JSON, CSV) are in
    /// degrees (revolute joints).
    #[arg(long)]
    deg: bool,
    /// Write the trajectory (one row per step: `t_s`, `q1_rad`.., `qd1_rad_per_s`..,
    /// `kinetic_J`, `potential_J`, `total_J`; `_deg` with --deg) to this CSV file.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Print the summary as JSON (`"schema": "fmc/simulate/v1"`).
    #[arg(long)]
    json: bool,
}

fn vector_or_zero(
    model: &fmc_model::RobotModel,
    v: Option<&Numbers>,
    deg: bool,
    what: &str,
) -> Result<Vec<f64>> {
    match v {
        Some(v) => joint_values(model, &v.0, deg, what),
        None => Ok(vec![0.0; model.dof()]),
    }
}

/// `fmc dynamics`.
pub fn dynamics(a: DynamicsArgs, out: &mut dyn Write) -> Result<()> {
    let model = a.robot.load()?;
    let q = joint_values(&model, &a.q.0, a.deg, "--q")?;
    let qd = vector_or_zero(&model, a.qd.as_ref(), a.deg, "--qd")?;
    let qdd = vector_or_zero(&model, a.qdd.as_ref(), a.deg, "--qdd")?;
    let r = InverseDynamics::compute(&Chain::from_model(&model), &q, &qd, &qdd)?;
    finite("tau (joint torques)", &r.tau)?;
    finite("M (mass matrix)", r.mass_matrix.iter().flatten())?;
    finite("g (gravity torques)", &r.gravity)?;
    finite("c (Coriolis and centrifugal torques)", &r.coriolis)?;
    print_report(out, a.json, "dynamics", &r)
}

/// The number of steps of `--duration` and `--dt` (usage errors for values out of range).
fn steps(duration: f64, dt: f64) -> Result<usize> {
    if !(duration.is_finite() && duration > 0.0) {
        crate::usage!("--duration must be a positive number of seconds, got {duration}");
    }
    if !(dt.is_finite() && dt > 0.0 && dt <= duration) {
        crate::usage!("--dt must be positive and no longer than --duration, got {dt}");
    }
    let steps = (duration / dt).round();
    if steps > 1e8 {
        crate::usage!("--duration / --dt gives {steps:.0} steps; at most 1e8 are allowed");
    }
    Ok(steps as usize)
}

/// `fmc simulate`.
pub fn simulate(a: SimulateArgs, out: &mut dyn Write) -> Result<()> {
    let steps = steps(a.duration, a.dt)?;
    let model = a.robot.load()?;
    let sim = ConstantTorque {
        tau: joint_values(&model, &a.tau.0, false, "--tau")?,
        q0: vector_or_zero(&model, a.q0.as_ref(), a.deg, "--q0")?,
        qd0: vector_or_zero(&model, a.qd0.as_ref(), a.deg, "--qd0")?,
        dt: a.dt,
        steps,
        integrator: match a.integrator {
            Integrator::Rk4 => fmc_dynamics::simulate::Integrator::Rk4,
            Integrator::Euler => fmc_dynamics::simulate::Integrator::Euler,
        },
        friction: match a.friction {
            FrictionChoice::None => JointFriction::None,
            FrictionChoice::Eq529 => JointFriction::Eq529,
        },
    };
    let chain = Chain::from_model(&model);
    let result = match &a.csv {
        Some(path) => sim.run_to_csv(&chain, a.deg, path).map_err(sim_error),
        None => sim.run(&chain, None).map_err(sim_error),
    };
    let mut report = result?;
    report.degrees = a.deg;
    print_report(out, a.json, "simulate", &report)?;
    if let (Some(path), false) = (&a.csv, a.json) {
        writeln!(out, "  trajectory written to {}", path.display())?;
    }
    Ok(())
}

/// A simulation error as the command says it (a diverged run names `--dt`).
fn sim_error(e: SimulateError) -> anyhow::Error {
    match e {
        SimulateError::Diverged { .. } => anyhow::anyhow!("{e}; try a smaller --dt"),
        e => e.into(),
    }
}
