//! Output files that are either complete or absent, whatever ends the
//! process: the rules of the command's `-o` (and of the Python package's
//! `write_bin` and `write_hair`), in [`write_path`].
//!
//! On Linux the file is written as an unnamed `O_TMPFILE` in the
//! destination's directory: if the process dies, even by SIGKILL or an
//! abort, the kernel frees it and nothing is left. On success it is linked
//! to a temp name (`linkat` through `/proc/self/fd/N`) and renamed over the
//! destination, so an existing output is replaced atomically and never
//! damaged. Where `O_TMPFILE` is not supported (some filesystems, other
//! systems) a named temp file `.NAME.splajn-PID-N.tmp` is used instead (`N`
//! counts the process's writes, so that two threads writing one path never
//! share one); it is removed on every error and, in a process that asked
//! for it ([`remove_temps_on_signal`]: the command), on SIGINT, SIGTERM,
//! SIGHUP and SIGQUIT (those not ignored from the start, as `nohup` ignores
//! SIGHUP), and stale ones of dead processes are removed by the next write
//! of the same output.
//!
//! What is at the destination decides how it is written:
//! - a symbolic link: the file it points to is replaced, and the link stays;
//! - an existing file: replaced by one with its permissions (and, where
//!   the process may, its owner and group); its other hard links keep the
//!   old contents, as with any replacement by rename. One this process
//!   may not write (read-only) is an error before any work, as the
//!   shell's `>` would be, not replaced;
//! - a device, named pipe or socket (`-o /dev/null`, a FIFO), or one of
//!   the process's descriptors (`/dev/stdout`, `/dev/fd/N`): written into
//!   as a stream, not replaced, which cannot be atomic;
//! - a directory: an error.

use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// Set (to anything) to skip `O_TMPFILE`, so that the tests can run the
/// named-temp-file path on a filesystem that supports it.
pub const NO_TMPFILE_ENV: &str = "SPLAJN_TEST_NO_O_TMPFILE";

/// A stale temp file is one whose process is dead and that nobody has
/// written for this long (a PID of another PID namespace may look dead).
const STALE_AFTER: std::time::Duration = std::time::Duration::from_secs(10);

/// Why [`write_path`] failed: the error, and whether something may have
/// been written (into a stream, whose reader may have read it); a file is
/// never left in part.
#[derive(Debug)]
pub struct WriteError {
    /// What failed: the system's error, or one that says which rule
    /// refused the path (its kind the closest, `PermissionDenied` for a
    /// read-only file, `IsADirectory` for a directory).
    pub error: io::Error,
    /// Whether the output is a stream (a device, a FIFO, a descriptor)
    /// that may have received a part; false where nothing was written.
    pub streamed: bool,
}

impl std::fmt::Display for WriteError {
    /// The error, and "(nothing was written)" where nothing was.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.streamed {
            write!(f, "{}", self.error)
        } else {
            write!(f, "{} (nothing was written)", self.error)
        }
    }
}

impl std::error::Error for WriteError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.error)
    }
}

/// Writes with `f` to the file `path` by the module's rules: a file (or
/// the one a link names) replaced whole or not at all, a stream or one of
/// the process's descriptors written into, a directory refused. `f`'s own
/// error fails the write as any other does.
pub fn write_path(path: &Path, f: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> Result<(), WriteError> {
    let nothing = |error: io::Error| WriteError { error, streamed: false };
    // What went into a stream may have been read: no "nothing".
    let streamed = |error: io::Error| WriteError { error, streamed: true };
    if path.as_os_str().is_empty() {
        return Err(nothing(io::Error::new(io::ErrorKind::NotFound, "the path is empty; give a file's name")));
    }
    if let Some(fd) = descriptor(path) {
        return write_descriptor(fd, f).map_err(streamed);
    }
    let target = resolve_links(path).map_err(nothing)?;
    match fs::metadata(&target) {
        Ok(m) if m.is_dir() => Err(nothing(io::Error::new(io::ErrorKind::IsADirectory, "is a directory; give the name of a file in it"))),
        Ok(m) if !m.is_file() => write_stream(&target, f).map_err(streamed),
        // A file, or none yet.
        existing => {
            refuse_unreplaceable(&target).map_err(nothing)?;
            write_file(&target, existing.ok().as_ref(), f).map_err(nothing)
        }
    }
}

/// An error when this process may not write the existing file `path`:
/// the rename would replace a file its owner made read-only, where the
/// shell's `>` refuses. Tested by opening it for writing (without
/// truncating: nothing changes), before any work is done.
fn refuse_unwritable(path: &Path) -> io::Result<()> {
    match fs::OpenOptions::new().write(true).open(path) {
        Err(e) if e.kind() == io::ErrorKind::PermissionDenied => Err(io::Error::new(e.kind(), format!("{e}: the file may not be written (read-only?), so it is not replaced"))),
        // A read-only mount fails the rename only after the work.
        Err(e) if e.kind() == io::ErrorKind::ReadOnlyFilesystem => Err(io::Error::new(e.kind(), format!("{e}: the file's filesystem is mounted read-only, so it is not replaced"))),
        // Any other failure is the write's own to report.
        _ => Ok(()),
    }
}

/// An error when the file `path` (a regular file, or none yet) could not
/// be put in place once written, found before any work: the file itself
/// may not be written (tested by opening it for writing, without
/// truncating it); its directory may not be
/// written, where the new file is made beside it and renamed over it (the
/// shell's `>` may still write an existing file there, in place); or the
/// directory is sticky (`/tmp`) and the file another user's, which only
/// its owner or the directory's may replace. Each was found only at the
/// final rename, after the whole job (found by review).
pub fn refuse_unreplaceable(path: &Path) -> io::Result<()> {
    let existing = fs::metadata(path).ok().filter(|m| m.is_file());
    if existing.is_some() {
        refuse_unwritable(path)?;
    }
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStrExt;
        use std::os::unix::fs::MetadataExt;
        let dir = directory_of(path);
        let name = std::ffi::CString::new(dir.as_os_str().as_bytes()).map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "a NUL byte in the path"))?;
        // SAFETY: a NUL-terminated path; AT_EACCESS checks as the effective user.
        if unsafe { libc::faccessat(libc::AT_FDCWD, name.as_ptr(), libc::W_OK | libc::X_OK, libc::AT_EACCESS) } != 0 {
            let e = io::Error::last_os_error();
            if e.kind() == io::ErrorKind::NotFound {
                return Err(io::Error::new(e.kind(), format!("{e}: there is no directory {} to write it in", dir.display())));
            }
            let why = match e.kind() {
                io::ErrorKind::ReadOnlyFilesystem => "is on a filesystem mounted read-only",
                _ => "may not be written",
            };
            return Err(io::Error::new(e.kind(), format!("{e}: the directory {} {why}, and the file is written beside its name and renamed into place; write it elsewhere", dir.display())));
        }
        // SAFETY: geteuid has no preconditions.
        let me = unsafe { libc::geteuid() };
        if let (Some(file), Ok(d)) = (existing, fs::metadata(dir)) {
            let sticky = d.mode() & libc::S_ISVTX != 0;
            if sticky && me != 0 && file.uid() != me && d.uid() != me {
                return Err(io::Error::new(io::ErrorKind::PermissionDenied, format!("the directory {} is sticky (as /tmp is) and the file is another user's, so it may not be replaced", dir.display())));
            }
        }
    }
    Ok(())
}

/// The most bytes a new file at `path` can take, and what sets it: the
/// free space of its filesystem (`f_bavail`; `f_bfree`, with the blocks
/// the filesystem reserves, for a process that may fill them), or the
/// process's file-size limit (`ulimit -f`), whichever is less. `None`
/// where neither is known or the path is a stream (a device, a FIFO). An
/// existing file is not counted as room: the new one is written beside
/// it and replaces it only when whole.
pub fn room(path: &Path) -> Option<(u64, &'static str)> {
    let target = resolve_links(path).ok()?;
    if fs::metadata(&target).is_ok_and(|m| !m.is_file()) {
        return None;
    }
    let free = free_space(directory_of(&target)).map(|b| (b, "its filesystem's free space"));
    let limit = file_size_limit().map(|b| (b, "the file-size limit (ulimit -f)"));
    match (free, limit) {
        (Some(f), Some(l)) => Some(if l.0 < f.0 { l } else { f }),
        (f, l) => f.or(l),
    }
}

#[cfg(unix)]
fn free_space(dir: &Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let dir = if dir.as_os_str().is_empty() { Path::new(".") } else { dir };
    let name = std::ffi::CString::new(dir.as_os_str().as_bytes()).ok()?;
    let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
    // SAFETY: a NUL-terminated path and a buffer of the right type.
    if unsafe { libc::statvfs(name.as_ptr(), &mut st) } != 0 {
        return None;
    }
    let blocks = if may_fill_reserved_blocks() { st.f_bfree } else { st.f_bavail };
    Some((blocks as u64).saturating_mul(st.f_frsize as u64))
}

/// Whether this process may fill the blocks a filesystem reserves (ext4's
/// `-m`): on Linux, one with `CAP_SYS_RESOURCE` in its effective set. Root
/// without it (a container's, by default) may not, unless the mount's
/// `resuid` is root's, which statvfs does not tell: then its reserve is
/// not counted, and a job that would fit only there is refused. (Taking
/// root's room as `f_bfree` let a container's root run a job that filled
/// the disk and failed at the end, found by review.) Elsewhere: root.
#[cfg(unix)]
fn may_fill_reserved_blocks() -> bool {
    const CAP_SYS_RESOURCE: u32 = 24;
    if cfg!(target_os = "linux") {
        let status = fs::read_to_string("/proc/self/status").unwrap_or_default();
        let effective = status.lines().find_map(|l| l.strip_prefix("CapEff:")).and_then(|h| u64::from_str_radix(h.trim(), 16).ok());
        return effective.is_some_and(|caps| caps & (1 << CAP_SYS_RESOURCE) != 0);
    }
    // SAFETY: geteuid has no preconditions.
    unsafe { libc::geteuid() == 0 }
}

#[cfg(not(unix))]
fn free_space(_: &Path) -> Option<u64> {
    None
}

#[cfg(unix)]
fn file_size_limit() -> Option<u64> {
    let mut r = libc::rlimit { rlim_cur: 0, rlim_max: 0 };
    // SAFETY: a buffer of the right type.
    if unsafe { libc::getrlimit(libc::RLIMIT_FSIZE, &mut r) } != 0 || r.rlim_cur == libc::RLIM_INFINITY {
        return None;
    }
    // `rlim_t` is u64 on Linux, narrower on some other systems.
    #[allow(clippy::unnecessary_cast)]
    Some(r.rlim_cur as u64)
}

#[cfg(not(unix))]
fn file_size_limit() -> Option<u64> {
    None
}

/// The descriptor of this process that `path` names (`/dev/stdout`,
/// `/dev/stderr`, `/dev/fd/N`, `/proc/self/fd/N`): an output written into
/// as the descriptor it is. Its link shows the file behind it, which a
/// rename would replace (losing what a shell's `>>` had there), or a pipe,
/// which is no file at all.
pub fn descriptor(path: &Path) -> Option<i32> {
    if !cfg!(unix) {
        return None;
    }
    let s = path.to_str()?;
    match s {
        "/dev/stdout" => return Some(1),
        "/dev/stderr" => return Some(2),
        _ => {}
    }
    let own = format!("/proc/{}/fd/", std::process::id());
    let n = s.strip_prefix("/dev/fd/").or_else(|| s.strip_prefix("/proc/self/fd/")).or_else(|| s.strip_prefix(own.as_str()))?;
    n.parse().ok().filter(|&fd: &i32| fd >= 0)
}

/// Writes into the open descriptor `fd` (not stdout) as a stream.
#[cfg(unix)]
fn write_descriptor(fd: i32, f: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> io::Result<()> {
    use std::os::fd::FromRawFd;
    // SAFETY: F_GETFD only asks whether the descriptor is open.
    if unsafe { libc::fcntl(fd, libc::F_GETFD) } < 0 {
        return Err(io::Error::other(format!("descriptor {fd} is not open")));
    }
    // SAFETY: the descriptor is open; ManuallyDrop leaves it open for its owner.
    let file = std::mem::ManuallyDrop::new(unsafe { File::from_raw_fd(fd) });
    let mut w = BufWriter::with_capacity(1 << 20, &*file);
    f(&mut w)?;
    w.flush()
}

#[cfg(not(unix))]
fn write_descriptor(_: i32, _: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> io::Result<()> {
    Err(io::Error::other("descriptors are written only on Unix"))
}

/// The directory `path` is in (`.` for a bare file name).
pub fn directory_of(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// Links at most this deep are followed (the kernel's own limit).
const MAX_LINKS: usize = 40;

/// `path` with its symbolic links followed, to the file they name, which
/// need not exist (a dangling link's target is created).
pub fn resolve_links(path: &Path) -> io::Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..MAX_LINKS {
        match fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let to = fs::read_link(&p)?;
                p = match p.parent() {
                    Some(dir) if to.is_relative() => dir.join(to),
                    _ => to,
                };
            }
            _ => return Ok(p),
        }
    }
    Err(io::Error::other("too many levels of symbolic links"))
}

/// Writes into a device, named pipe or socket as it is.
fn write_stream(path: &Path, f: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> io::Result<()> {
    let mut w = BufWriter::with_capacity(1 << 20, fs::OpenOptions::new().write(true).open(path)?);
    f(&mut w)?;
    w.flush()
}

/// Whether `a` and `b` name the same file: the same device and inode
/// where both exist, else the same path once links and `..` are resolved.
pub fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(x), Ok(y)) = (fs::metadata(a), fs::metadata(b)) {
            return x.dev() == y.dev() && x.ino() == y.ino();
        }
    }
    let full = |p: &Path| -> Option<PathBuf> {
        let p = resolve_links(p).ok()?;
        Some(fs::canonicalize(directory_of(&p)).ok()?.join(p.file_name()?))
    };
    matches!((full(a), full(b)), (Some(x), Some(y)) if x == y)
}

/// Gives the file about to replace an existing one that file's
/// permissions, owner and group: best effort, since only some processes
/// may give a file away (the permissions alone still apply then).
fn keep_attributes(file: &File, existing: Option<&fs::Metadata>) -> io::Result<()> {
    let Some(m) = existing else { return Ok(()) };
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        let _ = std::os::unix::fs::fchown(file, Some(m.uid()), Some(m.gid()));
    }
    file.set_permissions(m.permissions())
}

/// Replaces the regular file `path` (none, or `existing`) atomically.
fn write_file(path: &Path, existing: Option<&fs::Metadata>, f: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> io::Result<()> {
    let dir = directory_of(path);
    remove_stale_temps(path);
    #[cfg(target_os = "linux")]
    if std::env::var_os(NO_TMPFILE_ENV).is_none() {
        if let Ok(file) = tmpfile::open(dir) {
            return tmpfile::write(file, path, existing, f);
        }
    }
    write_named(path, existing, |w| f(w))
}

/// The named-temp-file path: written beside the destination, renamed into
/// place on success, removed on error or signal.
fn write_named(path: &Path, existing: Option<&fs::Metadata>, f: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> io::Result<()> {
    let tmp = temp_path(path);
    let _guard = signals::remove_on_signal(&tmp);
    let result = (|| {
        let file = write_synced(File::create(&tmp)?, f)?;
        keep_attributes(&file, existing)?;
        fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// Writes with `f` into `file` through a buffer and [`Writeback`], then
/// syncs it: the file, whole on disk, for the caller to name.
fn write_synced(file: File, f: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> io::Result<File> {
    let mut w = BufWriter::with_capacity(1 << 20, Writeback::new(file));
    f(&mut w)?;
    let file = w.into_inner().map_err(|e| e.into_error())?.into_inner();
    file.sync_all()?;
    Ok(file)
}

/// A file's bytes go to disk once written: the kernel is asked to start
/// writing back each `WRITEBACK_WINDOW` as soon as it is in the page
/// cache, so that the disk works while the samples are encoded and the
/// final fsync waits for the last window only. Without it, a machine with
/// memory to spare keeps the whole output dirty until that fsync: a
/// 1.3 GB CSV spent a quarter of its run waiting on it.
pub struct Writeback {
    file: File,
    written: u64,
    started: u64,
}

/// Bytes between two write-back requests: large enough that the requests
/// cost nothing, small against the outputs that gain.
const WRITEBACK_WINDOW: u64 = 16 << 20;

impl Writeback {
    /// Writes to `file` from its current end (a new file: offset 0).
    pub fn new(file: File) -> Self {
        Writeback { file, written: 0, started: 0 }
    }

    /// The file, all written; its sync is the caller's.
    pub fn into_inner(self) -> File {
        self.file
    }

    /// Asks for the write-back of the bytes since the last request. Only
    /// advice: an error here shows in the final fsync, which is checked.
    fn start_writeback(&mut self) {
        #[cfg(target_os = "linux")]
        {
            use std::os::unix::io::AsRawFd;
            let (offset, len) = (self.started as libc::off64_t, (self.written - self.started) as libc::off64_t);
            // SAFETY: the call only reads its integer arguments; the
            // descriptor is this open file's.
            unsafe { libc::sync_file_range(self.file.as_raw_fd(), offset, len, libc::SYNC_FILE_RANGE_WRITE) };
        }
        self.started = self.written;
    }
}

impl Write for Writeback {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.file.write(buf)?;
        self.written += n as u64;
        if self.written - self.started >= WRITEBACK_WINDOW {
            self.start_writeback();
        }
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.file.flush()
    }
}

/// The part of an output's file name that its temp file's name carries:
/// all of it, or its first bytes where `.NAME.splajn-PID-N.tmp` would pass
/// the 255 bytes a name may have (a valid name of 240 bytes failed its
/// link after the whole job, found by review).
fn temp_stem(name: &str) -> &str {
    // '.', ".splajn-", a PID of up to 10 digits, '-' and a count of up
    // to 20, ".tmp".
    const MAX: usize = 255 - 1 - 8 - 10 - 21 - 4;
    let mut end = name.len().min(MAX);
    while !name.is_char_boundary(end) {
        end -= 1;
    }
    &name[..end]
}

/// A new temp name for `path`, `.NAME.splajn-PID-N.tmp`: `N` counts this
/// process's temp names, so that two threads writing one path (a Python
/// program's) never share one (both wrote one `.NAME.splajn-PID.tmp`, and
/// one's rename found it gone).
fn temp_path(path: &Path) -> PathBuf {
    static NAMES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = NAMES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{}.splajn-{}-{n}.tmp", temp_stem(&name), std::process::id()))
}

/// The PID in a temp file's name `.NAME.splajn-PID-N.tmp` (or
/// `.NAME.splajn-PID.tmp`, as earlier versions named them).
fn temp_pid(file_name: &str) -> Option<u32> {
    let rest = file_name.strip_prefix('.')?.strip_suffix(".tmp")?;
    let (_, id) = rest.rsplit_once(".splajn-")?;
    let pid = match id.split_once('-') {
        Some((pid, n)) if !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()) => pid,
        Some(_) => return None,
        None => id,
    };
    pid.parse().ok()
}

/// Removes the temp files for `path` that dead processes left (SIGKILL or
/// an abort during the named-temp-file path). Only this output's: a PID of
/// another PID namespace (a container writing to shared storage) may look
/// dead while its process writes, and another output's temp file could be
/// such a live one (found by review). Best effort: errors are ignored.
fn remove_stale_temps(path: &Path) {
    let Some(own) = path.file_name().and_then(|n| n.to_str()).map(|n| format!(".{}.splajn-", temp_stem(n))) else { return };
    let Ok(entries) = fs::read_dir(directory_of(path)) else { return };
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(pid) = name.to_str().filter(|n| n.starts_with(&own)).and_then(temp_pid) else { continue };
        let old = e.metadata().ok().and_then(|m| m.modified().ok()).and_then(|t| t.elapsed().ok()).is_some_and(|age| age >= STALE_AFTER);
        if old && pid != std::process::id() && !process_alive(pid) {
            let _ = fs::remove_file(e.path());
        }
    }
}

#[cfg(unix)]
fn process_alive(pid: u32) -> bool {
    let Ok(pid) = libc::pid_t::try_from(pid) else { return true };
    // SAFETY: signal 0 only checks that the process exists.
    let r = unsafe { libc::kill(pid, 0) };
    // EPERM: it exists, someone else's.
    r == 0 || io::Error::last_os_error().raw_os_error() != Some(libc::ESRCH)
}

#[cfg(not(unix))]
fn process_alive(_pid: u32) -> bool {
    true
}

#[cfg(target_os = "linux")]
mod tmpfile {
    use std::ffi::CString;
    use std::fs::{self, File, OpenOptions};
    use std::io::{self, Seek, Write};
    use std::os::unix::ffi::OsStrExt;
    use std::os::unix::fs::OpenOptionsExt;
    use std::os::unix::io::AsRawFd;
    use std::path::Path;

    /// An unnamed file in `dir`; fails where the filesystem or kernel lacks
    /// `O_TMPFILE` (EOPNOTSUPP, EISDIR on old kernels).
    pub fn open(dir: &Path) -> io::Result<File> {
        OpenOptions::new().read(true).write(true).custom_flags(libc::O_TMPFILE).mode(0o666).open(dir)
    }

    pub fn write(file: File, path: &Path, existing: Option<&fs::Metadata>, f: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> io::Result<()> {
        let file = super::write_synced(file, f)?;
        super::keep_attributes(&file, existing)?;
        // The file gets a name only now, and only for the instant before the
        // rename; a signal then removes it, and a SIGKILL leaves a temp file
        // that the next run removes.
        let tmp = super::temp_path(path);
        let _guard = super::signals::remove_on_signal(&tmp);
        let _ = fs::remove_file(&tmp);
        if let Err(e) = link(&file, &tmp) {
            // No /proc, or linkat refused: copy into a named temp file.
            return copy_named(file, path, existing).map_err(|c| io::Error::new(c.kind(), format!("{c} (after linkat failed: {e})")));
        }
        fs::rename(&tmp, path).inspect_err(|_| {
            let _ = fs::remove_file(&tmp);
        })
    }

    fn link(file: &File, to: &Path) -> io::Result<()> {
        let from = CString::new(format!("/proc/self/fd/{}", file.as_raw_fd())).map_err(io::Error::other)?;
        let to = CString::new(to.as_os_str().as_bytes()).map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "a NUL byte in the path"))?;
        // SAFETY: both are NUL-terminated paths that live across the call.
        let r = unsafe { libc::linkat(libc::AT_FDCWD, from.as_ptr(), libc::AT_FDCWD, to.as_ptr(), libc::AT_SYMLINK_FOLLOW) };
        if r == 0 {
            Ok(())
        } else {
            Err(io::Error::last_os_error())
        }
    }

    fn copy_named(mut file: File, path: &Path, existing: Option<&fs::Metadata>) -> io::Result<()> {
        file.rewind()?;
        super::write_named(path, existing, |w| io::copy(&mut file, w).map(drop))
    }
}

/// Asks that the named temp files of [`write_path`] be removed on SIGINT,
/// SIGTERM, SIGHUP and SIGQUIT, which then end the process by the same
/// signal (a signal ignored from the start stays ignored). For a program
/// those signals end, as the command: the handlers are installed at the
/// first temp file. A host that handles them itself (Python turns SIGINT
/// into `KeyboardInterrupt`, raised once the write returns) leaves this
/// out, and a temp file there is removed when its write fails.
pub fn remove_temps_on_signal() {
    signals::WANTED.store(true, std::sync::atomic::Ordering::Relaxed);
}

/// Removal of named temp files on SIGINT, SIGTERM and SIGHUP, where
/// [`remove_temps_on_signal`] asked for it: a thread waits for them,
/// removes the registered files, and ends the process by the same signal
/// (so the exit status still tells).
mod signals {
    use std::path::{Path, PathBuf};
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::{Mutex, OnceLock};

    static PENDING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

    /// Whether the process asked for the handlers.
    pub static WANTED: AtomicBool = AtomicBool::new(false);

    /// Unregisters its file when dropped.
    pub struct Guard(PathBuf);

    impl Drop for Guard {
        fn drop(&mut self) {
            let mut p = PENDING.lock().unwrap_or_else(|e| e.into_inner());
            if let Some(i) = p.iter().position(|q| *q == self.0) {
                p.swap_remove(i);
            }
        }
    }

    pub fn remove_on_signal(path: &Path) -> Guard {
        if WANTED.load(Ordering::Relaxed) {
            start();
        }
        PENDING.lock().unwrap_or_else(|e| e.into_inner()).push(path.to_path_buf());
        Guard(path.to_path_buf())
    }

    #[cfg(unix)]
    fn start() {
        use signal_hook::consts::{SIGHUP, SIGINT, SIGQUIT, SIGTERM};
        static STARTED: OnceLock<()> = OnceLock::new();
        STARTED.get_or_init(|| {
            // A signal the process was started ignoring (`nohup`, a shell's
            // `trap '' INT`) stays ignored: handling it would make it end
            // the run, which it would not have.
            let ignored = |sig: i32| {
                // SAFETY: with a null new action, sigaction only reads the current one.
                let mut old: libc::sigaction = unsafe { std::mem::zeroed() };
                let read = unsafe { libc::sigaction(sig, std::ptr::null(), &mut old) };
                read == 0 && old.sa_sigaction == libc::SIG_IGN
            };
            let handled: Vec<i32> = [SIGINT, SIGTERM, SIGHUP, SIGQUIT].into_iter().filter(|&s| !ignored(s)).collect();
            // Without handlers the default action still ends the process;
            // only the temp file would stay, as before.
            let Ok(mut signals) = signal_hook::iterator::Signals::new(handled) else { return };
            let _ = std::thread::Builder::new().name("splajn-signals".into()).spawn(move || {
                if let Some(sig) = signals.forever().next() {
                    // Held to the end: no new temp file appears meanwhile.
                    let p = PENDING.lock().unwrap_or_else(|e| e.into_inner());
                    for path in p.iter() {
                        let _ = std::fs::remove_file(path);
                    }
                    let _ = signal_hook::low_level::emulate_default_handler(sig);
                    std::process::exit(128 + sig);
                }
            });
        });
    }

    #[cfg(not(unix))]
    fn start() {}

    #[cfg(test)]
    mod tests {
        #[test]
        fn guard_unregisters() {
            let p = std::path::Path::new("/nonexistent/x.tmp");
            let g = super::remove_on_signal(p);
            assert!(super::PENDING.lock().unwrap().iter().any(|q| q == p));
            drop(g);
            assert!(!super::PENDING.lock().unwrap().iter().any(|q| q == p));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn room_is_the_free_space_or_the_file_size_limit() {
        let (bytes, what) = room(&std::env::temp_dir().join("splajn-room-test")).expect("room is known on Linux");
        assert!(bytes > 0);
        if file_size_limit().is_none() {
            assert_eq!((bytes, what), (free_space(&std::env::temp_dir()).unwrap(), "its filesystem's free space"));
        }
        // A stream has no room to check.
        assert_eq!(room(Path::new("/dev/null")), None);
    }

    #[test]
    fn temp_names_carry_the_pid() {
        assert_eq!(temp_pid(".out.csv.splajn-1234.tmp"), Some(1234));
        assert_eq!(temp_pid(".out.csv.splajn-1234-5.tmp"), Some(1234));
        assert_eq!(temp_pid(".a.splajn-b.splajn-77-0.tmp"), Some(77));
        assert_eq!(temp_pid("out.csv"), None);
        assert_eq!(temp_pid(".out.csv.splajn-x.tmp"), None);
        assert_eq!(temp_pid(".out.csv.splajn-12-.tmp"), None);
        assert_eq!(temp_pid(".out.csv.splajn-12-x.tmp"), None);
        let p = temp_path(Path::new("/d/out.csv"));
        assert_eq!(temp_pid(p.file_name().unwrap().to_str().unwrap()), Some(std::process::id()));
        // Each call its own name.
        assert_ne!(temp_path(Path::new("/d/out.csv")), temp_path(Path::new("/d/out.csv")));
        // A name near the 255-byte limit gives a temp name within it,
        // cut at a character's boundary.
        for name in ["a".repeat(251) + ".csv", "é".repeat(125) + ".csv"] {
            let p = temp_path(&Path::new("/d").join(&name));
            let tmp = p.file_name().unwrap().to_str().unwrap();
            // Within 255 bytes with the longest PID and count too.
            let count = tmp.rsplit_once('-').unwrap().1.trim_end_matches(".tmp").len();
            assert!(tmp.len() + (10 - std::process::id().to_string().len()) + (20 - count) <= 255, "{}", tmp.len());
            assert_eq!(temp_pid(tmp), Some(std::process::id()));
            assert!(tmp.starts_with(&format!(".{}", &name[..name.len().min(200)])));
        }
    }
}
