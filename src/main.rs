//! The `losloc` command: parse, validate, run, print `Error: ...` and exit non-zero.
//!
//! There is no Rust `main`: the Rust runtime would reopen a closed stdout on `/dev/null` before
//! `main` and so hide it (`losloc run >&-` would exit 0 with its summary gone). The C `main` below
//! does what the runtime does, remembering what it did ([`stdio::guard_standard_fds`]).
#![cfg_attr(not(test), no_main)]

mod cli;
mod commands;
mod progress;
mod signals;
mod stdio;

use clap::Parser;

use commands::Failure;

/// The program, from arguments to exit status.
#[cfg_attr(test, allow(dead_code))]
fn losloc() -> u8 {
    let cli = cli::Cli::parse();
    match commands::run(cli) {
        Ok(code) => code,
        // A reader that went away wants nothing more, not even a message.
        Err(Failure::BrokenPipe) => stdio::BROKEN_PIPE_STATUS,
        Err(e) => {
            stdio::note!("Error: {e}");
            e.exit_code()
        }
    }
}

/// The process's entry point (the C runtime calls it; `std::env::args` works as under a Rust
/// `main`, from the C runtime's start-up).
#[cfg(not(test))]
#[no_mangle]
pub extern "C" fn main(
    _argc: std::ffi::c_int,
    _argv: *const *const std::ffi::c_char,
) -> std::ffi::c_int {
    stdio::guard_standard_fds();
    std::ffi::c_int::from(losloc())
}
