//! The command's outputs: stdout, or a file by the rules of
//! [`splajn::io::output_file`] (whole or absent, links followed, streams
//! written into, a read-only file refused), which the Python package's
//! writers share.

use std::io::{self, BufWriter, Write};
use std::path::Path;

pub use splajn::io::output_file::{descriptor, directory_of, refuse_unreplaceable, resolve_links, room, same_file, Writeback};
use splajn::io::output_file::{remove_temps_on_signal, write_path};

use crate::Failure;

/// Writes with `f` to `path`, or to stdout when `path` is `None` or `-`
/// (or names stdout, `/dev/stdout`).
pub fn write_output(path: Option<&Path>, f: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> Result<(), Failure> {
    let Some(path) = path.filter(|p| !is_stdio(p) && descriptor(p) != Some(1)) else { return write_stdout(f) };
    // A temp file is removed when a signal ends the command.
    remove_temps_on_signal();
    write_path(path, f).map_err(|e| {
        // Whoever read a stream has gone (`3>&1 | head`): a quiet non-zero
        // exit, as on stdout.
        if e.streamed && e.error.kind() == io::ErrorKind::BrokenPipe {
            Failure::broken_pipe()
        } else {
            Failure(format!("{}: {e}", path.display()))
        }
    })
}

/// `-`: stdin as the input, stdout as an output.
pub fn is_stdio(path: &Path) -> bool {
    path.as_os_str() == "-"
}

fn write_stdout(f: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> Result<(), Failure> {
    if super::stdout_was_closed() {
        return Err(Failure("stdout is closed, so the samples would be lost; give -o FILE or an open stdout (nothing was written)".into()));
    }
    let stdout = io::stdout();
    let mut w = BufWriter::with_capacity(1 << 20, stdout.lock());
    match f(&mut w).and_then(|()| w.flush()) {
        Ok(()) => Ok(()),
        // Whoever read has gone (`| head`): a quiet non-zero exit.
        Err(e) if e.kind() == io::ErrorKind::BrokenPipe => Err(Failure::broken_pipe()),
        Err(e) => Err(Failure(format!("writing to stdout: {e}"))),
    }
}
