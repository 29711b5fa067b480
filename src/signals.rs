//! Stopping `losloc` on SIGINT, SIGTERM and SIGHUP: Ctrl-C; Slurm's `scancel`, time limit and
//! preemption (SIGTERM, then SIGKILL after `KillWait`); a closed terminal.
//!
//! The handlers only set two atomics (async-signal-safe, through `signal-hook`): which signal
//! arrived, then the cancel flag that the library's runner reads at each wave of chunks. The
//! command then removes its temporary files (or writes a partial summary) and exits with
//! `128 + signal`, as a shell reports a process killed by that signal: 130, 143, 129. A signal
//! that arrives again while the run winds down changes nothing (the run is already stopping, and
//! a second Ctrl-C must not leave a temporary file behind).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::OnceLock;

use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};

/// The signals that stop a run.
pub const STOPPING: [i32; 3] = [SIGINT, SIGTERM, SIGHUP];

static CANCEL: AtomicBool = AtomicBool::new(false);
static SIGNAL: AtomicUsize = AtomicUsize::new(0);

/// Installs the handlers (once per process) and returns the flag they set.
pub fn install() -> Result<&'static AtomicBool, String> {
    static INSTALLED: OnceLock<Result<(), String>> = OnceLock::new();
    INSTALLED
        .get_or_init(|| {
            for sig in STOPPING {
                // Actions run in the order registered: the signal is recorded before the flag
                // that makes the runner stop, so a stopped run always knows why.
                signal_hook::flag::register_usize(sig, &SIGNAL, sig as usize)
                    .and_then(|_| signal_hook::flag::register(sig, &CANCEL))
                    .map_err(|e| format!("installing the handler of signal {sig}: {e}"))?;
            }
            Ok(())
        })
        .clone()
        .map(|()| &CANCEL)
}

/// The last stopping signal received, if any.
pub fn received() -> Option<i32> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => i32::try_from(s).ok(),
    }
}

/// The exit status of a run stopped by `signal`: `128 + signal`.
pub fn exit_status(signal: i32) -> u8 {
    u8::try_from(128 + signal).unwrap_or(255)
}

/// For work that cannot stop part-way (a sweep, a merge): on the first stopping signal, removes `paths`
/// (temporary files) and exits with `128 + signal`. Runs on its own thread.
pub fn remove_and_exit_on_signal(paths: Vec<PathBuf>) -> Result<(), String> {
    let mut signals = signal_hook::iterator::Signals::new(STOPPING)
        .map_err(|e| format!("installing the signal handlers: {e}"))?;
    std::thread::spawn(move || {
        if let Some(sig) = signals.forever().next() {
            for p in &paths {
                let _ = std::fs::remove_file(p);
            }
            std::process::exit(i32::from(exit_status(sig)));
        }
    });
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exit_status_is_128_plus_the_signal() {
        assert_eq!(exit_status(SIGINT), 130);
        assert_eq!(exit_status(SIGTERM), 143);
        assert_eq!(exit_status(SIGHUP), 129);
    }
}
