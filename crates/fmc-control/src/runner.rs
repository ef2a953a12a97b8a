//! A fixed-rate loop runner (15 Hz to 1 kHz) on simulated or wall-clock time, with cycle
//! statistics.

use std::ops::ControlFlow;
use std::time::{Duration, Instant};

use crate::error::ControlError;

/// Which clock paces the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Clock {
    /// Simulated time: cycle `k` is at `t = k T` exactly; no sleeping, so a simulation runs
    /// as fast as the machine allows and is deterministic.
    Simulated,
    /// Wall-clock time (hardware): each cycle starts at its absolute deadline `t0 + k T`;
    /// a cycle that starts later than one period after its deadline is an overrun and the
    /// schedule skips ahead rather than bursting.
    WallClock,
}

/// Statistics of the cycles run so far.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CycleStats {
    /// Cycles run.
    pub cycles: u64,
    /// Mean period between cycle starts, s (the nominal period on simulated time).
    pub mean_period_s: f64,
    /// Largest |actual − nominal| start-to-start period, s (0 on simulated time).
    pub max_jitter_s: f64,
    /// Cycles whose body took longer than the period, or started more than a period late.
    pub overruns: u64,
    /// Mean time spent in the cycle body, s (measured on both clocks).
    pub mean_busy_s: f64,
    /// Longest cycle body, s.
    pub max_busy_s: f64,
}

/// The runner.
#[derive(Debug, Clone)]
pub struct LoopRunner {
    rate_hz: f64,
    clock: Clock,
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
    pub fn new(rate_hz: f64, clock: Clock) -> Result<Self, ControlError> {
        if !(rate_hz >= RATE_RANGE_HZ.0 && rate_hz <= RATE_RANGE_HZ.1) {
            return Err(ControlError::InvalidParameter {
                what: "loop rate",
                reason: "must be within 10..=1000 Hz",
            });
        }
        Ok(Self {
            rate_hz,
            clock,
            stats: CycleStats::default(),
        })
    }

    /// The period, s.
    pub fn period(&self) -> f64 {
        1.0 / self.rate_hz
    }

    /// The statistics so far.
    pub fn stats(&self) -> CycleStats {
        self.stats
    }

    /// Runs `body(k, t)` for `k = 0, 1, ...` at most `max_cycles` times, until it returns
    /// `ControlFlow::Break(b)`; returns `Some(b)` or `None` when the cycles ran out.
    pub fn run<B>(
        &mut self,
        max_cycles: u64,
        mut body: impl FnMut(u64, f64) -> ControlFlow<B>,
    ) -> Option<B> {
        let period = self.period();
        let nominal = Duration::from_secs_f64(period);
        let t0 = Instant::now();
        let mut next = t0;
        let mut last_start: Option<Instant> = None;
        let (mut busy_sum, mut period_sum) = (0.0, 0.0);
        let first = self.stats.cycles;
        for k in 0..max_cycles {
            if self.clock == Clock::WallClock {
                let now = Instant::now();
                if next > now {
                    std::thread::sleep(next - now);
                } else if now - next > nominal {
                    self.stats.overruns += 1;
                    next = now;
                }
            }
            let start = Instant::now();
            if let (Clock::WallClock, Some(ls)) = (self.clock, last_start) {
                let p = (start - ls).as_secs_f64();
                period_sum += p;
                self.stats.max_jitter_s = self.stats.max_jitter_s.max((p - period).abs());
            }
            last_start = Some(start);
            let t = (first + k) as f64 * period;
            let flow = body(first + k, t);
            let busy = start.elapsed().as_secs_f64();
            busy_sum += busy;
            self.stats.max_busy_s = self.stats.max_busy_s.max(busy);
            if busy > period {
                self.stats.overruns += 1;
            }
            self.stats.cycles += 1;
            let ran = (k + 1) as f64;
            self.stats.mean_busy_s = busy_sum / ran;
            self.stats.mean_period_s = match self.clock {
                Clock::Simulated => period,
                Clock::WallClock if k > 0 => period_sum / k as f64,
                Clock::WallClock => period,
            };
            next += nominal;
            if let ControlFlow::Break(b) = flow {
                return Some(b);
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simulated_time_is_exact_and_rates_are_checked() {
        assert!(LoopRunner::new(5.0, Clock::Simulated).is_err());
        assert!(LoopRunner::new(2000.0, Clock::Simulated).is_err());
        let mut r = LoopRunner::new(15.0, Clock::Simulated).unwrap();
        let mut last = 0.0;
        let out = r.run(100, |k, t| {
            last = t;
            if k == 29 {
                ControlFlow::Break(k)
            } else {
                ControlFlow::Continue(())
            }
        });
        assert_eq!(out, Some(29));
        assert!((last - 29.0 / 15.0).abs() < 1e-12);
        assert_eq!(r.stats().cycles, 30);
        assert_eq!(r.stats().max_jitter_s, 0.0);
    }

    #[test]
    fn wall_clock_paces_the_loop() {
        let mut r = LoopRunner::new(1000.0, Clock::WallClock).unwrap();
        let t = Instant::now();
        r.run(20, |_, _| ControlFlow::<()>::Continue(()));
        assert!(t.elapsed() >= Duration::from_millis(18));
        assert_eq!(r.stats().cycles, 20);
        assert!(r.stats().mean_period_s > 0.0);
    }
}
