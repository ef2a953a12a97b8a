//! Argument parsing helpers shared by the commands.

use std::path::Path;

use anyhow::{Context, Result, bail};
use fmc_model::RobotModel;

/// A comma-separated list of finite numbers on the command line, e.g. `0.1,-0.2,3`.
#[derive(Debug, Clone, PartialEq)]
pub struct Numbers(pub Vec<f64>);

/// Parses a comma-separated list of finite numbers, e.g. `0.1,-0.2,3`.
pub fn number_list(s: &str) -> Result<Numbers, String> {
    if s.trim().is_empty() {
        return Err("expected a comma-separated list of numbers".into());
    }
    s.split(',')
        .enumerate()
        .map(|(i, part)| {
            let part = part.trim();
            let v: f64 = part
                .parse()
                .map_err(|_| format!("entry {} (`{part}`) is not a number", i + 1))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(format!("entry {} (`{part}`) is not finite", i + 1))
            }
        })
        .collect::<Result<Vec<f64>, String>>()
        .map(Numbers)
}

/// Loads a model file (TOML or URDF by extension).
pub fn load_model(path: &Path) -> Result<RobotModel> {
    fmc_model::load(path).map_err(anyhow::Error::from)
}

/// Joint values given on the command line, converted to radians for revolute joints when
/// `deg` is set, and checked against the model's DOF.
pub fn joint_values(model: &RobotModel, values: &[f64], deg: bool, what: &str) -> Result<Vec<f64>> {
    if values.len() != model.dof() {
        bail!(
            "{what} has {} values, the model `{}` has {} joints",
            values.len(),
            model.name,
            model.dof()
        );
    }
    Ok(values
        .iter()
        .zip(&model.joints)
        .map(|(v, j)| {
            if deg && j.kind == fmc_model::JointKind::Revolute {
                v.to_radians()
            } else {
                *v
            }
        })
        .collect())
}

/// Warns (on standard error) when joint values lie outside the model's limits.
pub fn warn_outside_limits(model: &RobotModel, q: &[f64]) {
    for (j, v) in model.joints.iter().zip(q) {
        if let Some(l) = j.limits
            && !l.contains(*v)
        {
            eprintln!(
                "warning: joint `{}` value {v:.6} is outside its limits [{:.6}, {:.6}]",
                j.name, l.min, l.max
            );
        }
    }
}

/// Writes a JSON value followed by a newline.
pub fn write_json(out: &mut dyn std::io::Write, value: &serde_json::Value) -> Result<()> {
    serde_json::to_writer(&mut *out, value).context("writing JSON")?;
    writeln!(out)?;
    Ok(())
}
