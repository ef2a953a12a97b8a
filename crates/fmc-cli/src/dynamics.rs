//! `fmc dynamics`, `fmc simulate`.

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use fmc_dynamics::{
    ArmPlant, DynamicsData, Friction, Rk4, SemiImplicitEuler, coriolis_centrifugal,
    gravity_torques, kinetic_energy, mass_matrix, potential_energy, rnea,
};
use fmc_kinematics::Chain;
use serde_json::json;

use crate::args::{Numbers, RobotArgs, finite, joint_values, number_list, write_json};
use crate::output::{num, with_schema};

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
    let chain = Chain::from_model(&model);
    let mut data = DynamicsData::new(&chain);
    let tau: Vec<f64> = rnea(&chain, &mut data, &q, &qd, &qdd)
        .iter()
        .copied()
        .collect();
    let m = mass_matrix(&chain, &mut data, &q).clone();
    let g: Vec<f64> = gravity_torques(&chain, &mut data, &q)
        .iter()
        .copied()
        .collect();
    let c: Vec<f64> = coriolis_centrifugal(&chain, &mut data, &q, &qd)
        .iter()
        .copied()
        .collect();
    finite("tau (joint torques)", &tau)?;
    finite("M (mass matrix)", m.iter())?;
    finite("g (gravity torques)", &g)?;
    finite("c (Coriolis and centrifugal torques)", &c)?;
    let n = chain.dof();
    let rows: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| m[(i, j)]).collect())
        .collect();
    if a.json {
        return write_json(
            out,
            &with_schema(
                "dynamics",
                json!({ "tau_Nm": tau, "M_si": rows, "g_Nm": g, "c_Nm": c }),
            ),
        );
    }
    let list = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:>11.5}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    writeln!(
        out,
        "{}: inverse dynamics (SI: N m for revolute joints, N for prismatic)",
        chain.name()
    )?;
    writeln!(out, "  tau = M qdd + c + g  [{}]", list(&tau))?;
    writeln!(out, "  g (gravity)          [{}]", list(&g))?;
    writeln!(out, "  c (Coriolis, centr.) [{}]", list(&c))?;
    writeln!(out, "  M (mass matrix):")?;
    for r in &rows {
        writeln!(out, "    [{}]", list(r))?;
    }
    Ok(())
}

/// `fmc simulate`.
pub fn simulate(a: SimulateArgs, out: &mut dyn Write) -> Result<()> {
    if !(a.duration.is_finite() && a.duration > 0.0) {
        crate::usage!(
            "--duration must be a positive number of seconds, got {}",
            a.duration
        );
    }
    if !(a.dt.is_finite() && a.dt > 0.0 && a.dt <= a.duration) {
        crate::usage!(
            "--dt must be positive and no longer than --duration, got {}",
            a.dt
        );
    }
    let steps = (a.duration / a.dt).round();
    if steps > 1e8 {
        crate::usage!("--duration / --dt gives {steps:.0} steps; at most 1e8 are allowed");
    }
    let steps = steps as usize;
    let model = a.robot.load()?;
    let tau = joint_values(&model, &a.tau.0, false, "--tau")?;
    let mut q = vector_or_zero(&model, a.q0.as_ref(), a.deg, "--q0")?;
    let mut qd = vector_or_zero(&model, a.qd0.as_ref(), a.deg, "--qd0")?;
    let chain = Chain::from_model(&model);
    let n = chain.dof();
    let mut plant = ArmPlant::new(&chain);
    plant.set_torques(&tau)?;
    if a.friction == FrictionChoice::Eq529 {
        plant.set_friction(&vec![Friction::thesis_eq_5_29(); n]);
    }
    // Shown in degrees with --deg (revolute joints; prismatic ones in m, m/s).
    let revolute: Vec<bool> = model
        .joints
        .iter()
        .map(|j| j.kind == fmc_model::JointKind::Revolute)
        .collect();
    let show = |v: &[f64]| -> Vec<f64> {
        v.iter()
            .zip(&revolute)
            .map(|(x, r)| if a.deg && *r { x.to_degrees() } else { *x })
            .collect()
    };
    let (qu, qdu) = if a.deg {
        ("deg", "deg_per_s")
    } else {
        ("rad", "rad_per_s")
    };
    let header = {
        let mut header = vec!["t_s".to_string()];
        header.extend((1..=n).map(|i| {
            let u = if revolute[i - 1] { qu } else { "m" };
            format!("q{i}_{u}")
        }));
        header.extend((1..=n).map(|i| {
            let u = if revolute[i - 1] { qdu } else { "m_per_s" };
            format!("qd{i}_{u}")
        }));
        header.extend(["kinetic_J".into(), "potential_J".into(), "total_J".into()]);
        header.join(",")
    };
    let mut energies = DynamicsData::new(&chain);
    let mut energy = |q: &[f64], qd: &[f64]| {
        let k = kinetic_energy(&chain, &mut energies, q, qd);
        let p = potential_energy(&chain, &mut energies, q);
        (k, p)
    };
    let write_row =
        |w: &mut dyn Write, t: f64, q: &[f64], qd: &[f64], k: f64, p: f64| -> Result<()> {
            let mut row = num(t);
            for v in show(q).iter().chain(&show(qd)) {
                row += ",";
                row += &num(*v);
            }
            row += &format!(",{},{},{}", num(k), num(p), num(k + p));
            writeln!(w, "{row}")?;
            Ok(())
        };
    let (k0, p0) = energy(&q, &qd);
    finite("the initial energy", &[k0, p0])?;
    let mut rk = Rk4::new(2 * n);
    let mut eu = SemiImplicitEuler::new(n);
    let mut t = 0.0;
    // The whole run, writing each row to `csv` when there is one.
    let mut integrate = |mut csv: Option<&mut dyn Write>| -> Result<()> {
        if let Some(w) = csv.as_mut() {
            writeln!(w, "{header}")?;
            write_row(*w, 0.0, &q, &qd, k0, p0)?;
        }
        for k in 0..steps {
            t = (k + 1) as f64 * a.dt;
            match a.integrator {
                Integrator::Rk4 => {
                    rk.step_mechanical(&mut plant, t - a.dt, &mut q, &mut qd, a.dt)?;
                }
                Integrator::Euler => eu.step(&mut plant, t - a.dt, &mut q, &mut qd, a.dt)?,
            }
            if q.iter().chain(&qd).any(|x| !x.is_finite()) {
                bail!(
                    "the simulation diverged at t = {t:.6} s (non-finite state); try a smaller --dt"
                );
            }
            if let Some(w) = csv.as_mut() {
                let (kk, pp) = energy(&q, &qd);
                finite(&format!("the energy at t = {t:.6} s"), &[kk, pp])?;
                write_row(*w, t, &q, &qd, kk, pp)?;
            }
        }
        Ok(())
    };
    match &a.csv {
        // Written to a temporary file renamed into place: a failed or killed run leaves
        // no CSV that looks complete.
        Some(path) => {
            let mut failure = None;
            let written = fmc_math::files::write_atomic_with(path, |w| {
                integrate(Some(w)).map_err(|e| {
                    let io = std::io::Error::other(format!("{e:#}"));
                    failure = Some(e);
                    io
                })
            });
            if let Some(e) = failure {
                return Err(e);
            }
            written.with_context(|| format!("writing the trajectory to {}", path.display()))?;
        }
        None => integrate(None)?,
    }
    let (k1, p1) = energy(&q, &qd);
    finite("the final energy", &[k1, p1])?;
    if a.json {
        return write_json(
            out,
            &with_schema(
                "simulate",
                json!({
                    "steps": steps,
                    "t_end_s": t,
                    format!("q_{qu}"): show(&q),
                    format!("qd_{qdu}"): show(&qd),
                    "energy_start_J": k0 + p0,
                    "energy_end_J": k1 + p1,
                }),
            ),
        );
    }
    writeln!(
        out,
        "{}: {steps} steps of {} s ({:?}), friction {:?}",
        chain.name(),
        a.dt,
        a.integrator,
        a.friction
    )?;
    let list = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:>10.5}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let (qt, qdt) = if a.deg {
        ("deg", "deg/s")
    } else {
        ("rad", "rad/s")
    };
    let prismatic = if revolute.iter().all(|r| *r) {
        ""
    } else {
        ", prismatic joints m"
    };
    writeln!(out, "  final q  [{}] {qt}{prismatic}", list(&show(&q)))?;
    writeln!(
        out,
        "  final qd [{}] {qdt}{}",
        list(&show(&qd)),
        if prismatic.is_empty() {
            ""
        } else {
            ", prismatic joints m/s"
        }
    )?;
    writeln!(
        out,
        "  energy: start {:.6} J, end {:.6} J (kinetic {:.6} J, potential {:.6} J)",
        k0 + p0,
        k1 + p1,
        k1,
        p1
    )?;
    if let Some(path) = &a.csv {
        writeln!(out, "  trajectory written to {}", path.display())?;
    }
    Ok(())
}
