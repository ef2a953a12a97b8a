//! `fmc model ...`.

use std::io::Write;

use anyhow::Result;
use clap::Subcommand;
use fmc_math::units;
use fmc_model::{JointGeometry, JointKind, LoadReport, LockSource, RobotModel};

use crate::args::RobotArgs;
use crate::output::with_schema;

/// Subcommands of `fmc model`.
#[derive(Debug, Subcommand)]
pub enum ModelCommand {
    /// Load, validate and describe a model: joints, links, limits, total mass; for a URDF
    /// also the chain's root and tip, the candidate tips when the tree branches, and the
    /// links merged and joints locked.
    Show {
        #[command(flatten)]
        robot: RobotArgs,
        /// Print JSON (`"schema": "fmc/model-show/v1"`; joints and links counted from 1,
        /// every number's unit in its key).
        #[arg(long)]
        json: bool,
    },
}

/// Runs an `fmc model` subcommand.
pub fn run(cmd: ModelCommand, out: &mut dyn Write) -> Result<()> {
    match cmd {
        ModelCommand::Show { robot, json } => {
            let loaded = robot.load_with_report()?;
            if json {
                let v = show_json(&loaded.model, &loaded.report);
                writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
                return Ok(());
            }
            show(&loaded.model, out)?;
            show_report(&loaded.report, out)
        }
    }
}

/// The chain's ends, the candidate tips, the merged links and the locked joints (URDF;
/// a TOML file has none of these).
fn show_report(r: &LoadReport, out: &mut dyn Write) -> Result<()> {
    let Some(root) = &r.root else {
        return Ok(());
    };
    writeln!(out, "chain: root link `{root}` -> tip link `{}`", r.tip)?;
    if r.branches() {
        let list: Vec<String> = r.candidate_tips.iter().map(ToString::to_string).collect();
        writeln!(
            out,
            "  the tree branches; candidate tips (--tip): {}",
            list.join(", ")
        )?;
    }
    let width = r
        .merged
        .iter()
        .map(|m| m.link.len())
        .chain(r.locked.iter().map(|l| l.name.len()))
        .max()
        .unwrap_or(0)
        .max(16);
    if !r.merged.is_empty() {
        writeln!(
            out,
            "merged links (mass, centre of mass and inertia carried by a model link):"
        )?;
        for m in &r.merged {
            let place = m.place.describe();
            let into = match &m.into {
                Some(l) => format!("into `{l}`"),
                None => "into the fixed base".to_string(),
            };
            writeln!(
                out,
                "  {:<width$} {:>9.4} kg  {into} ({place})",
                m.link, m.mass
            )?;
        }
    }
    if !r.locked.is_empty() {
        writeln!(
            out,
            "locked joints (off the chain; --lock NAME=VALUE in rad or m, default 0):"
        )?;
        for l in &r.locked {
            let (kind, value) = match l.kind {
                Some(JointKind::Revolute) => ("revolute", format!("{:.6} rad", l.value)),
                Some(JointKind::Prismatic) => ("prismatic", format!("{:.6} m", l.value)),
                None => ("multi-DOF", "zero configuration".to_string()),
            };
            let source = match &l.source {
                LockSource::Default => "default".to_string(),
                LockSource::Given => "--lock".to_string(),
                LockSource::Mimic {
                    leader,
                    multiplier,
                    offset,
                } => format!("mimics `{leader}`: {multiplier} x + {offset}"),
            };
            writeln!(out, "  {:<width$} {kind:<9} {value} ({source})", l.name)?;
        }
    }
    Ok(())
}

fn fmt_value(kind: JointKind, v: f64) -> String {
    match kind {
        JointKind::Revolute => format!("{:.2} deg", v.to_degrees()),
        JointKind::Prismatic => format!("{:.4} m", v),
    }
}

/// `model show --json`: the model and the load report, counted from 1, units in the keys.
fn show_json(m: &RobotModel, r: &LoadReport) -> serde_json::Value {
    use serde_json::{Value, json};
    let joints: Vec<Value> = m
        .joints
        .iter()
        .enumerate()
        .map(|(i, j)| {
            let (kind, u) = match j.kind {
                JointKind::Revolute => ("revolute", "rad"),
                JointKind::Prismatic => ("prismatic", "m"),
            };
            let mut o = serde_json::Map::new();
            o.insert("joint".into(), json!(i + 1));
            o.insert("name".into(), json!(j.name));
            o.insert("kind".into(), json!(kind));
            o.insert(format!("offset_{u}"), json!(j.offset));
            if let Some(l) = j.limits {
                o.insert(format!("min_{u}"), json!(l.min));
                o.insert(format!("max_{u}"), json!(l.max));
                if let Some(v) = l.max_velocity {
                    o.insert(format!("max_velocity_{u}_per_s"), json!(v));
                }
                if let Some(e) = l.max_effort {
                    let eu = if j.kind == JointKind::Revolute {
                        "Nm"
                    } else {
                        "N"
                    };
                    o.insert(format!("max_effort_{eu}"), json!(e));
                }
            }
            if let Some(module) = &j.module {
                o.insert("module".into(), json!(module));
            }
            Value::Object(o)
        })
        .collect();
    let links: Vec<Value> = m
        .links
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let inertia: Vec<Vec<f64>> = (0..3)
                .map(|r| (0..3).map(|c| l.inertia[(r, c)]).collect())
                .collect();
            json!({
                "link": i + 1,
                "name": l.name,
                "mass_kg": l.mass,
                "com_m": [l.com.x, l.com.y, l.com.z],
                "inertia_kg_m2": inertia,
            })
        })
        .collect();
    let tool = m.tool.map(|t| {
        let u = t.to_fixed_angles();
        json!({"xyz_m": [u[0], u[1], u[2]], "rpy_rad": [u[3], u[4], u[5]], "frame": m.dof()})
    });
    let sensor = m.ft_sensor.as_ref().map(|s| {
        json!({
            "model": s.model,
            "capacity": s.capacity.map(|c| json!({
                "axial_N": c.axial_force, "transverse_N": c.transverse_force, "torque_Nm": c.torque,
            })),
            "max_rate_Hz": s.max_rate_hz,
        })
    });
    with_schema(
        "model-show",
        json!({
        "name": m.name,
        "dof": m.dof(),
        "total_mass_kg": m.total_mass(),
        "gravity_m_per_s2": [m.gravity.x, m.gravity.y, m.gravity.z],
        "joints": joints,
        "links": links,
        "tool": tool,
        "ft_sensor": sensor,
        "chain": chain_json(r),
        }),
    )
}

/// The `chain` object of `model show --json`: the chain's ends, the candidate tips, the
/// merged links with their place in the tree, and the locked joints with where their
/// values come from.
fn chain_json(r: &LoadReport) -> serde_json::Value {
    use serde_json::{Map, Value, json};
    let merged: Vec<Value> = r
        .merged
        .iter()
        .map(|g| {
            json!({
                "link": g.link,
                "into": g.into,
                "mass_kg": g.mass,
                "place": g.place.tag(),
            })
        })
        .collect();
    let locked: Vec<Value> = r
        .locked
        .iter()
        .map(|l| {
            let mut o = Map::new();
            o.insert("joint".into(), json!(l.name));
            let unit = match l.kind {
                Some(JointKind::Revolute) => Some(("revolute", "rad")),
                Some(JointKind::Prismatic) => Some(("prismatic", "m")),
                None => None,
            };
            match unit {
                Some((kind, u)) => {
                    o.insert("kind".into(), json!(kind));
                    o.insert(format!("value_{u}"), json!(l.value));
                }
                None => {
                    o.insert("kind".into(), json!("multi-dof"));
                    o.insert("held_at".into(), json!("zero configuration"));
                }
            }
            o.insert("source".into(), json!(l.source.tag()));
            if let LockSource::Mimic {
                leader,
                multiplier,
                offset,
            } = &l.source
            {
                o.insert("leader".into(), json!(leader));
                o.insert("multiplier".into(), json!(multiplier));
                let u = unit.map_or("rad", |(_, u)| u);
                o.insert(format!("offset_{u}"), json!(offset));
            }
            Value::Object(o)
        })
        .collect();
    json!({
        "root": r.root,
        "tip": r.tip,
        "candidate_tips": r
            .candidate_tips
            .iter()
            .map(|c| json!({"link": c.link, "movable_joints": c.movable_joints}))
            .collect::<Vec<_>>(),
        "merged": merged,
        "locked": locked,
    })
}

fn show(m: &RobotModel, out: &mut dyn Write) -> Result<()> {
    writeln!(out, "model `{}`: {} joints", m.name, m.dof())?;
    writeln!(
        out,
        "  total mass {:.3} kg ({:.2} lb), gravity [{:.3}, {:.3}, {:.3}] m/s^2",
        m.total_mass(),
        units::kg_to_lb(m.total_mass()),
        m.gravity.x,
        m.gravity.y,
        m.gravity.z
    )?;
    writeln!(out, "joints:")?;
    for (i, j) in m.joints.iter().enumerate() {
        let kind = match j.kind {
            JointKind::Revolute => "revolute",
            JointKind::Prismatic => "prismatic",
        };
        let geometry = match j.geometry {
            JointGeometry::ModifiedDh { alpha, a, d, theta } => format!(
                "DH alpha {:.2} deg, a {:.4} m, d {:.4} m, theta {:.2} deg",
                alpha.to_degrees(),
                a,
                d,
                theta.to_degrees()
            ),
            JointGeometry::Fixed { origin, axis } => {
                let u = origin.to_fixed_angles();
                format!(
                    "origin xyz [{:.4}, {:.4}, {:.4}] m rpy [{:.2}, {:.2}, {:.2}] deg, axis [{:.3}, {:.3}, {:.3}]",
                    u[0],
                    u[1],
                    u[2],
                    u[3].to_degrees(),
                    u[4].to_degrees(),
                    u[5].to_degrees(),
                    axis.x,
                    axis.y,
                    axis.z
                )
            }
        };
        let limits = match j.limits {
            Some(l) => {
                let mut s = format!(
                    "limits [{}, {}]",
                    fmt_value(j.kind, l.min),
                    fmt_value(j.kind, l.max)
                );
                if let Some(v) = l.max_velocity {
                    s += &format!(", max velocity {}/s", fmt_value(j.kind, v));
                }
                if let Some(e) = l.max_effort {
                    let unit = if j.kind == JointKind::Revolute {
                        "N m"
                    } else {
                        "N"
                    };
                    s += &format!(", max effort {e:.2} {unit}");
                }
                s
            }
            None => "no limits".to_string(),
        };
        writeln!(out, "  {:>2} {:<16} {kind:<9} {geometry}", i + 1, j.name)?;
        writeln!(
            out,
            "     offset {}, {limits}{}",
            fmt_value(j.kind, j.offset),
            j.module
                .as_deref()
                .map(|s| format!(", module {s}"))
                .unwrap_or_default()
        )?;
    }
    writeln!(out, "links:")?;
    for (i, l) in m.links.iter().enumerate() {
        writeln!(
            out,
            "  {:>2} {:<16} mass {:.3} kg, com [{:.4}, {:.4}, {:.4}] m, inertia diag [{:.6}, {:.6}, {:.6}] kg m^2",
            i + 1,
            l.name,
            l.mass,
            l.com.x,
            l.com.y,
            l.com.z,
            l.inertia[(0, 0)],
            l.inertia[(1, 1)],
            l.inertia[(2, 2)]
        )?;
    }
    match &m.tool {
        Some(t) => {
            let u = t.to_fixed_angles();
            writeln!(
                out,
                "tool: xyz [{:.4}, {:.4}, {:.4}] m, rpy [{:.2}, {:.2}, {:.2}] deg in frame {}",
                u[0],
                u[1],
                u[2],
                u[3].to_degrees(),
                u[4].to_degrees(),
                u[5].to_degrees(),
                m.dof()
            )?;
        }
        None => writeln!(out, "tool: none (the end-effector is frame {})", m.dof())?,
    }
    if let Some(s) = &m.ft_sensor {
        writeln!(out, "force/torque sensor: {}", s.model)?;
        if let Some(c) = s.capacity {
            writeln!(
                out,
                "  capacity axial {:.1} N ({:.0} lb), transverse {:.1} N ({:.0} lb), torque {:.2} N m ({:.0} in-lb)",
                c.axial_force,
                units::n_to_lbf(c.axial_force),
                c.transverse_force,
                units::n_to_lbf(c.transverse_force),
                c.torque,
                units::nm_to_inlb(c.torque)
            )?;
        }
        if let Some(r) = s.max_rate_hz {
            writeln!(out, "  max rate {r:.0} Hz")?;
        }
    }
    Ok(())
}
