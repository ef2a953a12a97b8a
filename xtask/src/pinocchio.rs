//! `cargo xtask bench --vs pinocchio`: the same PowerCube model in fmc and in Pinocchio,
//! checked to agree, then timed side by side.
//!
//! Steps: a Python virtual environment in `target/pinocchio-venv/` gets the `pin` wheel
//! from PyPI (Pinocchio's headers and shared libraries) and `cmeel-eigen` (Eigen's
//! headers, which the wheel needs but does not pull in); `xtask/cpp/pinocchio_bench.cpp`
//! is compiled against them into `target/pinocchio-bench/`; the model is handed to it as a
//! small text file generated from the fmc chain; its results at a fixed state are compared
//! with fmc's to 1e-9 relative; then the fmc criterion benchmarks and the Pinocchio
//! timings run, and the comparison goes to `target/pinocchio-comparison.json`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::SystemTime;

use anyhow::{Context, Result, bail};
use fmc_dynamics::{DynamicsData, forward_dynamics, mass_matrix, rnea};
use fmc_ident::{FrictionTerms, LINK_PARAMETERS, RegressorData, joint_torque_regressor};
use fmc_kinematics::{Chain, ChainData, compute_jacobian, forward_kinematics};
use fmc_math::Pose;
use fmc_model::JointKind;
use serde_json::{Value, json};

use crate::bench::{self, BASELINE};
use crate::{cargo, root, target_dir};

/// The Pinocchio release compared against (the `pin` wheel on PyPI).
pub const PIN_VERSION: &str = "4.1.0";
/// Eigen headers for the wheel: `pin` links against Eigen but ships no Eigen headers, and
/// `cmeel-eigen` is what the wheel itself was built with (eigenpy's build requirement).
const EIGEN_VERSION: &str = "3.4.1";

/// The test state of the fmc benchmarks (crates/fmc-*/benches).
const Q: [f64; 6] = [0.3, -0.4, 0.9, 0.2, 0.7, -0.5];
const QD: [f64; 6] = [0.5, -0.2, 0.3, 1.0, -0.4, 0.8];
const QDD: [f64; 6] = [1.0, 0.5, -0.5, 0.2, 0.1, -1.0];
const TAU: [f64; 6] = [1.0, 20.0, 5.0, 0.5, 0.3, 0.1];

/// Largest relative difference (to the largest entry of fmc's value) accepted between
/// the two libraries' results.
const TOLERANCE: f64 = 1e-9;

/// Compiler options of the C++ side besides the target CPU: optimised, assertions off,
/// and the compile definitions Pinocchio's CMake targets (`pinocchio::pinocchio_headers`,
/// `pinocchio::pinocchio_default`) give their users, so the algorithms that the wheel
/// instantiates are taken from `libpinocchio_default.so`.
const CXX_FLAGS: &[&str] = &[
    "-std=c++17",
    "-O3",
    "-DNDEBUG",
    "-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION",
    "-DBOOST_MPL_LIMIT_LIST_SIZE=30",
    "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
    "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
    "-DBOOST_FUSION_INVOKE_MAX_ARITY=12",
];

/// One row of the comparison table.
struct Row {
    /// What is compared, as shown in the table.
    label: &'static str,
    /// Row name printed by the C++ program.
    pinocchio: &'static str,
    /// Criterion id of the fmc benchmark.
    fmc: &'static str,
}

const ROWS: &[Row] = &[
    Row {
        label: "forward kinematics",
        pinocchio: "fk",
        fmc: "kinematics/fk_powercube",
    },
    Row {
        label: "FK + Jacobian (pin: all joints)",
        pinocchio: "jacobians_all",
        fmc: "kinematics/fk_jacobian_powercube",
    },
    Row {
        label: "FK + Jacobian (pin: all + get tip)",
        pinocchio: "jacobians_all_get",
        fmc: "kinematics/fk_jacobian_powercube",
    },
    Row {
        label: "FK + Jacobian (pin: tip joint only)",
        pinocchio: "fk_joint_jacobian",
        fmc: "kinematics/fk_jacobian_powercube",
    },
    Row {
        label: "RNEA",
        pinocchio: "rnea",
        fmc: "dynamics/rnea_powercube",
    },
    Row {
        label: "CRBA",
        pinocchio: "crba",
        fmc: "dynamics/crba_powercube",
    },
    Row {
        label: "forward dynamics (pin: ABA)",
        pinocchio: "aba",
        fmc: "dynamics/forward_dynamics_powercube",
    },
    Row {
        label: "forward dynamics (pin: CRBA+Cholesky)",
        pinocchio: "crba_cholesky",
        fmc: "dynamics/forward_dynamics_powercube",
    },
    Row {
        label: "joint-torque regressor (6x60)",
        pinocchio: "regressor",
        fmc: "ident/regressor_powercube",
    },
];

/// Where the build and its inputs live.
struct Paths {
    venv: PathBuf,
    out: PathBuf,
}

/// Include and library directories of the wheel.
pub(crate) struct Prefix {
    include: PathBuf,
    eigen: PathBuf,
    lib: PathBuf,
}

/// Runs the whole comparison (`quick` shortens both sides' measurements; `filter`, if
/// given, narrows the fmc criterion run).
pub fn run(quick: bool, filter: Option<&str>) -> Result<()> {
    let target = target_dir();
    let paths = Paths {
        venv: target.join("pinocchio-venv"),
        out: target.join("pinocchio-bench"),
    };
    std::fs::create_dir_all(&paths.out)
        .with_context(|| format!("creating {}", paths.out.display()))?;

    let prefix = install_pinocchio(&paths.venv)?;
    let march = target_cpu_flag();
    let program = compile(&paths.out, &prefix, march.as_deref())?;

    let model_path = root().join("fixtures/robots/powercube.toml");
    let model = fmc_model::load(&model_path)
        .with_context(|| format!("loading {}", model_path.display()))?;
    let chain = Chain::from_model(&model);
    let model_file = paths.out.join("powercube.model");
    std::fs::write(&model_file, model_text(&chain)?)
        .with_context(|| format!("writing {}", model_file.display()))?;

    // Correctness first, so a wrong model fails before minutes of timing.
    let reference = fmc_values(&chain)?;
    let (checks, _) = run_program(&program, &model_file, &["--check-only"])?;
    let errors = compare(&reference, &checks)?;
    eprintln!(
        "xtask: Pinocchio and fmc agree on the PowerCube model (largest relative \
         difference {:.1e}, tolerance {TOLERANCE:.0e})",
        errors.iter().map(|e| e.1).fold(0.0, f64::max)
    );

    // fmc: the kinematics, dynamics and identification criterion benchmarks, summary as `cargo xtask bench`.
    let started = SystemTime::now();
    let mut cmd: Vec<&str> = vec![
        "bench",
        "-p",
        "fmc-kinematics",
        "-p",
        "fmc-dynamics",
        "-p",
        "fmc-ident",
        "--bench",
        "kinematics",
        "--bench",
        "dynamics",
        "--bench",
        "ident",
        "--locked",
        "--",
    ];
    bench::push_criterion_args(&mut cmd, quick, filter);
    cargo(&cmd, &[])?;
    let fmc_rows = bench::collect_fresh(started)?;
    bench::write_summary(&fmc_rows)?;

    // Pinocchio: the same state, timed by the C++ program.
    eprintln!("xtask: timing Pinocchio {PIN_VERSION}");
    let mut args = Vec::new();
    if quick {
        args.push("--quick");
    }
    let (checks, timings) = run_program(&program, &model_file, &args)?;
    compare(&reference, &checks)?;

    report(
        &fmc_rows,
        &timings,
        &errors,
        quick,
        march.as_deref(),
        &target.join("pinocchio-comparison.json"),
    )
}

/// Makes (or reuses) the virtual environment with the wheel in it and finds its prefix
/// (also the environment of `cargo xtask models`).
pub(crate) fn install_pinocchio(venv: &Path) -> Result<Prefix> {
    let python = venv.join("bin").join("python");
    if !python.exists() {
        eprintln!("xtask: creating {}", venv.display());
        let status = Command::new("python3")
            .args(["-m", "venv"])
            .arg(venv)
            .status()
            .map_err(|e| {
                anyhow::anyhow!(
                    "python3 not found ({e}): install Python 3 to compare with Pinocchio"
                )
            })?;
        if !status.success() || !python.exists() {
            bail!(
                "`python3 -m venv {}` failed ({status}): install the venv module (Debian: apt-get install python3-venv)",
                venv.display()
            );
        }
    }
    let installed = site_packages(venv).is_some_and(|sp| {
        sp.join(format!("pin-{PIN_VERSION}.dist-info")).is_dir()
            && sp
                .join(format!("cmeel_eigen-{EIGEN_VERSION}.dist-info"))
                .is_dir()
    });
    if !installed {
        let pin = format!("pin=={PIN_VERSION}");
        let eigen = format!("cmeel-eigen=={EIGEN_VERSION}");
        eprintln!("xtask: pip install {pin} {eigen}");
        let status = Command::new(&python)
            .args(["-m", "pip", "install", "--disable-pip-version-check", "-q"])
            .args([&pin, &eigen])
            .status()
            .map_err(|e| anyhow::anyhow!("cannot run {} ({e})", python.display()))?;
        if !status.success() {
            bail!(
                "`pip install {pin} {eigen}` failed ({status}): pip is missing from the venv or PyPI is unreachable (delete {} to start over)",
                venv.display()
            );
        }
    }
    let sp = site_packages(venv)
        .with_context(|| format!("no lib/python3.*/site-packages in {}", venv.display()))?;
    let base = sp.join("cmeel.prefix");
    let prefix = Prefix {
        include: base.join("include"),
        eigen: base.join("include").join("eigen3"),
        lib: base.join("lib"),
    };
    for needed in [
        prefix.include.join("pinocchio/algorithm/rnea.hpp"),
        prefix.eigen.join("Eigen/Core"),
        prefix.lib.join("libpinocchio_default.so"),
    ] {
        if !needed.exists() {
            bail!(
                "{} is missing: the pin {PIN_VERSION} wheel's layout is not the expected one",
                needed.display()
            );
        }
    }
    Ok(prefix)
}

/// `<venv>/lib/python3.X/site-packages`, if there is one.
pub(crate) fn site_packages(venv: &Path) -> Option<PathBuf> {
    let lib = venv.join("lib");
    std::fs::read_dir(&lib)
        .ok()?
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("python3"))
        })
        .map(|p| p.join("site-packages"))
        .find(|p| p.is_dir())
}

/// The g++ `-march` matching the Rust build's target CPU: the value of a
/// `-C target-cpu=...` in `RUSTFLAGS`, else rustc's default for x86-64 Linux
/// (`x86-64`, the baseline ISA). `None` on other architectures without a
/// `target-cpu` (g++'s default is then used, which is the baseline there too).
fn target_cpu_flag() -> Option<String> {
    let flags = std::env::var("RUSTFLAGS").unwrap_or_default();
    let words: Vec<&str> = flags.split_whitespace().collect();
    let mut cpu = None;
    for (i, w) in words.iter().enumerate() {
        let spec = if let Some(rest) = w.strip_prefix("-C") {
            if rest.is_empty() {
                words.get(i + 1).copied().unwrap_or("")
            } else {
                rest
            }
        } else {
            w
        };
        if let Some(c) = spec.strip_prefix("target-cpu=") {
            cpu = Some(c.to_string());
        }
    }
    match cpu {
        Some(c) => Some(format!("-march={c}")),
        None if std::env::consts::ARCH == "x86_64" => Some("-march=x86-64".to_string()),
        None => None,
    }
}

/// Compiles the C++ benchmark unless the binary is newer than its source and was built
/// with the same command line.
fn compile(out: &Path, prefix: &Prefix, march: Option<&str>) -> Result<PathBuf> {
    let source = root().join("xtask/cpp/pinocchio_bench.cpp");
    let program = out.join("pinocchio_bench");
    let mut args: Vec<String> = CXX_FLAGS.iter().map(|s| s.to_string()).collect();
    if let Some(m) = march {
        args.push(m.to_string());
    }
    args.extend([
        "-isystem".to_string(),
        prefix.include.display().to_string(),
        "-isystem".to_string(),
        prefix.eigen.display().to_string(),
        source.display().to_string(),
        "-o".to_string(),
        program.display().to_string(),
        format!("-L{}", prefix.lib.display()),
        "-lpinocchio_default".to_string(),
        format!("-Wl,-rpath,{}", prefix.lib.display()),
    ]);
    let stamp = out.join("pinocchio_bench.cmd");
    let command_line = format!("g++ {}\n", args.join(" "));
    let up_to_date = (|| -> Option<bool> {
        let built = std::fs::metadata(&program).ok()?.modified().ok()?;
        let src = std::fs::metadata(&source).ok()?.modified().ok()?;
        Some(built >= src && std::fs::read_to_string(&stamp).ok()? == command_line)
    })()
    .unwrap_or(false);
    if up_to_date {
        return Ok(program);
    }
    eprintln!("xtask: {}", command_line.trim_end());
    eprintln!("xtask: (compiling against Pinocchio's headers takes a minute or two)");
    let status = Command::new("g++").args(&args).status().map_err(|e| {
        anyhow::anyhow!("g++ not found ({e}): install g++ (Debian: apt-get install g++)")
    })?;
    if !status.success() {
        bail!("compiling {} failed ({status})", source.display());
    }
    std::fs::write(&stamp, command_line).with_context(|| format!("writing {}", stamp.display()))?;
    Ok(program)
}

/// The model file the C++ program reads: per joint, its placement in the parent joint's
/// frame (`fixed · Rot(axis, offset)`: fmc's fixed transform with the constant offset
/// folded in, which commutes with the joint's own rotation, so Pinocchio's joint frame is
/// fmc's link frame), its axis, and the link's inertial parameters in that frame; then
/// gravity and the test state.
fn model_text(chain: &Chain) -> Result<String> {
    if chain.has_tool() {
        bail!(
            "the model has a tool frame; the Pinocchio comparison uses the last link frame (remove the tool or extend the comparison)"
        );
    }
    let mut s = String::new();
    writeln!(s, "# {} for xtask/cpp/pinocchio_bench.cpp", chain.name())?;
    writeln!(
        s,
        "# generated by `cargo xtask bench --vs pinocchio` from fmc_kinematics::Chain"
    )?;
    for (joint, link) in chain.joints().iter().zip(chain.links()) {
        if joint.kind != JointKind::Revolute {
            bail!(
                "joint `{}` is prismatic; the Pinocchio comparison supports revolute joints only",
                joint.name
            );
        }
        let placement = joint
            .fixed
            .compose(&Pose::rot_axis(&joint.axis, joint.offset));
        let r = placement.rotation.matrix();
        let t = placement.translation;
        let name: String = joint
            .name
            .chars()
            .map(|c| if c.is_whitespace() { '_' } else { c })
            .collect();
        write!(s, "joint {name}")?;
        for i in 0..3 {
            for j in 0..3 {
                write!(s, " {}", r[(i, j)])?;
            }
        }
        write!(s, " {} {} {}", t.x, t.y, t.z)?;
        write!(s, " {} {} {}", joint.axis.x, joint.axis.y, joint.axis.z)?;
        write!(s, " {}", link.mass)?;
        write!(s, " {} {} {}", link.com.x, link.com.y, link.com.z)?;
        for i in 0..3 {
            for j in 0..3 {
                write!(s, " {}", link.inertia[(i, j)])?;
            }
        }
        writeln!(s)?;
    }
    let g = chain.gravity();
    writeln!(s, "gravity {} {} {}", g.x, g.y, g.z)?;
    for (key, v) in [("q", Q), ("qd", QD), ("qdd", QDD), ("tau", TAU)] {
        write!(s, "{key}")?;
        for x in v {
            write!(s, " {x}")?;
        }
        writeln!(s)?;
    }
    Ok(s)
}

/// A result matrix, row-major.
struct Values {
    rows: usize,
    cols: usize,
    data: Vec<f64>,
}

/// fmc's results at the test state, keyed by the C++ program's check names.
fn fmc_values(chain: &Chain) -> Result<Vec<(&'static str, Values)>> {
    let n = chain.dof();
    if n != Q.len() {
        bail!("the comparison's test state is for 6 joints, the model has {n}");
    }
    let mut kin = ChainData::new(chain);
    forward_kinematics(chain, &mut kin, &Q);
    let frame = kin.frame(n);
    let r = frame.rotation.matrix();
    let mut pose = Vec::with_capacity(12);
    for i in 0..3 {
        for j in 0..4 {
            pose.push(if j < 3 {
                r[(i, j)]
            } else {
                frame.translation[i]
            });
        }
    }
    let jac = compute_jacobian(chain, &mut kin, &Q);
    let jac: Vec<f64> = (0..6)
        .flat_map(|i| (0..n).map(move |j| (i, j)))
        .map(|(i, j)| jac[(i, j)])
        .collect();
    let mut dynamics = DynamicsData::new(chain);
    let tau: Vec<f64> = rnea(chain, &mut dynamics, &Q, &QD, &QDD)
        .iter()
        .copied()
        .collect();
    let m = mass_matrix(chain, &mut dynamics, &Q);
    let mass: Vec<f64> = (0..n)
        .flat_map(|i| (0..n).map(move |j| (i, j)))
        .map(|(i, j)| m[(i, j)])
        .collect();
    let qdd: Vec<f64> = forward_dynamics(chain, &mut dynamics, &Q, &QD, &TAU)
        .context("fmc forward dynamics at the test state")?
        .iter()
        .copied()
        .collect();
    // The regressor's inertial block (the first 10 N columns; friction columns, if any,
    // come after them and have no Pinocchio counterpart).
    let mut ident = RegressorData::new(chain, FrictionTerms::none());
    let y = joint_torque_regressor(chain, &mut ident, &Q, &QD, &QDD);
    let cols = n * LINK_PARAMETERS;
    if y.nrows() != n || y.ncols() < cols {
        bail!(
            "fmc's regressor is {}x{}, expected {n} rows and at least {cols} columns",
            y.nrows(),
            y.ncols()
        );
    }
    let regressor: Vec<f64> = (0..n)
        .flat_map(|i| (0..cols).map(move |j| (i, j)))
        .map(|(i, j)| y[(i, j)])
        .collect();
    let v = |rows, cols, data: Vec<f64>| Values { rows, cols, data };
    Ok(vec![
        ("pose", v(3, 4, pose)),
        ("jacobian", v(6, n, jac.clone())),
        ("jacobian_single", v(6, n, jac)),
        ("rnea", v(n, 1, tau)),
        ("crba", v(n, n, mass)),
        ("aba", v(n, 1, qdd.clone())),
        ("crba_cholesky", v(n, 1, qdd)),
        ("regressor", v(n, cols, regressor)),
    ])
}

/// What the C++ program printed: named results at the test state, and timing rows.
type ProgramOutput = (Vec<(String, Values)>, Vec<Value>);

/// Runs the C++ program and splits its JSON lines into checks and timing rows.
fn run_program(program: &Path, model_file: &Path, args: &[&str]) -> Result<ProgramOutput> {
    let output = Command::new(program)
        .arg(model_file)
        .args(args)
        .stderr(Stdio::inherit())
        .output()
        .with_context(|| format!("running {}", program.display()))?;
    if !output.status.success() {
        bail!("{} failed ({})", program.display(), output.status);
    }
    let stdout = String::from_utf8_lossy(&output.stdout);
    let mut checks = Vec::new();
    let mut timings = Vec::new();
    for line in stdout.lines().filter(|l| !l.trim().is_empty()) {
        let v: Value = serde_json::from_str(line)
            .with_context(|| format!("unparsable line from {}: {line}", program.display()))?;
        if let Some(name) = v["check"].as_str() {
            let rows = v["rows"].as_u64().context("check without rows")? as usize;
            let cols = v["cols"].as_u64().context("check without cols")? as usize;
            let data = v["values"]
                .as_array()
                .context("check without values")?
                .iter()
                .map(|x| x.as_f64().context("non-numeric check value"))
                .collect::<Result<Vec<f64>>>()?;
            checks.push((name.to_string(), Values { rows, cols, data }));
        } else if v["row"].is_string() {
            timings.push(v);
        }
    }
    Ok((checks, timings))
}

/// Compares Pinocchio's results with fmc's; returns each check's largest relative
/// difference, or an error naming the first quantity that differs.
fn compare(
    reference: &[(&'static str, Values)],
    checks: &[(String, Values)],
) -> Result<Vec<(&'static str, f64)>> {
    let mut out = Vec::new();
    for (name, want) in reference {
        let Some((_, got)) = checks.iter().find(|(n, _)| n == name) else {
            bail!("the Pinocchio program printed no `{name}` check");
        };
        if (got.rows, got.cols) != (want.rows, want.cols) || got.data.len() != want.data.len() {
            bail!(
                "`{name}`: Pinocchio gave {}x{}, fmc {}x{}",
                got.rows,
                got.cols,
                want.rows,
                want.cols
            );
        }
        let scale = want
            .data
            .iter()
            .fold(0.0_f64, |m, x| m.max(x.abs()))
            .max(f64::MIN_POSITIVE);
        let mut worst = (0.0_f64, 0_usize);
        for (k, (a, b)) in got.data.iter().zip(&want.data).enumerate() {
            let rel = (a - b).abs() / scale;
            if !rel.is_finite() || rel > worst.0 {
                worst = (if rel.is_finite() { rel } else { f64::INFINITY }, k);
            }
        }
        if worst.0 > TOLERANCE {
            let k = worst.1;
            bail!(
                "Pinocchio and fmc disagree on `{name}` at ({}, {}): pinocchio {:.17e}, fmc {:.17e} (relative {:.2e} > {TOLERANCE:.0e}); the models are not the same",
                k / want.cols,
                k % want.cols,
                got.data[k],
                want.data[k],
                worst.0
            );
        }
        out.push((*name, worst.0));
    }
    Ok(out)
}

/// Prints the table and writes the JSON report.
fn report(
    fmc_rows: &[(String, f64)],
    timings: &[Value],
    errors: &[(&'static str, f64)],
    quick: bool,
    march: Option<&str>,
    out: &Path,
) -> Result<()> {
    let fmc = |id: &str| fmc_rows.iter().find(|r| r.0 == id).map(|r| r.1);
    let baseline = fmc(BASELINE);
    let mut entries = Vec::new();
    println!();
    println!(
        "{:<40} {:>14} {:>12} {:>12}",
        "row", "pinocchio ns", "fmc ns", "fmc/pin"
    );
    for row in ROWS {
        let pin_row = timings
            .iter()
            .find(|t| t["row"].as_str() == Some(row.pinocchio));
        let pin = pin_row.and_then(|t| t["median_ns"].as_f64());
        let ours = fmc(row.fmc);
        let ratio = pin.zip(ours).map(|(p, f)| f / p);
        let show = |v: Option<f64>, prec: usize| {
            v.map_or_else(|| "-".to_string(), |x| format!("{x:.prec$}"))
        };
        println!(
            "{:<40} {:>14} {:>12} {:>12}",
            row.label,
            show(pin, 1),
            show(ours, 1),
            show(ratio, 2)
        );
        entries.push(json!({
            "row": row.label,
            "pinocchio_row": row.pinocchio,
            "pinocchio_call": pin_row.map(|t| t["what"].clone()),
            "pinocchio_median_ns": pin,
            "pinocchio_batches": pin_row.map(|t| t["batches"].clone()),
            "pinocchio_calls_per_batch": pin_row.map(|t| t["calls_per_batch"].clone()),
            "fmc_bench": row.fmc,
            "fmc_median_ns": ours,
            "fmc_ratio_to_baseline": ours.zip(baseline).map(|(f, b)| f / b),
            "ratio_fmc_over_pinocchio": ratio,
        }));
    }
    let missing: Vec<&str> = ROWS
        .iter()
        .filter(|r| fmc(r.fmc).is_none())
        .map(|r| r.fmc)
        .collect();
    if !missing.is_empty() {
        eprintln!(
            "xtask: warning: fmc benchmarks not measured in this run (filter?): {}",
            missing.join(", ")
        );
    }
    let unix = SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let mut cxx_flags: Vec<String> = CXX_FLAGS.iter().map(|s| s.to_string()).collect();
    cxx_flags.extend(march.map(str::to_string));
    let report = json!({
        "date_utc": utc_date(unix),
        "unix_time": unix,
        "quick": quick,
        "pinocchio_version": PIN_VERSION,
        "eigen_version": EIGEN_VERSION,
        "cxx": first_line("g++", &["--version"]),
        "cxx_flags": cxx_flags,
        "rustc": first_line(
            &std::env::var("RUSTC").unwrap_or_else(|_| "rustc".to_string()),
            &["--version"],
        ),
        "rustflags": std::env::var("RUSTFLAGS").unwrap_or_default(),
        "statistic": "median over batches of the mean time per call (criterion's median for fmc)",
        "tolerance": TOLERANCE,
        "max_relative_difference": errors
            .iter()
            .map(|(n, e)| (n.to_string(), json!(e)))
            .collect::<serde_json::Map<String, Value>>(),
        "baseline": BASELINE,
        "baseline_median_ns": baseline,
        "rows": entries,
    });
    std::fs::write(out, serde_json::to_string_pretty(&report)? + "\n")
        .with_context(|| format!("writing {}", out.display()))?;
    println!("wrote {}", out.display());
    Ok(())
}

/// The first line a tool prints, or "unknown".
fn first_line(program: &str, args: &[&str]) -> String {
    Command::new(program)
        .args(args)
        .output()
        .ok()
        .and_then(|o| {
            String::from_utf8_lossy(&o.stdout)
                .lines()
                .next()
                .map(str::to_string)
        })
        .unwrap_or_else(|| "unknown".to_string())
}

/// `YYYY-MM-DD` of a Unix time (UTC), by the civil-from-days algorithm.
fn utc_date(unix: u64) -> String {
    let days = (unix / 86_400) as i64;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_date_of_known_days() {
        assert_eq!(utc_date(0), "1970-01-01");
        assert_eq!(utc_date(951_782_400), "2000-02-29");
        assert_eq!(utc_date(1_767_225_600), "2026-01-01");
    }

    #[test]
    fn model_file_folds_the_offset_into_the_placement() {
        let model = fmc_model::load(&root().join("fixtures/robots/powercube.toml"))
            .expect("powercube fixture");
        let chain = Chain::from_model(&model);
        let text = model_text(&chain).expect("model text");
        let joints: Vec<&str> = text.lines().filter(|l| l.starts_with("joint ")).collect();
        assert_eq!(joints.len(), 6);
        // Joint 2: RotX(90°) · RotZ(−90°): first row of R is (cos −90°, −sin −90°, 0).
        let v: Vec<f64> = joints[1]
            .split_whitespace()
            .skip(2)
            .map(|x| x.parse().expect("number"))
            .collect();
        assert_eq!(v.len(), 28);
        assert!(v[0].abs() < 1e-15 && (v[1] - 1.0).abs() < 1e-15);
    }

    #[test]
    fn fmc_values_include_the_inertial_block_of_the_regressor() {
        let model = fmc_model::load(&root().join("fixtures/robots/powercube.toml"))
            .expect("powercube fixture");
        let chain = Chain::from_model(&model);
        let values = fmc_values(&chain).expect("fmc values");
        let (_, y) = values
            .iter()
            .find(|(name, _)| *name == "regressor")
            .expect("a regressor check");
        assert_eq!((y.rows, y.cols, y.data.len()), (6, 60, 360));
        // Y θ with Pinocchio-ordered link parameters is fmc's RNEA torque.
        let theta: Vec<f64> = chain
            .links()
            .iter()
            .flat_map(fmc_ident::link_parameters)
            .collect();
        let (_, tau) = values
            .iter()
            .find(|(name, _)| *name == "rnea")
            .expect("rnea");
        for i in 0..6 {
            let row = &y.data[i * 60..(i + 1) * 60];
            let t: f64 = row.iter().zip(&theta).map(|(a, b)| a * b).sum();
            assert!(
                (t - tau.data[i]).abs() < 1e-9,
                "joint {i}: {t} vs {}",
                tau.data[i]
            );
        }
    }

    #[test]
    fn compare_rejects_a_difference_beyond_the_tolerance() {
        let want = vec![(
            "rnea",
            Values {
                rows: 2,
                cols: 1,
                data: vec![10.0, 1.0],
            },
        )];
        let close = vec![(
            "rnea".to_string(),
            Values {
                rows: 2,
                cols: 1,
                data: vec![10.0, 1.0 + 1e-9],
            },
        )];
        assert!(compare(&want, &close).is_ok());
        let far = vec![(
            "rnea".to_string(),
            Values {
                rows: 2,
                cols: 1,
                data: vec![10.0, 1.0 + 1e-6],
            },
        )];
        assert!(compare(&want, &far).is_err());
    }
}
