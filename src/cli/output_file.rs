//! Output that is either complete or absent: a file is written beside its
//! destination and renamed into place only when everything succeeded.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::Failure;

/// Writes with `f` to `path`, or to stdout when `path` is `None`.
pub fn write_output(path: Option<&Path>, f: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> Result<(), Failure> {
    match path {
        None => {
            let stdout = io::stdout();
            let mut w = BufWriter::with_capacity(1 << 20, stdout.lock());
            f(&mut w).and_then(|()| w.flush()).map_err(|e| Failure(format!("writing to stdout: {e}")))
        }
        Some(path) => {
            let tmp = temp_path(path);
            let result = (|| {
                let file = File::create(&tmp)?;
                let mut w = BufWriter::with_capacity(1 << 20, file);
                f(&mut w)?;
                let file = w.into_inner().map_err(|e| e.into_error())?;
                file.sync_all()?;
                std::fs::rename(&tmp, path)
            })();
            if let Err(e) = result {
                let _ = std::fs::remove_file(&tmp);
                return Err(Failure(format!("{}: {e} (nothing was written)", path.display())));
            }
            Ok(())
        }
    }
}

fn temp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.splajn-{}.tmp", std::process::id()))
}
