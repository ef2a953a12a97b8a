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
//! is `J − J_plate`.
//!
//! **Uncertainty.** `J ∝ T²` (eq. 3-4), so a period known to `ΔT` gives `ΔJ/J = 2 ΔT/T`
//! (eq. 3-5); `r` enters squared and `M` and `L` linearly, so with the other measured
//! quantities, in quadrature,
//!
//! `ΔJ/J = √((2ΔT/T)² + (2Δr/r)² + (ΔL/L)² + (ΔM/M)²)`,  `ΔM = √2 Δm`
//!
//! (`M` is the plate's and the object's weighings, each to `Δm`; `ΔT` is half the
//! reading's resolution over the cycles timed). The object's uncertainty adds the plate
//! inertia's in quadrature: the file's `plate_inertia_uncertainty_kgm2`, or, for a plate
//! timed on the same pendulum ([`TrifilarPendulum::with_plate_period`]), the exact
//! propagation through `J_obj = g r² (M T² − m_p T₀²) / (4π² L)` (the `r` and `L` terms
//! then scale the object's inertia, not the total, and the plate's mass enters both
//! terms). A corrected inertia adds the correction's own uncertainty at its ratio,
//! relative to `1 + e(x)`: the calibration residuals' standard deviation and the fitted
//! `a`, `b`'s covariance ([`InertiaCorrection::error_sd_at`]).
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
    /// Uncertainty of `plate_inertia_kgm2`, kg·m² (a calculated or separately measured
    /// plate inertia; replaced by the period's when the plate is timed).
    #[serde(default)]
    pub plate_inertia_uncertainty_kgm2: f64,
    /// The empty plate timed on this pendulum (`[plate_period]`: `period_s`, `cycles`):
    /// when given, the plate inertia is the one this period gives, and its uncertainty
    /// follows from it ([`TrifilarPendulum::with_plate_period`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plate_period: Option<PlatePeriod>,
}

/// The empty plate's period, timed over `cycles` oscillations.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlatePeriod {
    /// The period, s.
    pub period_s: f64,
    /// Oscillations timed (default 1).
    #[serde(default = "one")]
    pub cycles: u32,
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
    /// The plate inertia's uncertainty, kg·m² (as subtracted).
    pub plate_uncertainty_kgm2: f64,
    /// The uncorrected object inertia's uncertainty (total, plate), kg·m².
    pub raw_object_uncertainty_kgm2: f64,
    /// The correction's relative uncertainty at this ratio, `σ_e(x) / (1 + e(x))` (0
    /// without a correction).
    pub correction_term: f64,
    /// Uncertainty of the object's (corrected) inertia, kg·m²: the raw object's and the
    /// correction's in quadrature.
    pub object_uncertainty_kgm2: f64,
    /// `object_uncertainty_kgm2 / corrected_kgm2`.
    pub object_relative_uncertainty: f64,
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
        non_negative(
            "plate_inertia_uncertainty_kgm2",
            self.plate_inertia_uncertainty_kgm2,
        )?;
        match self.plate_period {
            Some(p) => self.with_plate_period(p.period_s, p.cycles),
            None => Ok(self),
        }
    }

    /// The same pendulum with the plate inertia from the empty plate's period `period_s`
    /// timed over `cycles` oscillations (`J_plate = m_p g r² T₀² / (4π² L)`), and its
    /// uncertainty propagated with the object's (see the module docs).
    ///
    /// # Errors
    /// [`IdentError::InvalidValue`] for a non-positive period or cycle count.
    pub fn with_plate_period(mut self, period_s: f64, cycles: u32) -> Result<Self, IdentError> {
        let t0 = positive("plate period_s", period_s)?;
        positive("plate cycles", f64::from(cycles))?;
        self.plate_inertia_kgm2 = self.inertia_of(self.plate_mass_kg, t0);
        self.plate_period = Some(PlatePeriod {
            period_s: t0,
            cycles,
        });
        // The plate's own terms (its period and its mass); the r and L terms are shared
        // with the loaded measurement and enter there.
        let dt0 = self.period_resolution_s / 2.0 / f64::from(cycles);
        self.plate_inertia_uncertainty_kgm2 = self.plate_inertia_kgm2
            * ((2.0 * dt0 / t0).powi(2) + (self.mass_uncertainty_kg / self.plate_mass_kg).powi(2))
                .sqrt();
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
        let jp = self.plate_inertia_kgm2;
        let object = total - jp;
        let dt = self.period_resolution_s / 2.0 / f64::from(cycles);
        let period_term = 2.0 * dt / t;
        let radius_term = 2.0 * self.string_radius_uncertainty_m / self.string_radius_m;
        let length_term = self.string_length_uncertainty_m / self.string_length_m;
        let dm = self.mass_uncertainty_kg;
        // Two weighings (plate, object) in M: ΔM = √2 Δm; J ∝ M, so ΔJ/J gets ΔM/M.
        let mass_term = std::f64::consts::SQRT_2 * dm / total_mass;
        let rel =
            (period_term.powi(2) + radius_term.powi(2) + length_term.powi(2) + mass_term.powi(2))
                .sqrt();
        let dp = self.plate_inertia_uncertainty_kgm2;
        let raw_var = match self.plate_period {
            Some(pp) => {
                // J_obj = c (M T² − m_p T₀²), c = g r² / (4π² L): the r and L terms scale
                // the object; m_p enters both terms, the object's mass the first.
                let dt0 = self.period_resolution_s / 2.0 / f64::from(pp.cycles);
                let dj_dmp = total / total_mass - jp / self.plate_mass_kg;
                (total * period_term).powi(2)
                    + (jp * 2.0 * dt0 / pp.period_s).powi(2)
                    + (object * radius_term).powi(2)
                    + (object * length_term).powi(2)
                    + (dj_dmp * dm).powi(2)
                    + (total / total_mass * dm).powi(2)
            }
            None => (total * rel).powi(2) + dp.powi(2),
        };
        let raw_sd = raw_var.sqrt();
        let ratio = if jp > 0.0 { object / jp } else { f64::INFINITY };
        let (corrected, correction_term) = match correction {
            Some(c) => (
                c.correct(object, ratio),
                c.error_sd_at(ratio) / (1.0 + c.error_at(ratio)).abs(),
            ),
            None => (object, 0.0),
        };
        let object_rel = ((raw_sd / object).powi(2) + correction_term.powi(2)).sqrt();
        let object_sd = object_rel * corrected.abs();
        Ok(TrifilarResult {
            total_kgm2: total,
            object_kgm2: object,
            corrected_kgm2: corrected,
            inertia_ratio: ratio,
            period_term,
            total_relative_uncertainty: rel,
            plate_uncertainty_kgm2: dp,
            raw_object_uncertainty_kgm2: raw_sd,
            correction_term,
            object_uncertainty_kgm2: object_sd,
            object_relative_uncertainty: object_rel.abs(),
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
    /// Standard deviation of one run's error about the fit, `√(Σ r² / (n − 2))` (n ≥ 3).
    pub residual_sd: f64,
    /// Covariance of the fitted `(a, b)`, `σ² (XᵀX)⁻¹` with `σ = residual_sd`.
    pub covariance: [[f64; 2]; 2],
    /// Runs used.
    pub runs: usize,
}

impl InertiaCorrection {
    /// The error at ratio `x`.
    pub fn error_at(&self, x: f64) -> f64 {
        self.a + self.b / x
    }

    /// The standard deviation of the correction's error at ratio `x`: one run's scatter
    /// about the fit and the fit's own uncertainty there, `√(σ² + [1, 1/x] C [1, 1/x]ᵀ)`.
    pub fn error_sd_at(&self, x: f64) -> f64 {
        let u = 1.0 / x;
        let c = &self.covariance;
        let fit = c[0][0] + 2.0 * u * c[0][1] + u * u * c[1][1];
        (self.residual_sd.powi(2) + fit.max(0.0)).sqrt()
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
        let var = ssr / (n - 2.0);
        Ok((
            Self {
                a,
                b,
                rms_residual: (ssr / n).sqrt(),
                residual_sd: var.sqrt(),
                covariance: [
                    [var * suu / det, -var * su / det],
                    [-var * su / det, var * n / det],
                ],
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

/// The appendix-D correction with the runs it was fitted to: each run's inertia ratio
/// and relative error `(x, e)` ([`InertiaCorrection::fit`]). Serializes as the
/// correction's `a`, `b`, `rms_residual`, `residual_sd`, `runs` and the `points`
/// (`ratio`, `error`).
#[derive(Debug, Clone, PartialEq)]
pub struct FittedCorrection {
    /// The correction.
    pub correction: InertiaCorrection,
    /// Each calibration run's `(x, e)`.
    pub points: Vec<(f64, f64)>,
}

impl Serialize for FittedCorrection {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        #[derive(Serialize)]
        struct Point {
            ratio: f64,
            error: f64,
        }
        let c = &self.correction;
        let points: Vec<Point> = (self.points.iter())
            .map(|&(ratio, error)| Point { ratio, error })
            .collect();
        let mut m = s.serialize_map(Some(6))?;
        m.serialize_entry("a", &c.a)?;
        m.serialize_entry("b", &c.b)?;
        m.serialize_entry("rms_residual", &c.rms_residual)?;
        m.serialize_entry("residual_sd", &c.residual_sd)?;
        m.serialize_entry("runs", &c.runs)?;
        m.serialize_entry("points", &points)?;
        m.end()
    }
}

/// The object on the plate: its mass, kg, its period, s, and the oscillations timed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedObject {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Period, s.
    pub period_s: f64,
    /// Oscillations timed for that period.
    pub cycles: u32,
}

/// A trifilar-pendulum session as a report: the pendulum (with the plate's measured
/// period, if any), the appendix-D correction, the object's inertia and the knife-edge
/// centre of mass, each when measured. Serializes to the keys of
/// `fmc/ident-trifilar/v1`; displays as the text report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrifilarReport {
    /// The pendulum.
    pub pendulum: TrifilarPendulum,
    /// The plate's inertia, kg·m² (from the file, or from the plate's period).
    pub plate_inertia_kgm2: f64,
    /// The correction fitted to calibration runs.
    pub correction: Option<FittedCorrection>,
    /// The object's inertia (corrected when there is a correction).
    pub measurement: Option<TrifilarResult>,
    /// The knife-edge centre of mass.
    pub knife_edge: Option<KnifeEdge>,
}

impl TrifilarReport {
    /// Evaluates a session on `pendulum`: the correction fitted to `calibration` runs,
    /// the `object`'s inertia (eq. 3-5, corrected) and the centre of mass of the
    /// knife-edge `trials` (none: no centre of mass).
    ///
    /// # Errors
    /// What [`InertiaCorrection::fit`], [`TrifilarPendulum::measure`] and
    /// [`knife_edge_com`] return.
    pub fn evaluate(
        pendulum: TrifilarPendulum,
        calibration: Option<&[CalibrationRun]>,
        object: Option<TimedObject>,
        trials: &[[f64; 3]],
    ) -> Result<Self, IdentError> {
        let correction = match calibration {
            Some(runs) => {
                let (correction, points) = InertiaCorrection::fit(&pendulum, runs)?;
                Some(FittedCorrection { correction, points })
            }
            None => None,
        };
        let c = correction.as_ref().map(|c| &c.correction);
        let measurement = match object {
            Some(o) => Some(pendulum.measure(o.mass_kg, o.period_s, o.cycles, c)?),
            None => None,
        };
        let knife_edge = match trials {
            [] => None,
            t => Some(knife_edge_com(t)?),
        };
        Ok(TrifilarReport {
            plate_inertia_kgm2: pendulum.plate_inertia_kgm2,
            pendulum,
            correction,
            measurement,
            knife_edge,
        })
    }
}

impl std::fmt::Display for TrifilarReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let p = &self.pendulum;
        writeln!(
            f,
            "pendulum: L {} m, r {} m, plate {} kg, plate inertia {:.6} kg*m^2",
            p.string_length_m, p.string_radius_m, p.plate_mass_kg, p.plate_inertia_kgm2
        )?;
        if let Some(FittedCorrection {
            correction: c,
            points,
        }) = &self.correction
        {
            writeln!(
                f,
                "appendix-D correction e(x) = {:.4} + {:.4}/x from {} runs (rms {:.4}, \
                 residual sd {:.4})",
                c.a, c.b, c.runs, c.rms_residual, c.residual_sd
            )?;
            for (x, e) in points {
                writeln!(f, "  ratio {x:8.4}  error {:+7.2} %", e * 100.0)?;
            }
        }
        if let Some(r) = &self.measurement {
            writeln!(
                f,
                "object: {:.6} kg*m^2 measured, {:.6} corrected (ratio {:.4}), +- {:.6} \
                 ({:.2} %: 2dT/T = {:.2} %, total {:.2} %, plate +- {:.6}, correction {:.2} %)",
                r.object_kgm2,
                r.corrected_kgm2,
                r.inertia_ratio,
                r.object_uncertainty_kgm2,
                r.object_relative_uncertainty * 100.0,
                r.period_term * 100.0,
                r.total_relative_uncertainty * 100.0,
                r.plate_uncertainty_kgm2,
                r.correction_term * 100.0
            )?;
        }
        if let Some(c) = &self.knife_edge {
            let (m, e) = (c.com_m, c.standard_error_m);
            writeln!(
                f,
                "centre of mass ({:.4}, {:.4}, {:.4}) m +- ({:.4}, {:.4}, {:.4}) from {} \
                 trial(s)",
                m[0], m[1], m[2], e[0], e[1], e[2], c.trials
            )?;
        }
        Ok(())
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
