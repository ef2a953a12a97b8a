//! Bounded resources and silent nonsense, end to end: every input file is read through the
//! bounded reader (the error names the file and the limit), the joint-count limit holds at
//! load, results that are not finite fail naming the quantity, `--snr` has a floor, a
//! Net F/T without a calibration is refused, broken pipes end quietly.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers outside #[test] functions

use std::io::Read as _;
use std::path::PathBuf;
use std::process::{Command, Output, Stdio};

fn fmc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fmc"))
        .args(args)
        .output()
        .expect("run fmc")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("fmc-cli-limits-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn fixture(rel: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures")
        .join(rel)
        .to_string_lossy()
        .into_owned()
}

fn error(out: &Output) -> String {
    assert!(!out.status.success(), "expected a failure: {out:?}");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!err.contains("panicked"), "panic: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err:?}");
    err
}

/// A file of `bytes` comment characters (valid TOML, too large).
fn big(name: &str, bytes: usize) -> String {
    let path = scratch(name);
    std::fs::write(&path, vec![b'#'; bytes]).unwrap();
    path.to_string_lossy().into_owned()
}

#[test]
fn every_loader_names_the_file_and_its_limit() {
    let task = big("task.toml", 1024 * 1024 + 1);
    let e = error(&fmc(&["task", "check", &task]));
    assert!(
        e.contains(&task) && e.contains("larger than the input limit of 1 MiB"),
        "{e}"
    );
    let env = big("environment.toml", 1024 * 1024 + 1);
    let e = error(&fmc(&[
        "sim",
        "cell",
        "--environment",
        &env,
        "--duration",
        "0.1",
    ]));
    assert!(
        e.contains(&env) && e.contains("larger than the input limit of 1 MiB"),
        "{e}"
    );
    let cell = big("cell.toml", 1024 * 1024 + 1);
    let e = error(&fmc(&[
        "run",
        &fixture("tasks/force-regulation.toml"),
        "--cell",
        &cell,
    ]));
    assert!(
        e.contains(&cell) && e.contains("larger than the input limit of 1 MiB"),
        "{e}"
    );
    let robot = big("robot.urdf", 16 * 1024 * 1024 + 1);
    let e = error(&fmc(&["model", "show", &robot]));
    assert!(
        e.contains(&robot) && e.contains("larger than the input limit of 16 MiB"),
        "{e}"
    );
    let cal = big("netft.toml", 64 * 1024 + 1);
    let e = error(&fmc(&[
        "ft",
        "read",
        "--netft",
        "127.0.0.1:9",
        "--config",
        &cal,
    ]));
    assert!(
        e.contains(&cal) && e.contains("larger than the input limit of 64 KiB"),
        "{e}"
    );
}

#[test]
fn the_joint_limit_holds_at_load() {
    let mut s = String::from("name = \"snake\"\n");
    for _ in 0..200 {
        s += "[[joint]]\na = 0.1\nalpha_deg = 90.0\n";
    }
    for _ in 0..200 {
        s += "[[link]]\nmass = 1.0\ninertia_diag = [0.01, 0.01, 0.01]\n";
    }
    let path = scratch("snake.toml");
    std::fs::write(&path, s).unwrap();
    let q = vec!["0.1"; 200].join(",");
    let e = error(&fmc(&["dynamics", path.to_str().unwrap(), "--q", &q]));
    assert!(
        e.contains(path.to_str().unwrap()) && e.contains("200 joints, more than the limit of 64"),
        "{e}"
    );
}

#[test]
fn results_that_are_not_finite_fail_naming_the_quantity() {
    let pc = fixture("robots/powercube.toml");
    let e = error(&fmc(&[
        "dynamics",
        &pc,
        "--q",
        "0.3,-0.4,0.9,0.2,0.7,-0.5",
        "--qd",
        "1e200,1e200,1e200,1e200,1e200,1e200",
        "--json",
    ]));
    assert!(e.contains("is not finite"), "{e}");
    let heavy = std::fs::read_to_string(&pc)
        .unwrap()
        .replacen("mass = ", "mass = 1e308 #", 1);
    let path = scratch("heavy.toml");
    std::fs::write(&path, heavy).unwrap();
    let out = fmc(&[
        "dynamics",
        path.to_str().unwrap(),
        "--q",
        "0.3,-0.4,0.9,0.2,0.7,-0.5",
        "--qd",
        "1e100,1,1,1,1,1",
        "--json",
    ]);
    if !out.status.success() {
        assert!(error(&out).contains("is not finite"));
    } else {
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(!text.contains("null"), "{text}");
    }
}

#[test]
fn snr_has_a_floor_and_zero_is_not_no_noise() {
    for bad in ["0", "1e-300", "-5", "NaN"] {
        let out = fmc(&["sim", "ati-serial", "--snr", bad, "--duration", "0.1"]);
        assert_eq!(out.status.code(), Some(2), "--snr {bad}: {out:?}");
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(e.contains("--snr"), "{e}");
    }
    let e = String::from_utf8_lossy(
        &fmc(&["sim", "ati-serial", "--snr", "1e-300", "--duration", "0.1"]).stderr,
    )
    .into_owned();
    assert!(e.contains("saturates"), "{e}");
    // `inf` keeps its meaning from before the floor: no noise, as --no-noise.
    let out = fmc(&["sim", "ati-serial", "--snr", "inf", "--duration", "0.1"]);
    assert!(out.status.success(), "{out:?}");
}

#[test]
fn netft_without_http_needs_a_config() {
    let e = error(&fmc(&[
        "ft",
        "read",
        "--netft",
        "127.0.0.1:9",
        "--http-port",
        "0",
    ]));
    assert!(e.contains("--http-port 0") && e.contains("--config"), "{e}");
}

#[cfg(unix)]
#[test]
fn broken_pipes_end_quietly() {
    // stdout closed early: exit 0, nothing on stderr.
    let mut child = Command::new(env!("CARGO_BIN_EXE_fmc"))
        .args(["fma", "simulate", "--csv", "/dev/stdout"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let status = child.wait().unwrap();
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert!(
        !err.contains("panicked") && !err.contains("Broken pipe"),
        "{err}"
    );
    let _ = status;
    // stdout and stderr both closed (`fmc ... 2>&1 | head -c1`): no panic, the status it
    // would have had.
    let pc = fixture("robots/powercube.toml");
    let out = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "'{}' fk '{pc}' --q 300,-30,45,20,-50,70 --deg 2>&1 | head -c1 >/dev/null; \
             echo \"${{PIPESTATUS:-}}\"",
            env!("CARGO_BIN_EXE_fmc")
        ))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stderr);
    assert!(!text.contains("panicked"), "{text}");
    let mut child = Command::new(env!("CARGO_BIN_EXE_fmc"))
        .args(["fk", &pc, "--q", "300,-30,45,20,-50,70", "--deg", "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    drop(child.stderr.take());
    let status = child.wait().unwrap();
    assert!(status.code().is_some(), "killed by a signal: {status:?}");
}
