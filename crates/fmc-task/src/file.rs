//! TOML task files (`fixtures/tasks/*.toml`). The file holds the thesis's units (mm, lbf,
//! mm/lbf) in keys that name them; [`Task`] holds SI.

use std::path::{Path, PathBuf};

use fmc_math::nalgebra::Vector3;
use fmc_math::units::{M_PER_MM, M_PER_N_PER_MM_PER_LBF, N_PER_LBF};
use serde::Deserialize;

use crate::error::TaskError;
use crate::phases::PhasePlan;
use crate::profile::Profile;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTask {
    name: String,
    #[serde(default)]
    description: String,
    robot: String,
    #[serde(default)]
    environment: Option<String>,
    rate_hz: f64,
    duration_s: f64,
    #[serde(default = "default_seed")]
    seed: u64,
    approach: RawApproach,
    #[serde(default)]
    transition: RawTransition,
    law: RawLaw,
    reference: Profile,
    #[serde(default)]
    retract: Option<RawRetract>,
}

fn default_seed() -> u64 {
    1
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawApproach {
    #[serde(default = "down")]
    direction: [f64; 3],
    speed_mm_per_s: f64,
    #[serde(default = "threshold")]
    contact_threshold_lbf: f64,
}

fn down() -> [f64; 3] {
    [0.0, 0.0, -1.0]
}

fn threshold() -> f64 {
    0.25
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawTransition {
    #[serde(default)]
    duration_s: f64,
    #[serde(default)]
    gain_scale: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
enum RawLaw {
    Pid {
        kp_mm_per_lbf: f64,
        kv_mm_per_lbf: f64,
        ki_mm_per_lbf: f64,
        #[serde(default)]
        dead_band_lbf: f64,
    },
    Compliant {
        kp_mm_per_lbf: f64,
        #[serde(default)]
        dead_band_lbf: f64,
    },
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRetract {
    after_contact_s: f64,
    distance_mm: f64,
    speed_mm_per_s: f64,
}

/// The force law of a task (gains in m/N per control cycle, SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LawSpec {
    /// Pure force PID (eq. 4-10).
    Pid {
        /// Proportional gain.
        kp: f64,
        /// Derivative gain (on the per-cycle force difference).
        kv: f64,
        /// Integral gain (on the per-cycle sum).
        ki: f64,
    },
    /// Compliant control (eq. 4-11).
    Compliant {
        /// Compliance gain.
        kp: f64,
    },
}

/// A contact task (SI).
#[derive(Debug, Clone, PartialEq)]
pub struct Task {
    /// Name.
    pub name: String,
    /// What it is.
    pub description: String,
    /// The robot file (resolved against the task file's folder).
    pub robot: PathBuf,
    /// The environment file, if any.
    pub environment: Option<PathBuf>,
    /// Control rate, Hz.
    pub rate_hz: f64,
    /// Length of the run, s.
    pub duration: f64,
    /// Noise seed.
    pub seed: u64,
    /// Unit approach direction (base frame).
    pub approach_direction: Vector3<f64>,
    /// Approach speed, m/s.
    pub approach_speed: f64,
    /// The phase machine's plan.
    pub plan: PhasePlan,
    /// Gain factor during the transition phase (impact damping), `(0, 1]`.
    pub transition_gain_scale: f64,
    /// The force law.
    pub law: LawSpec,
    /// Dead band on the force error, N.
    pub dead_band: f64,
    /// The force reference along the contact normal, N, as a function of the time since
    /// contact.
    pub reference: Profile,
    /// Retract speed, m/s.
    pub retract_speed: f64,
}

impl Task {
    /// The task with every force-law gain multiplied by `k` (the chapter-4 reproduction
    /// runs the thesis's gains under a second reading of their unit: mm/N per cycle instead
    /// of mm/lbf per cycle is `k = N_PER_LBF`).
    pub fn with_gains_scaled(&self, k: f64) -> Task {
        let mut t = self.clone();
        t.law = match t.law {
            LawSpec::Pid { kp, kv, ki } => LawSpec::Pid {
                kp: kp * k,
                kv: kv * k,
                ki: ki * k,
            },
            LawSpec::Compliant { kp } => LawSpec::Compliant { kp: kp * k },
        };
        t
    }

    /// Parses a task; relative paths are resolved against `base`.
    ///
    /// # Errors
    /// [`TaskError::Parse`] / [`TaskError::Invalid`].
    pub fn parse(text: &str, base: &Path) -> Result<Self, TaskError> {
        let raw: RawTask = toml::from_str(text).map_err(|e| TaskError::Parse(e.to_string()))?;
        let inv = |m: &str| Err(TaskError::Invalid(m.to_string()));
        if !(raw.rate_hz.is_finite() && (10.0..=1000.0).contains(&raw.rate_hz)) {
            return inv("rate_hz must be within 10..=1000");
        }
        if !(raw.duration_s.is_finite() && raw.duration_s > 0.0 && raw.duration_s <= 3600.0) {
            return inv("duration_s must be in (0, 3600]");
        }
        let d = Vector3::from(raw.approach.direction);
        if !d.iter().all(|x| x.is_finite()) || d.norm() < 1e-9 {
            return inv("approach.direction must be a non-zero vector");
        }
        let pos = |x: f64| x.is_finite() && x > 0.0;
        if !pos(raw.approach.speed_mm_per_s) || !pos(raw.approach.contact_threshold_lbf) {
            return inv("approach speed and contact threshold must be > 0");
        }
        let g = |x: f64, n: &str| {
            if x.is_finite() && x >= 0.0 {
                Ok(x * M_PER_N_PER_MM_PER_LBF)
            } else {
                Err(TaskError::Invalid(format!("{n} must be finite and >= 0")))
            }
        };
        let (law, db) = match raw.law {
            RawLaw::Pid {
                kp_mm_per_lbf,
                kv_mm_per_lbf,
                ki_mm_per_lbf,
                dead_band_lbf,
            } => (
                LawSpec::Pid {
                    kp: g(kp_mm_per_lbf, "kp")?,
                    kv: g(kv_mm_per_lbf, "kv")?,
                    ki: g(ki_mm_per_lbf, "ki")?,
                },
                dead_band_lbf,
            ),
            RawLaw::Compliant {
                kp_mm_per_lbf,
                dead_band_lbf,
            } => (
                LawSpec::Compliant {
                    kp: g(kp_mm_per_lbf, "kp")?,
                },
                dead_band_lbf,
            ),
        };
        if !(db.is_finite() && db >= 0.0) {
            return inv("dead_band_lbf must be >= 0");
        }
        raw.reference.validate().map_err(TaskError::Invalid)?;
        let scale = raw.transition.gain_scale.unwrap_or(1.0);
        let td = raw.transition.duration_s;
        if !(scale > 0.0 && scale <= 1.0 && td.is_finite() && td >= 0.0) {
            return inv("transition.gain_scale must be in (0, 1], duration_s >= 0");
        }
        let (contact_time, retract_distance, retract_speed) = match raw.retract {
            Some(r) => {
                if !(pos(r.after_contact_s) && pos(r.distance_mm) && pos(r.speed_mm_per_s)) {
                    return inv("retract values must be > 0");
                }
                (
                    r.after_contact_s,
                    r.distance_mm * M_PER_MM,
                    r.speed_mm_per_s * M_PER_MM,
                )
            }
            None => (f64::INFINITY, 0.0, 0.0),
        };
        let threshold = raw.approach.contact_threshold_lbf * N_PER_LBF;
        Ok(Self {
            name: raw.name,
            description: raw.description,
            robot: base.join(raw.robot),
            environment: raw.environment.map(|e| base.join(e)),
            rate_hz: raw.rate_hz,
            duration: raw.duration_s,
            seed: raw.seed,
            approach_direction: d.normalize(),
            approach_speed: raw.approach.speed_mm_per_s * M_PER_MM,
            plan: PhasePlan {
                contact_threshold: threshold,
                transition_time: raw.transition.duration_s,
                contact_time,
                retract_distance,
                loss_threshold: 0.2 * threshold,
            },
            transition_gain_scale: scale,
            law,
            dead_band: db * N_PER_LBF,
            reference: raw.reference.scaled(N_PER_LBF),
            retract_speed,
        })
    }

    /// Reads a task file.
    ///
    /// # Errors
    /// [`TaskError::Io`], [`TaskError::Parse`], [`TaskError::Invalid`] (each naming the file).
    pub fn load(path: &Path) -> Result<Self, TaskError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| TaskError::Io(format!("{}: {e}", path.display())))?;
        let base = path.parent().unwrap_or(Path::new("."));
        Self::parse(&text, base).map_err(|e| e.in_file(path))
    }
}

impl Profile {
    /// The profile with its values multiplied by `k` (the task file's lbf → N). The
    /// PCB-insertion profile is defined in N by eq. 4-15 and is not scaled.
    pub fn scaled(&self, k: f64) -> Profile {
        match *self {
            Self::Constant { value } => Self::Constant { value: value * k },
            Self::Step { at, before, after } => Self::Step {
                at,
                before: before * k,
                after: after * k,
            },
            Self::Trapezoid { peak, total } => Self::Trapezoid {
                peak: peak * k,
                total,
            },
            Self::RectifiedSine { amplitude, period } => Self::RectifiedSine {
                amplitude: amplitude * k,
                period,
            },
            Self::PcbInsertion => Self::PcbInsertion,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixture_tasks_load_in_si_and_unknown_keys_are_refused() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/tasks");
        let t = Task::load(&dir.join("force-regulation.toml")).unwrap();
        assert_eq!(t.rate_hz, 15.0);
        assert!((t.approach_speed - 2.25e-3).abs() < 1e-15);
        assert!((t.reference.value(0.0) - 5.0 * N_PER_LBF).abs() < 1e-12);
        assert!(t.robot.ends_with("robots/powercube.toml"));
        let t = Task::load(&dir.join("force-tracking.toml")).unwrap();
        assert!(matches!(t.reference, Profile::RectifiedSine { .. }));
        let bad = "name='x'\nrobot='r'\nrate_hz=15\nduration_s=1\nbogus=1\n[approach]\nspeed_mm_per_s=1\n[law]\nkind='compliant'\nkp_mm_per_lbf=0.01\n[reference]\nkind='constant'\nvalue=5\n";
        assert!(matches!(
            Task::parse(bad, Path::new(".")),
            Err(TaskError::Parse(_))
        ));
        let bad_rate = bad
            .replace("bogus=1\n", "")
            .replace("rate_hz=15", "rate_hz=5000");
        assert!(matches!(
            Task::parse(&bad_rate, Path::new(".")),
            Err(TaskError::Invalid(_))
        ));
    }
}
