//! Contact environments: elastic planes with the series stiffness of eq. 3-9, normal
//! damping and Coulomb friction along the surface; presets and TOML files.

use std::path::Path;

use fmc_math::nalgebra::{Unit, Vector3};
use serde::Deserialize;

use crate::error::SimError;

/// The net interaction stiffness of sensor, tool and environment in series (eq. 3-9):
/// `1/K_eff = 1/K_sensor + 1/K_tool + 1/K_env`. An infinite stiffness drops out.
pub fn series_stiffness(k_sensor: f64, k_tool: f64, k_env: f64) -> f64 {
    let inv = |k: f64| if k.is_infinite() { 0.0 } else { 1.0 / k };
    1.0 / (inv(k_sensor) + inv(k_tool) + inv(k_env))
}

/// The compliant surface of the thesis (a weighing scale): 4391 N/m, the value of
/// eq. 4-13 (section 3.1.3 quotes "approximately 25 lb/in" = 4378 N/m).
pub const COMPLIANT_SCALE_N_PER_M: f64 = 4391.0;

/// The stiff surface (cork damper pad with hard rubber lining): the thesis gives no
/// number. fmc takes 1.0e5 N/m (≈ 571 lbf/in, 23x the scale), a documented choice: a
/// few-mm-thick cork/rubber pad under a ~1 cm² tool tip lies in the 1e4..1e6 N/m range,
/// and at this value the thesis's 10-15 Hz pure force loop with gain 0.1 mm/lbf per cycle
/// reaches a per-cycle loop gain above 2 — the unstable, impulsive contact the thesis
/// reports (section 4.3.2).
pub const CORK_PAD_N_PER_M: f64 = 1.0e5;

/// An elastic plane. The normal points out of the surface (into free space); the tool
/// penetrates when it is on the inner side.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactPlane {
    /// A point on the undeformed surface, m (base frame).
    pub point: Vector3<f64>,
    /// Outward unit normal.
    pub normal: Unit<Vector3<f64>>,
    /// Effective (series) stiffness, N/m.
    pub stiffness: f64,
    /// Normal damping, N·s/m (only while in contact, never pulling).
    pub damping: f64,
    /// Coulomb friction coefficient along the surface.
    pub friction: f64,
}

impl ContactPlane {
    /// A plane with the given effective stiffness, damping and friction.
    ///
    /// # Errors
    /// [`SimError::Invalid`] for a zero normal or negative/non-finite values.
    pub fn new(
        point: Vector3<f64>,
        normal: Vector3<f64>,
        stiffness: f64,
        damping: f64,
        friction: f64,
    ) -> Result<Self, SimError> {
        let ok = |x: f64| x.is_finite() && x >= 0.0;
        if !(point.iter().all(|x| x.is_finite()) && normal.iter().all(|x| x.is_finite()))
            || normal.norm() < 1e-12
        {
            return Err(SimError::Invalid {
                setting: "plane point and normal",
                requirement: "finite, with a non-zero normal",
            });
        }
        if !(ok(stiffness) && stiffness > 0.0 && ok(damping) && ok(friction)) {
            return Err(SimError::Invalid {
                setting: "plane stiffness, damping and friction",
                requirement: "finite, stiffness > 0, damping and friction >= 0",
            });
        }
        Ok(Self {
            point,
            normal: Unit::new_normalize(normal),
            stiffness,
            damping,
            friction,
        })
    }

    /// Penetration depth of point `p` (m, `> 0` in contact).
    pub fn penetration(&self, p: &Vector3<f64>) -> f64 {
        -(p - self.point).dot(&self.normal)
    }

    /// The force the surface applies to a tool tip at `p` moving at `v` (base frame, N):
    /// normal `max(0, k δ − c v_n)` along the normal, Coulomb friction `μ F_n` against the
    /// tangential velocity (smoothed below 1 mm/s).
    pub fn force(&self, p: &Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
        let d = self.penetration(p);
        if d <= 0.0 {
            return Vector3::zeros();
        }
        let n = self.normal.into_inner();
        let vn = v.dot(&n);
        let fn_ = (self.stiffness * d - self.damping * vn).max(0.0);
        let vt = v - n * vn;
        let speed = vt.norm();
        let ft = if speed > 1e-12 {
            -vt / speed * self.friction * fn_ * (speed / 1e-3).tanh()
        } else {
            Vector3::zeros()
        };
        n * fn_ + ft
    }
}

/// One plane of an environment file (SI).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlaneSpec {
    /// A point on the surface, m (base frame).
    pub point: [f64; 3],
    /// Outward normal (any length).
    pub normal: [f64; 3],
    /// The environment's own stiffness, N/m.
    pub stiffness_n_per_m: f64,
    /// The tool's stiffness, N/m (absent: rigid).
    #[serde(default)]
    pub tool_stiffness_n_per_m: Option<f64>,
    /// Normal damping, N·s/m.
    #[serde(default)]
    pub damping_n_s_per_m: f64,
    /// Coulomb friction coefficient.
    #[serde(default)]
    pub friction: f64,
}

/// A hand push of an environment file (section 4.2: the operator's hand on the tool): a
/// force (N, base frame, at the tool point) that rises over `ramp_s` with a raised cosine,
/// holds, and falls over `ramp_s`, from `start_s` for `duration_s` (both counted from the
/// start of the task run, not of the simulation, so that the bias before a run is taken
/// without it).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HandSpec {
    /// The force at full push, N, base frame.
    pub force_n: [f64; 3],
    /// When the push begins, s from the start of the run.
    pub start_s: f64,
    /// How long it lasts, ramps included, s.
    pub duration_s: f64,
    /// Rise and fall time, s (default 0.25).
    #[serde(default = "default_ramp")]
    pub ramp_s: f64,
}

fn default_ramp() -> f64 {
    0.25
}

impl HandSpec {
    /// The push's force at `t` s from the start of the run, N.
    pub fn force(&self, t: f64) -> Vector3<f64> {
        let tau = t - self.start_s;
        if !(0.0..=self.duration_s).contains(&tau) {
            return Vector3::zeros();
        }
        let r = self.ramp_s.min(0.5 * self.duration_s);
        let edge = tau.min(self.duration_s - tau);
        let k = if r > 0.0 && edge < r {
            0.5 - 0.5 * (core::f64::consts::PI * edge / r).cos()
        } else {
            1.0
        };
        Vector3::from(self.force_n) * k
    }

    fn check(&self) -> Result<(), SimError> {
        let ok = self.force_n.iter().all(|x| x.is_finite())
            && self.start_s.is_finite()
            && self.start_s >= 0.0
            && self.duration_s.is_finite()
            && self.duration_s > 0.0
            && self.ramp_s.is_finite()
            && self.ramp_s >= 0.0;
        if ok {
            Ok(())
        } else {
            Err(SimError::Invalid {
                setting: "hand",
                requirement: "force_n finite, start_s >= 0, duration_s > 0, ramp_s >= 0",
            })
        }
    }
}

/// The hand pushes of an environment as the world's [`crate::ExternalForce`], timed from
/// `origin` (the world time at which the run began).
#[derive(Debug, Clone)]
pub struct HandPushes {
    pushes: Vec<HandSpec>,
    origin: f64,
}

impl HandPushes {
    /// The pushes, timed from world time `origin`, s.
    ///
    /// # Errors
    /// [`SimError::Invalid`] for a push with a non-finite force or a bad time.
    pub fn new(pushes: Vec<HandSpec>, origin: f64) -> Result<Self, SimError> {
        for p in &pushes {
            p.check()?;
        }
        Ok(Self { pushes, origin })
    }
}

impl crate::ExternalForce for HandPushes {
    fn wrench(&mut self, t: f64, _pose: &fmc_math::Pose) -> fmc_math::nalgebra::Vector6<f64> {
        let f: Vector3<f64> = self.pushes.iter().map(|p| p.force(t - self.origin)).sum();
        fmc_math::nalgebra::Vector6::new(f.x, f.y, f.z, 0.0, 0.0, 0.0)
    }
}

/// An environment file (`fixtures/environments/*.toml`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentFile {
    /// Name.
    pub name: String,
    /// What it models.
    #[serde(default)]
    pub description: String,
    /// Surfaces.
    #[serde(default)]
    pub plane: Vec<PlaneSpec>,
    /// Hand pushes on the tool during a run.
    #[serde(default)]
    pub hand: Vec<HandSpec>,
}

impl EnvironmentFile {
    /// Parses TOML text.
    ///
    /// # Errors
    /// [`SimError::Parse`] (with the line and column) for malformed TOML or an unknown
    /// key, [`SimError::Invalid`] for a bad hand push.
    pub fn parse(text: &str) -> Result<Self, SimError> {
        let e: Self = toml::from_str(text).map_err(|e| SimError::toml(text, &e))?;
        for h in &e.hand {
            h.check()?;
        }
        Ok(e)
    }

    /// The largest environment file [`EnvironmentFile::load`] reads: 1 MiB.
    pub const MAX_FILE_BYTES: u64 = 1024 * 1024;

    /// Reads a file (at most [`EnvironmentFile::MAX_FILE_BYTES`]).
    ///
    /// # Errors
    /// [`SimError::Io`] with the path and the I/O error (also for a file over the limit,
    /// naming it); [`SimError::InFile`] with the path around an error of
    /// [`EnvironmentFile::parse`].
    pub fn load(path: &Path) -> Result<Self, SimError> {
        // The one bounded reader: at most MAX_FILE_BYTES; the error names the limit.
        let text =
            fmc_math::files::read_to_string_bounded(path, Self::MAX_FILE_BYTES).map_err(|e| {
                SimError::Io {
                    path: path.to_path_buf(),
                    source: std::sync::Arc::new(e),
                }
            })?;
        Self::parse(&text).map_err(|e| SimError::InFile {
            path: path.to_path_buf(),
            source: Box::new(e),
        })
    }

    /// The planes, each with the series stiffness of eq. 3-9 given the sensor's axial
    /// stiffness (N/m; `f64::INFINITY` for a rigid sensor).
    ///
    /// # Errors
    /// [`SimError::Invalid`].
    pub fn planes(&self, k_sensor: f64) -> Result<Vec<ContactPlane>, SimError> {
        self.plane
            .iter()
            .map(|p| {
                let k = series_stiffness(
                    k_sensor,
                    p.tool_stiffness_n_per_m.unwrap_or(f64::INFINITY),
                    p.stiffness_n_per_m,
                );
                ContactPlane::new(
                    Vector3::from(p.point),
                    Vector3::from(p.normal),
                    k,
                    p.damping_n_s_per_m,
                    p.friction,
                )
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hand_push_ramps_up_holds_and_releases() {
        let h = HandSpec {
            force_n: [10.0, 0.0, -4.0],
            start_s: 1.0,
            duration_s: 2.0,
            ramp_s: 0.5,
        };
        assert_eq!(h.force(0.99), Vector3::zeros());
        assert!((h.force(1.25) - Vector3::new(5.0, 0.0, -2.0)).norm() < 1e-12);
        assert_eq!(h.force(2.0), Vector3::new(10.0, 0.0, -4.0));
        assert!((h.force(2.75) - Vector3::new(5.0, 0.0, -2.0)).norm() < 1e-12);
        assert_eq!(h.force(3.01), Vector3::zeros());
        let mut p = HandPushes::new(vec![h], 100.0).unwrap();
        use crate::ExternalForce;
        assert_eq!(p.wrench(102.0, &fmc_math::Pose::IDENTITY)[0], 10.0);
        let bad = "name='x'\n[[hand]]\nforce_n=[1,0,0]\nstart_s=0\nduration_s=0\n";
        assert!(EnvironmentFile::parse(bad).is_err());
    }

    #[test]
    fn series_stiffness_is_eq_3_9() {
        let k = series_stiffness(1.75127e7, f64::INFINITY, COMPLIANT_SCALE_N_PER_M);
        assert!((k - 1.0 / (1.0 / 1.75127e7 + 1.0 / 4391.0)).abs() < 1e-9);
        assert!(k < 4391.0 && k > 4389.0);
        assert!((series_stiffness(2.0, 2.0, f64::INFINITY) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn plane_force_is_elastic_damped_and_has_friction() {
        let p = ContactPlane::new(Vector3::zeros(), Vector3::z(), 1000.0, 10.0, 0.5).unwrap();
        assert_eq!(
            p.force(&Vector3::new(0.0, 0.0, 0.01), &Vector3::zeros()),
            Vector3::zeros()
        );
        let f = p.force(&Vector3::new(0.0, 0.0, -0.002), &Vector3::zeros());
        assert!((f.z - 2.0).abs() < 1e-12);
        let f = p.force(
            &Vector3::new(0.0, 0.0, -0.002),
            &Vector3::new(0.1, 0.0, -0.01),
        );
        assert!((f.z - 2.1).abs() < 1e-12);
        assert!((f.x + 0.5 * 2.1).abs() < 1e-6);
        assert!(ContactPlane::new(Vector3::zeros(), Vector3::zeros(), 1.0, 0.0, 0.0).is_err());
    }

    #[test]
    fn environment_files_parse_and_refuse_unknown_keys() {
        for name in ["compliant-scale", "cork-pad"] {
            let path = Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../fixtures/environments")
                .join(format!("{name}.toml"));
            let env = EnvironmentFile::load(&path).unwrap();
            assert_eq!(env.name, name);
            assert_eq!(env.planes(1.75127e7).unwrap().len(), 1);
        }
        let e = EnvironmentFile::parse("name = \"x\"\nbogus = 1\n").unwrap_err();
        assert!(
            matches!(
                e,
                SimError::Parse {
                    line: 2,
                    column: 1,
                    ..
                }
            ),
            "{e:?}"
        );
        let missing = Path::new("no-such-environment.toml");
        let e = EnvironmentFile::load(missing).unwrap_err();
        assert!(
            matches!(&e, SimError::Io { path, source }
                if path == missing && source.kind() == std::io::ErrorKind::NotFound),
            "{e:?}"
        );
        assert_eq!(e.path(), Some(missing));
    }
}
