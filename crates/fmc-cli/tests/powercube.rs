//! `fmc powercube …` and `fmc sim powercube` through the built binary: on an in-process
//! simulated bus, and against the served simulated arm over socketcand on TCP loopback.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // helpers outside #[test] fns

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};

struct Killed(Child);
impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn fmc(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_fmc"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The number after `key ` in a status line.
fn field(out: &str, key: &str) -> f64 {
    out.split(&format!("{key} "))
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no `{key}` in {out}"))
}

fn ok(args: &[&str]) -> String {
    let (success, out, err) = fmc(args);
    assert!(success, "fmc {args:?} failed: {err}");
    out
}

#[test]
fn scan_status_and_move_on_the_in_process_simulator() {
    let out = ok(&["powercube", "scan", "--bus", "sim:3"]);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 3, "{out}");
    assert!(
        lines[0].contains("version 4638") && lines[0].contains("110001"),
        "{out}"
    );
    let out = ok(&["powercube", "status", "--bus", "sim", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["schema"], "fmc/powercube-status/v1");
    let v = &v["modules"];
    assert_eq!(v.as_array().unwrap().len(), 6);
    assert!(
        v[0]["flags"]
            .as_array()
            .unwrap()
            .iter()
            .any(|f| f == "BRAKEACTIVE")
    );
    // A fresh simulated arm is not homed: moving needs --home.
    let (success, _, err) = fmc(&[
        "powercube",
        "move",
        "--bus",
        "sim:1",
        "--id",
        "1",
        "--pos",
        "0.3",
    ]);
    assert!(!success && err.contains("not homed"), "{err}");
    let out = ok(&[
        "powercube",
        "move",
        "--bus",
        "sim:1",
        "--id",
        "1",
        "--pos",
        "20",
        "--deg",
        "--home",
    ]);
    let pos: f64 = out
        .split("pos ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    // --deg: the printed position is in degrees too, and says so.
    assert!((pos - 20.0).abs() < 3e-3f64.to_degrees(), "{out}");
    assert!(
        out.contains(" deg  vel ") && out.contains(" deg/s  cur "),
        "{out}"
    );
    let out = ok(&[
        "powercube",
        "vel",
        "--bus",
        "sim:1",
        "--id",
        "1",
        "--vel",
        "0.2",
        "--home",
        "--duration",
        "1",
    ]);
    assert!((field(&out, "vel") - 0.2).abs() < 0.01, "{out}");
    // Bad bus specs are argument errors (exit status 2).
    let o = Command::new(env!("CARGO_BIN_EXE_fmc"))
        .args(["powercube", "scan", "--bus", "can0"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let (success, _, err) = fmc(&["powercube", "scan", "--bus", "socketcan:nosuchcan9"]);
    assert!(!success && err.contains("nosuchcan9"), "{err}");
}

#[test]
fn the_served_simulated_arm_over_socketcand() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_fmc"))
        .args([
            "sim",
            "powercube",
            "--modules",
            "6",
            "--bitrate",
            "1M",
            "--serve",
            "127.0.0.1:0",
            "--duration",
            "300",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let _sim = Killed(child);
    let line = BufReader::new(stdout).lines().next().unwrap().unwrap();
    // "socketcand 127.0.0.1:PORT can0 (6 modules, M1)"
    let addr = line.split(' ').nth(1).unwrap().to_string();
    let bus = format!("socketcand:{addr}/can0");
    let b = bus.as_str();
    let out = ok(&["powercube", "scan", "--bus", b]);
    assert_eq!(out.lines().count(), 6, "{out}");
    let out = ok(&["powercube", "home", "--bus", b, "--id", "3"]);
    assert!(out.contains("HOME_OK"), "{out}");
    ok(&[
        "powercube",
        "move",
        "--bus",
        b,
        "--id",
        "3",
        "--pos",
        "0.25",
        "--vel",
        "1.0",
    ]);
    let out = ok(&["powercube", "status", "--bus", b, "--id", "3", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let p = v["modules"][0]["position_rad"].as_f64().unwrap();
    assert!((p - 0.25).abs() < 3e-3, "{out}");
    ok(&[
        "powercube",
        "move",
        "--bus",
        b,
        "--id",
        "3",
        "--pos",
        "0.0",
        "--step-ms",
        "400",
    ]);
    let out = ok(&[
        "powercube",
        "vel",
        "--bus",
        b,
        "--id",
        "3",
        "--vel",
        "0.1",
        "--duration",
        "0.5",
    ]);
    assert!((field(&out, "vel") - 0.1).abs() < 0.01, "{out}");
    let out = ok(&["powercube", "cur", "--bus", b, "--id", "3", "--amps", "0.3"]);
    let cur: f64 = out
        .split("cur ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!((cur - 0.3).abs() < 0.05, "{out}"); // the current loop's lag
    // On a real bus a torque needs the module's map.
    let (success, _, err) = fmc(&["powercube", "torque", "--bus", b, "--id", "3", "--nm", "1"]);
    assert!(
        !success && err.contains("has no current-torque map"),
        "{err}"
    );
    let out = ok(&["powercube", "halt", "--bus", b, "--id", "3"]);
    assert!(out.contains("HALTED"), "{out}");
    let (success, _, err) = fmc(&["powercube", "vel", "--bus", b, "--id", "3", "--vel", "0.1"]);
    assert!(!success && err.contains("halted"), "{err}");
    let out = ok(&["powercube", "reset", "--bus", b, "--id", "3"]);
    assert!(!out.contains("HALTED"), "{out}");
    // Every module, no --id: the others are not homed.
    let out = ok(&["powercube", "status", "--bus", b]);
    assert_eq!(out.lines().count(), 6, "{out}");
    assert!(out.lines().nth(2).unwrap().contains("HOME_OK"), "{out}");
    assert!(!out.lines().next().unwrap().contains("HOME_OK"), "{out}");
}

/// The current the module reports in a status line (`cur X A`).
fn cur_of(out: &str) -> f64 {
    field(out, "cur")
}

#[test]
fn a_map_written_by_ident_changes_the_current_the_torque_command_sends() {
    let dir = std::env::temp_dir().join(format!("fmc-cli-torque-map-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let map = dir.join("3.toml");
    let m = map.to_str().unwrap();
    ok(&[
        "ident",
        "current-torque",
        "--bus",
        "sim",
        "--id",
        "3",
        "--bar-length-m",
        "0.6",
        "--bar-mass-kg",
        "0.8",
        "--weight-kg",
        "2.0",
        "--out",
        m,
    ]);
    let torque = |extra: &[&str]| {
        let mut args = vec![
            "powercube",
            "torque",
            "--bus",
            "sim",
            "--id",
            "3",
            "--home",
            "--nm",
            "2.0",
        ];
        args.extend(extra);
        ok(&args)
    };
    // Without a map: parameter 0x07 (4 N*m/A), no dead band: 0.5 A.
    let plain = torque(&[]);
    // With the identified map (dead band about 0.55 A, slope about 4 N*m/A): about
    // 0.55 + 2 / 4 = 1.05 A, as the simulated module measures it.
    let mapped = torque(&["--torque-map", m]);
    let (i_plain, i_mapped) = (cur_of(&plain), cur_of(&mapped));
    assert!((i_plain - 0.5).abs() < 0.06, "{plain}");
    assert!((i_mapped - 1.05).abs() < 0.1, "{mapped}");
    assert!(i_mapped - i_plain > 0.45, "{plain}\n{mapped}");
    assert!(
        mapped.contains("map ") && plain.contains("parameter 0x07"),
        "{mapped}"
    );
    // `ID=FILE` names the module; a map measured on module 3 is refused for module 2.
    let same = torque(&["--torque-map", &format!("3={m}")]);
    assert!((cur_of(&same) - i_mapped).abs() < 0.06, "{same}");
    let (success, _, err) = fmc(&[
        "powercube",
        "torque",
        "--bus",
        "sim",
        "--id",
        "2",
        "--nm",
        "1",
        "--torque-map",
        &format!("2={m}"),
    ]);
    assert!(!success && err.contains("measured on module 3"), "{err}");
    // A map for a module the command does not drive.
    let (success, _, err) = fmc(&[
        "powercube",
        "torque",
        "--bus",
        "sim",
        "--id",
        "2",
        "--nm",
        "1",
        "--torque-map",
        m,
    ]);
    assert!(
        !success && err.contains("not driven by this command"),
        "{err}"
    );
    // Without --home the simulated module refuses to move, and the error says what to do.
    let (success, _, err) = fmc(&[
        "powercube",
        "torque",
        "--bus",
        "sim",
        "--id",
        "3",
        "--nm",
        "1",
        "--torque-map",
        m,
    ]);
    assert!(
        !success && err.contains("home the module first") && err.contains("not homed"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
