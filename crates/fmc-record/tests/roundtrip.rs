//! A recording written and read back through the MCAP reader (not our writer's code):
//! every topic, every value, the run's end; the loop's side never allocates and never
//! blocks; a full queue drops and counts; an abandoned recording leaves no file.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use fmc_record::{CycleSample, Recorder, Recording, RunInfo};

#[global_allocator]
static GLOBAL: fmc_testkit::CountingAllocator = fmc_testkit::CountingAllocator;

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fmc-record-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn info() -> RunInfo {
    RunInfo {
        task: "surface-following".into(),
        backend: "sim".into(),
        phases: vec!["approach".into(), "follow".into()],
        rate_hz: 50.0,
    }
}

fn sample(k: u64) -> CycleSample {
    let mut s = CycleSample::new(k, k as f64 * 0.02);
    s.phase = u16::from(k >= 50);
    s.wrench = [0.1, -0.2, k as f64 * 0.1, 0.0, 0.01, -0.01];
    s.position_m = [0.28, 0.0, -0.2295 - k as f64 * 1e-4];
    s.du = [0.0, 0.0, -1e-4, 0.0, 0.0, 0.0];
    s.twist = [0.0, 0.0, -5e-3, 0.0, 0.0, 0.0];
    s.reference_n = 10.0;
    s.normal_force_n = k as f64 * 0.1;
    s.true_position_m = [0.28, 0.0, -0.23];
    s.set_joints(
        &[0.0, -0.5, -1.0, 0.0, 1.5, 0.0],
        &[0.0, -0.5, -1.0, 0.0, 1.5, 1e-3],
    );
    s.busy_s = 1e-4;
    s
}

#[test]
fn every_cycle_reads_back_through_the_mcap_reader() {
    let d = dir("roundtrip");
    let path = d.join("run.mcap");
    let rec = Recorder::create(&path, &info(), 256).unwrap();
    for k in 0..100 {
        rec.record(&sample(k));
        if k % 50 == 49 {
            // Let the writer keep up: this test checks content, not drops.
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
    }
    let summary = rec.finish(Some("force-limit")).unwrap();
    assert_eq!((summary.cycles, summary.dropped), (100, 0));
    assert!(!d.join(".run.mcap.partial").exists());
    let r = Recording::open(&path).unwrap();
    for t in [
        "/fmc/wrench",
        "/fmc/pose",
        "/fmc/twist",
        "/fmc/joints",
        "/fmc/control",
        "/fmc/truth",
        "/fmc/loop",
    ] {
        assert_eq!(r.topic(t).map(|t| t.messages), Some(100), "{t}");
    }
    assert!(
        r.topic("/fmc/wrench_sensor").is_none(),
        "no raw wrench was given"
    );
    assert_eq!(r.topic("/fmc/pose").unwrap().schema, "foxglove.PoseInFrame");
    assert_eq!(r.topic("/fmc/wrench").unwrap().encoding, "json");
    assert!((r.duration_s() - 1.98).abs() < 1e-9, "{}", r.duration_s());
    assert_eq!(
        r.metadata().get("fmc.run.task").map(String::as_str),
        Some("surface-following")
    );
    let w = r.messages("/fmc/wrench").unwrap();
    assert_eq!(w[37].0, 740_000_000);
    assert!((w[37].1["fz_N"].as_f64().unwrap() - 3.7).abs() < 1e-12);
    assert_eq!(w[37].1["frame"], "base_aligned");
    let c = r.messages("/fmc/control").unwrap();
    assert_eq!(c[10].1["phase_name"], "approach");
    assert_eq!(c[60].1["phase_name"], "follow");
    let j = r.messages("/fmc/joints").unwrap();
    assert_eq!(j[0].1["measured_rad"][5].as_f64(), Some(1e-3));
    let end = r.messages("/fmc/run").unwrap();
    assert_eq!(end.len(), 1);
    assert_eq!(end[0].1["stopped"], "force-limit");
    assert_eq!(end[0].1["cycles"], 100);
    let csv = r.csv("/fmc/wrench").unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("log_time_s,"), "{header}");
    assert!(
        header.contains("fz_N") && header.contains("tx_Nm"),
        "{header}"
    );
    assert_eq!(lines.count(), 100);
    let jcsv = r.csv("/fmc/joints").unwrap();
    assert!(
        jcsv.lines().next().unwrap().contains("commanded_rad_1"),
        "{jcsv}"
    );
    assert!(r.csv("/no/such").is_err());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn recording_a_cycle_never_allocates_on_the_loops_thread() {
    fmc_testkit::assert_counting();
    let d = dir("alloc");
    let path = d.join("run.mcap");
    let rec = Recorder::create(&path, &info(), 4096).unwrap();
    let s = sample(3);
    let n = fmc_testkit::allocations_in(|| {
        for _ in 0..2000 {
            rec.record(&s);
        }
    });
    assert_eq!(n, 0, "record() allocated");
    let summary = rec.finish(None).unwrap();
    assert_eq!(summary.cycles + summary.dropped, 2000);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_full_queue_drops_counts_and_records_the_drops() {
    let d = dir("drops");
    let path = d.join("run.mcap");
    let rec = Recorder::create(&path, &info(), 1).unwrap();
    let t0 = std::time::Instant::now();
    for k in 0..5000 {
        rec.record(&sample(k));
    }
    // Never blocked: 5000 pushes into one slot take far less than writing them would.
    assert!(t0.elapsed() < std::time::Duration::from_millis(500));
    let dropped = rec.dropped();
    assert!(dropped > 0, "a one-slot queue kept up with 5000 pushes");
    let summary = rec.finish(None).unwrap();
    assert_eq!(summary.cycles + summary.dropped, 5000);
    let r = Recording::open(&path).unwrap();
    let end = r.messages("/fmc/run").unwrap();
    assert_eq!(end[0].1["dropped"].as_u64(), Some(summary.dropped));
    assert_eq!(r.topic("/fmc/wrench").unwrap().messages, summary.cycles);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn an_abandoned_recording_leaves_no_file() {
    let d = dir("abandoned");
    let path = d.join("run.mcap");
    {
        let rec = Recorder::create(&path, &info(), 16).unwrap();
        rec.record(&sample(0));
        // Dropped without finish: the run failed.
    }
    assert!(!path.exists());
    assert!(
        std::fs::read_dir(&d).unwrap().next().is_none(),
        "a partial file remains"
    );
    // Not MCAP: a clear error.
    std::fs::write(&path, b"not an mcap file").unwrap();
    let e = Recording::open(&path).unwrap_err().to_string();
    assert!(e.contains("run.mcap"), "{e}");
    std::fs::remove_dir_all(&d).unwrap();
}
