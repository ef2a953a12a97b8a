//! `fmc powercube ... --log-can FILE`: every frame of the command in candump `-L` format,
//! a request and a reply per module; the file appears only when the command has ended.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;

#[test]
fn a_status_command_logs_its_frames_in_candump_l_format() {
    let dir = std::env::temp_dir().join(format!("fmc-cli-canlog-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("bus.log");
    let out = Command::new(env!("CARGO_BIN_EXE_fmc"))
        .args([
            "powercube",
            "status",
            "--bus",
            "sim:3",
            "--id",
            "2",
            "--log-can",
        ])
        .arg(&log)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&log).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert!(lines.len() >= 2, "{text}");
    for l in &lines {
        // (SECONDS.MICROSECONDS) vcan0 ID#DATA
        let (time, rest) = l.split_once(") ").unwrap();
        let (secs, micros) = time.trim_start_matches('(').split_once('.').unwrap();
        assert!(secs.parse::<u64>().unwrap() > 1_600_000_000, "{l}");
        assert_eq!(micros.len(), 6, "{l}");
        let (iface, frame) = rest.split_once(' ').unwrap();
        assert_eq!(iface, "vcan0");
        let (id, data) = frame.split_once('#').unwrap();
        assert_eq!(id.len(), 3, "{l}");
        assert!(u16::from_str_radix(id, 16).unwrap() <= 0x7FF);
        assert!(data.len() % 2 == 0 && data.len() <= 16, "{l}");
        assert!(
            data.chars()
                .all(|c| c.is_ascii_hexdigit() && !c.is_lowercase()),
            "{l}"
        );
    }
    // Requests to module 2 (0x0C0 + id) and its replies (0x0A0 + id).
    assert!(lines.iter().any(|l| l.contains(" 0C2#")), "{text}");
    assert!(lines.iter().any(|l| l.contains(" 0A2#")), "{text}");
    assert!(
        std::fs::read_dir(&dir).unwrap().all(|e| !e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .ends_with(".partial")),
        "a partial file remains"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn motion_on_a_real_bus_needs_an_id_or_all() {
    // A socketcand address nobody serves: the refusal comes before the bus is opened.
    for cmd in [
        vec!["powercube", "move", "--pos", "0.1"],
        vec!["powercube", "vel", "--vel", "0.1", "--duration", "1"],
        vec!["powercube", "cur", "--amps", "0.1", "--duration", "1"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_fmc"))
            .args(&cmd)
            .args(["--bus", "socketcand:127.0.0.1:9/can0"])
            .output()
            .unwrap();
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("--id N, or --all"), "{cmd:?}: {err}");
    }
    // On the simulated bus the default (every module) stays.
    let out = Command::new(env!("CARGO_BIN_EXE_fmc"))
        .args([
            "powercube",
            "move",
            "--bus",
            "sim:2",
            "--home",
            "--pos",
            "0.05",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
