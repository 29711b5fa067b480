//! The standard streams as outputs: stdout written with errors reported (a broken pipe ends the
//! command quietly with 141, any other error is a failure), stderr written without ever failing,
//! and the one fact the Rust runtime would hide: that stdout was closed when `losloc` started.
//!
//! The binary has no Rust `main` (see `src/main.rs`): the runtime would reopen a closed stdout on
//! `/dev/null`, and writes there succeed, so `losloc run >&-` would exit 0 with its summary gone.
//! [`guard_standard_fds`] does what the runtime does (a closed 0, 1 or 2 is reopened on
//! `/dev/null`, so that no file the command opens takes its place) and remembers it, and the
//! outputs refuse a closed stdout before any work.

use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::commands::Failure;

static STDOUT_CLOSED: AtomicBool = AtomicBool::new(false);

/// The exit status of a command ended by a broken pipe: 128 + SIGPIPE, what a shell reports for
/// a process that SIGPIPE ended.
pub const BROKEN_PIPE_STATUS: u8 = 141;

/// Reopens a closed standard descriptor on `/dev/null` (so that files opened later cannot take its
/// number) and records whether stdout was closed; ignores SIGPIPE, so that writing to a closed
/// pipe is an error (`EPIPE`) that the command handles. Call first, before anything opens a file.
#[cfg_attr(test, allow(dead_code))]
pub fn guard_standard_fds() {
    for fd in 0..=2 {
        // SAFETY: fcntl and open on plain integers and a static C string; no memory is shared.
        let closed = unsafe { libc::fcntl(fd, libc::F_GETFD) } == -1
            && std::io::Error::last_os_error().raw_os_error() == Some(libc::EBADF);
        if !closed {
            continue;
        }
        if fd == 1 {
            STDOUT_CLOSED.store(true, Ordering::SeqCst);
        }
        // open returns the lowest free descriptor, which is `fd` (those below it are open).
        // SAFETY: a NUL-terminated string literal.
        unsafe { libc::open(c"/dev/null".as_ptr(), libc::O_RDWR) };
    }
    // SAFETY: setting a signal's disposition to SIG_IGN is async-signal-safe and process-wide.
    unsafe { libc::signal(libc::SIGPIPE, libc::SIG_IGN) };
}

/// Whether stdout was closed when `losloc` started.
pub fn stdout_closed() -> bool {
    STDOUT_CLOSED.load(Ordering::SeqCst)
}

/// The failure of a write to `what` (a flag and path, or `stdout`): a broken pipe is the quiet
/// [`Failure::BrokenPipe`], anything else an error naming it.
pub fn write_failure(what: &str, e: &std::io::Error) -> Failure {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        Failure::BrokenPipe
    } else {
        Failure::Runtime(format!("{what}: cannot write: {e}"))
    }
}

/// Writes `bytes` to stdout and flushes them.
pub fn to_stdout(bytes: &[u8]) -> Result<(), Failure> {
    if stdout_closed() {
        return Err(Failure::Runtime(
            "stdout: closed: the output has nowhere to go (give -o FILE)".into(),
        ));
    }
    let mut out = std::io::stdout().lock();
    out.write_all(bytes)
        .and_then(|()| out.flush())
        .map_err(|e| write_failure("stdout", &e))
}

/// Writes `text` to stderr; a failure to write there is not reported (there is nowhere to).
pub fn to_stderr(text: &str) {
    let mut err = std::io::stderr().lock();
    let _ = err.write_all(text.as_bytes()).and_then(|()| err.flush());
}

/// `eprintln!` that cannot panic.
macro_rules! note {
    ($($arg:tt)*) => {
        $crate::stdio::to_stderr(&format!("{}\n", format_args!($($arg)*)))
    };
}
pub(crate) use note;
