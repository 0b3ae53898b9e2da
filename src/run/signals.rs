//! SIGINT/SIGTERM during `run`: the first signal asks the run to stop at the next step boundary,
//! write a checkpoint and exit; a second one (or any signal while no run is active) terminates
//! at once with the default action. A SIGKILL cannot be caught: the atomic writes
//! ([`crate::io::atomic_write`]) keep the previous snapshot and checkpoint intact then.

use std::sync::atomic::{AtomicI32, AtomicUsize, Ordering};
use std::sync::OnceLock;

/// Number of the signal that asked the active run to stop (0 = none).
static STOP: AtomicI32 = AtomicI32::new(0);
/// Number of runs listening (none: signals keep their default action).
static ACTIVE: AtomicUsize = AtomicUsize::new(0);
static INSTALLED: OnceLock<Result<(), String>> = OnceLock::new();

/// The signals a run turns into a checkpoint and a clean exit.
const SIGNALS: [i32; 2] = [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM];

fn install() -> Result<(), String> {
    for sig in SIGNALS {
        let action = move || {
            if ACTIVE.load(Ordering::SeqCst) > 0
                && STOP.compare_exchange(0, sig, Ordering::SeqCst, Ordering::SeqCst).is_ok()
            {
                return;
            }
            let _ = signal_hook::low_level::emulate_default_handler(sig);
        };
        // SAFETY: the action only touches atomics and re-raises with the default disposition,
        // both async-signal-safe.
        unsafe { signal_hook::low_level::register(sig, action) }.map_err(|e| format!("signal {sig}: {e}"))?;
    }
    Ok(())
}

/// Listening for stop signals while alive (a signal stops every run of the process).
pub struct StopSignals(());

impl StopSignals {
    /// Start listening (handlers are installed once per process).
    pub fn listen() -> anyhow::Result<Self> {
        INSTALLED.get_or_init(install).clone().map_err(|e| anyhow::anyhow!("cannot install signal handlers: {e}"))?;
        if ACTIVE.fetch_add(1, Ordering::SeqCst) == 0 {
            STOP.store(0, Ordering::SeqCst);
        }
        Ok(StopSignals(()))
    }

    /// The signal that asked to stop, if any.
    pub fn received(&self) -> Option<i32> {
        Some(STOP.load(Ordering::SeqCst)).filter(|&s| s != 0)
    }
}

impl Drop for StopSignals {
    fn drop(&mut self) {
        ACTIVE.fetch_sub(1, Ordering::SeqCst);
    }
}

/// Conventional name of a signal number.
pub fn name(sig: i32) -> &'static str {
    match sig {
        signal_hook::consts::SIGINT => "SIGINT",
        signal_hook::consts::SIGTERM => "SIGTERM",
        _ => "a signal",
    }
}
