//! Process signals as a stop request: [`StopSignal`] is a flag that SIGINT, SIGTERM and
//! SIGHUP raise ([`StopSignal::on_termination`], or the process-wide [`termination`]) or
//! a program raises by hand ([`StopSignal::raise`]). Loops that move hardware poll it
//! (`fmc_powercube::guard::MotionGuard::supervise` does) and stop their devices through
//! their guards; the device crates own no process-wide signal handling.
//!
//! The first signal only raises the flag; a second one ends the process at once (exit
//! status 130), as an impatient operator expects — the modules' comm watchdog, armed
//! while they move, then stops them.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};

/// Why a [`StopSignal`] was raised.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopCause {
    /// SIGINT (Ctrl-C).
    Interrupt,
    /// SIGTERM.
    Terminate,
    /// SIGHUP (the terminal went away).
    Hangup,
    /// [`StopSignal::raise`].
    Requested,
}

impl core::fmt::Display for StopCause {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            StopCause::Interrupt => "SIGINT",
            StopCause::Terminate => "SIGTERM",
            StopCause::Hangup => "SIGHUP",
            StopCause::Requested => "a stop request",
        })
    }
}

const CAUSE_REQUESTED: usize = 1;
#[cfg(unix)]
const CAUSE_INT: usize = 2;
#[cfg(unix)]
const CAUSE_TERM: usize = 3;
#[cfg(unix)]
const CAUSE_HUP: usize = 4;

/// A request to stop, raised by SIGINT / SIGTERM / SIGHUP
/// ([`StopSignal::on_termination`]) or by hand ([`StopSignal::raise`]). Cheap to clone;
/// clones share the flag. Once raised it stays raised.
#[derive(Debug, Clone, Default)]
pub struct StopSignal {
    cause: Arc<AtomicUsize>,
    first: Arc<AtomicBool>,
}

impl StopSignal {
    /// A signal raised only by [`StopSignal::raise`].
    pub fn new() -> StopSignal {
        StopSignal::default()
    }

    /// A new signal raised by SIGINT, SIGTERM and SIGHUP (Unix). The first such signal
    /// only raises it; a second one ends the process at once (exit status 130). The
    /// handlers stay installed for the life of the process, so a program installs them
    /// once ([`termination`] does). Elsewhere than Unix the signal can only be raised by
    /// hand.
    ///
    /// # Errors
    /// The handlers could not be installed.
    pub fn on_termination() -> std::io::Result<StopSignal> {
        let s = StopSignal::new();
        #[cfg(unix)]
        {
            use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
            for (sig, cause) in [
                (SIGINT, CAUSE_INT),
                (SIGTERM, CAUSE_TERM),
                (SIGHUP, CAUSE_HUP),
            ] {
                // Order matters: the shutdown test runs before the flag is set, so only
                // a second signal finds it set.
                signal_hook::flag::register_conditional_shutdown(sig, 130, Arc::clone(&s.first))?;
                signal_hook::flag::register(sig, Arc::clone(&s.first))?;
                signal_hook::flag::register_usize(sig, Arc::clone(&s.cause), cause)?;
            }
        }
        #[cfg(not(unix))]
        tracing::warn!("no signal handling on this platform: StopSignal::raise only");
        Ok(s)
    }

    /// Raises it by hand (from any thread).
    pub fn raise(&self) {
        self.first.store(true, Ordering::SeqCst);
        let _ = self
            .cause
            .compare_exchange(0, CAUSE_REQUESTED, Ordering::SeqCst, Ordering::SeqCst);
    }

    /// Why it was raised, if it was.
    pub fn raised(&self) -> Option<StopCause> {
        match self.cause.load(Ordering::SeqCst) {
            0 => None,
            #[cfg(unix)]
            CAUSE_INT => Some(StopCause::Interrupt),
            #[cfg(unix)]
            CAUSE_TERM => Some(StopCause::Terminate),
            #[cfg(unix)]
            CAUSE_HUP => Some(StopCause::Hangup),
            _ => Some(StopCause::Requested),
        }
    }

    /// Why this signal or `other` was raised, this one's cause first.
    pub fn raised_or(&self, other: Option<&StopSignal>) -> Option<StopCause> {
        self.raised().or_else(|| other.and_then(StopSignal::raised))
    }
}

/// The process's SIGINT / SIGTERM / SIGHUP signal: installed on the first call
/// ([`StopSignal::on_termination`]), the same signal (a clone of it) on every later one.
/// Every motion a program starts polls it, so one signal stops whatever is moving.
///
/// # Errors
/// The handlers could not be installed (the first call; later calls repeat the error).
pub fn termination() -> Result<StopSignal, std::io::Error> {
    static SIGNAL: OnceLock<Result<StopSignal, (std::io::ErrorKind, String)>> = OnceLock::new();
    match SIGNAL.get_or_init(|| StopSignal::on_termination().map_err(|e| (e.kind(), e.to_string())))
    {
        Ok(s) => Ok(s.clone()),
        Err((kind, message)) => Err(std::io::Error::new(*kind, message.clone())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn raised_by_hand_stays_raised_and_is_shared_by_clones() {
        let s = StopSignal::new();
        let c = s.clone();
        assert_eq!(s.raised(), None);
        c.raise();
        assert_eq!(s.raised(), Some(StopCause::Requested));
        s.raise();
        assert_eq!(c.raised(), Some(StopCause::Requested));
        assert_eq!(
            StopSignal::new().raised_or(Some(&s)),
            Some(StopCause::Requested)
        );
        assert_eq!(StopSignal::new().raised_or(None), None);
    }

    #[cfg(unix)]
    #[test]
    fn sigterm_raises_the_process_signal_once_installed() {
        let a = termination().expect("handlers");
        let b = termination().expect("handlers");
        assert_eq!(a.raised(), None);
        // The first signal only raises the flag (a second would end the process).
        signal_hook::low_level::raise(signal_hook::consts::SIGTERM).expect("raise");
        assert_eq!(b.raised(), Some(StopCause::Terminate));
        assert_eq!(StopCause::Terminate.to_string(), "SIGTERM");
    }
}
