//! The subcommands, and the command's messages on stderr.

pub mod bench;
pub mod eval;
pub mod info;
pub mod memory;
pub mod output_file;
pub mod plot;
pub mod progress;

use std::io::Write;

/// Writes `splajn: MSG` on stderr. A stderr that cannot be written
/// (`2>/dev/full`, a closed terminal) loses the message, never the job:
/// unlike `eprintln!`, this does not panic, and the exit code still tells.
pub fn note(msg: impl std::fmt::Display) {
    let _ = writeln!(std::io::stderr().lock(), "splajn: {msg}");
}

/// Writes `text` to stdout: a closed stdout is an error, a broken pipe a
/// quiet non-zero exit (see [`output_file::write_output`]).
pub fn print(text: &str) -> Result<(), crate::Failure> {
    // (write_output's own message speaks of samples and of -o.)
    if stdout_was_closed() {
        return Err(crate::Failure("stdout is closed, so what this prints would be lost; run it with an open stdout".into()));
    }
    output_file::write_output(None, |w| w.write_all(text.as_bytes()))
}

/// Whether the command started with stdout closed (`splajn eval in.json >&-`).
/// The Rust runtime reopens a closed fd 1 on /dev/null before `main`, so
/// writes would succeed and the samples vanish with exit 0; a constructor
/// that runs before the runtime records how it really was.
pub fn stdout_was_closed() -> bool {
    imp::STDOUT_CLOSED.load(std::sync::atomic::Ordering::Relaxed)
}

#[cfg(target_os = "linux")]
mod imp {
    use std::sync::atomic::{AtomicBool, Ordering};

    pub static STDOUT_CLOSED: AtomicBool = AtomicBool::new(false);

    extern "C" fn record_stdout() {
        // SAFETY: fcntl(F_GETFD) only asks about the descriptor.
        if unsafe { libc::fcntl(1, libc::F_GETFD) } == -1 {
            STDOUT_CLOSED.store(true, Ordering::Relaxed);
        }
    }

    // Runs before main, as std's own argument capture does on glibc.
    #[used]
    #[link_section = ".init_array"]
    static RECORD_STDOUT: extern "C" fn() = record_stdout;
}

#[cfg(not(target_os = "linux"))]
mod imp {
    pub static STDOUT_CLOSED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
}
