//! A free-running simulation of an arm: the forward dynamics under gravity and constant
//! joint torques ([`ArmPlant`]), integrated with a fixed step, the trajectory streamed to
//! a sink row by row, the result a [`Simulation`] report with the energy at both ends.

use std::fmt;

use fmc_kinematics::Chain;
use fmc_model::JointKind;

use crate::data::DynamicsData;
use crate::energy::{kinetic_energy, potential_energy};
use crate::error::DynamicsError;
use crate::friction::Friction;
use crate::integrate::{Rk4, SemiImplicitEuler};
use crate::plant::ArmPlant;

/// The integration scheme of a [`ConstantTorque`] run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Integrator {
    /// Classic fourth-order Runge-Kutta ([`Rk4`]).
    Rk4,
    /// Semi-implicit (symplectic) Euler ([`SemiImplicitEuler`]).
    Euler,
}

/// The joint friction of a [`ConstantTorque`] run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointFriction {
    /// Frictionless joints.
    None,
    /// The thesis's harmonic-drive Stribeck model (eq. 5-29) on every joint.
    Eq529,
}

/// The arm from `(q0, q̇0)` under constant joint torques `tau` (N·m, N for prismatic
/// joints) and gravity, for `steps` steps of `dt`.
#[derive(Debug, Clone, PartialEq)]
pub struct ConstantTorque {
    /// The applied joint torques.
    pub tau: Vec<f64>,
    /// Initial joint positions, rad or m.
    pub q0: Vec<f64>,
    /// Initial joint velocities, rad/s or m/s.
    pub qd0: Vec<f64>,
    /// The fixed step, s.
    pub dt: f64,
    /// Number of steps.
    pub steps: usize,
    /// The integration scheme.
    pub integrator: Integrator,
    /// The joint friction.
    pub friction: JointFriction,
}

/// One instant of a trajectory: time, state and energies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectoryRow<'a> {
    /// Time, s.
    pub t: f64,
    /// Joint positions, rad or m.
    pub q: &'a [f64],
    /// Joint velocities, rad/s or m/s.
    pub qd: &'a [f64],
    /// Kinetic energy, J.
    pub kinetic: f64,
    /// Potential energy, J.
    pub potential: f64,
}

/// When a non-finite energy was found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EnergyAt {
    /// At the initial state.
    Start,
    /// After the step that ends at this time, s.
    Time(f64),
    /// At the final state.
    End,
}

/// Why a [`ConstantTorque`] run stopped.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimulateError {
    /// An input or a step was refused by the dynamics.
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
    /// The state left the finite numbers (the step is too long for the motion).
    #[error("the simulation diverged at t = {t:.6} s (non-finite state)")]
    Diverged {
        /// Time of the step that diverged, s.
        t: f64,
    },
    /// An energy is not finite: the model or the inputs are out of range.
    #[error(
        "{} is not finite (entry {entry}: {value}): the model or the inputs are out of the \
         range where the computation is meaningful",
        energy_name(*at)
    )]
    Energy {
        /// When.
        at: EnergyAt,
        /// 1 for the kinetic, 2 for the potential energy.
        entry: usize,
        /// The value.
        value: f64,
    },
    /// The trajectory sink failed.
    #[error("writing the trajectory: {0}")]
    Sink(#[source] std::io::Error),
    /// The trajectory file could not be written (the run itself succeeded).
    #[error("writing the trajectory to {}: {source}", path.display())]
    Write {
        /// The CSV file.
        path: std::path::PathBuf,
        /// The OS's error.
        #[source]
        source: std::io::Error,
    },
}

fn energy_name(at: EnergyAt) -> String {
    match at {
        EnergyAt::Start => "the initial energy".into(),
        EnergyAt::Time(t) => format!("the energy at t = {t:.6} s"),
        EnergyAt::End => "the final energy".into(),
    }
}

/// The result of a [`ConstantTorque`] run. Text: the steps, the final state and the
/// energies; JSON (`serde` feature): `steps`, `t_end_s`, `q_rad` and `qd_rad_per_s` (or
/// `q_deg`, `qd_deg_per_s` with [`Simulation::degrees`]), `energy_start_J`,
/// `energy_end_J`.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulation {
    /// The chain's name.
    pub name: String,
    /// Which joints are revolute (the others prismatic).
    pub revolute: Vec<bool>,
    /// The settings.
    pub run: ConstantTorque,
    /// The time at the end, s.
    pub t_end: f64,
    /// Final joint positions, rad or m.
    pub q: Vec<f64>,
    /// Final joint velocities, rad/s or m/s.
    pub qd: Vec<f64>,
    /// Kinetic and potential energy at the start, J.
    pub energy_start: (f64, f64),
    /// Kinetic and potential energy at the end, J.
    pub energy_end: (f64, f64),
    /// Show revolute joint values in degrees (text and JSON); SI otherwise.
    pub degrees: bool,
}

/// Receives each row of a trajectory.
pub type TrajectorySink<'a> = &'a mut dyn FnMut(&TrajectoryRow<'_>) -> std::io::Result<()>;

struct Energies<'c> {
    chain: &'c Chain,
    data: DynamicsData,
}

impl Energies<'_> {
    fn at(&mut self, at: EnergyAt, q: &[f64], qd: &[f64]) -> Result<(f64, f64), SimulateError> {
        let k = kinetic_energy(self.chain, &mut self.data, q, qd);
        let p = potential_energy(self.chain, &mut self.data, q);
        match [k, p].iter().position(|x| !x.is_finite()) {
            Some(i) => Err(SimulateError::Energy {
                at,
                entry: i + 1,
                value: [k, p][i],
            }),
            None => Ok((k, p)),
        }
    }
}

impl ConstantTorque {
    /// Runs the simulation on `chain` as [`ConstantTorque::run`], writing the trajectory
    /// to the CSV file `path` ([`Simulation::csv_header`], one [`Simulation::csv_row`] a
    /// step, numbers as [`fmc_math::text::num`]; revolute joint values in degrees with
    /// `degrees`). The file is written whole or not at all
    /// ([`fmc_math::files::write_atomic_with`]): a run that fails leaves no CSV that looks
    /// complete.
    ///
    /// # Errors
    /// As [`ConstantTorque::run`]; [`SimulateError::Write`] when the file cannot be written.
    pub fn run_to_csv(
        &self,
        chain: &Chain,
        degrees: bool,
        path: &std::path::Path,
    ) -> Result<Simulation, SimulateError> {
        let revolute: Vec<bool> = chain
            .joints()
            .iter()
            .map(|j| j.kind == JointKind::Revolute)
            .collect();
        let mut outcome = None;
        let written = fmc_math::files::write_atomic_with(path, |w| {
            writeln!(w, "{}", Simulation::csv_header(&revolute, degrees))?;
            let mut values = Vec::new();
            let mut sink = |r: &TrajectoryRow<'_>| {
                Simulation::csv_row(&revolute, degrees, r, &mut values);
                let text: Vec<String> = values.iter().copied().map(fmc_math::text::num).collect();
                writeln!(w, "{}", text.join(","))
            };
            let result = self.run(chain, Some(&mut sink));
            // A failed run fails the write too, so that no file is left.
            let failed = result
                .as_ref()
                .err()
                .map(|e| std::io::Error::other(e.to_string()));
            outcome = Some(result);
            failed.map_or(Ok(()), Err)
        });
        let write_error = |source| SimulateError::Write {
            path: path.to_path_buf(),
            source,
        };
        match outcome {
            // The run failed: its error, not the write's it caused.
            Some(Err(e)) => Err(e),
            Some(Ok(report)) => written.map(|()| report).map_err(write_error),
            // The file could not be made: the run never started.
            None => Err(write_error(written.err().unwrap_or_else(|| {
                std::io::Error::other("the trajectory file was not written")
            }))),
        }
    }

    /// Runs the simulation on `chain`, giving every row (the initial state first, then one
    /// per step, with its energies) to `sink` when there is one.
    ///
    /// # Errors
    /// [`DynamicsError`] for inputs that do not fit the chain or a non-positive step;
    /// [`SimulateError::Diverged`], [`SimulateError::Energy`] for a run that leaves the
    /// finite numbers; [`SimulateError::Sink`] when the sink fails.
    pub fn run(
        &self,
        chain: &Chain,
        mut sink: Option<TrajectorySink<'_>>,
    ) -> Result<Simulation, SimulateError> {
        let n = chain.dof();
        for (what, v) in [("tau", &self.tau), ("q0", &self.q0), ("qd0", &self.qd0)] {
            if v.len() != n {
                let got = v.len();
                return Err(DynamicsError::WrongLength {
                    what,
                    expected: n,
                    got,
                }
                .into());
            }
        }
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(DynamicsError::InvalidParameter {
                name: "dt",
                reason: "the step must be finite and positive",
            }
            .into());
        }
        let mut plant = ArmPlant::new(chain);
        plant.set_torques(&self.tau)?;
        if self.friction == JointFriction::Eq529 {
            plant.set_friction(&vec![Friction::thesis_eq_5_29(); n]);
        }
        let mut energies = Energies {
            chain,
            data: DynamicsData::new(chain),
        };
        let (mut q, mut qd) = (self.q0.clone(), self.qd0.clone());
        let (k0, p0) = energies.at(EnergyAt::Start, &q, &qd)?;
        emit(&mut sink, 0.0, &q, &qd, (k0, p0))?;
        let mut rk = Rk4::new(2 * n);
        let mut eu = SemiImplicitEuler::new(n);
        let mut t = 0.0;
        for k in 0..self.steps {
            t = (k + 1) as f64 * self.dt;
            let t0 = t - self.dt;
            match self.integrator {
                Integrator::Rk4 => rk.step_mechanical(&mut plant, t0, &mut q, &mut qd, self.dt)?,
                Integrator::Euler => eu.step(&mut plant, t0, &mut q, &mut qd, self.dt)?,
            }
            if q.iter().chain(&qd).any(|x| !x.is_finite()) {
                return Err(SimulateError::Diverged { t });
            }
            if sink.is_some() {
                let (kk, pp) = energies.at(EnergyAt::Time(t), &q, &qd)?;
                emit(&mut sink, t, &q, &qd, (kk, pp))?;
            }
        }
        let energy_end = energies.at(EnergyAt::End, &q, &qd)?;
        Ok(Simulation {
            name: chain.name().to_string(),
            revolute: chain
                .joints()
                .iter()
                .map(|j| j.kind == JointKind::Revolute)
                .collect(),
            run: self.clone(),
            t_end: t,
            q,
            qd,
            energy_start: (k0, p0),
            energy_end,
            degrees: false,
        })
    }
}

/// Gives one row to the sink, if any.
fn emit(
    sink: &mut Option<TrajectorySink<'_>>,
    t: f64,
    q: &[f64],
    qd: &[f64],
    (kinetic, potential): (f64, f64),
) -> Result<(), SimulateError> {
    match sink {
        Some(s) => s(&TrajectoryRow {
            t,
            q,
            qd,
            kinetic,
            potential,
        })
        .map_err(SimulateError::Sink),
        None => Ok(()),
    }
}

impl Simulation {
    /// `v` as shown: revolute joint values in degrees with [`Simulation::degrees`].
    pub fn shown(&self, v: &[f64]) -> Vec<f64> {
        show(&self.revolute, self.degrees, v)
    }

    /// The CSV header of a trajectory of `revolute` joints: `t_s`, `q1_rad`..,
    /// `qd1_rad_per_s`.., `kinetic_J`, `potential_J`, `total_J` (joints counted from 1;
    /// `_deg`, `_deg_per_s` with `degrees`, `_m`, `_m_per_s` for prismatic joints).
    pub fn csv_header(revolute: &[bool], degrees: bool) -> String {
        let (qu, qdu) = units(degrees);
        let mut header = vec!["t_s".to_string()];
        let unit = |r: bool, u: &'static str, m: &'static str| if r { u } else { m };
        header.extend(
            (1..=revolute.len()).map(|i| format!("q{i}_{}", unit(revolute[i - 1], qu, "m"))),
        );
        header.extend(
            (1..=revolute.len())
                .map(|i| format!("qd{i}_{}", unit(revolute[i - 1], qdu, "m_per_s"))),
        );
        header.extend(["kinetic_J".into(), "potential_J".into(), "total_J".into()]);
        header.join(",")
    }

    /// The values of one CSV row in the order of [`Simulation::csv_header`], into `row`
    /// (cleared first).
    pub fn csv_row(revolute: &[bool], degrees: bool, r: &TrajectoryRow<'_>, row: &mut Vec<f64>) {
        row.clear();
        row.push(r.t);
        row.extend(show(revolute, degrees, r.q));
        row.extend(show(revolute, degrees, r.qd));
        row.extend([r.kinetic, r.potential, r.kinetic + r.potential]);
    }
}

fn units(degrees: bool) -> (&'static str, &'static str) {
    if degrees {
        ("deg", "deg_per_s")
    } else {
        ("rad", "rad_per_s")
    }
}

fn show(revolute: &[bool], degrees: bool, v: &[f64]) -> Vec<f64> {
    v.iter()
        .zip(revolute)
        .map(|(x, r)| if degrees && *r { x.to_degrees() } else { *x })
        .collect()
}

impl fmt::Display for Simulation {
    fn fmt(&self, out: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            out,
            "{}: {} steps of {} s ({:?}), friction {:?}",
            self.name, self.run.steps, self.run.dt, self.run.integrator, self.run.friction
        )?;
        let list = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x:>10.5}"))
                .collect::<Vec<_>>()
                .join(" ")
        };
        let (qt, qdt) = if self.degrees {
            ("deg", "deg/s")
        } else {
            ("rad", "rad/s")
        };
        let all_revolute = self.revolute.iter().all(|r| *r);
        let (pm, pms) = if all_revolute {
            ("", "")
        } else {
            (", prismatic joints m", ", prismatic joints m/s")
        };
        writeln!(out, "  final q  [{}] {qt}{pm}", list(&self.shown(&self.q)))?;
        writeln!(
            out,
            "  final qd [{}] {qdt}{pms}",
            list(&self.shown(&self.qd))
        )?;
        let ((k0, p0), (k1, p1)) = (self.energy_start, self.energy_end);
        writeln!(
            out,
            "  energy: start {:.6} J, end {:.6} J (kinetic {k1:.6} J, potential {p1:.6} J)",
            k0 + p0,
            k1 + p1,
        )
    }
}

#[cfg(feature = "serde")]
impl serde::Serialize for Simulation {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let (qu, qdu) = units(self.degrees);
        let ((k0, p0), (k1, p1)) = (self.energy_start, self.energy_end);
        let mut o = s.serialize_map(Some(6))?;
        o.serialize_entry("steps", &self.run.steps)?;
        o.serialize_entry("t_end_s", &self.t_end)?;
        o.serialize_entry(&format!("q_{qu}"), &self.shown(&self.q))?;
        o.serialize_entry(&format!("qd_{qdu}"), &self.shown(&self.qd))?;
        o.serialize_entry("energy_start_J", &(k0 + p0))?;
        o.serialize_entry("energy_end_J", &(k1 + p1))?;
        o.end()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chain() -> Chain {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../fixtures/robots/powercube.toml");
        Chain::from_model(&fmc_model::load(&path).unwrap())
    }

    fn free(steps: usize) -> ConstantTorque {
        ConstantTorque {
            tau: vec![0.0; 6],
            q0: vec![0.1, 0.5, -0.3, 0.0, 0.2, 0.0],
            qd0: vec![0.0; 6],
            dt: 1e-3,
            steps,
            integrator: Integrator::Rk4,
            friction: JointFriction::None,
        }
    }

    #[test]
    fn a_trajectory_file_is_written_whole_or_not_at_all() {
        let chain = chain();
        let dir = std::env::temp_dir().join(format!("fmc-dynamics-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("swing.csv");
        let report = free(20).run_to_csv(&chain, true, &path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let mut lines = text.lines();
        assert!(lines.next().unwrap().starts_with("t_s,q1_deg,"));
        assert_eq!(lines.count(), 21, "the initial state and one row a step");
        assert!((report.t_end - 0.02).abs() < 1e-12, "{}", report.t_end);
        // A run that fails leaves no file behind.
        let bad = dir.join("diverged.csv");
        let mut diverging = free(200);
        diverging.tau[5] = 1e12;
        diverging.dt = 0.1;
        assert!(diverging.run_to_csv(&chain, false, &bad).is_err());
        assert!(!bad.exists());
        // A file that cannot be made is a write error naming it.
        let missing = dir.join("no-such-dir").join("x.csv");
        match free(2).run_to_csv(&chain, false, &missing) {
            Err(SimulateError::Write { path, .. }) => assert_eq!(path, missing),
            other => panic!("{other:?}"),
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_free_swing_keeps_its_energy_and_streams_every_step() {
        let chain = chain();
        let mut rows = 0;
        let mut sink = |r: &TrajectoryRow<'_>| {
            assert_eq!(r.q.len(), 6);
            rows += 1;
            Ok(())
        };
        let s = free(200).run(&chain, Some(&mut sink)).unwrap();
        assert_eq!(rows, 201);
        assert!((s.t_end - 0.2).abs() < 1e-12);
        let (e0, e1) = (
            s.energy_start.0 + s.energy_start.1,
            s.energy_end.0 + s.energy_end.1,
        );
        assert!((e0 - e1).abs() < 1e-6 * e0.abs().max(1.0), "{e0} {e1}");
        assert!(s.energy_end.0 > 0.0, "the arm falls under gravity");
        let text = s.to_string();
        assert!(
            text.contains(": 200 steps of 0.001 s (Rk4), friction None"),
            "{text}"
        );
    }

    #[test]
    fn degrees_change_the_shown_values_and_the_units() {
        let mut s = free(10).run(&chain(), None).unwrap();
        s.degrees = true;
        assert!((s.shown(&s.q)[0] - s.q[0].to_degrees()).abs() < 1e-12);
        assert!(s.to_string().contains("] deg\n"));
        let header = Simulation::csv_header(&[true, false], true);
        assert_eq!(
            header,
            "t_s,q1_deg,q2_m,qd1_deg_per_s,qd2_m_per_s,kinetic_J,potential_J,total_J"
        );
        #[cfg(feature = "serde")]
        {
            let v = serde_json::to_value(&s).unwrap();
            assert_eq!(v["steps"], 10);
            assert!(v["q_deg"].is_array() && v.get("q_rad").is_none());
        }
    }

    #[test]
    fn bad_inputs_are_errors() {
        let chain = chain();
        let mut short = free(1);
        short.tau.pop();
        assert!(matches!(
            short.run(&chain, None),
            Err(SimulateError::Dynamics(DynamicsError::WrongLength {
                what: "tau",
                ..
            }))
        ));
        let mut zero = free(1);
        zero.dt = 0.0;
        assert!(zero.run(&chain, None).is_err());
        let mut fails = |_: &TrajectoryRow<'_>| Err(std::io::Error::other("full"));
        assert!(matches!(
            free(1).run(&chain, Some(&mut fails)),
            Err(SimulateError::Sink(_))
        ));
    }
}
