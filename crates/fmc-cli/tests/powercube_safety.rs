//! Motion safety of `fmc powercube` through the built binary, against the simulated arm
//! served over socketcand on TCP loopback (in this process, so the tests see the
//! simulated joints' true state): SIGKILL of a running `vel` is stopped by the module's
//! comm watchdog within its time-out; SIGINT and SIGTERM stop it through the guard;
//! arguments that cannot go on the wire are refused before the bus is even opened; a
//! killed command's module is brought back by `recover`; a scan under a frame flood
//! finds every module or says it could not.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::print_stderr
)] // helpers outside #[test] fns; the SIGKILL test prints its measurement

use std::io::{Read, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Output, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use fmc_powercube::CubeState;
use fmc_powercube::bus::{BitRate, ClockMode, SocketcandServer, VirtualBus};
use fmc_powercube::codec::ModuleId;
use fmc_powercube::sim::SimArm;

/// The modules' comm-watchdog time-out (`fixtures/modules/*.toml`).
const WATCHDOG: Duration = Duration::from_millis(100);

struct Killed(Child);
impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// The thesis's arm on a paced bus, served over socketcand on loopback.
struct Served {
    bus: VirtualBus,
    arm: SimArm,
    srv: SocketcandServer,
}

impl Served {
    fn start() -> Served {
        let bus = VirtualBus::new(BitRate::M1, ClockMode::Paced);
        let arm = SimArm::thesis(&bus).unwrap();
        let srv =
            SocketcandServer::spawn("127.0.0.1:0".parse().unwrap(), bus.clone(), "can0").unwrap();
        Served { bus, arm, srv }
    }
    fn spec(&self) -> String {
        format!("socketcand:{}/can0", self.srv.addr())
    }
    /// (velocity, position, state) of module `k`, read from the simulation itself.
    fn joint(&self, k: u8) -> (f64, f64, CubeState) {
        self.arm
            .with_module(ModuleId::new(k).unwrap(), |m| {
                (m.velocity(), m.position(), m.state())
            })
            .unwrap()
    }
}

fn fmc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fmc"))
        .args(args)
        .output()
        .unwrap()
}

fn ok(args: &[&str]) -> String {
    let o = fmc(args);
    assert!(
        o.status.success(),
        "fmc {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn spawn(args: &[&str]) -> Killed {
    Killed(
        Command::new(env!("CARGO_BIN_EXE_fmc"))
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    )
}

/// Waits until module `k` runs at about `v` rad/s (the command has started), then a
/// further `settle` during which it must keep running with no comm error (the running
/// command keeps the watchdog fed for longer than its time-out).
fn wait_running(s: &Served, k: u8, v: f64, settle: Duration) {
    let end = Instant::now() + Duration::from_secs(20);
    while (s.joint(k).0 - v).abs() > 0.01 {
        assert!(
            Instant::now() < end,
            "module {k} never reached {v} rad/s: {:?}",
            s.joint(k)
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    let t0 = Instant::now();
    while t0.elapsed() < settle {
        let (vel, _, st) = s.joint(k);
        // (Within the velocity loop's overshoot.)
        assert!(
            (vel - v).abs() < 0.25 * v.abs()
                && !st.intersects(CubeState::ERROR | CubeState::HALTED),
            "module {k} stopped while the command ran: {vel} {st}"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn signal(child: &Killed, name: &str) {
    let st = Command::new("kill")
        .args([&format!("-{name}"), &child.0.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
}

fn wait_exit(mut child: Killed, within: Duration) -> (Option<i32>, String, String) {
    let end = Instant::now() + within;
    loop {
        if let Some(st) = child.0.try_wait().unwrap() {
            let mut out = String::new();
            let mut err = String::new();
            child
                .0
                .stdout
                .take()
                .unwrap()
                .read_to_string(&mut out)
                .unwrap();
            child
                .0
                .stderr
                .take()
                .unwrap()
                .read_to_string(&mut err)
                .unwrap();
            return (st.code(), out, err);
        }
        assert!(Instant::now() < end, "the command did not exit");
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn sigkill_of_a_running_vel_is_stopped_by_the_module_watchdog_within_its_time_out() {
    let s = Served::start();
    let b = s.spec();
    ok(&["powercube", "home", "--bus", &b, "--id", "3"]);
    let mut worst = Duration::ZERO;
    for (run, v) in [0.3, -0.3, 0.3].into_iter().enumerate() {
        let vs = v.to_string();
        let child = spawn(&[
            "powercube",
            "vel",
            "--bus",
            &b,
            "--id",
            "3",
            "--vel",
            &vs,
            "--hold",
        ]);
        // Half a second of running, five watchdog time-outs: it is being refreshed.
        wait_running(&s, 3, v, Duration::from_millis(500));
        let mut child = child;
        child.0.kill().unwrap(); // SIGKILL: no handler, no destructor runs
        let killed = Instant::now();
        let killed_bus = s.bus.now();
        let stopped = loop {
            let (vel, _, st) = s.joint(3);
            if vel == 0.0 && st.contains(CubeState::COMM_ERROR | CubeState::HALTED) {
                break killed.elapsed();
            }
            assert!(
                killed.elapsed() < Duration::from_secs(2),
                "still moving 2 s after SIGKILL: {vel} {st}"
            );
            std::thread::sleep(Duration::from_micros(200));
        };
        let _ = child.0.wait();
        // In the simulation's own time (the paced bus's clock) the joint stopped at the
        // watchdog's expiry, at most one time-out after the kill (the last refresh was
        // sent before it; 2 ms for one still on its way through TCP then) — however late
        // this machine ran the simulator's thread.
        let expired = s
            .arm
            .with_module(ModuleId::new(3).unwrap(), |m| m.watchdog_expired_at())
            .unwrap()
            .expect("the watchdog expired");
        let sim_stop = expired.saturating_duration_since(killed_bus);
        eprintln!(
            "run {run}: SIGKILL -> joint stopped by the watchdog {sim_stop:.1?} later (simulation time), observed after {stopped:.1?} (wall clock)"
        );
        assert!(
            sim_stop <= WATCHDOG + Duration::from_millis(2),
            "{sim_stop:?}"
        );
        worst = worst.max(stopped);
        // It stays stopped.
        let p = s.joint(3).1;
        std::thread::sleep(Duration::from_millis(200));
        assert_eq!(s.joint(3).1, p);
        // `recover` (runs 0 and 2) or `reset` (run 1) brings it back: the watchdog off,
        // RESET; it then stays healthy.
        if run == 1 {
            let out = ok(&["powercube", "reset", "--bus", &b, "--id", "3"]);
            assert!(!out.contains("ERROR"), "{out}");
        } else {
            let out = ok(&["powercube", "recover", "--bus", &b, "--id", "3"]);
            assert!(out.contains("comm watchdog turned off"), "{out}");
        }
        std::thread::sleep(Duration::from_millis(300));
        let st = s.joint(3).2;
        assert!(!st.intersects(CubeState::ERROR | CubeState::HALTED), "{st}");
    }
    // Observed from outside: the last refresh came at most one refresh period (40 ms)
    // before the kill, so the joint stops at most one time-out after it; 25 ms allow for
    // this machine's scheduling of the simulator's thread (it wakes at the deadline,
    // `sim::SimRunner`) and of this one.
    eprintln!("worst of 3 (wall clock): {worst:.1?} (watchdog time-out {WATCHDOG:?})");
    assert!(worst <= WATCHDOG + Duration::from_millis(25), "{worst:?}");
}

#[test]
fn sigint_and_sigterm_stop_the_joint_through_the_guard() {
    let s = Served::start();
    let b = s.spec();
    ok(&["powercube", "home", "--bus", &b, "--id", "4"]);
    // --hold ends normally on SIGINT: exit 0, a status line, the joint held still.
    let child = spawn(&[
        "powercube",
        "vel",
        "--bus",
        &b,
        "--id",
        "4",
        "--vel",
        "0.2",
        "--hold",
    ]);
    wait_running(&s, 4, 0.2, Duration::from_millis(200));
    signal(&child, "INT");
    let (code, out, err) = wait_exit(child, Duration::from_secs(5));
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("pos ") && out.contains("HOME_OK"), "{out}");
    std::thread::sleep(Duration::from_millis(800));
    let (v, _, st) = s.joint(4);
    assert!(v.abs() < 0.01, "{v}");
    // Held by the guard, not halted, and the watchdog was turned off (no comm error
    // long after the command is gone).
    assert!(!st.intersects(CubeState::ERROR | CubeState::HALTED), "{st}");
    // --duration cut short by SIGTERM: an error saying so; the joint held still.
    let child = spawn(&[
        "powercube",
        "cur",
        "--bus",
        &b,
        "--id",
        "4",
        "--amps",
        "1.2",
        "--duration",
        "30",
    ]);
    let end = Instant::now() + Duration::from_secs(10);
    while s.joint(4).0.abs() < 0.05 {
        assert!(
            Instant::now() < end,
            "1.2 A did not move it: {:?}",
            s.joint(4)
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    signal(&child, "TERM");
    let (code, _, err) = wait_exit(child, Duration::from_secs(5));
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("interrupted by SIGTERM") && err.contains("stopped"),
        "{err}"
    );
    std::thread::sleep(Duration::from_millis(800));
    let (v, _, st) = s.joint(4);
    assert!(
        v.abs() < 0.01 && !st.intersects(CubeState::ERROR | CubeState::HALTED),
        "{v} {st}"
    );
}

#[test]
fn recover_brings_a_module_back_from_a_soft_limit_overrun() {
    let s = Served::start();
    let b = s.spec();
    ok(&["powercube", "home", "--bus", &b, "--id", "3"]);
    ok(&[
        "powercube",
        "move",
        "--bus",
        &b,
        "--id",
        "3",
        "--pos",
        "2.9",
        "--vel",
        "1",
    ]);
    // Current mode pushes it past MaxPos: the module stops itself (BEYOND_SOFT) and the
    // command fails saying so (its guard then halts the module).
    let o = fmc(&[
        "powercube",
        "cur",
        "--bus",
        &b,
        "--id",
        "3",
        "--amps",
        "2",
        "--duration",
        "5",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("position limit reached"), "{err}");
    let (_, p, st) = s.joint(3);
    let max = 3.05f32 as f64;
    assert!(
        p > max + 0.02 && st.contains(CubeState::BEYOND_SOFT),
        "{p} {st}"
    );
    // Refused until recovered.
    let o = fmc(&[
        "powercube",
        "vel",
        "--bus",
        &b,
        "--id",
        "3",
        "--vel",
        "-0.1",
        "--duration",
        "0.2",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let out = ok(&["powercube", "recover", "--bus", &b, "--id", "3"]);
    assert!(
        out.contains("BEYOND_SOFT") && out.contains("moved back inside the soft limits"),
        "{out}"
    );
    let (_, p, st) = s.joint(3);
    assert!(p <= max && (p - (max - 0.02)).abs() < 5e-3, "{p}");
    assert!(
        st.fault().is_none() && !st.contains(CubeState::HALTED),
        "{st}"
    );
    // Moving again.
    let out = ok(&[
        "powercube",
        "move",
        "--bus",
        &b,
        "--id",
        "3",
        "--pos",
        "0",
        "--vel",
        "1",
    ]);
    assert!(out.contains("HOME_OK"), "{out}");
    assert!(s.joint(3).1.abs() < 3e-3);
}

#[test]
fn values_that_cannot_go_on_the_wire_are_refused_before_the_bus_is_opened() {
    let s = Served::start();
    let b = s.spec();
    let served = s.srv.served();
    for (args, says) in [
        (vec!["vel", "--vel", "1e300"], "not a finite 32-bit float"),
        (vec!["vel", "--vel", "-1e39"], "not a finite 32-bit float"),
        (
            vec!["vel", "--vel", "1e300", "--deg"],
            "not a finite 32-bit float",
        ),
        (vec!["cur", "--amps", "1e39"], "not a finite 32-bit float"),
        (
            vec!["vel", "--vel", "0.1", "--duration", "1e300"],
            "expected a number of seconds",
        ),
        (
            vec!["vel", "--vel", "0.1", "--duration", "-1"],
            "expected a number of seconds",
        ),
        (
            vec!["cur", "--amps", "0.1", "--duration", "NaN"],
            "expected a number of seconds",
        ),
        (vec!["move", "--pos", "1e39"], "not a finite 32-bit float"),
        (
            vec!["move", "--pos", "0.1", "--vel", "0"],
            "must be positive",
        ),
        (
            vec!["move", "--pos", "0.1", "--step-ms", "70000"],
            "expected 1 to 65535",
        ),
        (
            vec!["home", "--wait", "inf"],
            "expected a number of seconds",
        ),
        (
            vec!["recover", "--vel", "1e300"],
            "not a finite 32-bit float",
        ),
    ] {
        let mut all = vec!["powercube"];
        all.extend(&args);
        all.extend(["--bus", &b, "--id", "3"]);
        let o = fmc(&all);
        let err = String::from_utf8_lossy(&o.stderr);
        // Values the command cannot accept are usage errors (exit status 2).
        assert_eq!(o.status.code(), Some(2), "{all:?}: {err}");
        assert!(
            err.contains(says) && !err.contains("panicked"),
            "{all:?}: {err}"
        );
        assert_eq!(err.lines().count(), 1, "one line: {err}");
    }
    assert_eq!(
        s.srv.served(),
        served,
        "a refused command connected to the bus"
    );
    let (v, _, st) = s.joint(3);
    assert!(v == 0.0 && st.contains(CubeState::BRAKEACTIVE), "{v} {st}");
}

/// Floods the served bus through its own socketcand session with `< send ID 8 … >` as
/// fast as TCP takes them, until dropped.
struct Flood {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Flood {
    fn start(srv: &SocketcandServer, id: &str) -> Flood {
        let mut s = TcpStream::connect(srv.addr()).unwrap();
        let mut buf = [0u8; 64];
        let mut hello = |s: &mut TcpStream, cmd: &[u8]| {
            if !cmd.is_empty() {
                s.write_all(cmd).unwrap();
            }
            let n = s.read(&mut buf).unwrap();
            assert!(n > 0);
        };
        hello(&mut s, b"");
        hello(&mut s, b"< open can0 >");
        hello(&mut s, b"< rawmode >");
        let line = format!("< send {id} 8 ff ff ff ff ff ff ff ff >").repeat(64);
        let stop = Arc::new(AtomicBool::new(false));
        let st = Arc::clone(&stop);
        let thread = std::thread::spawn(move || {
            // Read (and drop) what the server forwards, so it never blocks on us.
            let mut r = s.try_clone().unwrap();
            let reader = std::thread::spawn(move || {
                let mut b = [0u8; 4096];
                while r.read(&mut b).is_ok_and(|n| n > 0) {}
            });
            while !st.load(Ordering::SeqCst) {
                if s.write_all(line.as_bytes()).is_err() {
                    break;
                }
            }
            let _ = s.shutdown(std::net::Shutdown::Both);
            let _ = reader.join();
        });
        Flood {
            stop,
            thread: Some(thread),
        }
    }
}

impl Drop for Flood {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[test]
fn a_scan_under_a_frame_flood_finds_every_module_or_says_it_could_not() {
    let s = Served::start();
    let b = s.spec();
    let scan = |extra: &[&str]| {
        let mut args = vec!["powercube", "scan", "--bus", &b, "--timeout-ms", "100"];
        args.extend(extra);
        let o = fmc(&args);
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stdout).into_owned(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    // Quiet bus: six, exit 0; told to expect seven: it says so, exit 1.
    let (code, out, err) = scan(&[]);
    assert_eq!((code, out.lines().count()), (Some(0), 6), "{out}{err}");
    let (code, _, err) = scan(&["--expect", "7"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("6 module(s) answered, 7 expected"), "{err}");
    // A high-priority flood (ID 0x001 wins every arbitration) and a low-priority one.
    for id in ["001", "7FF"] {
        let flood = Flood::start(&s.srv, id);
        std::thread::sleep(Duration::from_millis(200));
        for _ in 0..3 {
            let (code, out, err) = scan(&[]);
            match code {
                // Only with every module.
                Some(0) => assert_eq!(out.lines().count(), 6, "flood {id}: {out}"),
                Some(1) => assert!(
                    err.contains("could not make sure it found every module")
                        || err.contains("no reply")
                        || err.contains("no PowerCube module answers"),
                    "flood {id}: {err}"
                ),
                other => panic!("flood {id}: exit {other:?}: {err}"),
            }
            assert!(!err.contains("panicked"), "{err}");
        }
        if id == "7FF" {
            // Replies win arbitration over it: told how many, the scan is sure.
            let (code, out, err) = scan(&["--expect", "6"]);
            assert_eq!((code, out.lines().count()), (Some(0), 6), "{out}{err}");
        }
        drop(flood);
    }
    std::thread::sleep(Duration::from_millis(300));
    let (code, out, err) = scan(&[]);
    assert_eq!(
        (code, out.lines().count()),
        (Some(0), 6),
        "after the flood: {out}{err}"
    );
}
