//! Writing a robot model in the project's TOML robot format (docs/model-format.md), so an
//! identified model is a robot file that `fmc_model::load` reads back.
//!
//! Every value is written in SI with Rust's shortest round-trip float formatting, so the
//! model read back is the model written, bit for bit, except for rotations given by
//! fixed angles (joint origins), which round-trip to a few ulps.

use std::fmt::Write as _;

use fmc_model::{JointGeometry, JointKind, RobotModel};

fn v3(v: &nalgebra::Vector3<f64>) -> String {
    format!("[{:?}, {:?}, {:?}]", v.x, v.y, v.z)
}

fn m3(m: &nalgebra::Matrix3<f64>) -> String {
    let row = |i: usize| format!("[{:?}, {:?}, {:?}]", m[(i, 0)], m[(i, 1)], m[(i, 2)]);
    format!("[{}, {}, {}]", row(0), row(1), row(2))
}

fn quoted(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// The TOML text of `model`, preceded by `header` as comment lines.
pub fn model_to_toml(model: &RobotModel, header: &str) -> String {
    let mut s = String::new();
    for line in header.lines() {
        let _ = writeln!(s, "# {line}");
    }
    let _ = writeln!(s, "name = {}", quoted(&model.name));
    let _ = writeln!(s, "gravity = {}", v3(&model.gravity));
    for joint in &model.joints {
        let _ = writeln!(s, "\n[[joint]]");
        let _ = writeln!(s, "name = {}", quoted(&joint.name));
        if joint.kind == JointKind::Prismatic {
            let _ = writeln!(s, "type = \"prismatic\"");
        }
        match joint.geometry {
            JointGeometry::ModifiedDh { alpha, a, d, theta } => {
                let _ = writeln!(
                    s,
                    "alpha = {alpha:?}\na = {a:?}\nd = {d:?}\ntheta = {theta:?}"
                );
            }
            JointGeometry::Fixed { origin, axis } => {
                let f = origin.to_fixed_angles();
                let _ = writeln!(
                    s,
                    "origin = {{ xyz = [{:?}, {:?}, {:?}], rpy = [{:?}, {:?}, {:?}] }}",
                    f[0], f[1], f[2], f[3], f[4], f[5]
                );
                let _ = writeln!(s, "axis = {}", v3(&axis));
            }
        }
        if joint.offset != 0.0 {
            let _ = writeln!(s, "offset = {:?}", joint.offset);
        }
        if let Some(l) = joint.limits {
            let _ = writeln!(s, "limits = [{:?}, {:?}]", l.min, l.max);
            if let Some(v) = l.max_velocity {
                let _ = writeln!(s, "max_velocity = {v:?}");
            }
            if let Some(e) = l.max_effort {
                let _ = writeln!(s, "max_effort = {e:?}");
            }
        }
        if let Some(m) = &joint.module {
            let _ = writeln!(s, "module = {}", quoted(m));
        }
    }
    for link in &model.links {
        let _ = writeln!(s, "\n[[link]]");
        let _ = writeln!(s, "name = {}", quoted(&link.name));
        let _ = writeln!(s, "mass = {:?}", link.mass);
        let _ = writeln!(s, "com = {}", v3(&link.com));
        let _ = writeln!(s, "inertia = {}", m3(&link.inertia));
    }
    if let Some(tool) = &model.tool {
        let _ = writeln!(s, "\n[tool]");
        let _ = writeln!(s, "xyz = {}", v3(&tool.translation));
        let _ = writeln!(s, "rotation = {}", m3(tool.rotation.matrix()));
    }
    if let Some(ft) = &model.ft_sensor {
        let _ = writeln!(s, "\n[ft_sensor]");
        let _ = writeln!(s, "model = {}", quoted(&ft.model));
        let _ = writeln!(
            s,
            "rotation_sensor_in_tool = {}",
            m3(ft.tool_from_sensor.rotation.matrix())
        );
        let _ = writeln!(s, "xyz = {}", v3(&ft.tool_from_sensor.translation));
        if let Some(k) = ft.stiffness {
            let _ = writeln!(
                s,
                "stiffness_diag = [{:?}, {:?}, {:?}, {:?}, {:?}, {:?}]",
                k[0], k[1], k[2], k[3], k[4], k[5]
            );
        }
        if let Some(c) = ft.capacity {
            let _ = writeln!(
                s,
                "capacity = {{ axial_n = {:?}, transverse_n = {:?}, torque_nm = {:?} }}",
                c.axial_force, c.transverse_force, c.torque
            );
        }
        if let Some(r) = ft.max_rate_hz {
            let _ = writeln!(s, "max_rate_hz = {r:?}");
        }
        if let Some(b) = ft.serial_baud {
            let _ = writeln!(s, "serial_baud = {b}");
        }
        if let Some(r) = ft.signal_to_noise {
            let _ = writeln!(s, "signal_to_noise = {r:?}");
        }
    }
    s
}

/// Identified joint friction, written beside an identified robot file (the robot format
/// has no friction, and its reader refuses unknown keys, so it cannot carry it).
///
/// The file (`IDENTIFIED.friction.toml` beside `IDENTIFIED.toml`):
///
/// ```toml
/// robot = "IDENTIFIED.toml"            # the robot file it belongs to
/// law = "exponential_drop"             # or "coulomb_viscous"
/// regularisation_rad_s = 0.05          # v_ε of the smooth sign tanh(q̇ / v_ε)
/// rate_s_per_rad = 2.0                 # c of the drop (exponential_drop only)
///
/// [[joint]]                            # one per joint, base to tip
/// name = "joint1"
/// coulomb_Nm = 0.3                     # F_c
/// viscous_Nm_s_per_rad = 0.5           # F_v
/// drop_Nm = 0.1                        # a (exponential_drop only)
/// ```
///
/// `F(q̇) = F_c sgn(q̇) + F_v q̇ − a sgn(q̇) (1 − e^{−c|q̇|})`: fmc-dynamics'
/// `FrictionLaw::CoulombViscous` or `FrictionLaw::ExponentialDrop` (breakaway `F_c`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointFrictionFile {
    /// The robot file the friction belongs to (as written in the file).
    pub robot: String,
    /// `"coulomb_viscous"` or `"exponential_drop"`.
    pub law: String,
    /// Regularisation speed `v_ε` of the smooth sign, rad/s.
    pub regularisation_rad_s: f64,
    /// Rate `c` of the drop, s/rad (`exponential_drop` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate_s_per_rad: Option<f64>,
    /// One entry per joint, base to tip.
    #[serde(rename = "joint")]
    pub joints: Vec<JointFrictionEntry>,
}

/// One joint's coefficients in a [`JointFrictionFile`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointFrictionEntry {
    /// The joint's name in the robot file.
    pub name: String,
    /// Coulomb (breakaway) level `F_c`, N·m.
    #[serde(rename = "coulomb_Nm")]
    pub coulomb_nm: f64,
    /// Viscous coefficient `F_v`, N·m·s/rad.
    #[serde(rename = "viscous_Nm_s_per_rad")]
    pub viscous_nm_s_per_rad: f64,
    /// Drop `a` of the eq. 5-29 form, N·m (`exponential_drop` only).
    #[serde(rename = "drop_Nm", default, skip_serializing_if = "Option::is_none")]
    pub drop_nm: Option<f64>,
}

impl JointFrictionFile {
    /// The file's TOML text, preceded by `header` as comment lines.
    pub fn to_toml(&self, header: &str) -> String {
        let mut s = String::new();
        for line in header.lines() {
            let _ = writeln!(s, "# {line}");
        }
        let _ = writeln!(s, "robot = {}", quoted(&self.robot));
        let _ = writeln!(s, "law = {}", quoted(&self.law));
        let _ = writeln!(s, "regularisation_rad_s = {:?}", self.regularisation_rad_s);
        if let Some(c) = self.rate_s_per_rad {
            let _ = writeln!(s, "rate_s_per_rad = {c:?}");
        }
        for j in &self.joints {
            let _ = writeln!(s, "\n[[joint]]");
            let _ = writeln!(s, "name = {}", quoted(&j.name));
            let _ = writeln!(s, "coulomb_Nm = {:?}", j.coulomb_nm);
            let _ = writeln!(s, "viscous_Nm_s_per_rad = {:?}", j.viscous_nm_s_per_rad);
            if let Some(a) = j.drop_nm {
                let _ = writeln!(s, "drop_Nm = {a:?}");
            }
        }
        s
    }

    /// Reads a friction file's text; `path` names it in errors.
    ///
    /// # Errors
    /// [`crate::IdentError::File`] naming the file, the line and the key of a syntax or
    /// schema error (an unknown key, a missing one), an unknown law, a rate missing for
    /// (or given without) `exponential_drop`, or a coefficient that fmc-dynamics refuses.
    pub fn from_toml_str(text: &str, path: &str) -> Result<JointFrictionFile, crate::IdentError> {
        let file_error = |message: String| crate::IdentError::File {
            path: path.to_string(),
            message,
        };
        let f: JointFrictionFile = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|sp| fmc_math::files::line_of(text, sp.start));
            let msg = e.message().trim().to_string();
            file_error(match line {
                Some(l) => format!("line {l}: {msg}"),
                None => msg,
            })
        })?;
        match (f.law.as_str(), f.rate_s_per_rad) {
            ("coulomb_viscous", None) | ("exponential_drop", Some(_)) => {}
            ("coulomb_viscous", Some(_)) => {
                return Err(file_error(
                    "key `rate_s_per_rad`: only an exponential_drop law has a rate".into(),
                ));
            }
            ("exponential_drop", None) => {
                return Err(file_error(
                    "key `rate_s_per_rad`: missing (the exponential_drop law needs it)".into(),
                ));
            }
            (other, _) => {
                return Err(file_error(format!(
                    "key `law`: `{other}` is not `coulomb_viscous` or `exponential_drop`"
                )));
            }
        }
        f.frictions()
            .map_err(|e| file_error(format!("key `joint`: {e}")))?;
        Ok(f)
    }

    /// The fmc-dynamics friction model of every joint.
    ///
    /// # Errors
    /// A message naming the joint when fmc-dynamics refuses a coefficient (negative, not
    /// finite) or a drop is missing or given against the law.
    pub fn frictions(&self) -> Result<Vec<fmc_dynamics::Friction>, String> {
        use fmc_dynamics::{Friction, FrictionLaw};
        self.joints
            .iter()
            .enumerate()
            .map(|(i, j)| {
                let law = match (self.rate_s_per_rad, j.drop_nm) {
                    (Some(rate), Some(drop)) => FrictionLaw::ExponentialDrop {
                        breakaway: j.coulomb_nm,
                        viscous: j.viscous_nm_s_per_rad,
                        drop,
                        rate,
                    },
                    (None, None) => FrictionLaw::CoulombViscous {
                        coulomb: j.coulomb_nm,
                        viscous: j.viscous_nm_s_per_rad,
                    },
                    (Some(_), None) => {
                        return Err(format!("joint {} ({}): no `drop_Nm`", i + 1, j.name));
                    }
                    (None, Some(_)) => {
                        return Err(format!(
                            "joint {} ({}): `drop_Nm` without an exponential_drop law",
                            i + 1,
                            j.name
                        ));
                    }
                };
                Friction::new(law)
                    .and_then(|f| f.with_regularisation(self.regularisation_rad_s))
                    .map_err(|e| format!("joint {} ({}): {e}", i + 1, j.name))
            })
            .collect()
    }
}
