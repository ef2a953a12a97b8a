//! Inertia by trifilar pendulum and centre of mass by knife edge (thesis section
//! 3.1.1.2, appendix B, appendix D).
//!
//! **Formula.** Three equal strings of length `L`, attached at radius `r` from the centre
//! on both plates (vertical at rest); a total mass `M` (plate and object, the object's
//! centre of mass on the plate's axis) twisting by a small angle `φ` rises by
//! `r² φ² / (2L)`, so the restoring torque is `M g r² φ / L` and the period of the
//! torsional oscillation is `T = 2π √(J L / (M g r²))`, i.e.
//!
//! `J = M g r² T² / (4 π² L)`                      (Crede 1948, the thesis's reference)
//!
//! valid for small amplitudes (the thesis: below 5°, so sin φ ≈ φ). The object's inertia
//! is `J − J_plate`. `J ∝ T²` (eq. 3-4), so a period known to `ΔT` gives
//! `ΔJ/J = 2 ΔT/T` (eq. 3-5); with the other measured quantities, in quadrature,
//! `ΔJ/J = √((2ΔT/T)² + (2Δr/r)² + (ΔL/L)² + (ΔM/M)²)`.
//!
//! **Correction (appendix D).** The thesis compared standard shapes with their calculated
//! inertias and fitted the error against the ratio `x = J_measured / J_plate`; the error
//! grew as `x` fell. [`InertiaCorrection`] fits `e(x) = a + b/x` by least squares — `a`
//! is a proportional error (string radius, length), `b/x` an additive one (the plate's
//! inertia subtracted being off by `b · J_plate`) — and corrects `J = J_measured /
//! (1 + e(x))`.

use std::path::Path;

use fmc_math::units::STANDARD_GRAVITY;
use serde::{Deserialize, Serialize};

use crate::error::{IdentError, non_negative, positive};

/// A trifilar pendulum (SI), e.g. appendix B's (`fixtures/ident/trifilar-appendix-b.toml`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrifilarPendulum {
    /// String length `L`, m.
    pub string_length_m: f64,
    /// Radius `r` of the string attachments from the plate's centre, m.
    pub string_radius_m: f64,
    /// Bottom plate mass, kg.
    pub plate_mass_kg: f64,
    /// The bottom plate's inertia about the axis, subtracted from each measurement and the
    /// reference of appendix D's ratio, kg·m².
    pub plate_inertia_kgm2: f64,
    /// Resolution of the period reading, s (the thesis: one decimal place, 0.1 s).
    pub period_resolution_s: f64,
    /// Uncertainty of `L`, m.
    #[serde(default)]
    pub string_length_uncertainty_m: f64,
    /// Uncertainty of `r`, m.
    #[serde(default)]
    pub string_radius_uncertainty_m: f64,
    /// Uncertainty of each mass, kg.
    #[serde(default)]
    pub mass_uncertainty_kg: f64,
}

/// One inertia measurement.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrifilarResult {
    /// Inertia of plate and object, kg·m².
    pub total_kgm2: f64,
    /// The object's inertia (total − plate), uncorrected, kg·m².
    pub object_kgm2: f64,
    /// The object's inertia after the appendix-D correction (= `object_kgm2` without one).
    pub corrected_kgm2: f64,
    /// Appendix D's ratio `x = object / plate`.
    pub inertia_ratio: f64,
    /// `2ΔT/T` (eq. 3-5), with `ΔT` half the period resolution over the cycles timed.
    pub period_term: f64,
    /// Relative uncertainty of the total, all terms in quadrature.
    pub total_relative_uncertainty: f64,
    /// Absolute uncertainty of the object's inertia, kg·m².
    pub object_uncertainty_kgm2: f64,
}

impl TrifilarPendulum {
    /// Checks every field.
    ///
    /// # Errors
    /// [`IdentError::InvalidValue`].
    pub fn validated(self) -> Result<Self, IdentError> {
        positive("string_length_m", self.string_length_m)?;
        positive("string_radius_m", self.string_radius_m)?;
        positive("plate_mass_kg", self.plate_mass_kg)?;
        non_negative("plate_inertia_kgm2", self.plate_inertia_kgm2)?;
        non_negative("period_resolution_s", self.period_resolution_s)?;
        non_negative(
            "string_length_uncertainty_m",
            self.string_length_uncertainty_m,
        )?;
        non_negative(
            "string_radius_uncertainty_m",
            self.string_radius_uncertainty_m,
        )?;
        non_negative("mass_uncertainty_kg", self.mass_uncertainty_kg)?;
        Ok(self)
    }

    /// Reads a pendulum file (TOML with the field names of this struct).
    ///
    /// # Errors
    /// [`IdentError::File`], [`IdentError::InvalidValue`].
    pub fn load(path: &Path) -> Result<Self, IdentError> {
        let text = std::fs::read_to_string(path).map_err(|e| file_err(path, e))?;
        let p: Self = toml::from_str(&text).map_err(|e| file_err(path, e))?;
        p.validated()
    }

    /// `M g r² T² / (4π² L)` for total suspended mass `M` and period `T`, kg·m².
    pub fn inertia_of(&self, total_mass_kg: f64, period_s: f64) -> f64 {
        total_mass_kg * STANDARD_GRAVITY * self.string_radius_m.powi(2) * period_s.powi(2)
            / (4.0 * std::f64::consts::PI.powi(2) * self.string_length_m)
    }

    /// The period the pendulum would show with total mass `M` and total inertia `J`, s.
    pub fn period_of(&self, total_mass_kg: f64, total_inertia: f64) -> f64 {
        2.0 * std::f64::consts::PI
            * (total_inertia * self.string_length_m
                / (total_mass_kg * STANDARD_GRAVITY * self.string_radius_m.powi(2)))
            .sqrt()
    }

    /// The bottom plate's inertia from its own period (empty plate), kg·m².
    pub fn plate_inertia_from_period(&self, period_s: f64) -> f64 {
        self.inertia_of(self.plate_mass_kg, period_s)
    }

    /// The inertia of an object of `mass_kg` on the plate whose period, timed over
    /// `cycles` oscillations, is `period_s`; corrected by `correction` if given.
    ///
    /// # Errors
    /// [`IdentError::InvalidValue`] for a non-positive mass, period or cycle count.
    pub fn measure(
        &self,
        mass_kg: f64,
        period_s: f64,
        cycles: u32,
        correction: Option<&InertiaCorrection>,
    ) -> Result<TrifilarResult, IdentError> {
        let m = positive("mass_kg", mass_kg)?;
        let t = positive("period_s", period_s)?;
        positive("cycles", f64::from(cycles))?;
        let total_mass = self.plate_mass_kg + m;
        let total = self.inertia_of(total_mass, t);
        let object = total - self.plate_inertia_kgm2;
        let dt = self.period_resolution_s / 2.0 / f64::from(cycles);
        let period_term = 2.0 * dt / t;
        let rel = (period_term.powi(2)
            + (2.0 * self.string_radius_uncertainty_m / self.string_radius_m).powi(2)
            + (self.string_length_uncertainty_m / self.string_length_m).powi(2)
            + (self.mass_uncertainty_kg * 2.0 / total_mass).powi(2))
        .sqrt();
        let ratio = if self.plate_inertia_kgm2 > 0.0 {
            object / self.plate_inertia_kgm2
        } else {
            f64::INFINITY
        };
        let corrected = match correction {
            Some(c) => c.correct(object, ratio),
            None => object,
        };
        Ok(TrifilarResult {
            total_kgm2: total,
            object_kgm2: object,
            corrected_kgm2: corrected,
            inertia_ratio: ratio,
            period_term,
            total_relative_uncertainty: rel,
            // The plate's inertia is taken as known; its own error is what the appendix-D
            // correction absorbs.
            object_uncertainty_kgm2: rel * total * (corrected / object).abs(),
        })
    }
}

/// A standard shape of a calibration run, with its calculated inertia about the
/// pendulum's axis (its symmetry axis, vertical, through its centre of mass).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "lowercase")]
pub enum Shape {
    /// Solid cylinder or disc about its axis: `m r² / 2`.
    Cylinder {
        /// Radius, m.
        radius_m: f64,
    },
    /// Tube about its axis: `m (r_o² + r_i²) / 2`.
    Tube {
        /// Outer radius, m.
        outer_radius_m: f64,
        /// Inner radius, m.
        inner_radius_m: f64,
    },
    /// Rectangular plate lying flat, about its normal: `m (a² + b²) / 12`.
    Plate {
        /// Side a, m.
        length_m: f64,
        /// Side b, m.
        width_m: f64,
    },
}

impl Shape {
    /// The calculated inertia of `mass_kg` of this shape, kg·m².
    pub fn inertia(&self, mass_kg: f64) -> f64 {
        match *self {
            Shape::Cylinder { radius_m } => mass_kg * radius_m.powi(2) / 2.0,
            Shape::Tube {
                outer_radius_m,
                inner_radius_m,
            } => mass_kg * (outer_radius_m.powi(2) + inner_radius_m.powi(2)) / 2.0,
            Shape::Plate { length_m, width_m } => {
                mass_kg * (length_m.powi(2) + width_m.powi(2)) / 12.0
            }
        }
    }
}

/// One calibration run on a standard shape (a `[[run]]` of a calibration file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationRun {
    /// What was measured.
    pub name: String,
    /// Its shape and dimensions.
    #[serde(flatten)]
    pub shape: Shape,
    /// Its mass, kg.
    pub mass_kg: f64,
    /// The measured period, s.
    pub period_s: f64,
    /// Oscillations timed for that period (default 1).
    #[serde(default = "one")]
    pub cycles: u32,
}

fn one() -> u32 {
    1
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CalibrationFile {
    run: Vec<CalibrationRun>,
}

/// Appendix D's error correction `e(x) = a + b/x`, `x` = measured object inertia / plate
/// inertia, `e = J_measured / J_calculated − 1`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct InertiaCorrection {
    /// Proportional error.
    pub a: f64,
    /// Additive error, in units of the plate's inertia.
    pub b: f64,
    /// RMS of the fitted errors' residuals.
    pub rms_residual: f64,
    /// Runs used.
    pub runs: usize,
}

impl InertiaCorrection {
    /// The error at ratio `x`.
    pub fn error_at(&self, x: f64) -> f64 {
        self.a + self.b / x
    }

    /// `measured / (1 + e(x))`.
    pub fn correct(&self, measured: f64, x: f64) -> f64 {
        measured / (1.0 + self.error_at(x))
    }

    /// Least-squares fit of `e(x) = a + b/x` to calibration runs on `pendulum`; returns
    /// the correction and each run's `(x, e)`.
    ///
    /// # Errors
    /// [`IdentError::Fit`] with fewer than 3 runs or a singular fit;
    /// [`IdentError::InvalidValue`] for a bad run.
    pub fn fit(
        pendulum: &TrifilarPendulum,
        runs: &[CalibrationRun],
    ) -> Result<(Self, Vec<(f64, f64)>), IdentError> {
        if runs.len() < 3 {
            return Err(IdentError::Fit("at least 3 calibration runs are needed"));
        }
        let mut pts = Vec::with_capacity(runs.len());
        for r in runs {
            let m = pendulum.measure(r.mass_kg, r.period_s, r.cycles, None)?;
            let calc = positive("calculated inertia", r.shape.inertia(r.mass_kg))?;
            pts.push((m.inertia_ratio, m.object_kgm2 / calc - 1.0));
        }
        // Normal equations of e = a + b u, u = 1/x.
        let n = pts.len() as f64;
        let (mut su, mut suu, mut se, mut sue) = (0.0, 0.0, 0.0, 0.0);
        for &(x, e) in &pts {
            let u = 1.0 / x;
            su += u;
            suu += u * u;
            se += e;
            sue += u * e;
        }
        let det = n * suu - su * su;
        if det.is_nan() || det.abs() <= 1e-12 * n * suu {
            return Err(IdentError::Fit("the runs' inertia ratios do not spread"));
        }
        let b = (n * sue - su * se) / det;
        let a = (se - b * su) / n;
        let ssr: f64 = pts.iter().map(|&(x, e)| (e - a - b / x).powi(2)).sum();
        Ok((
            Self {
                a,
                b,
                rms_residual: (ssr / n).sqrt(),
                runs: pts.len(),
            },
            pts,
        ))
    }

    /// Reads a calibration file: `[[run]]` tables with `name`, `shape` (`cylinder` with
    /// `radius_m`; `tube` with `outer_radius_m`, `inner_radius_m`; `plate` with `length_m`,
    /// `width_m`), `mass_kg`, `period_s` and optionally `cycles`.
    ///
    /// # Errors
    /// [`IdentError::File`].
    pub fn load_runs(path: &Path) -> Result<Vec<CalibrationRun>, IdentError> {
        let text = std::fs::read_to_string(path).map_err(|e| file_err(path, e))?;
        let f: CalibrationFile = toml::from_str(&text).map_err(|e| file_err(path, e))?;
        Ok(f.run)
    }
}

/// Knife-edge balance points along the module's three principal axes (thesis 3.1.1.2.1):
/// the centre of mass is where the module balances on each axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct KnifeEdge {
    /// Centre of mass (mean balance point per axis, from the chosen reference face), m.
    pub com_m: [f64; 3],
    /// Standard error of each mean, m (0 with one trial).
    pub standard_error_m: [f64; 3],
    /// Trials per axis.
    pub trials: usize,
}

/// The centre of mass from repeated balance points `trials[k] = [x, y, z]` (m).
///
/// # Errors
/// [`IdentError::Fit`] with no trial; [`IdentError::InvalidValue`] for a non-finite one.
pub fn knife_edge_com(trials: &[[f64; 3]]) -> Result<KnifeEdge, IdentError> {
    if trials.is_empty() {
        return Err(IdentError::Fit("no balance point"));
    }
    for t in trials {
        for &v in t {
            if !v.is_finite() {
                return Err(IdentError::InvalidValue {
                    what: "balance point",
                    value: v,
                    reason: "must be finite",
                });
            }
        }
    }
    let n = trials.len() as f64;
    let mut com = [0.0; 3];
    let mut se = [0.0; 3];
    for a in 0..3 {
        com[a] = trials.iter().map(|t| t[a]).sum::<f64>() / n;
        if trials.len() > 1 {
            let var = trials.iter().map(|t| (t[a] - com[a]).powi(2)).sum::<f64>() / (n - 1.0);
            se[a] = (var / n).sqrt();
        }
    }
    Ok(KnifeEdge {
        com_m: com,
        standard_error_m: se,
        trials: trials.len(),
    })
}

fn file_err(path: &Path, e: impl std::fmt::Display) -> IdentError {
    IdentError::File {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}
