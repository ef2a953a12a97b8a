//! `fmc sim ati-serial`, `fmc sim netft`, `fmc ft read` and `fmc ft calibrate-tool`
//! through the built binary, over a real pseudo-terminal and UDP loopback.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // helpers outside #[test] fns

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};

use fmc_devices::ToolLoad;
use fmc_math::Pose;
use fmc_math::nalgebra::Vector3;

struct Killed(Child);
impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn spawn_sim(args: &[&str]) -> (Killed, Vec<String>, usize) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_fmc"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let mut lines = BufReader::new(stdout).lines();
    let want = if args[1] == "netft" { 2 } else { 1 };
    let got: Vec<String> = (0..want).map(|_| lines.next().unwrap().unwrap()).collect();
    (Killed(child), got, want)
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

#[test]
fn ft_read_from_the_serial_simulator_as_json() {
    let (_sim, lines, _) = spawn_sim(&[
        "sim",
        "ati-serial",
        "--baud",
        "230400",
        "--no-noise",
        "--wrench",
        "10,-20,100,1,-2,3",
        "--duration",
        "60",
    ]);
    let path = &lines[0];
    assert!(path.starts_with("/dev/"), "{path}");
    let dir = std::env::temp_dir().join(format!("fmc-ft-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("sensor.toml");
    std::fs::write(
        &cfg,
        "[calibration]\ncounts_per_force = 80.0\ncounts_per_torque = 40.0\nforce_unit = \"lbf\"\ntorque_unit = \"lbf-in\"\n",
    )
    .unwrap();
    for binary in [false, true] {
        let mut args = vec![
            "ft",
            "read",
            "--serial",
            path,
            "--baud",
            "230400",
            "--config",
            cfg.to_str().unwrap(),
            "--count",
            "5",
            "--json",
        ];
        if binary {
            args.push("--binary");
        }
        let (ok, out, err) = fmc(&args);
        assert!(ok, "{err}");
        let rows: Vec<serde_json::Value> = out
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(rows.len(), 5);
        for r in rows {
            assert!(
                (r["force_N"][2].as_f64().unwrap() - 100.0).abs() < 0.06,
                "{r}"
            );
            assert!(
                (r["torque_Nm"][1].as_f64().unwrap() + 2.0).abs() < 0.006,
                "{r}"
            );
        }
    }
    // Without a calibration the serial read refuses to guess.
    let (ok, _, err) = fmc(&["ft", "read", "--serial", path, "--count", "1"]);
    assert!(!ok);
    assert!(err.contains("--config"), "{err}");
}

#[test]
fn ft_read_from_the_netft_simulator_as_csv_with_bias() {
    let (_sim, lines, _) = spawn_sim(&[
        "sim",
        "netft",
        "--bind",
        "127.0.0.1:0",
        "--http",
        "127.0.0.1:0",
        "--rate",
        "1000",
        "--snr",
        "inf",
        "--wrench",
        "1,2,3,0.1,0.2,0.3",
        "--duration",
        "60",
    ]);
    let rdt = lines[0].strip_prefix("rdt ").unwrap();
    let http_port = lines[1].rsplit(':').next().unwrap();
    let (ok, out, err) = fmc(&[
        "ft",
        "read",
        "--netft",
        rdt,
        "--http-port",
        http_port,
        "--count",
        "4",
        "--csv",
    ]);
    assert!(ok, "{err}");
    let rows: Vec<&str> = out.lines().collect();
    assert_eq!(
        rows[0],
        "t_s,sequence,fx_N,fy_N,fz_N,tx_Nm,ty_Nm,tz_Nm,status"
    );
    let fz: f64 = rows[1].split(',').nth(4).unwrap().parse().unwrap();
    assert!((fz - 3.0).abs() < 1e-5);
    let (ok, out, err) = fmc(&[
        "ft",
        "read",
        "--netft",
        rdt,
        "--http-port",
        http_port,
        "--count",
        "2",
        "--csv",
        "--bias",
        "--filter",
        "16",
    ]);
    assert!(ok, "{err}");
    let fz: f64 = out
        .lines()
        .nth(2)
        .unwrap()
        .split(',')
        .nth(3)
        .unwrap()
        .parse()
        .unwrap();
    assert!(fz.abs() < 1e-5, "{out}");
}

#[test]
fn calibrate_tool_from_an_observation_file() {
    let tool = ToolLoad::new(0.75, Vector3::new(0.01, 0.0, 0.05)).unwrap();
    let g = Vector3::new(0.0, 0.0, -9.80665);
    let mut csv = String::from("# rx,ry,rz (deg), fx,fy,fz (N), tx,ty,tz (N m)\n");
    for (rx, ry) in [
        (0.0, 0.0),
        (90.0, 0.0),
        (0.0, 90.0),
        (180.0, 0.0),
        (45.0, 45.0),
    ] {
        let r =
            Pose::from_fixed_angles(0.0, 0.0, 0.0, f64::to_radians(rx), f64::to_radians(ry), 0.0)
                .rotation;
        let w = tool.gravity_wrench(&r, &g);
        csv.push_str(&format!(
            "{rx},{ry},0,{},{},{},{},{},{}\n",
            w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z
        ));
    }
    let path = std::env::temp_dir().join(format!("fmc-tool-obs-{}.csv", std::process::id()));
    std::fs::write(&path, csv).unwrap();
    let (ok, out, err) = fmc(&[
        "ft",
        "calibrate-tool",
        "--observations",
        path.to_str().unwrap(),
        "--json",
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v["schema"], "fmc/ft-calibrate-tool/v1");
    assert_eq!(v["offset_force_N"].as_array().unwrap().len(), 3, "{v}");
    assert_eq!(
        v["residual_rms_torque_Nm"].as_array().unwrap().len(),
        3,
        "{v}"
    );
    assert!((v["mass_kg"].as_f64().unwrap() - 0.75).abs() < 1e-6, "{v}");
    assert!((v["com_m"][2].as_f64().unwrap() - 0.05).abs() < 1e-6, "{v}");
    // The mass is the weight over the gravity given: the same readings at 9.81 m/s² are
    // a lighter tool.
    let (ok, out, err) = fmc(&[
        "ident",
        "payload",
        "--observations",
        path.to_str().unwrap(),
        "--gravity-m-per-s2",
        "9.81",
        "--json",
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v["schema"], "fmc/ident-payload/v1");
    let m = v["mass_kg"].as_f64().unwrap();
    assert!((m - 0.75 * 9.80665 / 9.81).abs() < 1e-6, "{v}");
    // Two poses are not enough.
    let two: String = std::fs::read_to_string(&path)
        .unwrap()
        .lines()
        .take(3)
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(&path, two).unwrap();
    let (ok, _, err) = fmc(&[
        "ft",
        "calibrate-tool",
        "--observations",
        path.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(err.contains("at least 3"), "{err}");
}
