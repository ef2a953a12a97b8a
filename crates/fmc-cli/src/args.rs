//! Argument parsing helpers shared by the commands.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use fmc_model::{LoadOptions, Loaded, ModelError, RobotModel};

use crate::output::Usage;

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

/// The robot file of a command, with the tip and the locked joints of a URDF
/// (`fmc_model::LoadOptions`): `FILE [--tip LINK] [--lock NAME=VALUE]...`.
#[derive(Debug, Clone, Args)]
pub struct RobotArgs {
    /// Robot model file (.toml or .urdf).
    pub file: PathBuf,
    /// `--tip LINK`, `--lock NAME=VALUE`: how the file is read.
    #[command(flatten)]
    pub load: LoadArgs,
}

/// `--tip LINK` and `--lock NAME=VALUE` (repeatable): how to read a robot file, for a
/// command that names its robot file in a flag of its own (`--robot FILE`); flatten it
/// into the command's arguments with `#[command(flatten)]`, turn it into
/// `fmc_model::LoadOptions` with [`LoadArgs::options`] and load with [`load_robot`] (or
/// hand the options on to a library that loads the file itself).
#[derive(Debug, Clone, Default, Args)]
pub struct LoadArgs {
    /// URDF: the link whose frame is the end-effector; the model is the chain from the root
    /// link to it (needed when the tree branches; `fmc model show` lists the candidates).
    /// TOML: only the file's end (the last link, or `tool`).
    #[arg(long, value_name = "LINK")]
    pub tip: Option<String>,
    /// URDF: hold the movable joint NAME, off the root-to-tip chain, at VALUE — rad for a
    /// revolute or continuous joint, m for a prismatic one, never degrees; its links
    /// are carried by the chain at that configuration. Repeatable; joints not named are
    /// held at 0, mimic joints follow their leader.
    #[arg(long = "lock", value_name = "NAME=VALUE", value_parser = lock_arg)]
    pub lock: Vec<(String, f64)>,
}

/// Parses `NAME=VALUE` of `--lock`: a joint name and a finite number (rad or m).
pub fn lock_arg(s: &str) -> Result<(String, f64), String> {
    let Some((name, value)) = s.rsplit_once('=') else {
        return Err(format!(
            "`{s}` is not NAME=VALUE (a joint name and its value in rad or m)"
        ));
    };
    let name = name.trim();
    if name.is_empty() {
        return Err(format!("`{s}` has no joint name before `=`"));
    }
    let v: f64 = value
        .trim()
        .parse()
        .map_err(|_| format!("`{}` in `{s}` is not a number (rad or m)", value.trim()))?;
    if !v.is_finite() {
        return Err(format!("`{}` in `{s}` is not finite", value.trim()));
    }
    Ok((name.to_string(), v))
}

impl LoadArgs {
    /// Whether neither `--tip` nor `--lock` was given.
    pub fn is_empty(&self) -> bool {
        self.tip.is_none() && self.lock.is_empty()
    }

    /// The load options these flags give ([`load_options`]).
    ///
    /// # Errors
    /// A usage error (exit status 2) when `--lock` names one joint twice.
    pub fn options(&self) -> Result<LoadOptions> {
        load_options(self.tip.as_deref(), &self.lock)
    }
}

/// The load options of `--tip` and `--lock` values (as parsed by [`lock_arg`]).
///
/// # Errors
/// A usage error (exit status 2) when `lock` names one joint twice.
pub fn load_options(tip: Option<&str>, lock: &[(String, f64)]) -> Result<LoadOptions> {
    let mut options = LoadOptions {
        tip: tip.map(str::to_owned),
        ..LoadOptions::default()
    };
    for (name, value) in lock {
        if options.lock.insert(name.clone(), *value).is_some() {
            crate::usage!("--lock {name}=... is given twice");
        }
    }
    Ok(options)
}

/// Loads a robot file with load options given on the command line (`--tip`, `--lock`),
/// and says what was chosen, merged and locked. A tip or a lock that does not fit the
/// file ([`ModelError::Option`]: no such link or joint, a joint on the chain, a value
/// outside the joint's limits; [`ModelError::TipWithoutJoints`] for a `--tip` on the
/// fixed base) is a usage error, exit status 2, as every value a command cannot accept;
/// a branching file without `--tip` says to give one. Options read from a task or cell
/// file are not command-line values: load those with `fmc_model::load_with_report`, whose
/// errors name the file (exit status 1).
///
/// # Errors
/// The loader's error, one line naming the file.
pub fn load_robot(file: &Path, options: &LoadOptions) -> Result<Loaded> {
    fmc_model::load_with_report(file, options).map_err(|e| match e {
        ModelError::AmbiguousTip { .. } => anyhow::anyhow!("{e}; choose one with --tip LINK"),
        ModelError::Option { .. } => anyhow::Error::new(Usage(e.to_string())),
        ModelError::TipWithoutJoints { .. } if options.tip.is_some() => {
            anyhow::Error::new(Usage(e.to_string()))
        }
        e => anyhow::Error::from(e),
    })
}

impl RobotArgs {
    /// The load options these arguments give (a usage error when `--lock` names one joint
    /// twice; [`load_options`]).
    pub fn options(&self) -> Result<LoadOptions> {
        self.load.options()
    }

    /// Loads the model (TOML or URDF by extension) with the tip and locks.
    pub fn load(&self) -> Result<RobotModel> {
        self.load_with_report().map(|l| l.model)
    }

    /// Loads the model, and says what was chosen, merged and locked ([`load_robot`]).
    pub fn load_with_report(&self) -> Result<Loaded> {
        load_robot(&self.file, &self.options()?)
    }
}

/// Joint values given on the command line, converted to radians for revolute joints when
/// `deg` is set, and checked against the model's DOF.
pub fn joint_values(model: &RobotModel, values: &[f64], deg: bool, what: &str) -> Result<Vec<f64>> {
    if values.len() != model.dof() {
        crate::usage!(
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
            crate::note!(
                "warning: joint `{}` value {v:.6} is outside its limits [{:.6}, {:.6}]",
                j.name,
                l.min,
                l.max
            );
        }
    }
}

/// Fails unless every value is finite, naming the quantity: every number a command
/// prints goes through this first, so a model or input far out of range (a mass of
/// 1e308 kg, `--qd 1e200`) ends in an error instead of `NaN` (JSON `null`) and exit 0.
pub fn finite<'a>(what: &str, values: impl IntoIterator<Item = &'a f64>) -> Result<()> {
    if let Some((i, v)) = values.into_iter().enumerate().find(|(_, v)| !v.is_finite()) {
        bail!(
            "{what} is not finite (entry {}: {v}): the model or the inputs are out of the \
             range where the computation is meaningful",
            i + 1
        );
    }
    Ok(())
}

/// Writes a JSON value followed by a newline.
pub fn write_json(out: &mut dyn std::io::Write, value: &serde_json::Value) -> Result<()> {
    serde_json::to_writer(&mut *out, value).context("writing JSON")?;
    writeln!(out)?;
    Ok(())
}

/// Parses the `HOST:PORT` of `--live` (a name such as `localhost` is resolved; the port
/// must be given, not 0, so that the URL printed is the one to connect to).
pub fn live_addr(s: &str) -> Result<std::net::SocketAddr, String> {
    use std::net::ToSocketAddrs;
    let addr = s
        .to_socket_addrs()
        .map_err(|e| format!("`{s}` is not HOST:PORT ({e}); e.g. 127.0.0.1:8765"))?
        .next()
        .ok_or_else(|| format!("`{s}` resolves to no address"))?;
    if addr.port() == 0 {
        return Err(format!(
            "`{s}`: give the port to listen on, e.g. 127.0.0.1:8765"
        ));
    }
    Ok(addr)
}

/// Parses a duration in seconds: a finite number, not negative.
pub fn seconds(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a number of seconds"))?;
    if !(0.0..=86_400.0).contains(&v) {
        return Err(format!("`{s}`: expected 0 to 86400 seconds"));
    }
    Ok(v)
}
