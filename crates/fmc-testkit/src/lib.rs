//! Test support shared by fmc's crates, used only as a dev-dependency.
//!
//! * [`CountingAllocator`] and [`allocations_in`]: the counting global allocator behind
//!   every "the hot path allocates nothing" test. It counts only allocations made by the
//!   calling thread while a measurement is running, so the test harness's other threads
//!   cannot disturb a count.
//! * [`fixture`]: the path of a file under the workspace's `fixtures/` directory.
//!
//! ```
//! // In a test binary:
//! // #[global_allocator]
//! // static GLOBAL: fmc_testkit::CountingAllocator = fmc_testkit::CountingAllocator;
//! let n = fmc_testkit::allocations_in(|| {
//!     let x = 1.0_f64 + 2.0;
//!     assert_eq!(x, 3.0);
//! });
//! // Without the allocator installed nothing is counted; with it, this closure counts 0.
//! assert_eq!(n, 0);
//! assert!(fmc_testkit::fixture("robots/powercube.toml").exists());
//! ```
#![warn(missing_docs)]
#![allow(unsafe_code)] // implementing GlobalAlloc requires `unsafe impl`

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::PathBuf;

/// A global allocator that forwards to the system allocator and counts the allocations
/// (and reallocations) of the current thread while [`allocations_in`] runs.
///
/// Install it in a test binary with
/// `#[global_allocator] static GLOBAL: fmc_testkit::CountingAllocator = fmc_testkit::CountingAllocator;`.
pub struct CountingAllocator;

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

fn note() {
    // `try_with`, so an allocation during thread teardown cannot panic.
    let _ = ARMED.try_with(|a| {
        if a.get() {
            let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        }
    });
}

// SAFETY: every call forwards to `System` with the same arguments; the bookkeeping touches
// only const-initialised thread-locals, which never allocate.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: forwarded unchanged.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: forwarded unchanged.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        // SAFETY: forwarded unchanged.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged.
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// The number of allocations the current thread made while running `f` (0 when
/// [`CountingAllocator`] is not the global allocator).
pub fn allocations_in(f: impl FnOnce()) -> usize {
    COUNT.with(|c| c.set(0));
    ARMED.with(|a| a.set(true));
    f();
    ARMED.with(|a| a.set(false));
    COUNT.with(|c| c.get())
}

/// Panics unless [`CountingAllocator`] is the global allocator of this binary: call it at
/// the start of a no-allocation test, so that the test cannot pass by counting nothing.
#[track_caller]
pub fn assert_counting() {
    let n = allocations_in(|| {
        std::hint::black_box(Box::new(0u64));
    });
    assert!(
        n >= 1,
        "fmc_testkit::CountingAllocator is not installed as the global allocator"
    );
}

/// The path of `relative` under the workspace's `fixtures/` directory.
pub fn fixture(relative: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures")
        .join(relative)
}

/// Brings up the Linux virtual CAN interface `iface` (`ip link add dev IFACE type vcan`
/// if it does not exist, then `ip link set up IFACE`) for SocketCAN tests: `Ok(())` when
/// it is up, else why not (no `vcan` module in the kernel, not root), so that a test can
/// say why it did not run.
///
/// # Errors
/// The reason the interface cannot be brought up.
pub fn vcan(iface: &str) -> Result<(), String> {
    use std::process::Command;
    let dev = format!("/sys/class/net/{iface}");
    if !std::path::Path::new(&dev).exists() {
        let add = Command::new("ip")
            .args(["link", "add", "dev", iface, "type", "vcan"])
            .output()
            .map_err(|e| format!("cannot run `ip`: {e}"))?;
        if !add.status.success() {
            return Err(format!(
                "`ip link add dev {iface} type vcan` failed: {} (no vcan module in this kernel, or not root)",
                String::from_utf8_lossy(&add.stderr).trim()
            ));
        }
    }
    let up = Command::new("ip")
        .args(["link", "set", "up", iface])
        .output()
        .map_err(|e| format!("cannot run `ip`: {e}"))?;
    if !up.status.success() {
        return Err(format!(
            "cannot bring {iface} up: {}",
            String::from_utf8_lossy(&up.stderr).trim()
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #[global_allocator]
    static GLOBAL: super::CountingAllocator = super::CountingAllocator;

    #[test]
    fn counts_allocations_of_this_thread_only() {
        let n = super::allocations_in(|| {
            let v: Vec<u64> = Vec::with_capacity(10);
            std::hint::black_box(&v);
            let b = Box::new(5u8);
            std::hint::black_box(&b);
        });
        assert_eq!(n, 2);
        assert_eq!(super::allocations_in(|| ()), 0);
        super::assert_counting();
        // Another thread's allocations are not counted.
        let n = super::allocations_in(|| {
            std::thread::scope(|s| {
                s.spawn(|| std::hint::black_box(vec![1u8; 100]));
            });
        });
        // Spawning a thread allocates on this thread (its handle), but the vector on the
        // other thread is not counted: the count stays small and does not include it.
        assert!(n < 10, "{n}");
    }
}
