//! Where the command's tests write their files: one directory per test
//! binary and process, `splajn-<tag>-<pid>` under the system's temp
//! directory, removed when the binary exits. It stays when a test failed
//! (its files are there to look at) or when `SPLAJN_KEEP_TEST_FILES` is
//! set. Each run of the suites had left about 90 MB behind.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::OnceLock;

static DIR: OnceLock<PathBuf> = OnceLock::new();

/// Set by the panic hook: some test failed.
static FAILED: AtomicBool = AtomicBool::new(false);

/// This binary's directory, made on first use (`tag` names the binary;
/// the first call's is kept).
pub fn dir(tag: &str) -> &'static Path {
    DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("splajn-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            FAILED.store(true, Ordering::Relaxed);
            previous(info);
        }));
        #[cfg(unix)]
        // SAFETY: registers a function without arguments, called once at
        // exit, after the test harness has joined its threads.
        unsafe {
            libc::atexit(remove_at_exit);
        }
        d
    })
}

/// A fresh subdirectory `name` of [`dir`], for a test that looks at all
/// that it leaves.
pub fn fresh(tag: &str, name: &str) -> PathBuf {
    let d = dir(tag).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

extern "C" fn remove_at_exit() {
    if FAILED.load(Ordering::Relaxed) || std::env::var_os("SPLAJN_KEEP_TEST_FILES").is_some() {
        return;
    }
    if let Some(d) = DIR.get() {
        let _ = std::fs::remove_dir_all(d);
    }
}
