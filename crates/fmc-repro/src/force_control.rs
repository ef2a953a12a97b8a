//! Chapter 4: the report of the force-control experiments of [`crate::experiments`] —
//! every row of the thesis's table 6-3 and the other numbers of chapter 4 beside fmc's
//! under both readings of the gain unit ([`TABLE_6_3`], [`CHAPTER_4`]), with a note on each
//! difference; which reading the thesis's numbers favour; the integral term behind the
//! regulation overshoot; every experiment's metrics and stop reason; their series as CSV,
//! a JSON summary and the figures of [`crate::plot::experiment_figures`].

use std::path::{Path, PathBuf};

use crate::error::ReproError;
use crate::experiments::{self, Experiment, GainReading};
use crate::plot::FigureFile;
use crate::{plot, write_file};

/// How a row's thesis value and fmc's are compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compare {
    /// By their ratio: the closer reading has the smaller `|ln(fmc / thesis)|`; "far" when
    /// even that is more than a factor of 2.
    Ratio,
    /// By their difference (signed quantities that may be near zero, e.g. a lag): "far"
    /// when even the closer is off by more than half the thesis's value.
    Difference,
    /// The thesis gives a lower bound: a reading agrees if fmc's value is at least the
    /// thesis's or was not reached within the run (`None`).
    AtLeast,
    /// A parameter of the experiment (the same in the thesis and in fmc by construction,
    /// up to the unit).
    Input,
    /// Reported, not compared (the thesis gives no number).
    Report,
}

/// One row of the thesis's table 6-3 (or another number of chapter 4) and the metric of
/// fmc's reproduction that corresponds to it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThesisRow {
    /// The quantity, with its unit.
    pub quantity: &'static str,
    /// Where the thesis gives it.
    pub source: &'static str,
    /// The thesis's value, in the row's unit (`NaN` where it gives none).
    pub thesis: f64,
    /// The thesis's value as it prints it.
    pub thesis_text: &'static str,
    /// The experiment ([`Experiment::name`]) under the mm/lbf reading; the mm/N reading's
    /// is this with [`GainReading::suffix`].
    pub experiment: &'static str,
    /// The metric key in that experiment (`gains`: the experiment's gains in SI).
    pub metric: &'static str,
    /// Factor from the metric's SI unit to the row's unit.
    pub scale: f64,
    /// How the values compare.
    pub compare: Compare,
    /// Why fmc's value differs from the thesis's (or why it agrees).
    pub note: &'static str,
}

#[allow(clippy::too_many_arguments)]
const fn row(
    quantity: &'static str,
    source: &'static str,
    thesis: f64,
    thesis_text: &'static str,
    experiment: &'static str,
    metric: &'static str,
    compare: Compare,
    note: &'static str,
) -> ThesisRow {
    ThesisRow {
        quantity,
        source,
        thesis,
        thesis_text,
        experiment,
        metric,
        scale: 1.0,
        compare,
        note,
    }
}

const fn input(
    quantity: &'static str,
    thesis: f64,
    thesis_text: &'static str,
    experiment: &'static str,
    metric: &'static str,
    scale: f64,
) -> ThesisRow {
    ThesisRow {
        quantity,
        source: "table 6-3",
        thesis,
        thesis_text,
        experiment,
        metric,
        scale,
        compare: Compare::Input,
        note: "A parameter: the thesis's value.",
    }
}

const REG: &str = "force-regulation-compliant";
const K03: &str = "compliant-kp-0.03";
const TRP: &str = "force-tracking-pure";
const TRC: &str = "force-tracking-compliant";
const NOTE_GAINS: &str = "A parameter, printed without a unit: fmc runs it read as mm/lbf per \
    cycle and as mm/N per cycle (the values in SI per cycle beside).";
const NOTE_RATE: &str = "A parameter: the thesis's \"control bandwidth\" is its loop rate; fmc's \
    loop runs at it.";

/// Every row of the thesis's table 6-3 (force regulation, sections 4.3 and 4.4; force
/// tracking, section 4.5), the table's "best settling time" split into the three measures
/// it can mean.
pub const TABLE_6_3: &[ThesisRow] = &[
    row(
        "regulation, pure force: time to reach the target (s)",
        "table 6-3 \"best settling time\"; section 4.3.1 \"target achieved in approximately 1.3 s\"",
        1.3,
        "1.3",
        REG,
        "time_to_target_s",
        Compare::Ratio,
        "From the detected contact to the first time the force reaches 5 lbf. The per-cycle PID \
         under mm/lbf gets there in about half the thesis's time; under mm/N (gains ×4.45) in an \
         eighth. The thesis's words describe this measure.",
    ),
    row(
        "regulation, pure force: settling time, 2 % band (s)",
        "table 6-3",
        1.3,
        "1.3",
        REG,
        "settling_time_s",
        Compare::Ratio,
        "Under mm/lbf the first crossing is followed by a large overshoot (the integral term, \
         below) that takes seconds to decay; under mm/N the overshoot is smaller and shorter. \
         If the table's \"settling time\" is this measure, mm/N fits it.",
    ),
    row(
        "regulation, pure force: settling time, 5 % band (s)",
        "table 6-3",
        1.3,
        "1.3",
        REG,
        "settling_time_5pct_s",
        Compare::Ratio,
        "As the 2 % band.",
    ),
    row(
        "regulation, pure force: contact impulse over the transition zone (N·s)",
        "table 6-3; section 4.3.1, figure 4-10",
        0.375,
        "0.375 = (0.5 N)(0.75 s)",
        REG,
        "contact_impulse_Ns",
        Compare::Ratio,
        "fmc's zone runs from first touch until the force stops rising at the transition's rate; \
         the PID drives the force through the target to its overshoot peak, so the zone holds \
         tens of newtons. The thesis's 0.5 N is far below the 5 lbf target: its zone can only \
         be the first touch, before the controller pushed (an approach of 2.25 mm/s into \
         4391 N/m builds 7.4 N in 0.75 s, so even that is not a ramp at the approach speed).",
    ),
    input(
        "regulation, pure force: approach velocity (mm/s)",
        2.25,
        "2.25",
        REG,
        "approach_velocity_m_per_s",
        1e3,
    ),
    ThesisRow {
        note: NOTE_GAINS,
        ..input(
            "regulation, pure force: gains (K_P, K_V, K_I)",
            f64::NAN,
            "(0.1, 0.1, 0.01)",
            REG,
            "gains",
            1.0,
        )
    },
    ThesisRow {
        note: NOTE_RATE,
        ..input(
            "regulation, pure force: control bandwidth (Hz)",
            15.0,
            "15",
            REG,
            "control_rate_Hz",
            1.0,
        )
    },
    row(
        "regulation, compliant K = 0.03: settling time, 2 % band (s)",
        "table 6-3; section 4.4",
        6.0,
        "6",
        K03,
        "settling_time_s",
        Compare::Ratio,
        "A first-order approach, time constant T/(K k) with the scale's k = 4391 N/m: 2.25 s \
         under mm/lbf (2 % after about 4 time constants), 0.51 s under mm/N. Only mm/lbf is \
         near the thesis's 6 s.",
    ),
    row(
        "regulation, compliant K = 0.03: settling time, 5 % band (s)",
        "table 6-3; section 4.4",
        6.0,
        "6",
        K03,
        "settling_time_5pct_s",
        Compare::Ratio,
        "As the 2 % band (about 3 time constants).",
    ),
    row(
        "regulation, compliant K = 0.03: contact impulse (N·s)",
        "table 6-3",
        10.0,
        "~10",
        K03,
        "contact_impulse_Ns",
        Compare::Ratio,
        "The compliant law keeps the force rising at the approach's rate for seconds (mm/lbf) \
         or about a second (mm/N), so its zone is long and its impulse large, larger than the \
         PID's as in the thesis; the thesis gives no F or Δt for this one.",
    ),
    input(
        "regulation, compliant: approach velocity (mm/s)",
        2.5,
        "2.5",
        K03,
        "approach_velocity_m_per_s",
        1e3,
    ),
    ThesisRow {
        note: NOTE_GAINS,
        ..input(
            "regulation, compliant: gain K",
            0.03,
            "0.03",
            K03,
            "gains",
            1.0,
        )
    },
    ThesisRow {
        note: NOTE_RATE,
        ..input(
            "regulation, compliant: control bandwidth (Hz)",
            15.0,
            "15",
            K03,
            "control_rate_Hz",
            1.0,
        )
    },
    row(
        "tracking, pure force: time lag (% of the period)",
        "table 6-3; section 4.5, figure 4-14",
        4.0,
        "4",
        TRP,
        "lag_pct_period",
        Compare::Difference,
        "Signed, from the cross-correlation of reference and force after contact. The PID's \
         integral term tracks a 50 s sine without lag under either reading (the loop's time \
         constant is a fraction of a second); the thesis's 2 s lag is not explained by the gain \
         unit.",
    ),
    row(
        "tracking, pure force: contact impulse (N·s)",
        "table 6-3; section 4.5",
        2.0,
        "2.0 = (1.0 N)(2.0 s)",
        TRP,
        "contact_impulse_Ns",
        Compare::Ratio,
        "The reference starts at its 0.45 lbf (2.0 N) floor, so the transition ends as the force \
         reaches about 2 N, a few tenths of a second after touch, under both readings (the gains \
         hardly matter at 1.25 mm/s). The peak matches the thesis's order of force; the thesis's \
         2 s zone is four times longer.",
    ),
    input(
        "tracking, pure force: approach velocity (mm/s)",
        1.25,
        "1.25",
        TRP,
        "approach_velocity_m_per_s",
        1e3,
    ),
    ThesisRow {
        note: NOTE_GAINS,
        ..input(
            "tracking, pure force: gains (K_P, K_V, K_I)",
            f64::NAN,
            "(0.1, 0.1, 0.01)",
            TRP,
            "gains",
            1.0,
        )
    },
    ThesisRow {
        note: NOTE_RATE,
        ..input(
            "tracking, pure force: control bandwidth (Hz)",
            25.0,
            "25",
            TRP,
            "control_rate_Hz",
            1.0,
        )
    },
    row(
        "tracking, compliant K = 0.003: time lag (% of the period)",
        "table 6-3; section 4.5, figure 4-15",
        4.0,
        "4",
        TRC,
        "lag_pct_period",
        Compare::Difference,
        "First order, time constant T/(K k) = 13.5 s under mm/lbf, 3.0 s under mm/N: mm/N is \
         near the thesis's 4 %. But section 4.5 says all parameters were those of regulation \
         (K = 0.03): read so, mm/lbf comes near 4 % (next table). The lag cannot tell the \
         readings apart while the gain itself is in doubt.",
    ),
    row(
        "tracking, compliant: contact impulse (N·s)",
        "table 6-3; section 4.5",
        2.975,
        "2.975 = (1.7 N)(1.75 s)",
        TRC,
        "contact_impulse_Ns",
        Compare::Ratio,
        "As for the PID: the zone ends when the force reaches the 2 N floor. The peak (about 2 N) \
         is near the thesis's 1.7 N; the thesis's zone is four times longer. The compliant \
         law's impulse is not larger than the PID's here: at 1.25 mm/s the approach, not the \
         law, makes the transition.",
    ),
    input(
        "tracking, compliant: approach velocity (mm/s)",
        1.25,
        "1.25",
        TRC,
        "approach_velocity_m_per_s",
        1e3,
    ),
    ThesisRow {
        note: NOTE_GAINS,
        ..input(
            "tracking, compliant: gain K",
            0.003,
            "0.003",
            TRC,
            "gains",
            1.0,
        )
    },
    ThesisRow {
        note: NOTE_RATE,
        ..input(
            "tracking, compliant: control bandwidth (Hz)",
            25.0,
            "25",
            TRC,
            "control_rate_Hz",
            1.0,
        )
    },
];

/// The numbers of chapter 4 outside table 6-3, and fmc's runs that test a reading.
pub const CHAPTER_4: &[ThesisRow] = &[
    row(
        "regulation, pure force: contact after the start (s)",
        "section 4.3.1, figure 4-9",
        4.0,
        "4",
        REG,
        "contact_time_s",
        Compare::Input,
        "By construction: the scale's plane sits 9 mm below the tool (compliant-scale.toml), 4 s \
         at 2.25 mm/s; detection (0.25 lbf through the 16-point average) adds about 0.2 s.",
    ),
    row(
        "regulation, pure force: overshoot (%)",
        "figure 4-9 (not stated)",
        f64::NAN,
        "—",
        REG,
        "overshoot_pct",
        Compare::Report,
        "The per-cycle integral term (next row and the section below).",
    ),
    row(
        "regulation, pure force without K_I: overshoot (%)",
        "fmc only: PID (0.1, 0.1, 0)",
        f64::NAN,
        "—",
        "force-regulation-compliant-ki-0",
        "overshoot_pct",
        Compare::Report,
        "Without the integral term the overshoot all but vanishes under both readings.",
    ),
    row(
        "regulation, compliant K = 0.03: overshoot (%)",
        "section 4.4, figure 4-13",
        14.0,
        "≈ 14",
        K03,
        "overshoot_pct",
        Compare::Ratio,
        "A first-order law on a spring cannot overshoot by 14 % without lag in the loop \
         comparable to its time constant; fmc's loop lags by about one cycle (the servo) and half \
         a cycle (the 16-point average over the 240 Hz stream), too little under either reading. \
         The thesis's loop had more lag than fmc models.",
    ),
    row(
        "regulation, compliant K = 0.01: settling time, 2 % band (s)",
        "section 4.4",
        10.0,
        "10",
        "compliant-kp-0.01",
        "settling_time_s",
        Compare::Ratio,
        "Time constant 6.75 s (mm/lbf) or 1.52 s (mm/N); the thesis's 10 s lies between. The \
         thesis's three settling times (6, 10, > 20 s for K = 0.03, 0.01, 0.003) do not scale as \
         1/K, so no single unit fits all three.",
    ),
    row(
        "regulation, compliant K = 0.01: settling time, 5 % band (s)",
        "section 4.4",
        10.0,
        "10",
        "compliant-kp-0.01",
        "settling_time_5pct_s",
        Compare::Ratio,
        "As the 2 % band.",
    ),
    row(
        "regulation, compliant K = 0.01: overshoot (%)",
        "section 4.4 \"no overshoot\"",
        0.0,
        "none",
        "compliant-kp-0.01",
        "overshoot_pct",
        Compare::Report,
        "None under either reading.",
    ),
    row(
        "regulation, compliant K = 0.003: settling time, 2 % band (s)",
        "section 4.4 \"more than 20 seconds\"",
        20.0,
        "> 20",
        "compliant-kp-0.003",
        "settling_time_s",
        Compare::AtLeast,
        "Time constant 22.5 s under mm/lbf: not settled in the 56 s after contact (—), as the \
         thesis says; under mm/N 5.1 s, settled in under 20 s, which contradicts it.",
    ),
    row(
        "regulation, compliant K = 0.003: settling time, 5 % band (s)",
        "section 4.4 \"more than 20 seconds\"",
        20.0,
        "> 20",
        "compliant-kp-0.003",
        "settling_time_5pct_s",
        Compare::AtLeast,
        "As the 2 % band.",
    ),
    row(
        "cork pad, pure force: contact impulse (N·s)",
        "section 4.3.2, figure 4-12",
        22.5,
        "22.5 = (30 N)(0.75 s)",
        "force-regulation-stiff",
        "contact_impulse_Ns",
        Compare::Ratio,
        "Per-cycle loop gain K_P k = 2.2 (mm/lbf) or 10 (mm/N) on 1.0e5 N/m: above 2, so the \
         loop is unstable under both readings and the contact is a train of impacts. fmc's zone \
         ends at the first impact's peak, after about a tenth of a second; the thesis's 0.75 s \
         spans more of the train. The pad's stiffness is fmc's estimate, and under mm/lbf it \
         decides the instability: fmc's runs settle below about 9e4 N/m (cork-pad.toml).",
    ),
    row(
        "cork pad, pure force: largest force in the transition zone (N)",
        "section 4.3.2 (the F of F·Δt)",
        30.0,
        "30",
        "force-regulation-stiff",
        "contact_peak_force_N",
        Compare::Ratio,
        "The first impact's peak; it scales with the gain, and with the pad's assumed stiffness.",
    ),
    row(
        "tracking, compliant K = 0.03 (section 4.5's \"all parameters the same\"): time lag (% of the period)",
        "section 4.5",
        4.0,
        "4",
        "force-tracking-compliant-kp-0.03",
        "lag_pct_period",
        Compare::Difference,
        "Time constant 1.35 s under mm/lbf, 0.30 s under mm/N: with the regulation gain, \
         mm/lbf is near the thesis's 4 %.",
    ),
];

/// Runs the chapter-4 experiments ([`experiments::force_control`]): `robot` is the robot
/// file, `environments` the folder with `compliant-scale.toml` and `cork-pad.toml`.
///
/// # Errors
/// [`ReproError`] when a file cannot be read or a run fails.
pub fn run(robot: &Path, environments: &Path) -> Result<Vec<Experiment>, ReproError> {
    experiments::force_control(robot, environments)
}

/// As [`run`], with the robot file read with `options` (a URDF's tip and the joints held
/// off its chain).
///
/// # Errors
/// As [`run`].
pub fn run_with(
    robot: &Path,
    options: &fmc_model::LoadOptions,
    environments: &Path,
) -> Result<Vec<Experiment>, ReproError> {
    experiments::force_control_with(robot, options, environments)
}

/// The inputs of the chapter-4 experiments: the robot file and the folder of the test
/// surfaces.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Inputs {
    /// The robot file.
    pub robot: PathBuf,
    /// The folder with `compliant-scale.toml` and `cork-pad.toml`.
    pub environments: PathBuf,
}

impl Inputs {
    /// `robot` and `environments` where given, else [`crate::ROBOT_FIXTURE`] and
    /// [`crate::ENVIRONMENTS_FIXTURE`] found by `find` (a fixture path relative to the
    /// fixtures directory, to a path or an error).
    ///
    /// # Errors
    /// `find`'s error for a default it cannot find.
    ///
    /// ```
    /// use std::path::{Path, PathBuf};
    /// use fmc_repro::force_control::Inputs;
    /// let find = |rel: &str| Ok::<_, ()>(Path::new("/fixtures").join(rel));
    /// let i = Inputs::resolve(Some(Path::new("arm.urdf")), None, find)?;
    /// assert_eq!(i.robot, PathBuf::from("arm.urdf"));
    /// assert_eq!(i.environments, PathBuf::from("/fixtures/environments"));
    /// # Ok::<(), ()>(())
    /// ```
    pub fn resolve<E>(
        robot: Option<&Path>,
        environments: Option<&Path>,
        find: impl Fn(&str) -> Result<PathBuf, E>,
    ) -> Result<Inputs, E> {
        let or_find = |p: Option<&Path>, rel| p.map_or_else(|| find(rel), |p| Ok(p.to_path_buf()));
        Ok(Inputs {
            robot: or_find(robot, crate::ROBOT_FIXTURE)?,
            environments: or_find(environments, crate::ENVIRONMENTS_FIXTURE)?,
        })
    }
}

/// The experiments as text: one line per run with its metrics and why it stopped, then
/// table 6-3 with the thesis's values and this reproduction's under both readings of the
/// gain unit.
#[derive(Debug, Clone, Copy)]
pub struct Listing<'a>(pub &'a [Experiment]);

impl std::fmt::Display for Listing<'_> {
    fn fmt(&self, out: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let exps = self.0;
        writeln!(
            out,
            "chapter-4 experiments on the simulated testbed ({} runs; -mm-per-n: the gains read \
             as mm/N per cycle instead of mm/lbf per cycle)",
            exps.len()
        )?;
        for e in exps {
            let m = e
                .metrics
                .iter()
                .map(|(k, v)| format!("{k} {}", show_metric(k, *v)))
                .collect::<Vec<_>>()
                .join(", ");
            writeln!(out, "  {:<44} {m} ({})", e.name, e.stopped)?;
        }
        writeln!(
            out,
            "table 6-3 (thesis | fmc, mm/lbf per cycle | fmc, mm/N per cycle):"
        )?;
        for row in TABLE_6_3 {
            writeln!(
                out,
                "  {:<78} {:<24} | {:<34} | {}",
                row.quantity,
                row.thesis_text,
                row_text(row, exps, GainReading::MmPerLbf),
                row_text(row, exps, GainReading::MmPerN)
            )?;
        }
        Ok(())
    }
}

/// The value of metric `key` of experiment `name` (`None` if either is missing or the
/// metric was not reached).
pub fn metric(exps: &[Experiment], name: &str, key: &str) -> Option<f64> {
    exps.iter()
        .find(|e| e.name == name)?
        .metrics
        .iter()
        .find(|(k, _)| *k == key)?
        .1
}

/// The reading of the gain unit a row's numbers are closer to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Closer {
    /// mm/lbf per cycle is closer (or alone agrees).
    MmPerLbf,
    /// mm/N per cycle is closer (or alone agrees).
    MmPerN,
    /// Both agree, or both are equally close.
    Both,
    /// Neither agrees (an [`Compare::AtLeast`] row both readings contradict).
    Neither,
}

impl ThesisRow {
    /// The name of this row's experiment under `reading`.
    pub fn experiment_in(&self, reading: GainReading) -> String {
        format!("{}{}", self.experiment, reading.suffix())
    }

    /// fmc's value of this row under the mm/lbf reading, in the row's unit.
    pub fn value(&self, exps: &[Experiment]) -> Option<f64> {
        self.value_in(exps, GainReading::MmPerLbf)
    }

    /// fmc's value of this row under `reading`, in the row's unit.
    pub fn value_in(&self, exps: &[Experiment], reading: GainReading) -> Option<f64> {
        metric(exps, &self.experiment_in(reading), self.metric).map(|v| v * self.scale)
    }

    /// Which reading fmc's values are closer to, and whether even the closer one is far
    /// from the thesis (beyond a factor of 2, or half the value for [`Compare::Difference`]);
    /// `None` for inputs, reported rows, or when the experiments are missing.
    pub fn closer(&self, exps: &[Experiment]) -> Option<(Closer, bool)> {
        let has = |r: GainReading| exps.iter().any(|e| e.name == self.experiment_in(r));
        if !(has(GainReading::MmPerLbf) && has(GainReading::MmPerN)) {
            return None;
        }
        let a = self.value_in(exps, GainReading::MmPerLbf);
        let b = self.value_in(exps, GainReading::MmPerN);
        let t = self.thesis;
        let pick = |da: f64, db: f64, far: f64| {
            let c = if !da.is_finite() && !db.is_finite() {
                Closer::Neither
            } else if da.is_finite() && db.is_finite() && (da - db).abs() <= 1e-9 * (da + db) {
                Closer::Both
            } else if da < db {
                Closer::MmPerLbf
            } else {
                Closer::MmPerN
            };
            Some((c, da.min(db) > far))
        };
        let distance = |v: Option<f64>, f: &dyn Fn(f64) -> f64| v.map_or(f64::INFINITY, f);
        match self.compare {
            Compare::Ratio => pick(
                distance(a, &|v| {
                    if v > 0.0 {
                        (v / t).ln().abs()
                    } else {
                        f64::INFINITY
                    }
                }),
                distance(b, &|v| {
                    if v > 0.0 {
                        (v / t).ln().abs()
                    } else {
                        f64::INFINITY
                    }
                }),
                2f64.ln(),
            ),
            Compare::Difference => pick(
                distance(a, &|v| (v - t).abs()),
                distance(b, &|v| (v - t).abs()),
                0.5 * t.abs(),
            ),
            Compare::AtLeast => {
                let ok = |v: Option<f64>| v.is_none_or(|v| v >= t);
                let c = match (ok(a), ok(b)) {
                    (true, true) => Closer::Both,
                    (true, false) => Closer::MmPerLbf,
                    (false, true) => Closer::MmPerN,
                    (false, false) => Closer::Neither,
                };
                Some((c, c == Closer::Neither))
            }
            Compare::Input | Compare::Report => None,
        }
    }
}

/// A number to three significant figures: plain for magnitudes from 0.001 to 99 999,
/// otherwise in scientific notation (`7.63e-5`); `0` for zero.
pub fn sig(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    if x == 0.0 {
        return "0".into();
    }
    let a = x.abs();
    if (1e-3..1e5).contains(&a) {
        let decimals = (2 - a.log10().floor() as i32).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{x:.2e}")
    }
}

/// The unit of a metric key, from its suffix, in words for a reader (`_m_per_N` → `m/N`,
/// `_Ns` → `N·s`, `_pct_period` → `% of the period`, `_ratio` → ``).
pub fn unit_of_key(key: &str) -> &'static str {
    const UNITS: &[(&str, &str)] = &[
        ("_m_per_Ns", "m/(N·s)"),
        ("_m_per_N_per_cycle", "m/N per cycle"),
        ("_m_per_N", "m/N"),
        ("_m_per_s", "m/s"),
        ("_m_s", "m/s"),
        ("_pct_period", "% of the period"),
        ("_pct", "%"),
        ("_Ns", "N·s"),
        ("_Hz", "Hz"),
        ("_N", "N"),
        ("_ratio", ""),
        ("_s", "s"),
        ("_m", "m"),
    ];
    UNITS
        .iter()
        .find(|(s, _)| key.ends_with(s))
        .map_or("", |(_, u)| u)
}

/// A metric value with its unit (`7.63e-5 m`), `—` when not reached or not applicable.
pub fn show_metric(key: &str, v: Option<f64>) -> String {
    match v {
        None => "—".into(),
        Some(v) => {
            let u = unit_of_key(key);
            if u.is_empty() {
                sig(v)
            } else {
                format!("{} {u}", sig(v))
            }
        }
    }
}

/// fmc's entry for a row under `reading`, as the report prints it: the value; for an
/// impulse also the zone's peak force and length; for `gains` the SI gains per cycle.
pub fn row_text(r: &ThesisRow, exps: &[Experiment], reading: GainReading) -> String {
    let name = r.experiment_in(reading);
    let m = |k: &str| metric(exps, &name, k);
    if !exps.iter().any(|e| e.name == name) {
        return "—".into();
    }
    match r.metric {
        "gains" => {
            let (p, v, i) = (
                m("kp_m_per_N_per_cycle"),
                m("kv_m_per_N_per_cycle"),
                m("ki_m_per_N_per_cycle"),
            );
            match (p, v, i) {
                (Some(p), Some(v), Some(i)) if v == 0.0 && i == 0.0 => format!("{} m/N", sig(p)),
                (Some(p), Some(v), Some(i)) => {
                    format!("({}, {}, {}) m/N", sig(p), sig(v), sig(i))
                }
                _ => "—".into(),
            }
        }
        "contact_impulse_Ns" => match (
            r.value_in(exps, reading),
            m("contact_peak_force_N"),
            m("contact_window_s"),
        ) {
            (Some(v), Some(f), Some(w)) => {
                format!("{} (peak {} N over {} s)", sig(v), sig(f), sig(w))
            }
            _ => "— (no transition zone)".into(),
        },
        _ => r.value_in(exps, reading).map_or("—".into(), sig),
    }
}

fn closer_text(r: &ThesisRow, exps: &[Experiment]) -> String {
    match r.closer(exps) {
        None => match r.compare {
            Compare::Input => "input".into(),
            _ => "".into(),
        },
        Some((c, far)) => {
            let s = match c {
                Closer::MmPerLbf => "mm/lbf",
                Closer::MmPerN => "mm/N",
                Closer::Both => "both",
                Closer::Neither => "neither",
            };
            if far && c != Closer::Neither {
                format!("{s} (both far)")
            } else {
                s.to_string()
            }
        }
    }
}

fn table(md: &mut String, rows: &[ThesisRow], exps: &[Experiment]) {
    md.push_str(
        "| quantity | where | thesis | fmc, mm/lbf per cycle | fmc, mm/N per cycle | closer | note |\n\
         | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for r in rows {
        md.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} |\n",
            r.quantity,
            r.source,
            r.thesis_text,
            row_text(r, exps, GainReading::MmPerLbf),
            row_text(r, exps, GainReading::MmPerN),
            closer_text(r, exps),
            r.note
        ));
    }
}

/// One experiment as JSON: `{"name", "reading", "metrics": {key: value or null},
/// "stopped"}`; `reading` is `mm/lbf per cycle`, `mm/N per cycle` or null (the thesis
/// states the unit).
pub fn experiment_json(e: &Experiment) -> serde_json::Value {
    let mut map = serde_json::Map::new();
    for (k, v) in &e.metrics {
        map.insert(
            k.to_string(),
            v.map_or(serde_json::Value::Null, serde_json::Value::from),
        );
    }
    serde_json::json!({
        "name": e.name,
        "robot": e.robot,
        "reading": e.reading.map(GainReading::label),
        "metrics": map,
        "stopped": e.stopped,
    })
}

/// Every experiment as JSON: `{"experiments": [...]}` (what `summary.json` holds and
/// `fmc reproduce force-control --json` prints).
pub fn summary_json(exps: &[Experiment]) -> serde_json::Value {
    serde_json::json!({"experiments": exps.iter().map(experiment_json).collect::<Vec<_>>()})
}

/// An experiment's series as CSV: the column names, then one row per sample, every number
/// exact (shortest round-trip form).
pub fn series_csv(e: &Experiment) -> String {
    let mut s = e.columns.join(",");
    s.push('\n');
    for row in &e.series {
        s.push_str(
            &row.iter()
                .map(|x| format!("{x}"))
                .collect::<Vec<_>>()
                .join(","),
        );
        s.push('\n');
    }
    s
}

/// Writes the reproduction into `dir` (made if missing): `<name>.csv` per experiment,
/// `summary.json`, the figures and `report.md`.
///
/// # Errors
/// [`ReproError::Io`], [`ReproError::Plot`] or [`ReproError::Json`] when something
/// cannot be written.
pub fn write_into(dir: &Path, exps: &[Experiment]) -> Result<(), ReproError> {
    crate::create_dir(dir)?;
    for e in exps {
        write_file(&dir.join(format!("{}.csv", e.name)), &series_csv(e))?;
    }
    write_file(
        &dir.join("summary.json"),
        &(serde_json::to_string_pretty(&summary_json(exps))? + "\n"),
    )?;
    let figures = plot::experiment_figures(dir, exps)?;
    write_file(&dir.join("report.md"), &report(exps, &figures))
}

/// The rows of `rows` whose closer reading is `c` (not counting rows where even the closer
/// one is far), as a list of their quantities.
fn favouring(rows: &[&ThesisRow], exps: &[Experiment], c: Closer) -> Vec<&'static str> {
    rows.iter()
        .filter(|r| r.closer(exps).is_some_and(|(k, far)| k == c && !far))
        .map(|r| r.quantity)
        .collect()
}

/// The damping ratio, natural frequency (rad/s) and slow zero (rad/s) of the per-cycle
/// PID on a spring `k`, in the continuous approximation: `u = K_V e + (K_P/T)∫e +
/// (K_I/T²)∬e`, `F = k u`.
pub fn pid_on_spring(kp: f64, kv: f64, ki: f64, t: f64, k: f64) -> (f64, f64, f64) {
    let lead = 1.0 + k * kv;
    let a = k * kp / (t * lead);
    let b = k * ki / (t * t * lead);
    let wn = b.sqrt();
    let zeta = a / (2.0 * wn);
    // Zeros of K_V s² + (K_P/T) s + K_I/T²: the slow one.
    let (p, q) = (kp / (t * kv), ki / (t * t * kv));
    let zero = 0.5 * (p - (p * p - 4.0 * q).max(0.0).sqrt());
    (zeta, wn, zero)
}

/// `report.md` of the force-control reproduction: how the thesis and fmc measure, table
/// 6-3 and chapter 4's other numbers under both readings with a note on every row, which
/// reading the numbers favour, the integral term, section 4.2's hand-guided experiments,
/// every experiment's metrics and stop reason, and the figures with their captions.
pub fn report(exps: &[Experiment], figures: &[FigureFile]) -> String {
    let mut md = String::from("# Chapter 4 force-control experiments on the simulated testbed\n\n");
    if let Some(r) = exps
        .first()
        .map(|e| e.robot.as_str())
        .filter(|r| !r.is_empty())
    {
        md.push_str(&format!(
            "**Robot:** `{r}`, its tool starting at the nominal tool pose (the PowerCube's \
             nominal joints; another arm's by inverse kinematics). The prose describes the \
             runs on the thesis's PowerCube (`powercube-6dof`); the tables and figures are \
             this robot's.\n\n"
        ));
    }
    md.push_str(
        "\
         Generated by `fmc reproduce force-control --out DIR` (or `fmc reproduce`), from the \
         fixtures and fixed seeds: the same numbers on every machine. The readings of the \
         thesis and the parameters are in `docs/control.md`. Nothing is tuned toward the \
         thesis: the parameters are the thesis's, the surfaces its (the scale, eq. 4-13) or \
         estimated (the cork pad, `fixtures/environments/cork-pad.toml`).\n\n\
         **Two readings of the gain unit.** Section 4.2 gives its gains in mm/lbf; the PID \
         (0.1, 0.1, 0.01) of section 4.3 and the compliant K = 0.003 / 0.01 / 0.03 of section \
         4.4 come without a unit. Every contact experiment runs twice: with the gains read as \
         **mm/lbf per control cycle** (its plain name) and as **mm/N per cycle** (the name \
         ends in `-mm-per-n`; the gains are 4.448 times larger in SI). Both are per cycle: the \
         thesis's laws are delta controllers (section 4.8).\n\n\
         **The loop.** The experiments run on the loop that `fmc run` and the hardware path \
         use (`fmc_cell::Cell::run_controller`, the `sim` cell), not on a separate \
         experiment rig as before; against that rig's numbers: (1) the sensor streams at \
         240 Hz whatever the control rate, where the rig streamed round(240 T) readings a \
         period (250 Hz at 25 Hz), so the 16-point average spans 67 ms and the tracking runs \
         detect contact one cycle earlier (7.52 s, was 7.56 s); (2) the bias is taken after \
         the move to the start pose, from the stream, so each run sees another noise \
         sequence — threshold measures on slow approaches (time to target of compliant \
         control, the tracking runs' contact impulse) moved by up to a third, the rest by a \
         few %; (3) the supervisor judges contact: on the cork pad the PID's contact is a \
         train of impacts, and the run stops `contact-lost` at the third loss of contact \
         where the rig ran on — the thesis too did not pursue it, the impulses being beyond \
         the manipulator's quasi-static force limits (section 4.3.2).\n\n\
         ## How the thesis measures, and how fmc does\n\n\
         - **Contact impulse** `contact_impulse_Ns` (sections 4.3.1, 4.3.2, 4.5; figure 4-10): \
         the thesis's `|F·Δt|` is the contact force over the shaded contact-transition zone of \
         figure 4-10 times the zone's length. fmc integrates the true contact force, `∫|F| dt`, \
         over the zone from the first touch (where the first ramp of the force extrapolates to \
         zero) until the force stops rising at the transition's rate: the first cycle whose \
         force rate `ΔF/Δt` is at most a tenth of the largest since the touch (a peak, a \
         plateau or a fall; `fmc_criteria::response::contact_window`). It reports the zone's \
         peak force `contact_peak_force_N` (the thesis's F, if F is a peak) and length \
         `contact_window_s` (its Δt). The measure fmc reported before, the force excess over \
         the reference in the 5 s after contact, is `overshoot_area_Ns`.\n\
         - **Time to target** `time_to_target_s` (section 4.3.1, \"the desired target force value \
         is achieved in approximately 1.3 seconds\", figure 4-9): from the detected contact to \
         the first time the force reaches the reference, interpolated between cycles.\n\
         - **Settling** `settling_time_s` (2 % band) and `settling_time_5pct_s` (5 %): from \
         the detected contact until the force stays in the band (table 6-3's \"settling time\", \
         section 4.4). `—`: not within the run.\n\
         - **Overshoot** `overshoot_pct` (section 4.4: 14 % at K = 0.03): the largest force after \
         contact above the reference, % of it, for the PID and compliant control alike.\n\
         - **Lag** `lag_s`, `lag_pct_period` (section 4.5, table 6-3): signed (positive: the \
         force lags the reference), the shift within ±¼ period that maximises the normalised \
         cross-correlation of reference and force after contact, refined between samples by a \
         parabola through the peak.\n\n\
         Times are from the detected contact (`contact_time_s`: 0.25 lbf through the sensor's \
         16-point average), forces the true normal contact force of the simulated surface.\n\n\
         ## Table 6-3, thesis vs fmc\n\n\
         \"closer\": the reading whose value is nearer the thesis's (by ratio; by difference for \
         lags); \"both far\": even the nearer is off by more than a factor of 2 (half the value \
         for lags).\n\n",
    );
    table(&mut md, TABLE_6_3, exps);
    md.push_str("\n## Chapter 4 outside table 6-3\n\n");
    table(&mut md, CHAPTER_4, exps);

    // Which reading.
    let all: Vec<&ThesisRow> = TABLE_6_3.iter().chain(CHAPTER_4).collect();
    let lbf = favouring(&all, exps, Closer::MmPerLbf);
    let n = favouring(&all, exps, Closer::MmPerN);
    let far: Vec<&str> = all
        .iter()
        .filter(|r| r.closer(exps).is_some_and(|(_, far)| far))
        .map(|r| r.quantity)
        .collect();
    let list = |v: &[&str]| {
        if v.is_empty() {
            "none".to_string()
        } else {
            v.join("; ")
        }
    };
    md.push_str(&format!(
        "\n## Which reading the thesis's numbers favour\n\n\
         Rows where one reading lands within a factor of 2 of the thesis (or, for a bound, \
         alone agrees with it) and is the nearer: **mm/lbf per cycle** {} — {}. **mm/N per \
         cycle** {} — {}. Rows where both are far: {}.\n\n",
        lbf.len(),
        list(&lbf),
        n.len(),
        list(&n),
        list(&far)
    ));
    let val = |name: &str, r: GainReading, k: &str| {
        metric(exps, &format!("{name}{}", r.suffix()), k)
            .map_or("not reached".to_string(), |v| format!("{} s", sig(v)))
    };
    let pct = |name: &str, r: GainReading| {
        metric(exps, &format!("{name}{}", r.suffix()), "lag_pct_period")
            .map_or("—".to_string(), |v| format!("{} %", sig(v)))
    };
    let (l, n) = (GainReading::MmPerLbf, GainReading::MmPerN);
    md.push_str(&format!(
        "**The numbers favour mm/lbf per cycle.** The rows that test the unit most directly \
         are those set by first-order dynamics of which fmc has every parameter — the thesis's \
         gain, its loop rate and the stiffness it measured for the scale (eq. 4-13): compliant \
         control approaches its target with the time constant T/(K k) (the test \
         `crates/fmc-repro/tests/chapter4.rs` checks fmc's runs against it). Under mm/lbf, \
         K = 0.03 settles in {} (5 %) / {} (2 %), the thesis about 6 s, and K = 0.003 is \
         {} / {} within the run, the thesis more than 20 s; under mm/N they settle in {} / {} \
         and {} / {}, contradicting both statements. The PID's time to reach 5 lbf, which is \
         what section 4.3.1 describes, is {} under mm/lbf and {} under mm/N, against 1.3 s. \
         mm/lbf is also the unit section 4.2 states for the gains of the same family of delta \
         controllers.\n\n\
         The rows that favour mm/N do not outweigh these. The PID *settles* under mm/N in {} \
         (5 %) / {} (2 %), near the table's 1.3 s, but only if the table's \"settling time\" \
         is a settling time while the text describes the first crossing. The compliant \
         tracking lag is {} under mm/N with table 6-3's K = 0.003 ({} under mm/lbf), but {} \
         under mm/lbf with section 4.5's \"all parameters the same\" K = 0.03: against 4 % it \
         tests which gain the thesis ran, not its unit. K = 0.01's 10 s lies between the two \
         readings ({} / {} under mm/lbf, {} / {} under mm/N, 5 % / 2 %); the thesis's three \
         compliant settling times do not scale as 1/K, so no single unit fits all of them. The \
         impulses do not decide: they hang on a zone the thesis does not define beyond figure \
         4-10 (its 0.5 N at 2.25 mm/s into 4391 N/m is not even the ramp an approach makes); \
         most of them are far from fmc under both readings, and at 1.25 mm/s the approach, not \
         the gain, makes the transition. Nor does the 14 % overshoot, which needs more loop lag \
         than either reading has.\n",
        val(K03, l, "settling_time_5pct_s"),
        val(K03, l, "settling_time_s"),
        val("compliant-kp-0.003", l, "settling_time_5pct_s"),
        val("compliant-kp-0.003", l, "settling_time_s"),
        val(K03, n, "settling_time_5pct_s"),
        val(K03, n, "settling_time_s"),
        val("compliant-kp-0.003", n, "settling_time_5pct_s"),
        val("compliant-kp-0.003", n, "settling_time_s"),
        val(REG, l, "time_to_target_s"),
        val(REG, n, "time_to_target_s"),
        val(REG, n, "settling_time_5pct_s"),
        val(REG, n, "settling_time_s"),
        pct(TRC, n),
        pct(TRC, l),
        pct("force-tracking-compliant-kp-0.03", l),
        val("compliant-kp-0.01", l, "settling_time_5pct_s"),
        val("compliant-kp-0.01", l, "settling_time_s"),
        val("compliant-kp-0.01", n, "settling_time_5pct_s"),
        val("compliant-kp-0.01", n, "settling_time_s"),
    ));

    // The integral term.
    let reg = |r: GainReading, k: &str| metric(exps, &format!("{REG}{}", r.suffix()), k);
    let ki0 = |r: GainReading, k: &str| {
        metric(
            exps,
            &format!("force-regulation-compliant-ki-0{}", r.suffix()),
            k,
        )
    };
    let s = |v: Option<f64>| v.map_or("—".to_string(), sig);
    md.push_str("\n## The integral term and the regulation overshoot\n\n");
    let mut lines = Vec::new();
    for r in GainReading::ALL {
        let (Some(kp), Some(kv), Some(ki), Some(rate)) = (
            reg(r, "kp_m_per_N_per_cycle"),
            reg(r, "kv_m_per_N_per_cycle"),
            reg(r, "ki_m_per_N_per_cycle"),
            reg(r, "control_rate_Hz"),
        ) else {
            continue;
        };
        let (zeta, wn, zero) =
            pid_on_spring(kp, kv, ki, 1.0 / rate, fmc_sim::COMPLIANT_SCALE_N_PER_M);
        lines.push(format!(
            "| {} | {} % | {} % | {} s | {} s | {} | {} rad/s | {} rad/s |\n",
            r.label(),
            s(reg(r, "overshoot_pct")),
            s(ki0(r, "overshoot_pct")),
            s(reg(r, "settling_time_s")),
            s(ki0(r, "settling_time_s")),
            sig(zeta),
            sig(wn),
            sig(zero)
        ));
    }
    md.push_str(&format!(
        "fmc runs eq. 4-10 once per cycle as a displacement, `Δu_k = K_P e_k + K_V (e_k − \
         e_{{k−1}}) + K_I Σ_j e_j`. The arm's position is the sum of the Δu, so `K_P` already \
         integrates the force error once (the tool moves at a speed proportional to it, which \
         alone would give a first-order approach) and `K_I` integrates it twice. On the \
         scale's spring the loop is then second order — in the continuous approximation `(1 + \
         k K_V) s² + (k K_P/T) s + k K_I/T² = 0`, with a zero near `−K_I/(K_P T)` — and the \
         per-cycle integral term is what makes the regulation overshoot: {} % under mm/lbf, {} % \
         under mm/N. Without it (`K_I = 0`, not an experiment of the thesis) the overshoot all \
         but vanishes:\n\n\
         | reading | overshoot | overshoot, K_I = 0 | settling (2 %) | settling (2 %), K_I = 0 | damping ratio ζ | natural frequency ω_n | slow zero |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- |\n",
        s(reg(GainReading::MmPerLbf, "overshoot_pct")),
        s(reg(GainReading::MmPerN, "overshoot_pct")),
    ));
    for l in lines {
        md.push_str(&l);
    }
    md.push_str(
        "\nThe slow zero sits close to ω_n, which is why the overshoot is larger than ζ alone \
         would give. The thesis writes eq. 4-10 as a velocity command with `∫e dt`; a \
         per-cycle sum is the delta controller of section 4.8 but not the only possible \
         discretisation, and the thesis does not report the overshoot of figure 4-9.\n",
    );

    // Section 4.2.
    md.push_str(
        "\n## Section 4.2: accommodation, virtual spring, virtual fixture\n\n\
         | quantity | thesis | fmc | note |\n| --- | --- | --- | --- |\n",
    );
    let m = |name: &str, k: &str| metric(exps, name, k);
    let shown = |name: &str, k: &str| show_metric(k, m(name, k));
    md.push_str(&format!(
        "| accommodation slope along x, velocity per force | K/T = {} | {} | The velocity follows the measured force a cycle later (the servo); the slope is a few % under K/T because the dead band and the 16-point average remove some force. |\n",
        shown("accommodation", "expected_slope_x_m_per_Ns"),
        shown("accommodation", "slope_x_m_per_Ns")
    ));
    md.push_str(&format!(
        "| accommodation slope along z | K/T = {} | {} | As x. |\n",
        shown("accommodation", "expected_slope_z_m_per_Ns"),
        shown("accommodation", "slope_z_m_per_Ns")
    ));
    md.push_str(&format!(
        "| slope z / slope x | 1.5 (\"1.5 times\", section 4.2) | {} | The gains' ratio 5.25/3.5. |\n",
        shown("accommodation", "slope_z_over_x_ratio")
    ));
    md.push_str(&format!(
        "| figure-of-eight extent, x × z | ±450 mm × −200..250 mm (figure 4-1) | {} × {} | fmc's hand pushes gently enough to stay under the supervisor's 50 mm/s; the thesis's figure would need about 220 mm/s. |\n",
        shown("accommodation", "x_range_m"),
        shown("accommodation", "z_range_m")
    ));
    md.push_str(&format!(
        "| virtual-spring compliance along x | 10 mm/lbf = {} | {} | From the static end of each push. |\n",
        shown("virtual-spring", "expected_compliance_x_m_per_N"),
        shown("virtual-spring", "compliance_x_m_per_N")
    ));
    md.push_str(&format!(
        "| virtual-spring compliance along z | 7 mm/lbf = {} | {} | As x. |\n",
        shown("virtual-spring", "expected_compliance_z_m_per_N"),
        shown("virtual-spring", "compliance_z_m_per_N")
    ));
    md.push_str(&format!(
        "| return to the equilibrium after release, largest error | \"settles down to equilibrium\" (figure 4-6) | {} | |\n",
        shown("virtual-spring", "return_error_m")
    ));
    md.push_str(&format!(
        "| largest / RMS distance from the fixture plane | a hard constraint (figure 4-7) | {} / {} | Drift off the plane (servo lag on the projected command) is removed every cycle. |\n\n",
        shown("virtual-fixture", "max_plane_error_m"),
        shown("virtual-fixture", "rms_plane_error_m")
    ));

    // Every experiment.
    md.push_str(
        "## Every experiment\n\nThe contact experiments side by side under both readings \
         (`—`: not reached within the run, or not applicable).\n\n",
    );
    let bases: Vec<&Experiment> = exps
        .iter()
        .filter(|e| e.reading == Some(GainReading::MmPerLbf))
        .collect();
    for e in &bases {
        let twin = exps
            .iter()
            .find(|x| x.name == format!("{}{}", e.name, GainReading::MmPerN.suffix()));
        md.push_str(&format!(
            "### {}\n\nstopped: {} (mm/lbf), {} (mm/N)\n\n| metric | mm/lbf per cycle | mm/N per cycle |\n| --- | --- | --- |\n",
            e.name,
            e.stopped,
            twin.map_or("—", |t| t.stopped.as_str())
        ));
        for (k, v) in &e.metrics {
            let w = twin.and_then(|t| t.metrics.iter().find(|(kk, _)| kk == k).and_then(|x| x.1));
            md.push_str(&format!(
                "| `{k}` | {} | {} |\n",
                show_metric(k, *v),
                show_metric(k, w)
            ));
        }
        md.push('\n');
    }
    for e in exps.iter().filter(|e| e.reading.is_none()) {
        md.push_str(&format!("### {}\n\nstopped: {}\n\n", e.name, e.stopped));
        for (k, v) in &e.metrics {
            md.push_str(&format!("- `{k}` = {}\n", show_metric(k, *v)));
        }
        md.push('\n');
    }

    // Figures.
    md.push_str("## Figures\n\n");
    for f in figures {
        md.push_str(&format!("{}\n\n![{}]({})\n\n", f.caption, f.file, f.file));
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    fn exp(
        name: &'static str,
        reading: Option<GainReading>,
        metrics: Vec<(&'static str, Option<f64>)>,
    ) -> Experiment {
        Experiment {
            name,
            reading,
            metrics,
            stopped: "completed".into(),
            columns: &["t_s", "force_N"],
            series: vec![vec![0.0, 1.0], vec![0.1, 2.5]],
            robot: "powercube-6dof".into(),
        }
    }

    #[test]
    fn the_listing_has_a_line_per_run_and_table_6_3() {
        let exps = [exp(
            "accommodation",
            None,
            vec![("peak_force_N", Some(12.5))],
        )];
        let text = Listing(&exps).to_string();
        let lines: Vec<&str> = text.lines().collect();
        assert!(lines[0].starts_with("chapter-4 experiments on the simulated testbed (1 runs;"));
        assert!(lines[1].starts_with("  accommodation "), "{}", lines[1]);
        assert!(lines[1].ends_with(" (completed)"), "{}", lines[1]);
        assert_eq!(lines.len(), 3 + TABLE_6_3.len());
    }

    #[test]
    fn inputs_default_to_the_fixtures() {
        let find = |rel: &str| Ok::<_, String>(PathBuf::from("/f").join(rel));
        let i = Inputs::resolve(None, None, find).unwrap();
        assert_eq!(i.robot, PathBuf::from("/f/robots/powercube.toml"));
        assert!(crate::DEFAULT_ROBOT.ends_with(crate::ROBOT_FIXTURE));
        assert!(crate::DEFAULT_ENVIRONMENTS.ends_with(crate::ENVIRONMENTS_FIXTURE));
        let missing = |rel: &str| Err::<PathBuf, _>(rel.to_string());
        assert_eq!(
            Inputs::resolve(Some(Path::new("a.toml")), None, missing),
            Err("environments".to_string())
        );
    }

    #[test]
    fn numbers_keep_three_significant_figures() {
        assert_eq!(sig(7.63e-5), "7.63e-5");
        assert_eq!(sig(22.1768), "22.2");
        assert_eq!(sig(4.8667), "4.87");
        assert_eq!(sig(0.687), "0.687");
        assert_eq!(sig(-0.00485), "-0.00485");
        assert_eq!(sig(0.0), "0");
        assert_eq!(sig(123456.0), "1.23e5");
        assert_eq!(show_metric("return_error_m", Some(7.6e-5)), "7.60e-5 m");
        assert_eq!(
            show_metric("slope_x_m_per_Ns", Some(0.0112)),
            "0.0112 m/(N·s)"
        );
        assert_eq!(show_metric("lag_pct_period", None), "—");
        assert_eq!(unit_of_key("settling_time_5pct_s"), "s");
        assert_eq!(unit_of_key("approach_velocity_m_per_s"), "m/s");
        assert_eq!(unit_of_key("kp_m_per_N_per_cycle"), "m/N per cycle");
        assert_eq!(unit_of_key("slope_z_over_x_ratio"), "");
    }

    #[test]
    fn rows_compare_both_readings() {
        let exps = [
            exp(
                TRP,
                Some(GainReading::MmPerLbf),
                vec![("lag_pct_period", Some(3.5)), ("contact_impulse_Ns", None)],
            ),
            exp(
                "force-tracking-pure-mm-per-n",
                Some(GainReading::MmPerN),
                vec![
                    ("lag_pct_period", Some(0.5)),
                    ("contact_impulse_Ns", Some(2.2)),
                    ("contact_peak_force_N", Some(2.0)),
                    ("contact_window_s", Some(1.5)),
                ],
            ),
        ];
        let lag = TABLE_6_3
            .iter()
            .find(|r| r.experiment == TRP && r.metric == "lag_pct_period")
            .unwrap();
        assert_eq!(lag.value(&exps), Some(3.5));
        assert_eq!(lag.value_in(&exps, GainReading::MmPerN), Some(0.5));
        assert_eq!(lag.closer(&exps), Some((Closer::MmPerLbf, false)));
        let imp = TABLE_6_3
            .iter()
            .find(|r| r.experiment == TRP && r.metric == "contact_impulse_Ns")
            .unwrap();
        // Not reached under mm/lbf: mm/N is the only one, and within a factor of 2.
        assert_eq!(imp.closer(&exps), Some((Closer::MmPerN, false)));
        assert_eq!(
            row_text(imp, &exps, GainReading::MmPerN),
            "2.20 (peak 2.00 N over 1.50 s)"
        );
        assert_eq!(
            row_text(imp, &exps, GainReading::MmPerLbf),
            "— (no transition zone)"
        );
        // A row whose experiments are missing compares nothing.
        assert_eq!(TABLE_6_3[0].closer(&exps), None);
        let md = report(
            &exps,
            &[FigureFile {
                file: "fig4-14-tracking-pure.svg".into(),
                caption: "Figure 4-14: x".into(),
            }],
        );
        assert!(md.contains("| 4 | 3.50 | 0.500 | mm/lbf |"), "{md}");
        assert!(md.contains("![fig4-14-tracking-pure.svg](fig4-14-tracking-pure.svg)"));
        assert!(md.contains("| `contact_impulse_Ns` | — | 2.20 N·s |"));
    }

    #[test]
    fn a_bound_agrees_when_not_reached() {
        let r = CHAPTER_4
            .iter()
            .find(|r| r.compare == Compare::AtLeast)
            .unwrap();
        let exps = [
            exp(
                "compliant-kp-0.003",
                Some(GainReading::MmPerLbf),
                vec![("settling_time_s", None)],
            ),
            exp(
                "compliant-kp-0.003-mm-per-n",
                Some(GainReading::MmPerN),
                vec![("settling_time_s", Some(18.7))],
            ),
        ];
        assert_eq!(r.closer(&exps), Some((Closer::MmPerLbf, false)));
    }

    #[test]
    fn the_pid_on_a_spring() {
        // K_I = 0 would be first order; with the thesis's gains in mm/lbf on the scale,
        // ζ ≈ 0.47 and ω_n ≈ 1.4 rad/s at 15 Hz.
        let g = fmc_math::units::mm_per_lbf_to_m_per_n;
        let (zeta, wn, zero) = pid_on_spring(g(0.1), g(0.1), g(0.01), 1.0 / 15.0, 4391.0);
        assert!((zeta - 0.474).abs() < 0.005, "{zeta}");
        assert!((wn - 1.42).abs() < 0.01, "{wn}");
        assert!((zero - 1.69).abs() < 0.01, "{zero}");
        // ×4.448 on every gain: ζ grows by about √4.448 (less the K_V lead).
        let (z2, _, zero2) = pid_on_spring(
            g(0.1) * 4.448,
            g(0.1) * 4.448,
            g(0.01) * 4.448,
            1.0 / 15.0,
            4391.0,
        );
        assert!(z2 > 1.7 * zeta && (zero2 - zero).abs() < 1e-9);
    }

    #[test]
    fn json_and_csv_of_an_experiment() {
        let e = exp(
            "x",
            Some(GainReading::MmPerN),
            vec![("a_s", Some(1.0)), ("b_N", None)],
        );
        let v = summary_json(std::slice::from_ref(&e));
        assert_eq!(v["experiments"][0]["name"], "x");
        assert_eq!(v["experiments"][0]["reading"], "mm/N per cycle");
        assert_eq!(v["experiments"][0]["metrics"]["a_s"], 1.0);
        assert!(v["experiments"][0]["metrics"]["b_N"].is_null());
        assert_eq!(series_csv(&e), "t_s,force_N\n0,1\n0.1,2.5\n");
    }
}
