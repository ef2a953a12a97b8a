//! The deburring task (eq. 5-24..5-27) run and reported per actuator class: one run with
//! chosen settings ([`RunSpec`] → [`ClassRun`]), every class side by side
//! ([`Comparison`]), the torque–speed envelope with its C ⊂ E ⊂ R regions
//! ([`EnvelopeReport`], figure 5-12) and the star-compound gear train ([`GearReport`],
//! table 5-2). Each report has a text form (`Display`) and a JSON form (`Serialize`,
//! the unit in every key, prime movers counted from 1).

use std::fmt;
use std::time::Instant;

use fmc_criteria::envelope::{EnvelopeGrid, OperatingPoint, Region};
use serde::Serialize;
use serde::ser::SerializeStruct;

use crate::classes::ActuatorClass;
use crate::control::{ControlConfig, CriterionChoice, DesignModel, Gains, InternalMotion};
use crate::envelope::EnvelopeSpec;
use crate::error::FmaError;
use crate::gear::{Coefficients, StarCompound};
use crate::sim::{AsBuilt, ModelKind, Run, SimConfig};
use crate::task::{DeburringTask, NoiseEntry};

/// The gain of the null-space loop that holds the criterion's split when the internal
/// motion is held ([`InternalMotion::Held`]), 1/s.
pub const HELD_GAIN: f64 = 200.0;

/// The settings of one run of the deburring task on an actuator class: the model, the
/// controller's choices on top of the class's own ([`ActuatorClass::default_control`])
/// and the loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSpec {
    /// The actuator class.
    pub class: ActuatorClass,
    /// The actuator model.
    pub model: ModelKind,
    /// The redundancy-resolution criterion; `None` keeps the class's own.
    pub criterion: Option<CriterionChoice>,
    /// The internal motion; `None`: free for the reduced model, held (at [`HELD_GAIN`])
    /// for the coupled one.
    pub internal: Option<InternalMotion>,
    /// Natural frequency of the PID outer loop (triple pole), rad/s; 0 runs eq. 5-28
    /// without feedback.
    pub omega_n: f64,
    /// Add the measured external torque to the computed torque.
    pub disturbance_feedforward: bool,
    /// Clamp the voltages to the supply.
    pub saturate: bool,
    /// Where the disturbance noise of eq. 5-27 enters.
    pub noise: NoiseEntry,
    /// Step, duration, seed, recording.
    pub sim: SimConfig,
}

impl RunSpec {
    /// The thesis's settings for `class`: reduced model, the class's criterion, a 20 rad/s
    /// PID, noise in plant and sensor, [`SimConfig::default`] without recording.
    pub fn new(class: ActuatorClass) -> RunSpec {
        RunSpec {
            class,
            model: ModelKind::Reduced,
            criterion: None,
            internal: None,
            omega_n: 20.0,
            disturbance_feedforward: false,
            saturate: false,
            noise: NoiseEntry::PlantAndSensor,
            sim: SimConfig {
                record: false,
                ..SimConfig::default()
            },
        }
    }

    /// The controller: the class's own with these choices.
    ///
    /// # Errors
    /// [`FmaError::InvalidParameter`] for a negative or non-finite `omega_n`.
    pub fn control(&self) -> Result<ControlConfig, FmaError> {
        let mut c = self.class.default_control();
        if let Some(choice) = self.criterion {
            c.weighting = choice.weighting;
            c.homogeneous = choice.homogeneous;
        }
        c.internal = self.internal.unwrap_or(match self.model {
            ModelKind::Reduced => InternalMotion::Free,
            ModelKind::Coupled => InternalMotion::Held { gain: HELD_GAIN },
        });
        c.gains = if self.omega_n == 0.0 {
            Gains::none()
        } else {
            Gains::triple_pole(self.omega_n)?
        };
        c.disturbance_feedforward = self.disturbance_feedforward;
        c.saturate = self.saturate;
        Ok(c)
    }

    /// Runs the task: the as-built plant (table 5-3, eq. 5-29), the as-designed model.
    ///
    /// # Errors
    /// As [`RunSpec::control`] and [`crate::sim::simulate`].
    pub fn run(&self) -> Result<ClassRun, FmaError> {
        let mut task = DeburringTask::thesis();
        task.noise = self.noise;
        let run = self.class.build()?.simulate(
            self.model,
            &AsBuilt::thesis(),
            &DesignModel::thesis(),
            &self.control()?,
            &task,
            &self.sim,
        )?;
        ClassRun {
            class: self.class,
            run,
        }
        .finite("")
    }
}

/// The key path (` entry K` for array entries, counted from 1; `.key` for object keys) of
/// the first `null` or non-finite number in `v`, appended to `at`; `false` if there is one.
fn all_finite(v: &serde_json::Value, at: &mut String) -> bool {
    use serde_json::Value;
    let step = |at: &mut String, key: String, x: &Value| {
        let len = at.len();
        at.push_str(&key);
        let ok = all_finite(x, at);
        if ok {
            at.truncate(len);
        }
        ok
    };
    match v {
        Value::Null => false,
        Value::Number(n) => n.as_f64().is_none_or(f64::is_finite),
        Value::Array(a) => a
            .iter()
            .enumerate()
            .all(|(i, x)| step(at, format!(" entry {}", i + 1), x)),
        Value::Object(o) => o.iter().all(|(k, x)| step(at, format!(".{k}"), x)),
        _ => true,
    }
}

impl ClassRun {
    /// The run, if its summary and energy ledger are finite (serde turns a NaN or an
    /// infinity into `null`, and neither holds an optional value); else
    /// [`FmaError::ResultNotFinite`] naming the first value, after `prefix`.
    fn finite(self, prefix: &str) -> Result<ClassRun, FmaError> {
        for (name, value) in [
            ("summary", serde_json::to_value(self.run.summary)),
            ("energy", serde_json::to_value(self.run.ledger)),
        ] {
            let mut at = format!("{prefix}{name}");
            let ok = value.is_ok_and(|v| all_finite(&v, &mut at));
            if !ok {
                return Err(FmaError::ResultNotFinite { what: at });
            }
        }
        Ok(self)
    }
}

/// One run of an actuator class. Text: the errors, each prime mover's load, the energy
/// balance; JSON: `class`, `model`, `summary`, `energy` and `energy_residual_J`.
#[derive(Debug, Clone, PartialEq)]
pub struct ClassRun {
    /// The class.
    pub class: ActuatorClass,
    /// The run.
    pub run: Run,
}

impl Serialize for ClassRun {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut o = s.serialize_struct("ClassRun", 5)?;
        o.serialize_field("class", self.class.name())?;
        o.serialize_field("model", self.run.model.name())?;
        o.serialize_field("summary", &self.run.summary)?;
        o.serialize_field("energy", &self.run.ledger)?;
        o.serialize_field("energy_residual_J", &self.run.ledger.residual())?;
        o.end()
    }
}

impl fmt::Display for ClassRun {
    fn fmt(&self, out: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (class, run) = (self.class, &self.run);
        let s = &run.summary;
        writeln!(
            out,
            "{} ({}), {} model",
            class.name(),
            class.description(),
            run.model.name()
        )?;
        writeln!(
            out,
            "  position error max {:.5} rad (small disturbance {:.5}, large {:.5}), rms {:.5}",
            s.all.pos_max, s.small.pos_max, s.large.pos_max, s.all.pos_rms
        )?;
        writeln!(
            out,
            "  tracking performance (1 - max|e_v|/w_peak): small {:.1} %, large {:.1} %",
            100.0 * s.tracking_performance_small,
            100.0 * s.tracking_performance_large
        )?;
        for (i, label) in run.labels.iter().enumerate().take(run.n_motors) {
            writeln!(
                out,
                "  prime mover {} ({label}): mean |speed| {:.2} rad/s, mean |torque| {:.4} N·m, peak {:.1} V / {:.1} A",
                i + 1,
                s.mean_speed[i],
                s.mean_torque[i],
                s.peak_voltage[i],
                s.peak_current[i]
            )?;
        }
        if run.n_motors == 2 {
            writeln!(
                out,
                "  speed ratio {:.2}, torque ratio {:.2}, PVKE (share of prime mover 1) {:.1} %, {} weight switches",
                s.velocity_ratio,
                s.torque_ratio,
                100.0 * s.pvke,
                s.weight_switches
            )?;
        }
        let l = &run.ledger;
        writeln!(
            out,
            "  energy: in {:.2} J = copper {:.2} + damping {:.3} + joint friction {:.2} + burr {:.2} + dKE {:.4} + dPE {:.2} + other {:.3} (residual {:.2e})",
            l.electrical_in,
            l.copper,
            l.motor_damping + l.motor_friction,
            l.joint_friction,
            l.burr,
            l.kinetic_end - l.kinetic_start,
            l.potential_end - l.potential_start,
            l.conversion_defect + l.constraint_loss,
            l.residual()
        )?;
        if s.after_fault.samples > 0 {
            writeln!(
                out,
                "  after the fault: max |e| {:.5} rad, rms {:.5} rad",
                s.after_fault.pos_max, s.after_fault.pos_rms
            )?;
        }
        Ok(())
    }
}

/// Every actuator class ([`ActuatorClass::ALL`], table 6-5 and the uni-domain baselines)
/// on the same task: the coupled model, each class's own controller. Text: one table row
/// per class; JSON: `classes`, each with `class`, `description`, `summary`,
/// `energy_in_J` and `copper_J`.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// One run per class, in [`ActuatorClass::ALL`]'s order.
    pub runs: Vec<ClassRun>,
}

impl Comparison {
    /// Runs every class with noise seed `seed` (nothing recorded).
    ///
    /// # Errors
    /// The first class whose run fails.
    pub fn run(seed: u64) -> Result<Comparison, FmaError> {
        let task = DeburringTask::thesis();
        let cfg = SimConfig {
            seed,
            record: false,
            ..SimConfig::default()
        };
        let runs = ActuatorClass::ALL
            .into_iter()
            .map(|class| {
                let run = class.build()?.simulate(
                    ModelKind::Coupled,
                    &AsBuilt::thesis(),
                    &DesignModel::thesis(),
                    &class.default_control(),
                    &task,
                    &cfg,
                )?;
                ClassRun { class, run }.finite(&format!("{} ", class.name()))
            })
            .collect::<Result<Vec<_>, FmaError>>()?;
        Ok(Comparison { runs })
    }
}

/// A row of [`Comparison`]'s JSON.
struct CompareRow<'a>(&'a ClassRun);

impl Serialize for CompareRow<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let r = self.0;
        let mut o = s.serialize_struct("CompareRow", 5)?;
        o.serialize_field("class", r.class.name())?;
        o.serialize_field("description", r.class.description())?;
        o.serialize_field("summary", &r.run.summary)?;
        o.serialize_field("energy_in_J", &r.run.ledger.electrical_in)?;
        o.serialize_field("copper_J", &r.run.ledger.copper)?;
        o.end()
    }
}

impl Serialize for Comparison {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let rows: Vec<CompareRow<'_>> = self.runs.iter().map(CompareRow).collect();
        let mut o = s.serialize_struct("Comparison", 1)?;
        o.serialize_field("classes", &rows)?;
        o.end()
    }
}

impl fmt::Display for Comparison {
    fn fmt(&self, out: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            out,
            "{:<19} {:>10} {:>10} {:>9} {:>9} {:>10} {:>16} {:>16}",
            "class",
            "max|e| rad",
            "rms e rad",
            "perf.sm",
            "perf.lg",
            "energy J",
            "peak V",
            "peak A"
        )?;
        let join = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x:.1}"))
                .collect::<Vec<_>>()
                .join("/")
        };
        for r in &self.runs {
            let s = &r.run.summary;
            let n = r.run.n_motors.min(s.peak_voltage.len());
            writeln!(
                out,
                "{:<19} {:>10.5} {:>10.5} {:>8.1}% {:>8.1}% {:>10.1} {:>16} {:>16}",
                r.class.name(),
                s.all.pos_max,
                s.all.pos_rms,
                100.0 * s.tracking_performance_small,
                100.0 * s.tracking_performance_large,
                r.run.ledger.electrical_in,
                join(&s.peak_voltage[..n]),
                join(&s.peak_current[..n])
            )?;
        }
        Ok(())
    }
}

/// A value per region `C`, `E`, `R` (JSON `{"C": .., "E": .., "R": ..}`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PerRegion {
    /// Conservative region.
    #[serde(rename = "C")]
    pub c: f64,
    /// Enhanced region.
    #[serde(rename = "E")]
    pub e: f64,
    /// Reserve region.
    #[serde(rename = "R")]
    pub r: f64,
}

impl PerRegion {
    fn of(v: [f64; 3]) -> PerRegion {
        PerRegion {
            c: v[0],
            e: v[1],
            r: v[2],
        }
    }

    /// `[C, E, R]`.
    pub fn as_array(&self) -> [f64; 3] {
        [self.c, self.e, self.r]
    }
}

/// The shares of a task's operating points per region and outside the grid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Coverage {
    /// The shares in `C`, `E`, `R` (each region including the smaller ones).
    #[serde(flatten)]
    pub regions: PerRegion,
    /// The share outside the grid.
    pub outside: f64,
}

/// An actuator class's torque–speed envelope (figure 5-12): the area, the largest speed
/// and the stall torque of each region, and, when the task's operating points were
/// placed on it ([`EnvelopeReport::cover`]), their shares (figure 5-13).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EnvelopeReport {
    /// The class (its name).
    #[serde(serialize_with = "class_name")]
    pub class: ActuatorClass,
    /// Grid points (speed nodes × torque nodes).
    pub nodes: usize,
    /// Time the sweep took, s.
    #[serde(rename = "elapsed_s")]
    pub elapsed: f64,
    /// The speed range of the grid, rad/s.
    #[serde(rename = "speed_range_rad_per_s")]
    pub speed_range: (f64, f64),
    /// The torque range of the grid, N·m.
    #[serde(rename = "torque_range_Nm")]
    pub torque_range: (f64, f64),
    /// Region areas, rad/s·N·m.
    #[serde(rename = "area_Nm_rad_per_s")]
    pub area: PerRegion,
    /// Largest output speed in each region, rad/s (0 for an empty region).
    #[serde(rename = "max_speed_rad_per_s")]
    pub max_speed: PerRegion,
    /// Largest torque at rest in each region, N·m (0 for an empty region).
    #[serde(rename = "stall_torque_Nm")]
    pub stall_torque: PerRegion,
    /// The task's operating points per region, when placed.
    #[serde(rename = "task_coverage")]
    pub coverage: Option<Coverage>,
}

fn class_name<S: serde::Serializer>(c: &ActuatorClass, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(c.name())
}

impl EnvelopeReport {
    /// Sweeps `class`'s envelope on a `nodes` × `nodes` grid covering its reserve region
    /// ([`EnvelopeSpec::covering`]), the nominal weighting its default controller's;
    /// `progress` is told of the points done. Returns the report and the grid.
    ///
    /// # Errors
    /// As [`ActuatorClass::build`] and [`crate::envelope::sweep`] (fewer than 2 nodes).
    pub fn sweep(
        class: ActuatorClass,
        nodes: usize,
        progress: Option<&(dyn Fn(usize) + Sync)>,
    ) -> Result<(EnvelopeReport, EnvelopeGrid), FmaError> {
        let act = class.build()?;
        let spec: EnvelopeSpec = act.envelope_spec(nodes, nodes)?;
        let nominal = class.default_control().weighting;
        let started = Instant::now();
        let grid = act.envelope(&spec, &nominal, progress)?;
        let elapsed = started.elapsed().as_secs_f64();
        let per = |f: &dyn Fn(Region) -> f64| PerRegion::of(Region::ATTAINABLE.map(f));
        let report = EnvelopeReport {
            class,
            nodes: nodes * nodes,
            elapsed,
            speed_range: spec.speed,
            torque_range: spec.torque,
            area: per(&|r| grid.area(r)),
            max_speed: per(&|r| grid.max_speed(r).unwrap_or(0.0)),
            stall_torque: per(&|r| grid.max_torque_at_rest(r).unwrap_or(0.0)),
            coverage: None,
        };
        Ok((report, grid))
    }

    /// Places the task's operating points `points` on `grid` (this report's) and keeps
    /// their shares.
    ///
    /// # Errors
    /// [`FmaError::Criteria`] for no points.
    pub fn cover(
        &mut self,
        grid: &EnvelopeGrid,
        points: &[OperatingPoint],
    ) -> Result<(), FmaError> {
        let (c, outside) = grid.coverage(points)?;
        self.coverage = Some(Coverage {
            regions: PerRegion::of(c),
            outside,
        });
        Ok(())
    }
}

/// The demanded output operating points of the deburring task on `class` (figure 5-13):
/// the coupled model with the class's own controller, recorded.
///
/// # Errors
/// As the run.
pub fn task_operating_points(class: ActuatorClass) -> Result<Vec<OperatingPoint>, FmaError> {
    let run = class.build()?.simulate(
        ModelKind::Coupled,
        &AsBuilt::thesis(),
        &DesignModel::thesis(),
        &class.default_control(),
        &DeburringTask::thesis(),
        &SimConfig::default(),
    )?;
    Ok(crate::compare::operating_points(&run))
}

impl fmt::Display for EnvelopeReport {
    fn fmt(&self, out: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            out,
            "{} torque–speed envelope: {} points in {:.3} s (speed 0..{:.1} rad/s, torque ±{:.1} N·m)",
            self.class.name(),
            self.nodes,
            self.elapsed,
            self.speed_range.1,
            self.torque_range.1
        )?;
        let names = ["C (conservative)", "E (enhanced)", "R (reserve)"];
        let (areas, speeds, stall) = (
            self.area.as_array(),
            self.max_speed.as_array(),
            self.stall_torque.as_array(),
        );
        for (k, name) in names.iter().enumerate() {
            writeln!(
                out,
                "  {name:<17} area {:8.1} rad/s·N·m, max speed {:6.2} rad/s, stall torque {:6.1} N·m",
                areas[k], speeds[k], stall[k]
            )?;
        }
        if let Some(c) = &self.coverage {
            writeln!(
                out,
                "  deburring task operating points: {:.1} % in C, {:.1} % in E, {:.1} % in R, {:.1} % outside the grid",
                100.0 * c.regions.c,
                100.0 * c.regions.e,
                100.0 * c.regions.r,
                100.0 * c.outside
            )?;
        }
        Ok(())
    }
}

/// The star-compound gear train's coefficients g1, g2 and ρ (eq. 5-7, 5-8, 5-12) by the
/// tabular method of table 5-2 and in closed form. JSON: `g1`, `g2`, `rho`, `r12` and
/// `tabular` (the closed form at the top).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GearReport {
    /// The train.
    pub train: StarCompound,
    /// Closed form.
    pub closed: Coefficients,
    /// Tabular method.
    pub tabular: Coefficients,
}

impl GearReport {
    /// The report of a train built from its radii ([`StarCompound::from_radii`]).
    ///
    /// # Errors
    /// As [`StarCompound::from_radii`].
    pub fn from_radii(r9: f64, r10: f64, r11: f64, hypo: f64) -> Result<GearReport, FmaError> {
        let train = StarCompound::from_radii(r9, r10, r11, hypo)?;
        Ok(GearReport {
            train,
            closed: train.closed_form(),
            tabular: train.tabular(),
        })
    }

    /// Every ratio of the report and `r12`, for a finiteness check.
    pub fn values(&self) -> [f64; 7] {
        let (c, t) = (self.closed, self.tabular);
        [c.g1, c.g2, c.rho, t.g1, t.g2, t.rho, self.train.r12]
    }
}

impl Serialize for GearReport {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut o = s.serialize_struct("GearReport", 5)?;
        o.serialize_field("g1", &self.closed.g1)?;
        o.serialize_field("g2", &self.closed.g2)?;
        o.serialize_field("rho", &self.closed.rho)?;
        o.serialize_field("r12", &self.train.r12)?;
        o.serialize_field("tabular", &self.tabular)?;
        o.end()
    }
}

impl fmt::Display for GearReport {
    fn fmt(&self, out: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (t, c, tab) = (&self.train, &self.closed, &self.tabular);
        writeln!(
            out,
            "star-compound gear train: r9 {} r10 {} r11 {} r12 {} (= r9 + r10 + r11), hypocyclic {}:1",
            t.r9, t.r10, t.r11, t.r12, t.hypo_reduction
        )?;
        let row = t.table(1.0, 0.0);
        writeln!(
            out,
            "table 5-2, carrier locked, sun +1: planet {:.6}, ring {:.6}",
            row.carrier_locked.planet, row.carrier_locked.ring
        )?;
        writeln!(out, "g1 = {:.6}  (tabular {:.6}, eq. 5-7)", c.g1, tab.g1)?;
        writeln!(out, "g2 = {:.6}  (tabular {:.6}, eq. 5-8)", c.g2, tab.g2)?;
        writeln!(out, "rho = |g2/g1| = {:.4}  (eq. 5-12)", c.rho)
    }
}

#[cfg(test)]
mod tests {

    #[test]
    fn the_first_value_that_is_not_finite_is_named_by_its_key_path() {
        let v = serde_json::json!({"all": {"a": 1.0, "b": [0.5, null]}, "c": 2});
        let mut at = "summary".to_string();
        assert!(!all_finite(&v, &mut at));
        assert_eq!(at, "summary.all.b entry 2");
        let mut at = "energy".to_string();
        assert!(all_finite(&serde_json::json!({"x": [1, 2.5]}), &mut at));
        assert_eq!(at, "energy");
    }

    use super::*;

    #[test]
    fn the_run_spec_defaults_follow_the_model() {
        let mut spec = RunSpec::new(ActuatorClass::Fva);
        assert_eq!(spec.control().unwrap().internal, InternalMotion::Free);
        spec.model = ModelKind::Coupled;
        assert_eq!(
            spec.control().unwrap().internal,
            InternalMotion::Held { gain: HELD_GAIN }
        );
        spec.internal = Some(InternalMotion::Free);
        spec.omega_n = 0.0;
        let c = spec.control().unwrap();
        assert_eq!(c.internal, InternalMotion::Free);
        assert_eq!(c.gains, Gains::none());
        spec.criterion = Some(CriterionChoice::parse("min-norm").unwrap());
        assert_eq!(
            spec.control().unwrap().weighting,
            crate::control::Weighting::Identity
        );
    }

    #[test]
    fn a_class_run_reports_text_and_json() {
        let mut spec = RunSpec::new(ActuatorClass::Fva);
        spec.sim.duration = 1.0;
        let r = spec.run().unwrap();
        let text = r.to_string();
        assert!(text.starts_with("FVA (force/motion"), "{text}");
        assert!(text.contains("prime mover 2 ("), "{text}");
        let v = serde_json::to_value(&r).unwrap();
        assert_eq!(v["class"], "FVA");
        assert_eq!(v["model"], "reduced");
        assert_eq!(v["summary"]["n_motors"], 2);
        assert_eq!(
            v["summary"]["peak_voltage_V"].as_array().map(Vec::len),
            Some(2)
        );
        assert!(v["summary"]["all"]["pos_max_rad"].as_f64().unwrap() > 0.0);
        assert!(v["energy"]["electrical_in_J"].is_number());
        assert!(v["energy_residual_J"].is_number());
    }

    #[test]
    fn the_envelope_report_has_nested_regions() {
        let (mut report, grid) = EnvelopeReport::sweep(ActuatorClass::Fva, 6, None).unwrap();
        assert_eq!(report.nodes, 36);
        let a = report.area.as_array();
        assert!(a[0] <= a[1] && a[1] <= a[2] && a[2] > 0.0, "{a:?}");
        let v = serde_json::to_value(&report).unwrap();
        assert_eq!(v["class"], "FVA");
        assert!(v["task_coverage"].is_null());
        assert_eq!(v["area_Nm_rad_per_s"]["R"], a[2]);
        let at_rest = [OperatingPoint {
            speed: 0.0,
            torque: 0.0,
        }];
        report.cover(&grid, &at_rest).unwrap();
        let v = serde_json::to_value(&report).unwrap();
        assert!(v["task_coverage"]["outside"].is_number());
        assert!(
            report
                .to_string()
                .contains("deburring task operating points")
        );
    }

    #[test]
    fn the_gear_report_is_the_thesis_train() {
        let t = StarCompound::thesis();
        let r = GearReport::from_radii(t.r9, t.r10, t.r11, t.hypo_reduction).unwrap();
        assert!((r.closed.rho - r.tabular.rho).abs() < 1e-12);
        let v = serde_json::to_value(r).unwrap();
        assert_eq!(v["rho"], r.closed.rho);
        assert_eq!(v["tabular"]["g1"], r.tabular.g1);
        assert!(r.to_string().contains("(eq. 5-12)"));
        assert!(GearReport::from_radii(0.0, 1.0, 1.0, 150.0).is_err());
    }
}
