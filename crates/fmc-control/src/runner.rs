//! A fixed-rate loop runner (10 Hz to 1 kHz) on any [`Pacer`] — the wall clock on
//! hardware, simulated time in a simulated cell — with cycle statistics.

use std::ops::ControlFlow;
use std::time::Duration;

use fmc_devices::{Clock, Pacer, Timestamp};

use crate::error::ControlError;

/// Statistics of the cycles run so far, measured on the pacer's clock.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CycleStats {
    /// Cycles run.
    pub cycles: u64,
    /// Mean period between cycle starts, s (the nominal period in a lock-step simulation).
    pub mean_period_s: f64,
    /// Largest |actual − nominal| start-to-start period, s (0 in a lock-step simulation).
    pub max_jitter_s: f64,
    /// Cycles whose body took longer than the period, or that started more than a period
    /// late (the schedule then skips ahead rather than bursting).
    pub overruns: u64,
    /// Mean time spent in the cycle body on the pacer's clock, s: CPU and I/O time on the
    /// wall clock; in a simulated cell, the simulated time its I/O took (a CAN exchange
    /// takes bus time, computation none).
    pub mean_busy_s: f64,
    /// Longest cycle body, s (same clock).
    pub max_busy_s: f64,
}

/// The runner: cycle `k` is due at `t0 + k T` on the pacer's clock, where `t0` is the
/// clock's time when the first cycle runs.
#[derive(Debug, Clone)]
pub struct LoopRunner {
    rate_hz: f64,
    period: Duration,
    origin: Option<Timestamp>,
    last_start: Option<Timestamp>,
    period_sum_s: f64,
    busy_sum_s: f64,
    stats: CycleStats,
}

/// The loop rates the runner accepts, Hz (the thesis runs 10-25 Hz; servo loops 1 kHz).
pub const RATE_RANGE_HZ: (f64, f64) = (10.0, 1000.0);

impl LoopRunner {
    /// A runner at `rate_hz` (10..=1000 Hz: the thesis's 10-25 Hz force loops up to a
    /// 1 kHz servo loop).
    ///
    /// # Errors
    /// [`ControlError::InvalidParameter`] outside the range.
    pub fn new(rate_hz: f64) -> Result<Self, ControlError> {
        if !(rate_hz >= RATE_RANGE_HZ.0 && rate_hz <= RATE_RANGE_HZ.1) {
            return Err(ControlError::InvalidParameter {
                what: "loop rate",
                reason: "must be within 10..=1000 Hz",
            });
        }
        Ok(Self {
            rate_hz,
            period: Duration::from_secs_f64(1.0 / rate_hz),
            origin: None,
            last_start: None,
            period_sum_s: 0.0,
            busy_sum_s: 0.0,
            stats: CycleStats::default(),
        })
    }

    /// The rate, Hz.
    pub fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    /// The period, s.
    pub fn period(&self) -> f64 {
        1.0 / self.rate_hz
    }

    /// The statistics so far.
    pub fn stats(&self) -> CycleStats {
        self.stats
    }

    /// Runs `body(k, t)` for at most `max_cycles` cycles, until it returns
    /// `ControlFlow::Break(b)`: `Ok(Some(b))`, or `Ok(None)` when the cycles ran out.
    /// `t` is the cycle's nominal time, s since the first cycle of this runner (`k T`);
    /// successive calls continue the same schedule and the same `k`.
    ///
    /// Before each cycle the runner waits on `pacer` until the cycle is due; a cycle
    /// that starts more than one period late is an overrun and the schedule moves to
    /// now.
    ///
    /// # Errors
    /// The pacer's error (a simulated plant or bus that cannot advance); the loop stops
    /// there.
    pub fn run<P: Pacer, B>(
        &mut self,
        pacer: &mut P,
        max_cycles: u64,
        mut body: impl FnMut(u64, f64) -> ControlFlow<B>,
    ) -> Result<Option<B>, P::Error> {
        let period_s = self.period();
        for _ in 0..max_cycles {
            let k = self.stats.cycles;
            let origin = *self.origin.get_or_insert_with(|| pacer.now());
            let due = origin
                + self
                    .period
                    .saturating_mul(u32::try_from(k).unwrap_or(u32::MAX));
            pacer.wait_until(due)?;
            let start = pacer.now();
            if start - due > self.period {
                self.stats.overruns += 1;
                // Skip ahead: the schedule restarts from this cycle.
                self.origin = Some(
                    start.saturating_sub(
                        self.period
                            .saturating_mul(u32::try_from(k).unwrap_or(u32::MAX)),
                    ),
                );
            }
            if let Some(ls) = self.last_start {
                let p = (start - ls).as_secs_f64();
                self.period_sum_s += p;
                let nominal = self.period.as_secs_f64();
                self.stats.max_jitter_s = self.stats.max_jitter_s.max((p - nominal).abs());
            }
            self.last_start = Some(start);
            let flow = body(k, k as f64 * period_s);
            let busy = (pacer.now() - start).as_secs_f64();
            self.busy_sum_s += busy;
            self.stats.max_busy_s = self.stats.max_busy_s.max(busy);
            if busy > period_s {
                self.stats.overruns += 1;
            }
            self.stats.cycles += 1;
            self.stats.mean_busy_s = self.busy_sum_s / self.stats.cycles as f64;
            self.stats.mean_period_s = if self.stats.cycles > 1 {
                self.period_sum_s / (self.stats.cycles - 1) as f64
            } else {
                period_s
            };
            if let ControlFlow::Break(b) = flow {
                return Ok(Some(b));
            }
        }
        Ok(None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fmc_devices::{SimClock, WallClock};

    #[test]
    fn simulated_time_is_exact_and_rates_are_checked() {
        assert!(LoopRunner::new(5.0).is_err());
        assert!(LoopRunner::new(2000.0).is_err());
        let mut r = LoopRunner::new(15.0).unwrap();
        let mut clock = SimClock::new();
        let mut last = 0.0;
        let out = r
            .run(&mut clock, 100, |k, t| {
                last = t;
                if k == 29 {
                    ControlFlow::Break(k)
                } else {
                    ControlFlow::Continue(())
                }
            })
            .unwrap();
        assert_eq!(out, Some(29));
        assert!((last - 29.0 / 15.0).abs() < 1e-12);
        assert_eq!(r.stats().cycles, 30);
        assert_eq!(r.stats().max_jitter_s, 0.0);
        // The clock stands at the start of the last cycle.
        assert!((clock.now().as_secs_f64() - 29.0 / 15.0).abs() < 1e-8);
        // A second run continues the schedule.
        let out = r.run(&mut clock, 1, |k, _| ControlFlow::Break(k)).unwrap();
        assert_eq!(out, Some(30));
    }

    #[test]
    fn busy_time_is_measured_on_the_pacer_clock() {
        let mut r = LoopRunner::new(100.0).unwrap();
        let mut clock = SimClock::new();
        let io = clock.clone();
        // Each body "takes" 2 ms of simulated time (as a CAN exchange would); every third
        // takes 15 ms, an overrun.
        r.run(&mut clock, 9, |k, _| {
            let d = if k % 3 == 2 { 15 } else { 2 };
            io.advance_by(Duration::from_millis(d));
            ControlFlow::<()>::Continue(())
        })
        .unwrap();
        let s = r.stats();
        assert!((s.max_busy_s - 0.015).abs() < 1e-9);
        assert!(s.overruns >= 3);
    }

    #[test]
    fn wall_clock_paces_the_loop() {
        let mut r = LoopRunner::new(1000.0).unwrap();
        let mut clock = WallClock::new();
        let t = std::time::Instant::now();
        r.run(&mut clock, 20, |_, _| ControlFlow::<()>::Continue(()))
            .unwrap();
        assert!(t.elapsed() >= Duration::from_millis(18));
        assert_eq!(r.stats().cycles, 20);
        assert!(r.stats().mean_period_s > 0.0);
    }
}
