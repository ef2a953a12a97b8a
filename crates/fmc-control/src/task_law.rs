//! [`TaskLaw`]: an [`fmc_task::Task`] as one [`CartesianLaw`] — its phases run in order,
//! each phase's law of this crate over the task frame, the exits checked every cycle.
//!
//! Per cycle, with `W` the environment-on-tool wrench (base-aligned), `R` the phase's task
//! frame, `P₀` the commanded pose when the phase began, `τ` the time since the phase began
//! and `t_c` the time since contact (eq. 4-12; `τ` before any contact):
//!
//! * **Task-frame phases** (section 2.2.2; hybrid control, pure force PID eq. 4-10,
//!   compliant control eq. 4-11, approach and retract moves): in task coordinates,
//!   a force axis runs the force law on `Rᵀ W − f_ref(t_c)` (scaled by the phase's
//!   `gain_scale`, the thesis's impact damping), a velocity axis moves `v(τ) T`, a
//!   position axis goes to `P₀ + x(τ)`, a held axis returns to `P₀`; `Δu = R Δu_task`.
//! * Accommodation (eq. 4-2), the virtual spring (eq. 4-4, about `P₀` unless given), the
//!   plane and line fixtures (eq. 4-6..4-8, through `P₀` unless given) and admittance
//!   (about `P₀`) are the laws of [`crate::cartesian`], built when their phase begins.
//!
//! A phase's law state is fresh when the phase begins unless it says `carry_state` and the
//! previous phase ran the same law (the contact phase after the transition: one integral
//! across both). Exits are checked before the law runs, in the order given; the first that
//! holds moves to its phase (one move per cycle). Past the last phase the task is done and
//! `Δu = 0`. Allocates nothing per cycle; a phase change builds its law (no allocation
//! either).

use fmc_math::Pose;
use fmc_math::linalg::plane_basis;
use fmc_math::nalgebra::{Rotation3, Vector3, Vector6};
use fmc_task::{AxisSpec, Condition, FixtureGeometry, LawSpec, PhaseLaw, PhaseSpec, Task};

use crate::cartesian::{
    Accommodation, Admittance, CartesianLaw, CartesianState, ForcePid, VirtualFixture,
    VirtualSpring,
};
use crate::error::ControlError;

/// The law running in the current phase.
#[derive(Debug, Clone)]
#[allow(clippy::large_enum_variant)] // one per task, replaced only at a phase change
enum Active {
    Done,
    TaskFrame(ForcePid),
    Accommodation(Accommodation),
    Spring(VirtualSpring),
    Fixture(VirtualFixture),
    Admittance(Admittance, [bool; 6]),
}

/// A task's phases as one position-based law (module doc).
#[derive(Debug, Clone)]
pub struct TaskLaw {
    phases: Vec<PhaseSpec>,
    normal: Vector3<f64>,
    reference: fmc_task::Profile,
    floor: f64,
    current: usize,
    active: Active,
    started: bool,
    t: f64,
    entered_at: f64,
    entry: Pose,
    contact_at: Option<f64>,
    last_reference: f64,
    last_normal_force: f64,
}

fn rotate6(r: &Rotation3<f64>, v: &Vector6<f64>) -> Vector6<f64> {
    let a = r * Vector3::new(v[0], v[1], v[2]);
    let b = r * Vector3::new(v[3], v[4], v[5]);
    Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
}

fn force_pid(
    force: &Option<LawSpec>,
    moment: &Option<LawSpec>,
    axes: &[AxisSpec; 6],
    dead_band: (f64, f64),
) -> Result<ForcePid, ControlError> {
    let (fp, fv, fi) = force.map_or((0.0, 0.0, 0.0), |l| l.gains());
    let (mp, mv, mi) = moment.map_or((0.0, 0.0, 0.0), |l| l.gains());
    let on = |i: usize, f: f64, m: f64| {
        if !axes[i].is_force() {
            0.0
        } else if i < 3 {
            f
        } else {
            m
        }
    };
    let kp = Vector6::from_fn(|i, _| on(i, fp, mp));
    let kv = Vector6::from_fn(|i, _| on(i, fv, mv));
    let ki = Vector6::from_fn(|i, _| on(i, fi, mi));
    let mut pid = ForcePid::new(kp, kv, ki, Vector6::zeros())?;
    let (f, m) = dead_band;
    pid.set_dead_band(Vector6::new(f, f, f, m, m, m))?;
    Ok(pid)
}

impl TaskLaw {
    /// The law of `task`. Every phase's law is built once here to check its parameters
    /// (each is rebuilt when its phase begins).
    ///
    /// # Errors
    /// [`ControlError::InvalidParameter`] / [`ControlError::NotFinite`] for a phase whose
    /// law refuses its parameters.
    pub fn new(task: &Task) -> Result<Self, ControlError> {
        if task.phases.is_empty() {
            return Err(ControlError::InvalidParameter {
                what: "task",
                reason: "a task has at least one phase",
            });
        }
        for p in &task.phases {
            Self::build(p, &Pose::IDENTITY)?;
            if p.exits.iter().any(|e| e.goto > task.phases.len()) {
                return Err(ControlError::InvalidParameter {
                    what: "task exits",
                    reason: "an exit goes to a phase that does not exist",
                });
            }
        }
        let n = task.contact_normal;
        if !(n.iter().all(|x| x.is_finite()) && (n.norm() - 1.0).abs() < 1e-6) {
            return Err(ControlError::InvalidParameter {
                what: "contact normal",
                reason: "must be a unit vector",
            });
        }
        Ok(Self {
            phases: task.phases.clone(),
            normal: n,
            reference: task.reference.clone(),
            floor: task.dead_band,
            current: 0,
            active: Active::Done,
            started: false,
            t: 0.0,
            entered_at: 0.0,
            entry: Pose::IDENTITY,
            contact_at: None,
            last_reference: 0.0,
            last_normal_force: 0.0,
        })
    }

    fn build(p: &PhaseSpec, entry: &Pose) -> Result<Active, ControlError> {
        Ok(match &p.law {
            PhaseLaw::TaskFrame {
                force,
                moment,
                axes,
                dead_band,
                ..
            } => Active::TaskFrame(force_pid(force, moment, axes, *dead_band)?),
            PhaseLaw::Accommodation { gain, dead_band } => {
                Active::Accommodation(Accommodation::new(*gain, *dead_band)?)
            }
            PhaseLaw::Spring {
                compliance,
                dead_band,
                equilibrium,
            } => Active::Spring(VirtualSpring::new(
                *compliance,
                *dead_band,
                equilibrium.unwrap_or(*entry),
            )?),
            PhaseLaw::Fixture {
                geometry,
                gain,
                dead_band,
            } => {
                let p0 = entry.translation;
                let f = match *geometry {
                    FixtureGeometry::PlanePoints(pts) => {
                        VirtualFixture::plane(pts, *gain, *dead_band)?
                    }
                    FixtureGeometry::PlaneNormal(n) => {
                        let r = fmc_task::frame_with_z(&n);
                        let (e1, e2) = (r * Vector3::x(), r * Vector3::y());
                        VirtualFixture::plane([p0, p0 + e1, p0 + e2], *gain, *dead_band)?
                    }
                    FixtureGeometry::LinePoints([a, b]) => {
                        VirtualFixture::line(a, b, *gain, *dead_band)?
                    }
                    FixtureGeometry::LineDirection(d) => {
                        VirtualFixture::line(p0, p0 + d, *gain, *dead_band)?
                    }
                };
                // A plane through three given points must be a plane.
                if let FixtureGeometry::PlanePoints(pts) = geometry {
                    plane_basis(&pts[0], &pts[1], &pts[2])?;
                }
                Active::Fixture(f)
            }
            PhaseLaw::Admittance {
                mass,
                damping,
                stiffness,
                reference,
            } => {
                let on: [bool; 6] = core::array::from_fn(|i| damping[i] > 0.0);
                let d = Vector6::from_fn(|i, _| if on[i] { damping[i] } else { 1.0 });
                let m = Vector6::from_fn(|i, _| if on[i] { mass[i] } else { 0.0 });
                let k = Vector6::from_fn(|i, _| if on[i] { stiffness[i] } else { 0.0 });
                let r = Vector6::from_fn(|i, _| if on[i] { reference[i] } else { 0.0 });
                Active::Admittance(Admittance::new(m, d, k, r, *entry)?, on)
            }
            PhaseLaw::Impedance { .. } | PhaseLaw::ActiveStiffness { .. } => {
                return Err(ControlError::InvalidParameter {
                    what: "task",
                    reason: "a torque-level phase runs in the TorqueTaskController, not in a position-based law",
                });
            }
        })
    }

    /// The index of the current phase (`phases().len()` once done).
    pub fn phase(&self) -> usize {
        self.current
    }

    /// The name of the current phase (`done` once done).
    pub fn phase_name(&self) -> &str {
        self.phases
            .get(self.current)
            .map_or("done", |p| p.name.as_str())
    }

    /// The phases.
    pub fn phases(&self) -> &[PhaseSpec] {
        &self.phases
    }

    /// When contact was first detected (s from the start).
    pub fn contact_time(&self) -> Option<f64> {
        self.contact_at
    }

    /// The force reference along the contact normal in the last cycle, N (0 when no force
    /// axis lies along the normal).
    pub fn reference_now(&self) -> f64 {
        self.last_reference
    }

    /// The force along the contact normal the last cycle saw, N.
    pub fn normal_force(&self) -> f64 {
        self.last_normal_force
    }

    /// The task's main force reference (N, along the contact normal) at time `t` (s from
    /// the start), given the contact time: `max(f(t − t_c), floor)` after contact, 0
    /// before. The metrics compare the force with it.
    pub fn reference_at(&self, t: f64) -> f64 {
        match self.contact_at {
            Some(c) if t >= c => self.reference.value(t - c).max(self.floor),
            _ => 0.0,
        }
    }

    fn enter(&mut self, next: usize, t: f64, pose: &Pose) -> Result<(), ControlError> {
        let carry = self
            .phases
            .get(next)
            .is_some_and(|p| p.carry_state && next > 0)
            && self.current < self.phases.len()
            && matches!(
                (&self.phases[self.current].law, &self.phases[next].law),
                (PhaseLaw::TaskFrame { .. }, PhaseLaw::TaskFrame { .. })
            );
        let fresh = match self.phases.get(next) {
            Some(p) => Self::build(p, pose)?,
            None => Active::Done,
        };
        self.active = match (carry, &mut self.active, fresh) {
            (true, Active::TaskFrame(old), Active::TaskFrame(new)) => {
                let mut kept = old.clone();
                kept.set_gains_from(&new);
                Active::TaskFrame(kept)
            }
            (_, _, fresh) => fresh,
        };
        self.current = next;
        self.entered_at = t;
        self.entry = *pose;
        Ok(())
    }

    /// The exit that holds now, if any: its phase, and whether it is a contact.
    fn exit_now(&self, t: f64, normal: f64, pose: &Pose) -> Option<(usize, bool)> {
        let p = self.phases.get(self.current)?;
        p.exits.iter().find_map(|e| {
            let holds = match e.when {
                Condition::Contact(f) => normal > f,
                Condition::ForceBelow(f) => normal < f,
                Condition::After(d) => t - self.entered_at >= d,
                Condition::Moved(d) => (pose.translation - self.entry.translation).norm() >= d,
            };
            holds.then_some((e.goto, matches!(e.when, Condition::Contact(_))))
        })
    }
}

impl CartesianLaw for TaskLaw {
    fn phase(&self) -> usize {
        self.current
    }
    fn force_reference(&self) -> f64 {
        self.last_reference
    }
    fn force_reference_at(&self, t: f64) -> f64 {
        TaskLaw::reference_at(self, t)
    }
    fn contact_time(&self) -> Option<f64> {
        self.contact_at
    }
    fn step(&mut self, s: &CartesianState) -> Result<Vector6<f64>, ControlError> {
        let t = self.t;
        let f = Vector3::new(s.wrench[0], s.wrench[1], s.wrench[2]);
        if !(f.iter().all(|x| x.is_finite()) && s.pose.is_finite()) {
            return Err(ControlError::NotFinite { what: "state" });
        }
        let normal = f.dot(&self.normal);
        if !self.started {
            self.started = true;
            let first = Self::build(&self.phases[0], &s.pose)?;
            self.active = first;
            self.entry = s.pose;
        }
        if let Some((next, contact)) = self.exit_now(t, normal, &s.pose) {
            if contact && self.contact_at.is_none() {
                self.contact_at = Some(t);
            }
            self.enter(next, t, &s.pose)?;
        }
        self.t += s.dt;
        self.last_normal_force = normal;
        self.last_reference = 0.0;
        let Some(phase) = self.phases.get(self.current) else {
            return Ok(Vector6::zeros());
        };
        let tau = t - self.entered_at;
        let tc = self.contact_at.map_or(tau, |c| (t - c).max(0.0));
        let scale = phase.gain_scale;
        match (&mut self.active, &phase.law) {
            (
                Active::TaskFrame(pid),
                PhaseLaw::TaskFrame {
                    axes,
                    reference_floor,
                    ..
                },
            ) => {
                let r = phase.frame;
                let rt = r.inverse();
                // The commanded pose's offset from the phase's start, task axes.
                let offset = rotate6(&rt, &self.entry.error_to(&s.pose));
                let mut reference = Vector6::zeros();
                let mut any_force = false;
                for (i, a) in axes.iter().enumerate() {
                    if let AxisSpec::Force(p) = a {
                        let v = p.value(tc);
                        reference[i] = if i < 3 && *reference_floor > 0.0 {
                            v.max(*reference_floor)
                        } else {
                            v
                        };
                        any_force = true;
                    }
                }
                let du_force = if any_force {
                    pid.set_reference(reference)?;
                    pid.step(&CartesianState {
                        wrench: rotate6(&rt, &s.wrench),
                        ..*s
                    })? * scale
                } else {
                    Vector6::zeros()
                };
                let mut du = Vector6::zeros();
                for (i, a) in axes.iter().enumerate() {
                    du[i] = match a {
                        AxisSpec::Force(_) => du_force[i],
                        AxisSpec::Velocity(p) => p.value(tau) * s.dt,
                        // Where the profile is at the end of this cycle.
                        AxisSpec::Position(p) => p.value(tau + s.dt) - offset[i],
                        AxisSpec::Hold => -offset[i],
                    };
                }
                let ref_base = r * Vector3::new(reference[0], reference[1], reference[2]);
                self.last_reference = ref_base.dot(&self.normal);
                Ok(rotate6(&r, &du))
            }
            (Active::Accommodation(l), _) => Ok(l.step(s)? * scale),
            (Active::Spring(l), _) => Ok(l.step(s)?),
            (Active::Fixture(l), _) => Ok(l.step(s)? * scale),
            (Active::Admittance(l, on), _) => {
                let w = Vector6::from_fn(|i, _| if on[i] { s.wrench[i] } else { 0.0 });
                l.step(&CartesianState { wrench: w, ..*s })
            }
            _ => Err(ControlError::InvalidParameter {
                what: "task",
                reason: "the phase's law was not built",
            }),
        }
    }

    fn reset(&mut self) {
        self.current = 0;
        self.active = Active::Done;
        self.started = false;
        self.t = 0.0;
        self.entered_at = 0.0;
        self.contact_at = None;
        self.last_reference = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fmc_task::Exit;

    const DT: f64 = 0.02;

    fn task(text: &str) -> Task {
        let head = "name='t'\nrobot='r'\nrate_hz=50\nduration_s=10\n";
        Task::parse(&format!("{head}{text}"), std::path::Path::new(".")).unwrap()
    }

    fn state(fz: f64, pose: Pose) -> CartesianState {
        CartesianState {
            wrench: Vector6::new(0.0, 0.0, fz, 0.0, 0.0, 0.0),
            pose,
            dt: DT,
        }
    }

    #[test]
    fn phases_follow_their_exits_and_the_contact_time_is_the_first_touch() {
        let t = task(
            "[[phase]]\nname='approach'\nkind='guarded-approach'\nspeed_m_per_s=0.01\ncontact_n=1\n\
             [[phase]]\nname='press'\nkind='compliant'\nkp_m_per_s_per_n=1e-3\n[phase.axes]\nz={force_n=5}\n\
             [phase.until]\nafter_s=0.1\n[phase.on_loss]\nbelow_n=0.5\ngoto='approach'\n\
             [[phase]]\nname='up'\nkind='move'\n[phase.axes]\nz={velocity_m_per_s=0.01}\n[phase.until]\nmoved_m=0.001\n",
        );
        let mut law = TaskLaw::new(&t).unwrap();
        let mut pose = Pose::IDENTITY;
        // Approach: down at 10 mm/s.
        let du = law.step(&state(0.0, pose)).unwrap();
        assert!((du[2] + 0.01 * DT).abs() < 1e-15 && du.fixed_rows::<2>(0).norm() < 1e-15);
        pose = pose.integrate(&du);
        assert_eq!(law.phase_name(), "approach");
        // Touch (2 N > 1 N) at the second cycle: contact, the compliant law runs.
        let du = law.step(&state(2.0, pose)).unwrap();
        assert_eq!(law.phase_name(), "press");
        assert_eq!(law.contact_time(), Some(DT));
        // Δu = K_P T (W − W_ref) = 1e-3 · 0.02 · (2 − 5) along z.
        assert!((du[2] - 1e-3 * DT * -3.0).abs() < 1e-15);
        assert_eq!(law.reference_now(), 5.0);
        // A bounce (0.2 N < 0.5 N) goes back to the approach; the contact time stays.
        law.step(&state(0.2, pose)).unwrap();
        assert_eq!(law.phase_name(), "approach");
        assert_eq!(law.contact_time(), Some(DT));
        law.step(&state(2.0, pose)).unwrap();
        for _ in 0..5 {
            law.step(&state(5.0, pose)).unwrap();
        }
        assert_eq!(law.phase_name(), "up");
        // Up 1 mm, then done and still.
        for _ in 0..6 {
            let du = law.step(&state(0.0, pose)).unwrap();
            pose = pose.integrate(&du);
        }
        assert_eq!(law.phase_name(), "done");
        assert_eq!(law.step(&state(0.0, pose)).unwrap(), Vector6::zeros());
    }

    #[test]
    fn held_axes_return_to_the_phase_start_and_position_axes_follow_their_profile() {
        let t = task(
            "[[phase]]\nname='m'\nkind='move'\n[phase.axes]\n\
             x={position={kind='step', at_s=0.0, before_m=0.0, after_m=0.01}}\nz={velocity_m_per_s=0.02}\n",
        );
        let mut law = TaskLaw::new(&t).unwrap();
        let start = Pose::from_translation(Vector3::new(0.3, 0.1, -0.2));
        law.step(&state(0.0, start)).unwrap();
        // Pushed off in y and turned: held axes come back, x goes to +10 mm at once.
        let off = start.integrate(&Vector6::new(0.0, 0.002, 0.0, 0.0, 0.0, 0.01));
        let du = law.step(&state(0.0, off)).unwrap();
        let next = off.integrate(&du);
        assert!((next.translation.x - 0.31).abs() < 1e-12);
        assert!((next.translation.y - 0.1).abs() < 1e-12);
        assert!((next.translation.z - (-0.2 + 0.02 * DT)).abs() < 1e-12);
        assert!(next.rotation.angle_to(&start.rotation) < 1e-12);
    }

    #[test]
    fn carried_state_keeps_the_integral_and_a_fresh_phase_does_not() {
        let text = |carry: bool| {
            format!(
                "[[phase]]\nname='a'\nkind='pid'\nki_m_per_n_per_cycle=1e-3\nkp_m_per_n_per_cycle=0\n[phase.axes]\nz={{force_n=0}}\n[phase.until]\nafter_s=0.05\n\
                 [[phase]]\nname='b'\nkind='pid'\ncarry_state={carry}\nki_m_per_n_per_cycle=1e-3\nkp_m_per_n_per_cycle=0\n[phase.axes]\nz={{force_n=0}}\n"
            )
        };
        let run = |carry: bool| {
            let mut law = TaskLaw::new(&task(&text(carry))).unwrap();
            let mut du = Vector6::zeros();
            for _ in 0..4 {
                du = law.step(&state(1.0, Pose::IDENTITY)).unwrap();
            }
            assert_eq!(law.phase_name(), "b");
            du[2]
        };
        // Phase a runs cycles 0..=2 (exit at t >= 0.05 s on cycle 3), b from cycle 3.
        assert!((run(true) - 4e-3).abs() < 1e-15, "{}", run(true));
        assert!((run(false) - 1e-3).abs() < 1e-15, "{}", run(false));
    }

    #[test]
    fn a_task_frame_turns_the_axes() {
        // z of the task frame along base x (ry = 90°): a force reference on task z is a
        // force along base x.
        let t = task(
            "[[phase]]\nname='p'\nkind='compliant'\nframe_rpy_deg=[0, 90, 0]\nkp_m_per_n_per_cycle=1e-3\n[phase.axes]\nz={force_n=4}\n",
        );
        let mut law = TaskLaw::new(&t).unwrap();
        let du = law
            .step(&CartesianState {
                wrench: Vector6::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0),
                pose: Pose::IDENTITY,
                dt: DT,
            })
            .unwrap();
        assert!((du[0] - 1e-3 * (1.0 - 4.0)).abs() < 1e-15, "{du:?}");
        assert!(du[2].abs() < 1e-15);
    }

    #[test]
    fn a_law_with_bad_parameters_is_refused_when_built() {
        let mut t = task("[[phase]]\nname='a'\nkind='move'\n");
        t.phases[0].exits.push(Exit {
            when: Condition::After(1.0),
            goto: 7,
        });
        assert!(TaskLaw::new(&t).is_err());
        let mut t = task("[[phase]]\nname='a'\nkind='move'\n");
        t.phases[0].law = PhaseLaw::Accommodation {
            gain: Vector6::repeat(-1.0),
            dead_band: Vector6::zeros(),
        };
        assert!(TaskLaw::new(&t).is_err());
        let t = task(
            "[[phase]]\nname='a'\nkind='move'\n[phase.axes]\nz={velocity={kind='constant', value_m_per_s=0.1}}\n",
        );
        let mut law = TaskLaw::new(&t).unwrap();
        assert!(law.step(&state(f64::NAN, Pose::IDENTITY)).is_err());
    }
}
