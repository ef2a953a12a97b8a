//! `fmc run --live`: the arguments refused in one line with exit status 2 (no port, no
//! address, `--live-wait` alone or negative), and an address in use refused with status 1
//! before anything runs. The served run itself is checked by `cargo xtask recording`
//! with a client that is not fmc's.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::{Command, Output};

fn fmc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fmc"))
        .args(args)
        .current_dir(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../.."))
        .output()
        .expect("run fmc")
}

const TASK: &str = "fixtures/tasks/pcb-insertion.toml";

#[test]
fn bad_live_arguments_are_one_line_and_status_2() {
    for (args, says) in [
        (vec!["--live", "127.0.0.1:0"], "give the port"),
        (vec!["--live", "nohost"], "HOST:PORT"),
        (vec!["--live-wait", "3"], "--live"),
        (
            vec!["--live", "127.0.0.1:8765", "--live-wait=-1"],
            "seconds",
        ),
    ] {
        let mut all = vec!["run", TASK];
        all.extend(&args);
        let out = fmc(&all);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
    }
}

#[test]
fn an_address_in_use_is_an_error_before_the_run() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap().to_string();
    let out = fmc(&["run", TASK, "--live", &addr]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("cannot listen on"), "{err}");
    assert!(out.stdout.is_empty(), "metrics printed: {err}");
}
