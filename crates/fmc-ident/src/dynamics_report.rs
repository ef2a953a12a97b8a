//! How a dynamic identification reads: [`DynamicsIdentSummary`], the
//! [`DynamicsIdentReport`] with the prior model and where its files came from and went,
//! serializes to the keys of the `fmc/ident-dynamics/v1` document (a unit in every
//! numeric key) and displays as the text report of `fmc ident dynamics`.

use std::fmt;
use std::path::Path;

use fmc_model::RobotModel;
use serde::Serialize;
use serde::ser::{SerializeMap, Serializer};

use crate::estimate::Validation;
use crate::excitation::FourierTrajectory;
use crate::procedure::{
    CompletionOutcome, DynamicsIdentReport, FileProvenance, RunReport, SimulatedFriction,
    base_parameter_unit, friction_path,
};

/// A dynamic identification as a report: [`DynamicsIdentReport`], the prior it started
/// from, where the prior and the data came from, and where the identified robot file went
/// (`written`: whether [`DynamicsIdentReport::files`] were written to `out`).
#[derive(Debug, Clone, Copy)]
pub struct DynamicsIdentSummary<'a> {
    /// What the procedure found.
    pub report: &'a DynamicsIdentReport,
    /// The prior model (its joint and link names).
    pub prior: &'a RobotModel,
    /// The prior file, the data file and what the loader made of the prior.
    pub provenance: &'a FileProvenance<'a>,
    /// The identified robot file's path.
    pub out: &'a Path,
    /// Whether the identified files were written.
    pub written: bool,
}

/// One base parameter's entry.
#[derive(Serialize)]
struct BaseEntry<'a> {
    name: &'a str,
    unit: &'static str,
    value: f64,
    std_dev: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    true_value: Option<f64>,
}

/// A validation with what it compared against.
#[derive(Serialize)]
struct ValidationEntry<'a> {
    trajectory: &'static str,
    #[serde(flatten)]
    validation: &'a Validation,
}

/// A link that is not physical.
#[derive(Serialize)]
struct LinkEntry<'a> {
    link: usize,
    name: &'a str,
    reason: &'a str,
}

/// Joint `joint`'s friction coefficients, keyed `NAME_UNIT` (and `true_NAME_UNIT`).
struct JointFriction<'a> {
    summary: &'a DynamicsIdentSummary<'a>,
    joint: usize,
}

impl Serialize for JointFriction<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let r = self.summary.report;
        let i = self.joint;
        let truth = match &r.run {
            RunReport::Simulated { true_friction, .. } => true_friction.as_ref(),
            RunReport::Recorded { .. } => None,
        };
        let nf = r.terms.count();
        let mut m = s.serialize_map(None)?;
        m.serialize_entry("joint", &self.summary.prior.joints[i].name)?;
        for (k, (name, c)) in r.terms.names().iter().zip(r.friction_of(i)).enumerate() {
            let u = if *name == "Fv" { "Nm_s_per_rad" } else { "Nm" };
            m.serialize_entry(&format!("{name}_{u}"), c)?;
            if let Some(t) = truth {
                m.serialize_entry(&format!("true_{name}_{u}"), &t[i * nf + k])?;
            }
        }
        m.end()
    }
}

impl Serialize for CompletionOutcome {
    /// `applied`, and the rounds, the base parameters' relative change, the changed links
    /// (from 1), the distance and the search's wall-clock time when applied, or the error.
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(None)?;
        m.serialize_entry(
            "applied",
            &matches!(self, CompletionOutcome::Applied { .. }),
        )?;
        match self {
            CompletionOutcome::NotNeeded => {}
            CompletionOutcome::Applied {
                completion: c,
                time_s,
            } => {
                m.serialize_entry("rounds", &c.iterations)?;
                m.serialize_entry("base_parameter_change_rel", &c.base_change)?;
                let links: Vec<usize> = c.changed_links.iter().map(|j| j + 1).collect();
                m.serialize_entry("changed_links", &links)?;
                m.serialize_entry("distance", &c.distance)?;
                m.serialize_entry("time_s", time_s)?;
            }
            CompletionOutcome::Failed(e) => m.serialize_entry("error", e)?,
        }
        m.end()
    }
}

/// The excitation trajectory's keys.
#[derive(Serialize)]
struct TrajectoryEntry<'a> {
    #[serde(rename = "base_frequency_Hz")]
    base_frequency: f64,
    period_s: f64,
    #[serde(rename = "offsets_rad")]
    offsets: &'a [f64],
    #[serde(rename = "sine_coefficients_rad_s")]
    a: &'a [Vec<f64>],
    #[serde(rename = "cosine_coefficients_rad_s")]
    b: &'a [Vec<f64>],
}

impl<'a> TrajectoryEntry<'a> {
    fn of(t: &'a FourierTrajectory) -> Self {
        TrajectoryEntry {
            base_frequency: t.base_frequency,
            period_s: t.period(),
            offsets: &t.offsets,
            a: &t.a,
            b: &t.b,
        }
    }
}

/// The simulated arm's friction with its drop's rate.
#[derive(Serialize)]
struct SimFrictionEntry {
    #[serde(rename = "coulomb_Nm")]
    coulomb_nm: f64,
    #[serde(rename = "viscous_Nm_s_per_rad")]
    viscous_nm_s_per_rad: f64,
    #[serde(rename = "drop_Nm")]
    drop_nm: f64,
    rate_s_per_rad: f64,
}

impl SimFrictionEntry {
    fn of(f: &SimulatedFriction, rate: f64) -> Self {
        SimFrictionEntry {
            coulomb_nm: f.coulomb_nm,
            viscous_nm_s_per_rad: f.viscous_nm_s_per_rad,
            drop_nm: f.drop_nm,
            rate_s_per_rad: rate,
        }
    }
}

impl DynamicsIdentSummary<'_> {
    fn links<'b>(&'b self, bad: &'b [(usize, String)]) -> Vec<LinkEntry<'b>> {
        bad.iter()
            .map(|(j, why)| LinkEntry {
                link: j + 1,
                name: &self.prior.links[*j].name,
                reason: why,
            })
            .collect()
    }

    fn base_entries(&self) -> Vec<BaseEntry<'_>> {
        let r = self.report;
        let truth = match &r.run {
            RunReport::Simulated { true_beta, .. } => true_beta.as_ref(),
            RunReport::Recorded { .. } => None,
        };
        r.base
            .names()
            .iter()
            .enumerate()
            .map(|(j, name)| BaseEntry {
                name,
                unit: base_parameter_unit(name),
                value: r.estimate.beta[j],
                std_dev: r.estimate.std_dev[j],
                true_value: truth.map(|t| t[j]),
            })
            .collect()
    }

    /// The keys of the run: what was simulated, or the recording's samples.
    fn serialize_run<M: SerializeMap>(&self, m: &mut M) -> Result<(), M::Error> {
        match &self.report.run {
            RunReport::Recorded {
                recorded_samples,
                held_out_samples,
            } => {
                m.serialize_entry("mode", "data")?;
                m.serialize_entry("data", &self.provenance.data)?;
                m.serialize_entry("recorded_samples", recorded_samples)?;
                m.serialize_entry("held_out_samples", held_out_samples)?;
            }
            RunReport::Simulated {
                noise,
                exact,
                duration_s,
                excitation: e,
                friction,
                friction_rate_s_per_rad: rate,
                true_beta,
                ..
            } => {
                m.serialize_entry("mode", "simulate")?;
                m.serialize_entry("noise_torque_Nm", &noise.torque)?;
                m.serialize_entry("noise_position_rad", &noise.position)?;
                m.serialize_entry("exact_samples", exact)?;
                m.serialize_entry("simulated_duration_s", duration_s)?;
                m.serialize_entry("excitation_condition_number", &e.condition_number)?;
                let initial = &e.initial_condition_number;
                m.serialize_entry("excitation_initial_condition_number", initial)?;
                m.serialize_entry("excitation", &TrajectoryEntry::of(&e.trajectory))?;
                let f = friction.as_ref().map(|f| SimFrictionEntry::of(f, *rate));
                m.serialize_entry("sim_friction", &f)?;
                m.serialize_entry("truth_representable", &true_beta.is_some())?;
            }
        }
        Ok(())
    }

    /// The friction file written beside the robot file, when it was.
    fn friction_out(&self) -> Option<String> {
        (self.written && self.report.terms.count() > 0)
            .then(|| friction_path(self.out).display().to_string())
    }
}

impl Serialize for DynamicsIdentSummary<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let (r, est) = (self.report, &self.report.estimate);
        let names = r.terms.names();
        let what = r.validation_target();
        let mut m = s.serialize_map(None)?;
        m.serialize_entry("robot", self.provenance.prior)?;
        m.serialize_entry("friction_terms", &names)?;
        m.serialize_entry("samples", &est.samples)?;
        m.serialize_entry("base_parameter_count", &r.base.len())?;
        m.serialize_entry("full_parameter_count", &r.base.full())?;
        m.serialize_entry("base_parameters", &self.base_entries())?;
        m.serialize_entry("condition_number", &est.condition_number)?;
        m.serialize_entry("noise_sigma_Nm", &est.joint_sigma)?;
        m.serialize_entry("residual_rms_Nm", &est.residual_rms)?;
        m.serialize_entry("covariance_lags", &est.covariance_lags)?;
        let friction: Vec<JointFriction<'_>> = (0..self.prior.dof())
            .map(|joint| JointFriction {
                summary: self,
                joint,
            })
            .collect();
        m.serialize_entry("friction", &friction)?;
        let validation = |v| ValidationEntry {
            trajectory: what,
            validation: v,
        };
        m.serialize_entry("validation", &validation(&r.validation))?;
        m.serialize_entry("inconsistent_links", &self.links(&r.inconsistent))?;
        let closest = self.links(&r.closest_inconsistent);
        m.serialize_entry("closest_inconsistent_links", &closest)?;
        m.serialize_entry("physical_completion", &r.completion)?;
        m.serialize_entry("validation_closest", &validation(&r.validation_closest))?;
        let negative: Vec<LinkFriction> = r
            .negative_friction
            .iter()
            .map(|&(i, k)| LinkFriction {
                joint: i + 1,
                coefficient: names[k],
            })
            .collect();
        m.serialize_entry("negative_friction", &negative)?;
        m.serialize_entry("physically_consistent", &r.physically_consistent())?;
        m.serialize_entry("out", &self.out.display().to_string())?;
        m.serialize_entry("written", &self.written)?;
        m.serialize_entry("friction_out", &self.friction_out())?;
        m.serialize_entry("tip", &self.provenance.load.tip)?;
        let locked: Vec<Locked<'_>> = (self.provenance.load.locked.iter())
            .map(|l| Locked {
                name: &l.name,
                value: l.value,
            })
            .collect();
        m.serialize_entry("locked_joints", &locked)?;
        if let Some(e) = r.largest_base_parameter_error() {
            m.serialize_entry("largest_base_parameter_error_rel", &e)?;
        }
        self.serialize_run(&mut m)?;
        m.end()
    }
}

/// A negative friction coefficient.
#[derive(Serialize)]
struct LinkFriction {
    joint: usize,
    coefficient: &'static str,
}

/// A joint held fixed by the loader.
#[derive(Serialize)]
struct Locked<'a> {
    name: &'a str,
    value: f64,
}

impl fmt::Display for DynamicsIdentSummary<'_> {
    /// The text report: the fit and its base parameters, the validation, the completion,
    /// each joint's friction and the files written (one line each).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let r = self.report;
        let (base, est) = (&r.base, &r.estimate);
        writeln!(
            f,
            "{}: {} base parameters of {}, {} samples, cond(W_B) {:.1}",
            self.provenance.prior,
            base.len(),
            base.full(),
            est.samples,
            est.condition_number
        )?;
        if let RunReport::Simulated {
            excitation, noise, ..
        } = &r.run
        {
            let t = &excitation.trajectory;
            writeln!(
                f,
                "excitation: {} harmonics at {} Hz, cond {:.1} (best random start {:.1}); \
                 noise {} N*m, {} rad",
                t.a.first().map_or(0, Vec::len),
                t.base_frequency,
                excitation.condition_number,
                excitation.initial_condition_number,
                noise.torque,
                noise.position
            )?;
        }
        writeln!(
            f,
            "  {:<40} {:>14} {:>12}  unit",
            "base parameter", "estimate", "std dev"
        )?;
        for (j, name) in base.names().iter().enumerate() {
            writeln!(
                f,
                "  {:<40} {:>14.6e} {:>12.3e}  {}",
                name,
                est.beta[j],
                est.std_dev[j],
                base_parameter_unit(name)
            )?;
        }
        if let Some(e) = r.largest_base_parameter_error() {
            writeln!(f, "largest base-parameter error (relative) {e:.3e}")?;
        }
        let sig: Vec<String> = est.joint_sigma.iter().map(|s| format!("{s:.4}")).collect();
        writeln!(f, "noise sigma per joint, N*m: {}", sig.join(" "))?;
        self.fmt_checks(f)
    }
}

impl DynamicsIdentSummary<'_> {
    /// The text report's validation, completion, friction and files.
    fn fmt_checks(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let r = self.report;
        let v = &r.validation;
        let jr: Vec<String> = (v.joint_relative_rms.iter())
            .map(|s| format!("{s:.3e}"))
            .collect();
        writeln!(
            f,
            "validation on {}: relative RMS {:.3e} (per joint {}), max {:.3e} N*m",
            r.validation_target(),
            v.relative_rms,
            jr.join(" "),
            v.max_abs
        )?;
        if let CompletionOutcome::Applied { completion: c, .. } = &r.completion {
            writeln!(
                f,
                "closest full parameters not physical (links {}): projected onto physical \
                 links in {} rounds, base parameters changed by {:.1e} (relative); held-out \
                 relative RMS {:.3e} before, {:.3e} after",
                r.closest_links(),
                c.iterations,
                c.base_change,
                r.validation_closest.relative_rms,
                v.relative_rms
            )?;
        }
        let names = r.terms.names();
        for (i, joint) in self.prior.joints.iter().enumerate() {
            if names.is_empty() {
                break;
            }
            let c: Vec<String> = (names.iter().zip(r.friction_of(i)))
                .map(|(name, c)| format!("{name} {c:.4e}"))
                .collect();
            writeln!(f, "  friction {}: {}", joint.name, c.join(", "))?;
        }
        if self.written {
            writeln!(f, "identified robot written to {}", self.out.display())?;
            if let Some(p) = self.friction_out() {
                writeln!(f, "identified friction written to {p}")?;
            }
        }
        Ok(())
    }
}
