//! `cargo xtask models`: published robot descriptions, loaded by fmc and by Pinocchio,
//! compared at random states.
//!
//! The URDFs are those of the `example-robot-data` package on PyPI (pinned to
//! [`ERD_VERSION`]), installed into the virtual environment of `cargo xtask bench --vs
//! pinocchio` (`target/pinocchio-venv/`, with the `pin` wheel). For every robot of
//! [`ROBOTS`] — a tip link and some locked joints — fmc loads the file with
//! `fmc_model::load_with_report` (the chain from the root to the tip, movable joints off
//! it locked and their links merged); `xtask/python/pinocchio_models.py` loads it with
//! Pinocchio's own URDF parser and locks every joint off the chain with
//! `buildReducedModel` at the same values (reading mimic joints from the URDF itself).
//! Both then give, at the same random states (`--states N` per robot, positions within
//! the joint limits, velocities and accelerations in ±2 rad/s, rad/s²), the tip's pose,
//! its Jacobian (base frame, linear rows first) and the RNEA torques and CRBA mass matrix.
//! The worst difference per robot and quantity is printed and written to
//! `target/models-comparison.json`; any above [`TOLERANCE`] (absolute, or relative to
//! the largest entry when that exceeds 1), a different set of locked joints, or a
//! different total mass fails the command.

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use fmc_dynamics::{DynamicsData, mass_matrix, rnea};
use fmc_kinematics::{Chain, ChainData, compute_jacobian, forward_kinematics};
use fmc_model::LoadOptions;
use fmc_signal::SplitMix64;
use serde_json::{Value, json};

use crate::pinocchio::{self, PIN_VERSION};
use crate::{root, target_dir};

/// The `example-robot-data` release whose URDFs are compared.
pub const ERD_VERSION: &str = "6.0.0";

/// Largest accepted difference between fmc's and Pinocchio's values: absolute, or
/// relative to the largest entry of the quantity when that is above 1.
pub const TOLERANCE: f64 = 1e-12;

/// States per robot unless `--states` says otherwise.
const DEFAULT_STATES: usize = 20;

/// One robot of the comparison: a URDF of example-robot-data, the tip, the locks.
pub struct Robot {
    /// Short name in the table.
    pub name: &'static str,
    /// The URDF, relative to example-robot-data's `robots/` folder.
    pub urdf: &'static str,
    /// The tip link.
    pub tip: &'static str,
    /// Locked joints and their values (rad, m); the others off the chain are held at 0.
    pub lock: &'static [(&'static str, f64)],
}

/// The robots compared: the arms of the issue that example-robot-data ships (UR5, UR10,
/// Franka Panda, Kinova j2s6s200, Unitree Z1; not the Bravo 7, which it does not ship),
/// and arms that exercise the rest of the loader: continuous joints (Kinova), a prismatic
/// joint on the chain and continuous wheels, a head and a hand off it (TIAGo), a second
/// arm and mimic grippers off the chain (Baxter), a gripper beyond the tip with fixed
/// joints carrying mimic tags (TALOS's arm), a file whose joints come in reverse order
/// (SO-101).
pub const ROBOTS: &[Robot] = &[
    Robot {
        name: "ur5",
        urdf: "ur_description/urdf/ur5_robot.urdf",
        tip: "tool0",
        lock: &[],
    },
    Robot {
        name: "ur10",
        urdf: "ur_description/urdf/ur10_robot.urdf",
        tip: "tool0",
        lock: &[],
    },
    Robot {
        name: "panda",
        urdf: "panda_description/urdf/panda.urdf",
        tip: "panda_hand_tcp",
        lock: &[("panda_finger_joint1", 0.02)],
    },
    Robot {
        name: "panda-fingers-0",
        urdf: "panda_description/urdf/panda.urdf",
        tip: "panda_hand_tcp",
        lock: &[],
    },
    Robot {
        name: "kinova-j2s6s200",
        urdf: "kinova_description/robots/kinova.urdf",
        tip: "j2s6s200_end_effector",
        lock: &[],
    },
    Robot {
        name: "z1",
        urdf: "z1_description/urdf/z1.urdf",
        tip: "link06",
        lock: &[("jointGripper", -0.6)],
    },
    Robot {
        name: "xarm7",
        urdf: "xarm_description/urdf/xarm7.urdf",
        tip: "link_eef",
        lock: &[],
    },
    Robot {
        name: "so101",
        urdf: "so_arm_description/urdf/so101.urdf",
        tip: "gripper_frame_link",
        lock: &[("gripper", 0.5)],
    },
    Robot {
        name: "talos-left-arm",
        urdf: "talos_data/robots/talos_left_arm.urdf",
        tip: "gripper_left_base_link",
        lock: &[("gripper_left_joint", -0.5)],
    },
    Robot {
        name: "baxter-right-arm",
        urdf: "baxter_description/urdf/baxter.urdf",
        tip: "right_gripper",
        lock: &[("left_s0", 0.3), ("r_gripper_l_finger_joint", 0.01)],
    },
    Robot {
        name: "tiago-arm",
        urdf: "tiago_description/robots/tiago.urdf",
        tip: "hand_tool_link",
        lock: &[("head_1_joint", 0.4), ("wheel_left_joint", 1.0)],
    },
];

/// The quantities compared, in the table's order: key in the Pinocchio output, column.
const QUANTITIES: [(&str, &str); 5] = [
    ("p", "FK position (m)"),
    ("R", "FK rotation"),
    ("J", "Jacobian"),
    ("tau", "RNEA (N m)"),
    ("M", "CRBA M"),
];

/// `cargo xtask models [--states N]`.
pub fn run(args: &[String]) -> Result<()> {
    let mut states = DEFAULT_STATES;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--states" => {
                states = it
                    .next()
                    .and_then(|n| n.parse().ok())
                    .filter(|&n: &usize| n > 0)
                    .context("--states needs a positive number")?;
            }
            other => bail!("unknown argument `{other}` (usage: cargo xtask models [--states N])"),
        }
    }
    let started = Instant::now();
    let target = target_dir();
    let venv = target.join("pinocchio-venv");
    pinocchio::install_pinocchio(&venv)?;
    let robots_dir = install_robots(&venv)?;
    let setup = started.elapsed();

    let t_fmc = Instant::now();
    let mut jobs = Vec::new();
    let mut mine = Vec::new();
    for (i, r) in ROBOTS.iter().enumerate() {
        let (job, values) = fmc_side(r, &robots_dir.join(r.urdf), states, 0x5eed + i as u64)
            .with_context(|| format!("fmc on {} ({})", r.name, r.urdf))?;
        jobs.push(job);
        mine.push(values);
    }
    let fmc_time = t_fmc.elapsed();

    let out = target.join("models-check");
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let job_file = out.join("job.json");
    std::fs::write(
        &job_file,
        serde_json::to_string(&json!({ "robots": jobs }))?,
    )
    .with_context(|| format!("writing {}", job_file.display()))?;
    let t_pin = Instant::now();
    let theirs = pinocchio_side(&venv, &job_file)?;
    let pin_time = t_pin.elapsed();

    let rows = compare(&mine, &theirs)?;
    let total = started.elapsed();
    print_table(&rows, states);
    eprintln!(
        "xtask: models took {:.1} s (environment {:.1} s, fmc {:.2} s, Pinocchio {:.1} s)",
        total.as_secs_f64(),
        setup.as_secs_f64(),
        fmc_time.as_secs_f64(),
        pin_time.as_secs_f64()
    );
    let summary = json!({
        "pinocchio": theirs["pinocchio"],
        "example_robot_data": ERD_VERSION,
        "states_per_robot": states,
        "tolerance": TOLERANCE,
        "seconds": {
            "total": total.as_secs_f64(),
            "environment": setup.as_secs_f64(),
            "fmc": fmc_time.as_secs_f64(),
            "pinocchio": pin_time.as_secs_f64(),
        },
        "robots": rows.iter().map(Row::to_json).collect::<Vec<_>>(),
    });
    let path = target.join("models-comparison.json");
    std::fs::write(&path, serde_json::to_string_pretty(&summary)? + "\n")
        .with_context(|| format!("writing {}", path.display()))?;
    eprintln!("xtask: wrote {}", path.display());
    let failed: Vec<String> = rows
        .iter()
        .filter(|r| !r.problems.is_empty())
        .map(|r| format!("{}: {}", r.name, r.problems.join("; ")))
        .collect();
    if !failed.is_empty() {
        bail!(
            "fmc and Pinocchio differ on {} robot(s):\n  {}",
            failed.len(),
            failed.join("\n  ")
        );
    }
    eprintln!(
        "xtask: fmc and Pinocchio {} agree on {} robots within {TOLERANCE:.0e}",
        theirs["pinocchio"].as_str().unwrap_or(PIN_VERSION),
        rows.len()
    );
    Ok(())
}

/// Installs example-robot-data into the venv (unless there) and returns its `robots/`.
fn install_robots(venv: &Path) -> Result<PathBuf> {
    let sp = pinocchio::site_packages(venv)
        .with_context(|| format!("no lib/python3.*/site-packages in {}", venv.display()))?;
    let dist = sp.join(format!("example_robot_data-{ERD_VERSION}.dist-info"));
    if !dist.is_dir() {
        let spec = format!("example-robot-data=={ERD_VERSION}");
        eprintln!("xtask: pip install {spec} (the robot descriptions, about 130 MB)");
        let python = venv.join("bin").join("python");
        let status = Command::new(&python)
            .args(["-m", "pip", "install", "--disable-pip-version-check", "-q"])
            .arg(&spec)
            .status()
            .map_err(|e| anyhow::anyhow!("cannot run {} ({e})", python.display()))?;
        if !status.success() {
            bail!(
                "`pip install {spec}` failed ({status}): PyPI is unreachable or the venv is \
                 broken (delete {} to start over)",
                venv.display()
            );
        }
    }
    let robots = sp.join("cmeel.prefix/share/example-robot-data/robots");
    if !robots.is_dir() {
        bail!(
            "{} is missing: the example-robot-data {ERD_VERSION} wheel's layout is not the \
             expected one",
            robots.display()
        );
    }
    Ok(robots)
}

/// fmc's values of one robot at its states, by state: `p` (3), `R` (9, row-major), `J`
/// (6 × n, row-major), `tau` (n), `M` (n × n).
struct Mine {
    name: &'static str,
    dof: usize,
    locked: BTreeSet<String>,
    total_mass: f64,
    states: Vec<Vec<(&'static str, Vec<f64>)>>,
}

/// Loads one robot in fmc, draws its states and computes its values; returns the job
/// entry for the Pinocchio script and the values.
fn fmc_side(r: &Robot, urdf: &Path, n_states: usize, seed: u64) -> Result<(Value, Mine)> {
    let mut options = LoadOptions::default().with_tip(r.tip);
    for (name, value) in r.lock {
        options = options.with_lock(*name, *value);
    }
    let loaded = fmc_model::load_with_report(urdf, &options)?;
    let chain = Chain::from_model(&loaded.model);
    let n = chain.dof();
    let mut rng = SplitMix64::new(seed);
    let mut kin = ChainData::new(&chain);
    let mut dynamics = DynamicsData::new(&chain);
    let mut states_json = Vec::new();
    let mut values = Vec::new();
    for _ in 0..n_states {
        let q: Vec<f64> = (0..n)
            .map(|i| {
                let (lo, hi) = chain.limits_of(i);
                let (lo, hi) = if lo.is_finite() && hi.is_finite() {
                    (lo, hi)
                } else {
                    (-std::f64::consts::PI, std::f64::consts::PI)
                };
                rng.uniform_in(lo, hi)
            })
            .collect();
        let qd: Vec<f64> = (0..n).map(|_| rng.uniform_in(-2.0, 2.0)).collect();
        let qdd: Vec<f64> = (0..n).map(|_| rng.uniform_in(-2.0, 2.0)).collect();
        let t = *forward_kinematics(&chain, &mut kin, &q);
        let rot = t.rotation.matrix();
        let p = vec![t.translation.x, t.translation.y, t.translation.z];
        let rm: Vec<f64> = (0..9).map(|k| rot[(k / 3, k % 3)]).collect();
        let jac = compute_jacobian(&chain, &mut kin, &q);
        let j: Vec<f64> = (0..6 * n).map(|k| jac[(k / n, k % n)]).collect();
        let tau: Vec<f64> = rnea(&chain, &mut dynamics, &q, &qd, &qdd)
            .iter()
            .copied()
            .collect();
        let mm = mass_matrix(&chain, &mut dynamics, &q);
        let m: Vec<f64> = (0..n * n).map(|k| mm[(k / n, k % n)]).collect();
        values.push(vec![("p", p), ("R", rm), ("J", j), ("tau", tau), ("M", m)]);
        states_json.push(json!({ "q": q, "qd": qd, "qdd": qdd }));
    }
    let job = json!({
        "name": r.name,
        "urdf": urdf,
        "tip": r.tip,
        "lock": r.lock.iter().map(|(k, v)| (k.to_string(), json!(v))).collect::<serde_json::Map<_, _>>(),
        "joints": chain.joints().iter().map(|j| j.name.clone()).collect::<Vec<_>>(),
        "states": states_json,
    });
    let mine = Mine {
        name: r.name,
        dof: n,
        locked: loaded
            .report
            .locked
            .iter()
            .map(|l| l.name.clone())
            .collect(),
        total_mass: loaded.model.total_mass(),
        states: values,
    };
    Ok((job, mine))
}

/// Runs the Pinocchio script on the job file.
fn pinocchio_side(venv: &Path, job_file: &Path) -> Result<Value> {
    let python = venv.join("bin").join("python");
    let script = root().join("xtask/python/pinocchio_models.py");
    eprintln!("xtask: {} {}", script.display(), job_file.display());
    let output = Command::new(&python)
        .arg(&script)
        .arg(job_file)
        .stderr(Stdio::inherit())
        .output()
        .with_context(|| format!("running {}", python.display()))?;
    if !output.status.success() {
        bail!("{} failed ({})", script.display(), output.status);
    }
    serde_json::from_slice(&output.stdout)
        .with_context(|| format!("{} printed no JSON document", script.display()))
}

/// One robot's result: the worst difference per quantity and what failed.
struct Row {
    name: &'static str,
    dof: usize,
    locked: usize,
    total_mass: f64,
    /// Per quantity: the largest absolute difference and the largest |entry|.
    worst: Vec<(&'static str, f64, f64)>,
    problems: Vec<String>,
}

impl Row {
    fn to_json(&self) -> Value {
        json!({
            "name": self.name,
            "dof": self.dof,
            "locked_joints": self.locked,
            "total_mass_kg": self.total_mass,
            "worst": self.worst.iter().map(|(k, d, s)| (k.to_string(), json!({
                "abs": d, "largest_entry": s, "scaled": d / s.max(1.0),
            }))).collect::<serde_json::Map<_, _>>(),
            "problems": self.problems,
        })
    }
}

/// Compares fmc's values with Pinocchio's, robot by robot.
fn compare(mine: &[Mine], theirs: &Value) -> Result<Vec<Row>> {
    let robots = theirs["robots"]
        .as_array()
        .context("the Pinocchio script printed no `robots`")?;
    let mut rows = Vec::new();
    for m in mine {
        let t = robots
            .iter()
            .find(|r| r["name"] == m.name)
            .with_context(|| format!("no Pinocchio result for {}", m.name))?;
        let mut problems = Vec::new();
        let locked: BTreeSet<String> = t["locked"]
            .as_array()
            .context("no `locked`")?
            .iter()
            .filter_map(|v| v.as_str().map(str::to_owned))
            .collect();
        if locked != m.locked {
            problems.push(format!(
                "locked joints differ: fmc {:?}, Pinocchio {:?}",
                m.locked, locked
            ));
        }
        let pin_mass = t["total_mass_kg"].as_f64().context("no `total_mass_kg`")?;
        if (pin_mass - m.total_mass).abs() > TOLERANCE * pin_mass.max(1.0) {
            problems.push(format!(
                "total mass: fmc {} kg, Pinocchio {pin_mass} kg",
                m.total_mass
            ));
        }
        let states = t["states"].as_array().context("no `states`")?;
        if states.len() != m.states.len() {
            bail!("{}: Pinocchio gave {} states", m.name, states.len());
        }
        let mut worst: Vec<(&'static str, f64, f64)> =
            QUANTITIES.iter().map(|(k, _)| (*k, 0.0, 0.0)).collect();
        for (mine_state, their_state) in m.states.iter().zip(states) {
            for (key, ours) in mine_state {
                let pin: Vec<f64> = pinocchio_values(their_state, key)?;
                if pin.len() != ours.len() {
                    bail!(
                        "{}: `{key}` has {} values in Pinocchio, {} in fmc",
                        m.name,
                        pin.len(),
                        ours.len()
                    );
                }
                let slot = worst.iter_mut().find(|w| w.0 == *key).context("quantity")?;
                for (a, b) in ours.iter().zip(&pin) {
                    // A NaN on either side is an infinite difference (`max` would skip it).
                    let d = (a - b).abs();
                    slot.1 = if d.is_nan() {
                        f64::INFINITY
                    } else {
                        slot.1.max(d)
                    };
                    slot.2 = slot.2.max(b.abs());
                }
            }
        }
        for (key, d, s) in &worst {
            if d / s.max(1.0) > TOLERANCE {
                problems.push(format!("{key} differs by {d:.3e} (largest entry {s:.3e})"));
            }
        }
        rows.push(Row {
            name: m.name,
            dof: m.dof,
            locked: m.locked.len(),
            total_mass: m.total_mass,
            worst,
            problems,
        });
    }
    Ok(rows)
}

/// Pinocchio's values of one quantity at one state, laid out as fmc's.
fn pinocchio_values(state: &Value, key: &str) -> Result<Vec<f64>> {
    let array = |k: &str| -> Result<Vec<f64>> {
        state[k]
            .as_array()
            .with_context(|| format!("no `{k}` in a Pinocchio state"))?
            .iter()
            .map(|x| x.as_f64().context("non-numeric value"))
            .collect()
    };
    Ok(match key {
        // The homogeneous transform, row-major 4 × 4.
        "p" => {
            let t = array("T")?;
            vec![t[3], t[7], t[11]]
        }
        "R" => {
            let t = array("T")?;
            vec![t[0], t[1], t[2], t[4], t[5], t[6], t[8], t[9], t[10]]
        }
        k => array(k)?,
    })
}

fn print_table(rows: &[Row], states: usize) {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "worst |fmc - Pinocchio| over {states} random states per robot (example-robot-data {ERD_VERSION}):"
    );
    let _ = write!(
        s,
        "{:<18} {:>3} {:>6} {:>9}",
        "robot", "dof", "locked", "mass kg"
    );
    for (_, label) in QUANTITIES {
        let _ = write!(s, " {label:>15}");
    }
    let _ = writeln!(s, "  ok");
    for r in rows {
        let _ = write!(
            s,
            "{:<18} {:>3} {:>6} {:>9.4}",
            r.name, r.dof, r.locked, r.total_mass
        );
        for (_, d, _) in &r.worst {
            let _ = write!(s, " {d:>15.2e}");
        }
        let _ = writeln!(s, "  {}", if r.problems.is_empty() { "yes" } else { "NO" });
    }
    print!("{s}");
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mine(tau: f64) -> Mine {
        Mine {
            name: "r",
            dof: 1,
            locked: ["finger".to_string()].into_iter().collect(),
            total_mass: 2.0,
            states: vec![vec![
                ("p", vec![0.1, 0.2, 0.3]),
                ("R", vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]),
                ("J", vec![0.0; 6]),
                ("tau", vec![tau]),
                ("M", vec![0.5]),
            ]],
        }
    }

    fn theirs(locked: &[&str], mass: f64) -> Value {
        json!({ "robots": [{
            "name": "r",
            "locked": locked,
            "total_mass_kg": mass,
            "states": [{
                "T": [1.0, 0.0, 0.0, 0.1, 0.0, 1.0, 0.0, 0.2, 0.0, 0.0, 1.0, 0.3, 0.0, 0.0, 0.0, 1.0],
                "J": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                "tau": [40.0],
                "M": [0.5],
            }],
        }]})
    }

    #[test]
    fn equal_values_pass_and_each_kind_of_difference_fails() {
        let ok = compare(&[mine(40.0)], &theirs(&["finger"], 2.0)).unwrap();
        assert!(ok[0].problems.is_empty(), "{:?}", ok[0].problems);
        // RNEA is scaled by its largest entry (40): 1e-11 absolute is 2.5e-13, within.
        let ok = compare(&[mine(40.0 + 1e-11)], &theirs(&["finger"], 2.0)).unwrap();
        assert!(ok[0].problems.is_empty(), "{:?}", ok[0].problems);
        let bad = compare(&[mine(40.0 + 1e-9)], &theirs(&["finger"], 2.0)).unwrap();
        assert!(
            bad[0].problems[0].starts_with("tau differs"),
            "{:?}",
            bad[0].problems
        );
        let bad = compare(&[mine(f64::NAN)], &theirs(&["finger"], 2.0)).unwrap();
        assert!(bad[0].problems[0].contains("inf"), "{:?}", bad[0].problems);
        let bad = compare(&[mine(40.0)], &theirs(&[], 2.0)).unwrap();
        assert!(bad[0].problems[0].starts_with("locked joints differ"));
        let bad = compare(&[mine(40.0)], &theirs(&["finger"], 2.1)).unwrap();
        assert!(bad[0].problems[0].starts_with("total mass"));
    }

    #[test]
    fn every_robot_names_a_tip_and_distinct_name() {
        let names: BTreeSet<&str> = ROBOTS.iter().map(|r| r.name).collect();
        assert_eq!(names.len(), ROBOTS.len());
        assert!(
            ROBOTS
                .iter()
                .all(|r| r.urdf.ends_with(".urdf") && !r.tip.is_empty())
        );
    }
}
