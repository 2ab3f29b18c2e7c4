//! How many bytes this process may still allocate. `MemAvailable` alone
//! ignores `RLIMIT_AS` and the cgroup's `memory.max`, and a process under
//! either aborts on allocation instead of refusing the job (issue 10). The
//! parsers take the files' text so that tests can feed them samples.

use std::fs;
use std::path::{Path, PathBuf};

/// One bound on what may still be allocated, and where it comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Bound {
    pub bytes: u64,
    pub source: &'static str,
}

/// Bytes this process may still allocate: the least of MemAvailable, the
/// address-space limit less the address space in use, and what the
/// cgroup (v2 `memory.max`, v1 `memory.limit_in_bytes`) leaves; `None`
/// where none of them is known.
// The number alone, for a caller that sizes its own batches (the streaming
// pipeline); `check` also names the bound.
#[allow(dead_code)]
pub fn memory_limit() -> Option<u64> {
    tightest().map(|b| b.bytes)
}

/// The tightest of the known bounds.
pub fn tightest() -> Option<Bound> {
    bounds().into_iter().min_by_key(|b| b.bytes)
}

/// Every bound this system tells, read afresh (they change as we allocate).
pub fn bounds() -> Vec<Bound> {
    let read = |p: &Path| fs::read_to_string(p).ok();
    let mut out = Vec::new();
    if let Some(bytes) = read(Path::new("/proc/meminfo")).as_deref().and_then(mem_available) {
        out.push(Bound { bytes, source: "MemAvailable in /proc/meminfo" });
    }
    if let Some(bytes) = address_space_left() {
        out.push(Bound { bytes, source: "the address-space limit (RLIMIT_AS, ulimit -v) less what is mapped" });
    }
    let cgroup = read(Path::new("/proc/self/cgroup")).unwrap_or_default();
    // The cgroups' usage counts the page cache, which the kernel reclaims
    // before it fails an allocation: its inactive part (memory.stat's
    // inactive_file) is not counted as used. (Counted, an earlier run's
    // output still in the cache refused the next job.)
    let reclaimable = |d: &Path, field: &str| read(&d.join("memory.stat")).as_deref().and_then(|t| stat_field(t, field)).unwrap_or(0);
    if let Some(bytes) = cgroup_v2_dirs(&cgroup).into_iter().filter_map(|d| cgroup_v2_left(&read(&d.join("memory.max"))?, &read(&d.join("memory.current"))?, reclaimable(&d, "inactive_file"))).min() {
        out.push(Bound { bytes, source: "the cgroup's memory.max less memory.current, its inactive page cache not counted" });
    }
    if let Some(bytes) = cgroup_v1_dirs(&cgroup)
        .into_iter()
        .filter_map(|d| cgroup_v1_left(&read(&d.join("memory.limit_in_bytes"))?, &read(&d.join("memory.usage_in_bytes"))?, reclaimable(&d, "total_inactive_file")))
        .min()
    {
        out.push(Bound { bytes, source: "the cgroup's memory.limit_in_bytes less memory.usage_in_bytes, its inactive page cache not counted" });
    }
    out
}

/// Refuses a job that needs more than the tightest bound, naming both.
pub fn check(need_bytes: u64, what: &str) -> Result<(), String> {
    match tightest() {
        Some(b) if need_bytes > b.bytes => Err(refusal(need_bytes, what, b)),
        _ => Ok(()),
    }
}

fn refusal(need_bytes: u64, what: &str, b: Bound) -> String {
    format!("{what} need {}, but this process may allocate only {} more ({})", size(need_bytes), size(b.bytes), b.source)
}

/// Bytes in the unit a person reads, with the exact count.
pub fn size(bytes: u64) -> String {
    let gib = bytes as f64 / (1u64 << 30) as f64;
    if gib >= 1.0 {
        format!("{gib:.2} GiB ({bytes} bytes)")
    } else {
        format!("{:.1} MiB ({bytes} bytes)", bytes as f64 / (1u64 << 20) as f64)
    }
}

/// A `Name:  N kB` line of /proc/meminfo or /proc/self/status, in bytes.
fn kib_field(text: &str, name: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.split(':').next() == Some(name))?;
    let mut fields = line.split(':').nth(1)?.split_whitespace();
    let n: u64 = fields.next()?.parse().ok()?;
    match fields.next() {
        Some("kB") => n.checked_mul(1024),
        None => Some(n),
        Some(_) => None,
    }
}

/// `MemAvailable` of /proc/meminfo.
pub fn mem_available(meminfo: &str) -> Option<u64> {
    kib_field(meminfo, "MemAvailable")
}

/// `VmSize` (the address space mapped) of /proc/self/status.
pub fn vm_size(status: &str) -> Option<u64> {
    kib_field(status, "VmSize")
}

/// The address-space limit (RLIMIT_AS) less the address space mapped now,
/// read afresh; `None` without a limit. (Without the current size the
/// limit itself is the best bound.)
pub fn address_space_left() -> Option<u64> {
    let limit = address_space_limit(&fs::read_to_string("/proc/self/limits").ok()?)?;
    let used = fs::read_to_string("/proc/self/status").ok().as_deref().and_then(vm_size).unwrap_or(0);
    Some(limit.saturating_sub(used))
}

/// The soft limit of "Max address space" in /proc/self/limits; `None` when
/// unlimited.
pub fn address_space_limit(limits: &str) -> Option<u64> {
    let line = limits.lines().find(|l| l.starts_with("Max address space"))?;
    line["Max address space".len()..].split_whitespace().next()?.parse().ok()
}

/// Address space that `threads` worker threads reserve as they start: each
/// a stack of `stack` bytes with its guard page, plus its signal stack and
/// thread-local storage, for which 64 KiB is a generous figure (glibc's
/// signal stack is a few pages). Under `ulimit -v` a thread whose signal
/// stack cannot be mapped panics inside std, so this is checked first.
pub fn thread_reservation(threads: u64, stack: u64) -> u64 {
    const PER_THREAD_EXTRA: u64 = 64 << 10;
    threads.saturating_mul(stack.saturating_add(PER_THREAD_EXTRA))
}

/// The cgroup v2 directories of this process, its own first, then each
/// parent (a parent's limit binds its children too).
pub fn cgroup_v2_dirs(cgroup: &str) -> Vec<PathBuf> {
    let Some(rel) = cgroup.lines().find_map(|l| l.strip_prefix("0::")) else { return Vec::new() };
    let root = Path::new("/sys/fs/cgroup");
    let mut dirs = Vec::new();
    let mut p = Path::new(rel.trim());
    loop {
        dirs.push(root.join(p.strip_prefix("/").unwrap_or(p)));
        match p.parent() {
            Some(parent) => p = parent,
            None => break,
        }
    }
    dirs
}

/// A `name value` line of a cgroup's memory.stat.
pub fn stat_field(stat: &str, name: &str) -> Option<u64> {
    stat.lines().find_map(|l| l.strip_prefix(name)?.strip_prefix(' ')?.trim().parse().ok())
}

/// `memory.max − (memory.current − reclaimable)`; `None` for `max` (no limit).
pub fn cgroup_v2_left(max: &str, current: &str, reclaimable: u64) -> Option<u64> {
    let max: u64 = max.trim().parse().ok()?;
    let current: u64 = current.trim().parse().ok()?;
    Some(max.saturating_sub(current.saturating_sub(reclaimable)))
}

/// The cgroup v1 memory controller's directories of this process (the
/// hierarchy's root as well, where a container mounts its own there).
pub fn cgroup_v1_dirs(cgroup: &str) -> Vec<PathBuf> {
    let root = Path::new("/sys/fs/cgroup/memory");
    let rel = cgroup.lines().find_map(|l| {
        let mut parts = l.splitn(3, ':');
        let (_, controllers, path) = (parts.next()?, parts.next()?, parts.next()?);
        controllers.split(',').any(|c| c == "memory").then_some(path)
    });
    match rel {
        Some(rel) if rel.trim() != "/" => vec![root.join(rel.trim().trim_start_matches('/')), root.to_path_buf()],
        Some(_) => vec![root.to_path_buf()],
        None => Vec::new(),
    }
}

/// `memory.limit_in_bytes − (memory.usage_in_bytes − reclaimable)`; v1
/// spells "no limit" as a number near 2⁶³, so anything beyond 2⁶⁰ is none.
pub fn cgroup_v1_left(limit: &str, usage: &str, reclaimable: u64) -> Option<u64> {
    let limit: u64 = limit.trim().parse().ok()?;
    let usage: u64 = usage.trim().parse().ok()?;
    (limit < 1 << 60).then(|| limit.saturating_sub(usage.saturating_sub(reclaimable)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn meminfo_and_status_fields_are_read_in_bytes() {
        let meminfo = "MemTotal:       24576000 kB\nMemFree:         1000000 kB\nMemAvailable:   12000000 kB\nBuffers:  10 kB\n";
        assert_eq!(mem_available(meminfo), Some(12_000_000 * 1024));
        assert_eq!(mem_available("MemTotal: 5 kB\n"), None);
        let status = "Name:\tsplajn\nVmPeak:\t  300000 kB\nVmSize:\t  123456 kB\nVmRSS:\t 2000 kB\n";
        assert_eq!(vm_size(status), Some(123_456 * 1024));
        // VmSizeX must not pass for VmSize.
        assert_eq!(vm_size("VmSizeX:\t 1 kB\n"), None);
    }

    #[test]
    fn address_space_limit_reads_the_soft_limit() {
        let limits = "Limit                     Soft Limit           Hard Limit           Units     \n\
                      Max stack size            8388608              unlimited            bytes     \n\
                      Max address space         4294967296           unlimited            bytes     \n";
        assert_eq!(address_space_limit(limits), Some(4 << 30));
        let unlimited = "Max address space         unlimited            unlimited            bytes     \n";
        assert_eq!(address_space_limit(unlimited), None);
        assert_eq!(address_space_limit(""), None);
    }

    #[test]
    fn cgroup_v2_limit_is_max_less_current_in_each_ancestor() {
        assert_eq!(cgroup_v2_left("2147483648\n", "1073741824\n", 0), Some(1 << 30));
        assert_eq!(cgroup_v2_left("max\n", "1073741824\n", 0), None);
        assert_eq!(cgroup_v2_left("100\n", "200\n", 0), Some(0));
        // The inactive page cache is not counted as used (found by review:
        // an earlier run's output in the cache refused the next job).
        let stat = "anon 1048576\nfile 805306368\nactive_file 268435456\ninactive_file 536870912\n";
        assert_eq!(stat_field(stat, "inactive_file"), Some(1 << 29));
        assert_eq!(stat_field(stat, "file"), Some(805_306_368));
        assert_eq!(stat_field(stat, "active"), None);
        assert_eq!(cgroup_v2_left("1073741824\n", "1073741824\n", 1 << 29), Some(1 << 29));
        assert_eq!(cgroup_v2_left("100\n", "200\n", 1000), Some(100));
        let dirs = cgroup_v2_dirs("0::/user.slice/session-1.scope\n");
        assert_eq!(dirs, [Path::new("/sys/fs/cgroup/user.slice/session-1.scope"), Path::new("/sys/fs/cgroup/user.slice"), Path::new("/sys/fs/cgroup")]);
        assert_eq!(cgroup_v2_dirs("0::/\n"), [Path::new("/sys/fs/cgroup")]);
        assert!(cgroup_v2_dirs("4:memory:/docker/abc\n").is_empty());
    }

    #[test]
    fn cgroup_v1_limit_ignores_the_no_limit_value() {
        assert_eq!(cgroup_v1_left("536870912\n", "268435456\n", 0), Some(1 << 28));
        assert_eq!(cgroup_v1_left("9223372036854771712\n", "268435456\n", 0), None);
        let stat = "cache 183500800\nrss 262144\ninactive_file 1\ntotal_inactive_file 183238656\n";
        assert_eq!(stat_field(stat, "total_inactive_file"), Some(183_238_656));
        assert_eq!(cgroup_v1_left("209715200\n", "192020480\n", 183_238_656), Some(209_715_200 - (192_020_480 - 183_238_656)));
        let dirs = cgroup_v1_dirs("12:pids:/docker/abc\n4:memory:/docker/abc\n0::/\n");
        assert_eq!(dirs, [Path::new("/sys/fs/cgroup/memory/docker/abc"), Path::new("/sys/fs/cgroup/memory")]);
        assert_eq!(cgroup_v1_dirs("4:cpu,memory:/\n"), [Path::new("/sys/fs/cgroup/memory")]);
        assert!(cgroup_v1_dirs("0::/\n").is_empty());
    }

    #[test]
    fn refusal_names_the_size_and_the_limit() {
        let b = Bound { bytes: 1 << 30, source: "the address-space limit (RLIMIT_AS, ulimit -v) less what is mapped" };
        let m = refusal(3 << 30, "the job's 201326592 samples", b);
        assert_eq!(
            m,
            "the job's 201326592 samples need 3.00 GiB (3221225472 bytes), but this process may allocate only 1.00 GiB (1073741824 bytes) more \
             (the address-space limit (RLIMIT_AS, ulimit -v) less what is mapped)"
        );
        assert_eq!(size(5 << 20), "5.0 MiB (5242880 bytes)");
        // Something is always known on Linux, and a job of 1 byte fits.
        if cfg!(target_os = "linux") {
            assert!(memory_limit().is_some());
            check(1, "one byte").unwrap();
            assert!(check(u64::MAX, "everything").unwrap_err().contains("everything need"));
        }
    }
}
