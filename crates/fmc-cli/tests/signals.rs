//! `fmc run` and SIGINT / SIGTERM: on a simulated cell paced in wall time (`--live`), a
//! signal is a requested stop, the same contract as on hardware: the run's output is
//! printed, the recording is closed whole (readable, no `.partial` left), and the exit
//! status is the signal's (130 for SIGINT, 143 for SIGTERM).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A port on 127.0.0.1 free a moment ago.
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// Runs a wall-paced task with a recording, sends `signal` once the run is under way, and
/// checks the contract; `code` is the expected exit status.
fn stopped_by(signal: &str, code: i32) {
    let dir = std::env::temp_dir().join(format!("fmc-signal-{signal}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let record = dir.join("run.mcap");
    let live = format!("127.0.0.1:{}", free_port());
    let child = Command::new(env!("CARGO_BIN_EXE_fmc"))
        .args(["run", "fixtures/tasks/surface-following.toml", "--json"])
        .args(["--live", &live, "--record", record.to_str().unwrap()])
        .current_dir(root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run fmc");
    // The run lasts 18 s of wall time; the signal comes once the live view is up.
    let start = Instant::now();
    while std::net::TcpStream::connect(&live).is_err() && start.elapsed() < Duration::from_secs(20)
    {
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(800));
    let kill = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(kill.success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "{err}");
    assert!(
        start.elapsed() < Duration::from_secs(15),
        "the run went on after the signal"
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("the run's JSON");
    assert_eq!(v["metrics"]["stopped"], "requested", "{v}");
    assert!(err.contains("stopped by SIG"), "{err}");
    // The recording is whole: it opens, and it ends with the run's end.
    let info = Command::new(env!("CARGO_BIN_EXE_fmc"))
        .args(["log", "info", record.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert!(
        info.status.success(),
        "{}",
        String::from_utf8_lossy(&info.stderr)
    );
    let info: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
    let topics = info["topics"].as_array().unwrap();
    assert!(
        topics
            .iter()
            .any(|t| t["topic"] == "/fmc/run" && t["messages"] == 1),
        "{info}"
    );
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(left, vec!["run.mcap".to_string()], "files left: {left:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sigint_is_a_requested_stop_with_the_recording_whole_and_status_130() {
    stopped_by("INT", 130);
}

#[test]
fn sigterm_is_a_requested_stop_with_the_recording_whole_and_status_143() {
    stopped_by("TERM", 143);
}
