//! A task described in SI ([`Task::describe`]): what `fmc task check` prints of a task —
//! its robot, rate, start pose, limits and phases, every gain both rate-independent and
//! per control cycle, every profile with its thesis equation.

use core::fmt;
use std::path::{Component, Path, PathBuf};

use fmc_math::nalgebra::{Vector3, Vector6};

use crate::{
    AXIS_NAMES, AxisSpec, Condition, FixtureGeometry, LawSpec, PhaseLaw, PhaseSpec, Profile,
    StartPose, Task,
};

/// A task as fmc reads it, in SI ([`Task::describe`]); its [`Display`](fmt::Display) is the
/// text of `fmc task check`: one line per setting, then each phase with its law, its axes
/// and its exits.
#[derive(Debug, Clone, Copy)]
pub struct TaskDescription<'t> {
    task: &'t Task,
}

impl Task {
    /// The task described in SI: gains both rate-independent and per control cycle at the
    /// task's rate, profiles named with their equations (5-24, 4-12, 4-15).
    pub fn describe(&self) -> TaskDescription<'_> {
        TaskDescription { task: self }
    }
}

/// A number as fmc's reports print it: `0`; six decimals at most between 1e-3 and 1e4;
/// else four digits of exponent form (`3.3721e-4`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Si(pub f64);

impl fmt::Display for Si {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&g(self.0))
    }
}

/// `p` with `.` and `dir/..` removed (lexically: `fixtures/tasks/../robots` is
/// `fixtures/robots`), as reports name a file.
pub fn lexically_normal(p: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                if matches!(out.components().next_back(), Some(Component::Normal(_))) {
                    out.pop();
                } else if !matches!(
                    out.components().next_back(),
                    Some(Component::RootDir | Component::Prefix(_))
                ) {
                    out.push("..");
                }
            }
            other => out.push(other.as_os_str()),
        }
    }
    if out.as_os_str().is_empty() {
        out.push(".");
    }
    out
}

impl fmt::Display for TaskDescription<'_> {
    fn fmt(&self, out: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.header(out)?;
        self.limits(out)?;
        for (i, p) in self.task.phases.iter().enumerate() {
            self.phase(out, i, p)?;
        }
        Ok(())
    }
}

impl TaskDescription<'_> {
    /// The robot, the rate, the start pose and the plant.
    fn header(&self, out: &mut fmt::Formatter<'_>) -> fmt::Result {
        let t = self.task;
        let rate = t.rate_hz;
        writeln!(out, "task {}: {}", t.name, t.description)?;
        writeln!(
            out,
            "  robot        {}",
            lexically_normal(&t.robot).display()
        )?;
        if let Some(tip) = &t.tip {
            writeln!(out, "  tip          {tip}")?;
        }
        for (n, v) in &t.lock {
            writeln!(out, "  lock         {n} = {}", g(*v))?;
        }
        if let Some(e) = &t.environment {
            writeln!(out, "  environment  {}", lexically_normal(e).display())?;
        }
        writeln!(
            out,
            "  rate         {} Hz (period {} s), duration {} s, seed {}",
            g(rate),
            g(1.0 / rate),
            g(t.duration),
            t.seed
        )?;
        match &t.start {
            None => writeln!(out, "  start        the cell's")?,
            Some(StartPose::Joints(q)) => writeln!(
                out,
                "  start        q = [{}] rad",
                q.iter().map(|x| g(*x)).collect::<Vec<_>>().join(", ")
            )?,
            Some(StartPose::Tool {
                position,
                orientation,
            }) => writeln!(
                out,
                "  start        tool at ({}, {}, {}) m{}, by inverse kinematics",
                g(position.x),
                g(position.y),
                g(position.z),
                match orientation {
                    Some(r) => {
                        let (rx, ry, rz) = r.euler_angles();
                        format!(", roll-pitch-yaw ({}, {}, {}) rad", g(rx), g(ry), g(rz))
                    }
                    None => ", orientation of the cell's start".into(),
                }
            )?,
        }
        if let Some(p) = t.plant {
            let name = match p {
                crate::PlantFidelity::PositionServo => "position-servo",
                crate::PlantFidelity::RigidBody => "rigid-body",
            };
            writeln!(out, "  plant        {name}")?;
        }
        Ok(())
    }

    /// The task's limits, its redundancy resolution and its contact.
    fn limits(&self, out: &mut fmt::Formatter<'_>) -> fmt::Result {
        let t = self.task;
        let l = &t.limits;
        if let Some(f) = l.max_force_n {
            writeln!(
                out,
                "  task limit   |F| <= ({}, {}, {}) N",
                g(f[0]),
                g(f[1]),
                g(f[2])
            )?;
        }
        if let Some(m) = l.max_moment_nm {
            writeln!(
                out,
                "  task limit   |M| <= ({}, {}, {}) N·m",
                g(m[0]),
                g(m[1]),
                g(m[2])
            )?;
        }
        if let Some(v) = l.max_speed_m_per_s {
            writeln!(out, "  task limit   speed <= {} m/s", g(v))?;
        }
        if let Some((lo, hi)) = l.workspace_m {
            writeln!(out, "  task limit   workspace {lo:?} .. {hi:?} m")?;
        }
        if let Some(e) = l.following_error_rad {
            writeln!(out, "  task limit   following error <= {} rad", g(e))?;
        }
        if let Some(s) = l.contact_timeout_s {
            writeln!(out, "  task limit   out of contact <= {} s", g(s))?;
        }
        if let Some(r) = &t.redundancy {
            writeln!(
                out,
                "  redundancy   {:?} criterion, gain {}, weights {}",
                r.criterion,
                g(r.gain),
                match &r.weights {
                    Some(w) => format!(
                        "[{}]",
                        w.iter().map(|x| g(*x)).collect::<Vec<_>>().join(", ")
                    ),
                    None => "all 1".into(),
                }
            )?;
        }
        writeln!(
            out,
            "  contact      normal ({}, {}, {}); metrics reference {}",
            g(t.contact_normal.x),
            g(t.contact_normal.y),
            g(t.contact_normal.z),
            profile(&t.reference, "N")
        )?;
        Ok(())
    }

    /// Phase `i` (from 0): its kind, frame, law and exits.
    fn phase(&self, out: &mut fmt::Formatter<'_>, i: usize, p: &PhaseSpec) -> fmt::Result {
        let t = self.task;
        if p.kind == p.law.name() {
            writeln!(out, "  phase {} `{}`: {}", i + 1, p.name, p.kind)?;
        } else {
            writeln!(
                out,
                "  phase {} `{}`: {} (fmc runs it as `{}`)",
                i + 1,
                p.name,
                p.kind,
                p.law.name()
            )?;
        }
        if p.frame != fmc_math::nalgebra::Rotation3::identity() {
            let (rx, ry, rz) = p.frame.euler_angles();
            writeln!(
                out,
                "      frame    roll-pitch-yaw ({}, {}, {}) rad",
                g(rx),
                g(ry),
                g(rz)
            )?;
        }
        if p.gain_scale != 1.0 {
            writeln!(
                out,
                "      scale    {} on the law's output",
                g(p.gain_scale)
            )?;
        }
        if p.carry_state {
            writeln!(out, "      carries  the previous phase's law state")?;
        }
        phase_law(out, &p.law, t.rate_hz)?;
        for e in &p.exits {
            let target = t.phases.get(e.goto).map_or("done", |p| p.name.as_str());
            let when = match e.when {
                Condition::Contact(f) => format!("normal force > {} N (contact)", g(f)),
                Condition::ForceBelow(f) => format!("normal force < {} N", g(f)),
                Condition::After(s) => format!("after {} s", g(s)),
                Condition::Moved(m) => format!("moved {} m", g(m)),
            };
            writeln!(out, "      until    {when} -> {target}")?;
        }
        Ok(())
    }
}

/// A phase's law, its gains at `rate` (Hz) both rate-independent and per cycle.
fn phase_law(out: &mut fmt::Formatter<'_>, pl: &PhaseLaw, rate: f64) -> fmt::Result {
    match pl {
        PhaseLaw::TaskFrame {
            force,
            moment,
            axes,
            dead_band,
            reference_floor,
        } => {
            if let Some(f) = force {
                writeln!(out, "      force    {}", law(f, rate, false))?;
            }
            if let Some(m) = moment {
                writeln!(out, "      moment   {}", law(m, rate, true))?;
            }
            if dead_band.0 > 0.0 || dead_band.1 > 0.0 {
                writeln!(
                    out,
                    "      band     {} N, {} N·m on the force error",
                    g(dead_band.0),
                    g(dead_band.1)
                )?;
            }
            if *reference_floor > 0.0 {
                writeln!(
                    out,
                    "      floor    force references >= {} N",
                    g(*reference_floor)
                )?;
            }
            for (k, a) in axes.iter().enumerate() {
                let rot = k >= 3;
                let s = match a {
                    AxisSpec::Hold => continue,
                    AxisSpec::Force(pr) => {
                        if rot {
                            format!("moment {}", profile(pr, "N·m"))
                        } else {
                            format!("force {}", profile(pr, "N"))
                        }
                    }
                    AxisSpec::Velocity(pr) => {
                        format!(
                            "velocity {}",
                            profile(pr, if rot { "rad/s" } else { "m/s" })
                        )
                    }
                    AxisSpec::Position(pr) => {
                        format!(
                            "position offset {}",
                            profile(pr, if rot { "rad" } else { "m" })
                        )
                    }
                };
                writeln!(out, "      {:<8} {s}", AXIS_NAMES[k])?;
            }
            writeln!(out, "      (other axes held)")?;
        }
        PhaseLaw::Accommodation { gain, dead_band } => {
            writeln!(
                out,
                "      gain     [{}] m/s per N, rad/s per N·m",
                v6(&(gain * rate))
            )?;
            writeln!(out, "      band     [{}] N, N·m", v6(dead_band))?;
        }
        PhaseLaw::Spring {
            compliance,
            dead_band,
            equilibrium,
        } => {
            writeln!(out, "      compliance [{}] m/N, rad/(N·m)", v6(compliance))?;
            writeln!(out, "      band     [{}] N, N·m", v6(dead_band))?;
            match equilibrium {
                Some(e) => writeln!(out, "      about    {:?} m", e.translation.as_slice())?,
                None => writeln!(out, "      about    the pose the phase begins with")?,
            }
        }
        PhaseLaw::Fixture {
            geometry,
            gain,
            dead_band,
        } => {
            let geo = match geometry {
                FixtureGeometry::PlanePoints(p) => format!(
                    "plane through {} m",
                    p.iter().map(point).collect::<Vec<_>>().join(", ")
                ),
                FixtureGeometry::PlaneNormal(n) => format!(
                    "plane of normal ({}, {}, {}) through the start point",
                    g(n.x),
                    g(n.y),
                    g(n.z)
                ),
                FixtureGeometry::LinePoints(p) => format!(
                    "line through {} m",
                    p.iter().map(point).collect::<Vec<_>>().join(", ")
                ),
                FixtureGeometry::LineDirection(d) => format!(
                    "line along ({}, {}, {}) through the start point",
                    g(d.x),
                    g(d.y),
                    g(d.z)
                ),
            };
            writeln!(out, "      on       {geo}")?;
            writeln!(
                out,
                "      gain     ({}, {}, {}) m/s per N; band {} N",
                g(gain.x * rate),
                g(gain.y * rate),
                g(gain.z * rate),
                g(*dead_band)
            )?;
        }
        PhaseLaw::Admittance {
            mass,
            damping,
            stiffness,
            reference,
        } => {
            writeln!(out, "      mass     [{}] kg, kg·m²", v6(mass))?;
            writeln!(
                out,
                "      damping  [{}] N·s/m, N·m·s/rad (0: held)",
                v6(damping)
            )?;
            writeln!(out, "      stiffness [{}] N/m, N·m/rad", v6(stiffness))?;
            writeln!(out, "      reference [{}] N, N·m", v6(reference))?;
        }
        PhaseLaw::Impedance { stiffness, damping } => {
            writeln!(
                out,
                "      stiffness [{}] N/m, N·m/rad (torque level)",
                v6(stiffness)
            )?;
            writeln!(out, "      damping  [{}] N·s/m, N·m·s/rad", v6(damping))?;
        }
        PhaseLaw::ActiveStiffness {
            stiffness,
            joint_damping,
        } => {
            writeln!(
                out,
                "      stiffness [{}] N/m, N·m/rad (torque level)",
                v6(stiffness)
            )?;
            writeln!(
                out,
                "      joint damping [{}] N·m·s/rad",
                joint_damping
                    .iter()
                    .map(|x| g(*x))
                    .collect::<Vec<_>>()
                    .join(", ")
            )?;
        }
    }
    Ok(())
}

fn g(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else if (1e-3..1e4).contains(&x.abs()) {
        format!("{}", (x * 1e6).round() / 1e6)
    } else {
        format!("{x:.4e}")
    }
}

fn profile(p: &Profile, unit: &str) -> String {
    match *p {
        Profile::Constant { value } => format!("{} {unit}", g(value)),
        Profile::Step { at, before, after } => {
            format!(
                "step {} {unit} -> {} {unit} at {} s",
                g(before),
                g(after),
                g(at)
            )
        }
        Profile::Trapezoid { peak, total } => {
            format!(
                "trapezoid (eq. 5-24) peak {} {unit} over {} s",
                g(peak),
                g(total)
            )
        }
        Profile::RectifiedSine { amplitude, period } => format!(
            "rectified sine (eq. 4-12) {} {unit}, period {} s",
            g(amplitude),
            g(period)
        ),
        Profile::PcbInsertion => "PCB insertion (eq. 4-15), N".into(),
    }
}

fn law(l: &LawSpec, rate: f64, moment: bool) -> String {
    let (f, r, ri) = if moment {
        ("rad/(N·m)", "rad/s per N·m", "rad/s² per N·m")
    } else {
        ("m/N", "m/s per N", "m/s² per N")
    };
    let (kp, kv, ki) = l.gains();
    format!(
        "{}: K_P {} {r} ({} {f} per cycle), K_D {} {f}, K_I {} {ri} ({} {f} per cycle)",
        l.name(),
        g(kp * rate),
        g(kp),
        g(kv),
        g(ki * rate * rate),
        g(ki)
    )
}

fn v6(v: &Vector6<f64>) -> String {
    v.iter().map(|x| g(*x)).collect::<Vec<_>>().join(", ")
}

/// A point as `(x, y, z)`.
fn point(p: &Vector3<f64>) -> String {
    format!("({}, {}, {})", g(p.x), g(p.y), g(p.z))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;

    #[test]
    fn numbers_read_as_reports_print_them() {
        assert_eq!(Si(0.0).to_string(), "0");
        assert_eq!(Si(15.0).to_string(), "15");
        assert_eq!(Si(1.0 / 15.0).to_string(), "0.066667");
        assert_eq!(Si(2.248_089_4e-5).to_string(), "2.2481e-5");
        assert_eq!(Si(12_345.0).to_string(), "1.2345e4");
    }

    #[test]
    fn paths_are_normalised_lexically() {
        let n = |p: &str| lexically_normal(Path::new(p)).display().to_string();
        assert_eq!(
            n("fixtures/tasks/../robots/powercube.toml"),
            "fixtures/robots/powercube.toml"
        );
        assert_eq!(n("./a/./b"), "a/b");
        assert_eq!(n("../x"), "../x");
        assert_eq!(n("/.."), "/");
        assert_eq!(n("."), ".");
    }

    #[test]
    fn a_phase_task_is_described_in_si_with_gains_per_cycle() {
        let text = "name = 'press'\nrobot = 'r.toml'\nrate_hz = 50\nduration_s = 2\n\
                    [[phase]]\nname = 'push'\nkind = 'pid'\nkp_m_per_s_per_n = 1e-3\n\
                    [phase.axes]\nz = { force = { kind = 'trapezoid', peak_n = 10, total_s = 2 } }\n\
                    [phase.until]\nafter_s = 1.5\n";
        let t = Task::parse_named(text, Path::new("."), "t.toml").unwrap();
        let d = t.describe().to_string();
        let lines: Vec<&str> = d.lines().collect();
        assert_eq!(lines[0], "task press: ");
        assert!(d.contains("  robot        r.toml\n"), "{d}");
        assert!(
            d.contains("  rate         50 Hz (period 0.02 s), duration 2 s, seed "),
            "{d}"
        );
        assert!(d.contains("  phase 1 `push`: pid\n"), "{d}");
        // 1e-3 m/s per N at 50 Hz is 2e-5 m/N per cycle.
        assert!(
            d.contains("      force    pid: K_P 0.001 m/s per N (2.0000e-5 m/N per cycle)"),
            "{d}"
        );
        assert!(
            d.contains("      z        force trapezoid (eq. 5-24) peak 10 N over 2 s\n"),
            "{d}"
        );
        assert!(d.contains("      (other axes held)\n"), "{d}");
        assert!(d.contains("      until    after 1.5 s -> done\n"), "{d}");
    }
}
