//! Opt-in real-time settings for a control loop on Linux, in the manner of libfranka's
//! `RealtimeConfig`: the loop's thread at a `SCHED_FIFO` priority, the process's memory
//! locked (`mlockall(MCL_CURRENT | MCL_FUTURE)`), the thread pinned to a CPU, and
//! [`DeadlinePacer`], which sleeps to each cycle's absolute deadline
//! (`clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)`) a margin early and busy-waits the
//! rest. [`RtPolicy::Enforce`] refuses to start when a setting cannot be applied (no
//! `CAP_SYS_NICE`, an `RLIMIT_MEMLOCK` too small); [`RtPolicy::Ignore`] warns and goes on.
//!
//! Nothing here is on by default: a cell file's `[realtime]` table or the CLI asks for it.
//! On other systems [`apply`] reports every setting as unavailable and the pacer sleeps
//! with the standard library.
//!
//! [`signal`] turns the process's SIGINT / SIGTERM / SIGHUP into a stop request
//! ([`StopSignal`]) that every loop moving hardware polls.
//!
//! `cargo xtask rt-jitter` measures the loop's wake-up lateness at 1 kHz with and without
//! these settings, beside a minimal C loop doing the same sleep and spin as the floor
//! (`docs/performance.md`).
#![warn(missing_docs)]

pub mod signal;
pub use signal::{StopCause, StopSignal, termination};

use std::time::{Duration, Instant};

use fmc_devices::{Clock, ErrorType, Pacer, Timestamp, WallClock};
use thiserror::Error;

/// What to do when a requested setting cannot be applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RtPolicy {
    /// Refuse to start (the loop would not have the timing asked for).
    #[default]
    Enforce,
    /// Log a warning and go on without it.
    Ignore,
}

/// The real-time settings of a loop (each `None`/`false`: leave it as it is).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RtConfig {
    /// `SCHED_FIFO` priority of the loop's thread, 1..=99.
    pub priority: Option<u8>,
    /// Lock the process's current and future memory (no page faults in the loop).
    pub lock_memory: bool,
    /// Pin the loop's thread to this CPU.
    pub cpu: Option<usize>,
    /// Busy-wait this long before each deadline after an absolute-deadline sleep
    /// ([`DeadlinePacer`]); zero: sleep all the way.
    pub spin_margin: Duration,
    /// What a setting that fails does.
    pub policy: RtPolicy,
}

/// A setting that could not be applied under [`RtPolicy::Enforce`].
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error(
    "real-time setting `{setting}` could not be applied: {reason} (policy enforce; use `ignore` to run without it)"
)]
pub struct RtError {
    /// Which setting (`priority`, `lock_memory`, `cpu`).
    pub setting: &'static str,
    /// Why (the OS's error).
    pub reason: String,
}

/// What [`apply`] did: per setting, applied, not asked for, or why it failed (under
/// [`RtPolicy::Ignore`]).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RtReport {
    /// The priority set, or why not.
    pub priority: Option<Result<u8, String>>,
    /// Memory locked, or why not.
    pub lock_memory: Option<Result<(), String>>,
    /// The CPU pinned to, or why not.
    pub cpu: Option<Result<usize, String>>,
}

fn check<T>(
    setting: &'static str,
    r: Result<T, String>,
    policy: RtPolicy,
) -> Result<Option<Result<T, String>>, RtError> {
    match r {
        Ok(v) => Ok(Some(Ok(v))),
        Err(reason) if policy == RtPolicy::Enforce => Err(RtError { setting, reason }),
        Err(reason) => {
            tracing::warn!(setting, %reason, "real-time setting not applied; going on without it");
            Ok(Some(Err(reason)))
        }
    }
}

/// Applies `cfg` to the calling thread (priority, CPU) and the process (memory).
///
/// # Errors
/// [`RtError`] for the first setting that fails under [`RtPolicy::Enforce`] (those
/// before it stay applied).
pub fn apply(cfg: &RtConfig) -> Result<RtReport, RtError> {
    let mut report = RtReport::default();
    if cfg.lock_memory {
        report.lock_memory = check("lock_memory", sys::lock_memory(), cfg.policy)?;
    }
    if let Some(cpu) = cfg.cpu {
        report.cpu = check("cpu", sys::pin(cpu).map(|()| cpu), cfg.policy)?;
    }
    if let Some(p) = cfg.priority {
        let r = if (1..=99).contains(&p) {
            sys::fifo(p).map(|()| p)
        } else {
            Err(format!("priority {p} is outside 1..=99"))
        };
        report.priority = check("priority", r, cfg.policy)?;
    }
    Ok(report)
}

/// A wall-clock pacer that sleeps to absolute deadlines: `clock_nanosleep` with
/// `TIMER_ABSTIME` on `CLOCK_MONOTONIC` until `spin_margin` before the deadline, then a
/// busy-wait (the spin absorbs the kernel's wake-up latency; a cycle whose deadline has
/// passed returns at once). Its timestamps are those of its [`WallClock`].
#[derive(Debug, Clone)]
pub struct DeadlinePacer {
    clock: WallClock,
    spin_margin: Duration,
}

impl DeadlinePacer {
    /// A pacer on `clock` with `spin_margin` of busy-wait before each deadline.
    pub fn new(clock: WallClock, spin_margin: Duration) -> Self {
        Self { clock, spin_margin }
    }

    /// The busy-wait margin.
    pub fn spin_margin(&self) -> Duration {
        self.spin_margin
    }
}

impl Clock for DeadlinePacer {
    fn now(&self) -> Timestamp {
        self.clock.now()
    }
}

impl ErrorType for DeadlinePacer {
    type Error = fmc_devices::ErrorKind;
}

impl Pacer for DeadlinePacer {
    fn wait_until(&mut self, deadline: Timestamp) -> Result<(), Self::Error> {
        let target: Instant = self.clock.instant_of(deadline);
        let wake = target.checked_sub(self.spin_margin).unwrap_or(target);
        sys::sleep_until(wake);
        while Instant::now() < target {
            std::hint::spin_loop();
        }
        Ok(())
    }
}

#[cfg(target_os = "linux")]
mod sys {
    use std::time::Instant;

    use nix::sys::time::TimeSpec;
    use nix::time::{ClockId, ClockNanosleepFlags, clock_gettime, clock_nanosleep};

    pub fn lock_memory() -> Result<(), String> {
        use nix::sys::mman::{MlockAllFlags, mlockall};
        mlockall(MlockAllFlags::MCL_CURRENT | MlockAllFlags::MCL_FUTURE).map_err(|e| e.to_string())
    }

    pub fn pin(cpu: usize) -> Result<(), String> {
        use nix::sched::{CpuSet, sched_setaffinity};
        use nix::unistd::Pid;
        let mut set = CpuSet::new();
        set.set(cpu).map_err(|e| format!("CPU {cpu}: {e}"))?;
        sched_setaffinity(Pid::from_raw(0), &set).map_err(|e| format!("CPU {cpu}: {e}"))
    }

    pub fn fifo(priority: u8) -> Result<(), String> {
        use thread_priority::{
            RealtimeThreadSchedulePolicy, ThreadPriority, ThreadSchedulePolicy,
            set_thread_priority_and_policy, thread_native_id,
        };
        let p = ThreadPriority::from_posix(thread_priority::ScheduleParams {
            sched_priority: i32::from(priority),
        });
        set_thread_priority_and_policy(
            thread_native_id(),
            p,
            ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
        )
        .map_err(|e| format!("{e:?}"))
    }

    /// Sleeps until `wake` (an `Instant`, which is `CLOCK_MONOTONIC` on Linux) with an
    /// absolute-deadline `clock_nanosleep`, restarting after a signal.
    pub fn sleep_until(wake: Instant) {
        let Ok(now) = clock_gettime(ClockId::CLOCK_MONOTONIC) else {
            std::thread::sleep(wake.saturating_duration_since(Instant::now()));
            return;
        };
        let left = wake.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return;
        }
        let target = now + TimeSpec::from_duration(left);
        loop {
            match clock_nanosleep(
                ClockId::CLOCK_MONOTONIC,
                ClockNanosleepFlags::TIMER_ABSTIME,
                &target,
            ) {
                Err(nix::errno::Errno::EINTR) => continue,
                _ => return,
            }
        }
    }
}

#[cfg(not(target_os = "linux"))]
mod sys {
    use std::time::Instant;

    pub fn lock_memory() -> Result<(), String> {
        Err("memory locking is available on Linux only".into())
    }
    pub fn pin(_cpu: usize) -> Result<(), String> {
        Err("CPU affinity is available on Linux only".into())
    }
    pub fn fifo(_priority: u8) -> Result<(), String> {
        Err("SCHED_FIFO is available on Linux only".into())
    }
    pub fn sleep_until(wake: Instant) {
        std::thread::sleep(wake.saturating_duration_since(Instant::now()));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pacer_never_wakes_early_and_a_late_deadline_returns_at_once() {
        let clock = WallClock::new();
        let mut p = DeadlinePacer::new(clock, Duration::from_micros(200));
        let mut worst = Duration::ZERO;
        let start = p.now();
        for k in 1..=200u64 {
            let deadline = start + Duration::from_micros(500 * k);
            p.wait_until(deadline).unwrap();
            let now = p.now();
            assert!(
                now >= deadline,
                "woke {:?} early",
                deadline.saturating_duration_since(now)
            );
            worst = worst.max(now.saturating_duration_since(deadline));
        }
        // A deadline in the past: no sleep.
        let t0 = Instant::now();
        p.wait_until(Timestamp::ZERO).unwrap();
        assert!(t0.elapsed() < Duration::from_millis(1));
        assert!(worst < Duration::from_millis(50), "{worst:?}");
    }

    #[test]
    fn enforce_refuses_what_ignore_reports() {
        // An impossible CPU fails on every machine.
        let bad = RtConfig {
            cpu: Some(100_000),
            policy: RtPolicy::Enforce,
            ..Default::default()
        };
        let e = apply(&bad).unwrap_err();
        assert_eq!(e.setting, "cpu");
        assert!(e.to_string().contains("use `ignore`"), "{e}");
        let r = apply(&RtConfig {
            policy: RtPolicy::Ignore,
            ..bad
        })
        .unwrap();
        assert!(matches!(r.cpu, Some(Err(_))));
        let e = apply(&RtConfig {
            priority: Some(0),
            ..Default::default()
        })
        .unwrap_err();
        assert!(e.reason.contains("1..=99"), "{e}");
        // Nothing asked: nothing done.
        assert_eq!(apply(&RtConfig::default()).unwrap(), RtReport::default());
    }
}
