//! `fmc run --record` and `fmc log`: a run recorded on the sim and hil cells, its topics
//! listed and exported with unit-suffixed headers; a bad file is one line.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn fmc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fmc"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("run fmc")
}

fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn a_recorded_run_lists_and_exports_every_topic() {
    let dir = std::env::temp_dir().join(format!("fmc-cli-record-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for backend in ["sim", "hil"] {
        let file = dir.join(format!("{backend}.mcap"));
        let f = file.to_str().unwrap();
        let run = fmc(&[
            "run",
            "fixtures/tasks/surface-following.toml",
            "--backend",
            backend,
            "--record",
            f,
            "--json",
        ]);
        let v: serde_json::Value = serde_json::from_str(&ok(&run)).unwrap();
        assert_eq!(v["recording"]["cycles"], 900, "{backend}");
        assert_eq!(v["recording"]["dropped"], 0, "{backend}");
        let info: serde_json::Value =
            serde_json::from_str(&ok(&fmc(&["log", "info", f, "--json"]))).unwrap();
        assert_eq!(info["metadata"]["fmc.run.backend"], backend);
        let topics = info["topics"].as_array().unwrap();
        let count = |t: &str| {
            topics
                .iter()
                .find(|x| x["topic"] == t)
                .map(|x| x["messages"].as_u64().unwrap())
        };
        assert_eq!(count("/fmc/wrench"), Some(900));
        assert_eq!(count("/fmc/joints"), Some(900));
        assert_eq!(
            count("/fmc/truth"),
            Some(900),
            "simulated cells record the truth"
        );
        assert_eq!(count("/fmc/run"), Some(1));
        assert!((info["duration_s"].as_f64().unwrap() - 17.98).abs() < 1e-9);
        let csv = ok(&fmc(&[
            "log",
            "export",
            f,
            "--topic",
            "/fmc/wrench",
            "--csv",
        ]));
        let header = csv.lines().next().unwrap();
        assert!(header.starts_with("log_time_s,"), "{header}");
        assert!(
            header
                .split(',')
                .all(|h| h == "cycle" || h == "frame" || h.contains('_')),
            "{header}"
        );
        assert_eq!(csv.lines().count(), 901);
        // The force held while following: the recording agrees with the metrics.
        let control = ok(&fmc(&[
            "log",
            "export",
            f,
            "--topic",
            "/fmc/control",
            "--csv",
        ]));
        let cols: Vec<&str> = control.lines().next().unwrap().split(',').collect();
        let phase = cols.iter().position(|c| *c == "phase_name").unwrap();
        let force = cols.iter().position(|c| *c == "normal_force_N").unwrap();
        let follow: Vec<f64> = control
            .lines()
            .skip(1)
            .map(|l| l.split(',').collect::<Vec<_>>())
            .filter(|c| c[phase] == "follow")
            .map(|c| c[force].parse().unwrap())
            .collect();
        assert!(follow.len() > 300, "{backend}");
        let tail = &follow[follow.len() / 2..];
        let mean = tail.iter().sum::<f64>() / tail.len() as f64;
        assert!((mean - 10.0).abs() < 0.5, "{backend}: {mean}");
    }
    let bad = dir.join("bad.mcap");
    std::fs::write(&bad, b"nope").unwrap();
    let out = fmc(&["log", "info", bad.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("bad.mcap"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
