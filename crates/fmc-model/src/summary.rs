//! A loaded model described: [`ModelSummary`] — joints, links, limits, total mass, tool
//! and sensor, and the [`LoadReport`] (the chain's root and tip, the candidate tips, the
//! merged links and the locked joints) — as text (`Display`) and as JSON (`Serialize`:
//! joints and links counted from 1, every number's unit in its key).
//!
//! The text names the load options by the `fmc` command line's flags (`--tip`,
//! `--lock NAME=VALUE`), the options of [`LoadOptions`](crate::LoadOptions).

use std::fmt;

use fmc_math::units;
use serde::Serialize;
use serde::ser::{SerializeMap, Serializer};

use crate::model::{JointGeometry, JointKind, RobotModel};
use crate::options::{LoadReport, LockSource};

/// A model and what loading it chose, merged and locked.
///
/// ```
/// use fmc_model::{LoadReport, ModelSummary, RobotModel};
///
/// let text = "name = \"one\"\n[[joint]]\nname = \"j\"\n[[link]]\nmass = 2.0\ninertia_diag = [0.1, 0.1, 0.1]\n";
/// let model = RobotModel::from_toml_str(text, None)?;
/// let report = LoadReport {
///     root: None,
///     tip: String::new(),
///     candidate_tips: Vec::new(),
///     merged: Vec::new(),
///     locked: Vec::new(),
/// };
/// let summary = ModelSummary { model: &model, report: &report };
/// assert!(summary.to_string().starts_with("model `one`: 1 joints\n"));
/// # Ok::<(), fmc_model::ModelError>(())
/// ```
#[derive(Debug, Clone, Copy)]
pub struct ModelSummary<'a> {
    /// The model.
    pub model: &'a RobotModel,
    /// What loading it chose.
    pub report: &'a LoadReport,
}

/// `revolute`/`prismatic` and the unit of its values (`rad`/`m`).
fn kind_unit(kind: JointKind) -> (&'static str, &'static str) {
    match kind {
        JointKind::Revolute => ("revolute", "rad"),
        JointKind::Prismatic => ("prismatic", "m"),
    }
}

fn fmt_value(kind: JointKind, v: f64) -> String {
    match kind {
        JointKind::Revolute => format!("{:.2} deg", v.to_degrees()),
        JointKind::Prismatic => format!("{:.4} m", v),
    }
}

impl fmt::Display for ModelSummary<'_> {
    fn fmt(&self, out: &mut fmt::Formatter<'_>) -> fmt::Result {
        let m = self.model;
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
        self.fmt_joints(out)?;
        self.fmt_links_tool_sensor(out)?;
        self.fmt_report(out)
    }
}

impl ModelSummary<'_> {
    fn fmt_joints(&self, out: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(out, "joints:")?;
        for (i, j) in self.model.joints.iter().enumerate() {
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
            let kind = kind_unit(j.kind).0;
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
        Ok(())
    }

    fn fmt_links_tool_sensor(&self, out: &mut fmt::Formatter<'_>) -> fmt::Result {
        let m = self.model;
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

    /// The chain's ends, the candidate tips, the merged links and the locked joints (URDF;
    /// a TOML file has none of these).
    fn fmt_report(&self, out: &mut fmt::Formatter<'_>) -> fmt::Result {
        let r = self.report;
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
}

/// A list serialized item by item as [`Json`] (each item a map).
struct Each<'a, T>(&'a [T]);

/// One item of an [`Each`]: its index and the item.
struct Json<'a, T>(usize, &'a T);

impl<'a, T> Serialize for Each<'a, T>
where
    Json<'a, T>: Serialize,
{
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(self.0.iter().enumerate().map(|(i, x)| Json(i, x)))
    }
}

impl Serialize for Json<'_, crate::model::Joint> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let (i, j) = (self.0, self.1);
        let (kind, u) = kind_unit(j.kind);
        let mut o = s.serialize_map(None)?;
        o.serialize_entry("joint", &(i + 1))?;
        o.serialize_entry("name", &j.name)?;
        o.serialize_entry("kind", kind)?;
        o.serialize_entry(&format!("offset_{u}"), &j.offset)?;
        if let Some(l) = j.limits {
            o.serialize_entry(&format!("min_{u}"), &l.min)?;
            o.serialize_entry(&format!("max_{u}"), &l.max)?;
            if let Some(v) = l.max_velocity {
                o.serialize_entry(&format!("max_velocity_{u}_per_s"), &v)?;
            }
            if let Some(e) = l.max_effort {
                let eu = if j.kind == JointKind::Revolute {
                    "Nm"
                } else {
                    "N"
                };
                o.serialize_entry(&format!("max_effort_{eu}"), &e)?;
            }
        }
        if let Some(module) = &j.module {
            o.serialize_entry("module", module)?;
        }
        o.end()
    }
}

impl Serialize for Json<'_, crate::model::Link> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let (i, l) = (self.0, self.1);
        let inertia: Vec<[f64; 3]> = (0..3)
            .map(|r| [l.inertia[(r, 0)], l.inertia[(r, 1)], l.inertia[(r, 2)]])
            .collect();
        let mut o = s.serialize_map(Some(5))?;
        o.serialize_entry("link", &(i + 1))?;
        o.serialize_entry("name", &l.name)?;
        o.serialize_entry("mass_kg", &l.mass)?;
        o.serialize_entry("com_m", &[l.com.x, l.com.y, l.com.z])?;
        o.serialize_entry("inertia_kg_m2", &inertia)?;
        o.end()
    }
}

impl Serialize for Json<'_, crate::options::LockedJoint> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let l = self.1;
        let mut o = s.serialize_map(None)?;
        o.serialize_entry("joint", &l.name)?;
        let unit = l.kind.map(kind_unit);
        match unit {
            Some((kind, u)) => {
                o.serialize_entry("kind", kind)?;
                o.serialize_entry(&format!("value_{u}"), &l.value)?;
            }
            None => {
                o.serialize_entry("kind", "multi-dof")?;
                o.serialize_entry("held_at", "zero configuration")?;
            }
        }
        o.serialize_entry("source", l.source.tag())?;
        if let LockSource::Mimic {
            leader,
            multiplier,
            offset,
        } = &l.source
        {
            o.serialize_entry("leader", leader)?;
            o.serialize_entry("multiplier", multiplier)?;
            let u = unit.map_or("rad", |(_, u)| u);
            o.serialize_entry(&format!("offset_{u}"), offset)?;
        }
        o.end()
    }
}

impl Serialize for Json<'_, crate::options::MergedLink> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let g = self.1;
        let mut o = s.serialize_map(Some(4))?;
        o.serialize_entry("link", &g.link)?;
        o.serialize_entry("into", &g.into)?;
        o.serialize_entry("mass_kg", &g.mass)?;
        o.serialize_entry("place", g.place.tag())?;
        o.end()
    }
}

impl Serialize for Json<'_, crate::error::TipCandidate> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut o = s.serialize_map(Some(2))?;
        o.serialize_entry("link", &self.1.link)?;
        o.serialize_entry("movable_joints", &self.1.movable_joints)?;
        o.end()
    }
}

/// The `chain` object: the chain's ends, the candidate tips, the merged links with their
/// place in the tree, and the locked joints with where their values come from.
struct ChainJson<'a>(&'a LoadReport);

impl Serialize for ChainJson<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let r = self.0;
        let mut o = s.serialize_map(Some(5))?;
        o.serialize_entry("root", &r.root)?;
        o.serialize_entry("tip", &r.tip)?;
        o.serialize_entry("candidate_tips", &Each(&r.candidate_tips))?;
        o.serialize_entry("merged", &Each(&r.merged))?;
        o.serialize_entry("locked", &Each(&r.locked))?;
        o.end()
    }
}

/// The tool frame: `xyz_m`, `rpy_rad` and the frame it is given in.
struct ToolJson([f64; 6], usize);

impl Serialize for ToolJson {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let u = self.0;
        let mut o = s.serialize_map(Some(3))?;
        o.serialize_entry("xyz_m", &[u[0], u[1], u[2]])?;
        o.serialize_entry("rpy_rad", &[u[3], u[4], u[5]])?;
        o.serialize_entry("frame", &self.1)?;
        o.end()
    }
}

/// The force/torque sensor: its model, capacity (N, N·m) and rate.
struct SensorJson<'a>(&'a crate::model::FtSensorMount);

impl Serialize for SensorJson<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let sensor = self.0;
        let capacity = sensor.capacity.map(|c| {
            [
                ("axial_N", c.axial_force),
                ("transverse_N", c.transverse_force),
                ("torque_Nm", c.torque),
            ]
            .into_iter()
            .collect::<std::collections::BTreeMap<_, _>>()
        });
        let mut o = s.serialize_map(Some(3))?;
        o.serialize_entry("model", &sensor.model)?;
        o.serialize_entry("capacity", &capacity)?;
        o.serialize_entry("max_rate_Hz", &sensor.max_rate_hz)?;
        o.end()
    }
}

impl Serialize for ModelSummary<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let m = self.model;
        let mut o = s.serialize_map(Some(9))?;
        o.serialize_entry("name", &m.name)?;
        o.serialize_entry("dof", &m.dof())?;
        o.serialize_entry("total_mass_kg", &m.total_mass())?;
        o.serialize_entry("gravity_m_per_s2", &[m.gravity.x, m.gravity.y, m.gravity.z])?;
        o.serialize_entry("joints", &Each(&m.joints))?;
        o.serialize_entry("links", &Each(&m.links))?;
        let tool = m.tool.map(|t| ToolJson(t.to_fixed_angles(), m.dof()));
        o.serialize_entry("tool", &tool)?;
        o.serialize_entry("ft_sensor", &m.ft_sensor.as_ref().map(SensorJson))?;
        o.serialize_entry("chain", &ChainJson(self.report))?;
        o.end()
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::{LoadOptions, load_with_report};

    fn fixture(name: &str) -> crate::Loaded {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../fixtures/robots")
            .join(name);
        load_with_report(&path, &LoadOptions::default()).unwrap()
    }

    #[test]
    fn a_toml_model_is_described_without_a_chain_report() {
        let l = fixture("powercube.toml");
        let s = ModelSummary {
            model: &l.model,
            report: &l.report,
        };
        let text = s.to_string();
        assert!(text.starts_with(&format!("model `{}`: 6 joints\n", l.model.name)));
        assert!(text.contains("\njoints:\n") && text.contains("\nlinks:\n"));
        assert!(!text.contains("chain: root link"));
        let v = serde_json::to_value(s).unwrap();
        assert_eq!(v["dof"], 6);
        assert_eq!(v["joints"][0]["joint"], 1);
        assert!(v["joints"][0]["offset_rad"].is_number());
        assert_eq!(v["links"][5]["link"], 6);
        assert_eq!(
            v["links"][0]["inertia_kg_m2"].as_array().map(Vec::len),
            Some(3)
        );
        assert!(v["chain"]["root"].is_null());
    }

    #[test]
    fn a_urdf_model_reports_its_chain_and_merged_links() {
        let l = fixture("redundant7.urdf");
        let s = ModelSummary {
            model: &l.model,
            report: &l.report,
        };
        let text = s.to_string();
        assert!(
            text.contains("chain: root link `base_link` -> tip link `tool0`"),
            "{text}"
        );
        assert!(text.contains("merged links"), "{text}");
        let v = serde_json::to_value(s).unwrap();
        assert_eq!(v["chain"]["root"], "base_link");
        assert_eq!(v["chain"]["merged"][0]["place"], "fixed-on-chain");
        assert_eq!(v["tool"]["frame"], 7);
        assert!(v["joints"][0]["max_effort_Nm"].is_number());
    }
}
