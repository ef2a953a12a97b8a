//! Injectable faults, shared between a test and a running simulator through atomics.

use std::sync::Arc;
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use std::time::Duration;

#[derive(Debug, Default)]
struct Inner {
    garble: AtomicU32,
    drop: AtomicU32,
    stall_us: AtomicU64,
    status: AtomicU32,
    status_code: AtomicU32,
    bad_checksum: AtomicU32,
    duplicate: AtomicU32,
    injected_garble: AtomicU64,
    injected_drop: AtomicU64,
    injected_stall: AtomicU64,
    injected_status: AtomicU64,
    injected_checksum: AtomicU64,
    injected_duplicate: AtomicU64,
}

/// A handle to a simulator's fault injector; clones share the same state. Each
/// `*_next(n)` arms a fault for the next `n` records (or datagrams); the simulator
/// consumes them as it sends.
///
/// * garbled: the record's bytes are corrupted (serial: a byte replaced by one that breaks
///   the format or the checksum, plus a burst of line noise; Net F/T: a datagram of the
///   wrong length);
/// * dropped: the record is not sent (Net F/T: its `rdt_sequence` is still used up, as a
///   lost datagram);
/// * stall: no output at all for a duration;
/// * status: the record carries a non-zero status word;
/// * bad checksum (serial binary with checksum): the checksum byte is wrong;
/// * duplicate (Net F/T): the previous datagram is sent again.
#[derive(Debug, Clone, Default)]
pub struct WireFaults(Arc<Inner>);

/// How many faults of each kind a simulator has injected so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FaultCounts {
    /// Garbled records.
    pub garbled: u64,
    /// Dropped records.
    pub dropped: u64,
    /// Stalls.
    pub stalls: u64,
    /// Records with an error status.
    pub status_errors: u64,
    /// Records with a wrong checksum.
    pub bad_checksums: u64,
    /// Duplicated datagrams.
    pub duplicates: u64,
}

fn take(a: &AtomicU32) -> bool {
    a.fetch_update(Ordering::AcqRel, Ordering::Acquire, |n| n.checked_sub(1))
        .is_ok()
}

impl WireFaults {
    /// No faults armed.
    pub fn new() -> Self {
        Self::default()
    }

    /// Garbles the next `n` records.
    pub fn garble_next(&self, n: u32) {
        self.0.garble.fetch_add(n, Ordering::AcqRel);
    }

    /// Drops the next `n` records.
    pub fn drop_next(&self, n: u32) {
        self.0.drop.fetch_add(n, Ordering::AcqRel);
    }

    /// Stops all output for `d` from the next record on.
    pub fn stall(&self, d: Duration) {
        let us = u64::try_from(d.as_micros()).unwrap_or(u64::MAX);
        self.0.stall_us.store(us.max(1), Ordering::Release);
    }

    /// Sends the next `n` records with status word `code` (non-zero).
    pub fn status_next(&self, n: u32, code: u32) {
        self.0.status_code.store(code, Ordering::Release);
        self.0.status.fetch_add(n, Ordering::AcqRel);
    }

    /// Sends the next `n` binary records with a wrong checksum.
    pub fn bad_checksum_next(&self, n: u32) {
        self.0.bad_checksum.fetch_add(n, Ordering::AcqRel);
    }

    /// Sends the next `n` datagrams twice.
    pub fn duplicate_next(&self, n: u32) {
        self.0.duplicate.fetch_add(n, Ordering::AcqRel);
    }

    /// Faults injected so far.
    pub fn injected(&self) -> FaultCounts {
        let l = |a: &AtomicU64| a.load(Ordering::Acquire);
        FaultCounts {
            garbled: l(&self.0.injected_garble),
            dropped: l(&self.0.injected_drop),
            stalls: l(&self.0.injected_stall),
            status_errors: l(&self.0.injected_status),
            bad_checksums: l(&self.0.injected_checksum),
            duplicates: l(&self.0.injected_duplicate),
        }
    }

    pub(crate) fn take_garble(&self) -> bool {
        let t = take(&self.0.garble);
        if t {
            self.0.injected_garble.fetch_add(1, Ordering::AcqRel);
        }
        t
    }

    pub(crate) fn take_drop(&self) -> bool {
        let t = take(&self.0.drop);
        if t {
            self.0.injected_drop.fetch_add(1, Ordering::AcqRel);
        }
        t
    }

    pub(crate) fn take_stall(&self) -> Option<Duration> {
        let us = self.0.stall_us.swap(0, Ordering::AcqRel);
        (us > 0).then(|| {
            self.0.injected_stall.fetch_add(1, Ordering::AcqRel);
            Duration::from_micros(us)
        })
    }

    /// Waits out a stall taken by [`Self::take_stall`], in slices of at most 10 ms, and
    /// returns early once `stop` is set, so a stalled simulator can still be dropped.
    pub(crate) fn wait_stall(d: Duration, stop: &std::sync::atomic::AtomicBool) {
        let end = std::time::Instant::now() + d;
        while !stop.load(Ordering::Acquire) {
            let left = end.saturating_duration_since(std::time::Instant::now());
            if left.is_zero() {
                break;
            }
            std::thread::sleep(left.min(Duration::from_millis(10)));
        }
    }

    pub(crate) fn take_status(&self) -> Option<u32> {
        take(&self.0.status).then(|| {
            self.0.injected_status.fetch_add(1, Ordering::AcqRel);
            self.0.status_code.load(Ordering::Acquire)
        })
    }

    pub(crate) fn take_bad_checksum(&self) -> bool {
        let t = take(&self.0.bad_checksum);
        if t {
            self.0.injected_checksum.fetch_add(1, Ordering::AcqRel);
        }
        t
    }

    pub(crate) fn take_duplicate(&self) -> bool {
        let t = take(&self.0.duplicate);
        if t {
            self.0.injected_duplicate.fetch_add(1, Ordering::AcqRel);
        }
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn armed_faults_are_consumed_once_each() {
        let f = WireFaults::new();
        f.drop_next(2);
        assert!(f.take_drop());
        assert!(f.clone().take_drop());
        assert!(!f.take_drop());
        assert_eq!(f.injected().dropped, 2);
        f.stall(Duration::from_millis(5));
        assert_eq!(f.take_stall(), Some(Duration::from_millis(5)));
        assert_eq!(f.take_stall(), None);
        f.status_next(1, 0x8002_0000);
        assert_eq!(f.take_status(), Some(0x8002_0000));
        assert_eq!(f.take_status(), None);
    }
}
