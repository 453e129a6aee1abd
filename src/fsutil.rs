//! Atomic file writes: write a temporary file beside the target, flush, fsync, rename.
//!
//! The temporary file is `.{name}.tmp.{pid}.{n}` in the target's directory, `n` counting the
//! writes of this process, created exclusively: two saves of one file at once (the I/O layer
//! runs file work on a thread pool) each have their own, where a shared name let one writer
//! truncate the file the other had just renamed into place (an empty parameter file after a
//! burst of saves). Writes are also serialized within the process. A writer killed between
//! create and rename (kill -9, power loss) leaves its temporary file behind; the target is
//! always either the old or the new complete file. [`remove_stale_temporaries`] clears the
//! leftovers of writers that no longer run (called at start for every file we write).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

/// Numbers the temporary files of this process.
static WRITES: AtomicU64 = AtomicU64::new(0);
/// One atomic write at a time in this process.
static WRITING: Mutex<()> = Mutex::new(());

/// Writes `path` through `fill` so that readers see either the old file or the complete new one.
pub fn write_atomically(
    path: &Path,
    fill: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let n = WRITES.fetch_add(1, Ordering::Relaxed);
    let tmp = dir.join(format!("{}{}.{n}", temporary_prefix(path), std::process::id()));
    // A writer that panicked while holding the lock left no state to protect.
    let _serial = WRITING.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let result = (|| {
        let mut w = BufWriter::new(File::options().write(true).create_new(true).open(&tmp)?);
        fill(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        // Best effort: the temporary file may never have been created, and the error that
        // matters is the one returned.
        #[allow(clippy::let_underscore_must_use)]
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes bytes atomically.
pub fn write_bytes_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomically(path, |w| w.write_all(bytes))
}

/// The temporary files of `path` are this (in its directory) followed by the writer's pid and
/// `.{n}`.
fn temporary_prefix(path: &Path) -> String {
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("out");
    format!(".{name}.tmp.")
}

/// Whether process `pid` exists (kill(2) with signal 0: no signal is sent).
fn process_alive(pid: u32) -> bool {
    let Ok(pid) = libc::pid_t::try_from(pid) else { return false };
    // SAFETY: signal 0 only checks for the process; no memory is touched.
    let r = unsafe { libc::kill(pid, 0) };
    r == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
}

/// Removes the temporary files [`write_atomically`] left beside `path` for writers that no
/// longer run (this process counts as not running: it has written nothing yet when this is
/// called at start). Files of other names, and those of live writers (another instance saving
/// now), are left alone. Returns the files removed; failures to list or remove are skipped.
pub fn remove_stale_temporaries(path: &Path) -> Vec<std::path::PathBuf> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let prefix = temporary_prefix(path);
    let Ok(entries) = std::fs::read_dir(dir) else { return Vec::new() };
    let mut removed = Vec::new();
    for e in entries.flatten() {
        let name = e.file_name();
        let rest = name.to_str().and_then(|n| n.strip_prefix(&prefix));
        // `{pid}.{n}`, or `{pid}` alone as earlier versions named them.
        let Some(pid) = rest.and_then(|r| r.split('.').next()).and_then(|p| p.parse::<u32>().ok()) else {
            continue;
        };
        if (pid == std::process::id() || !process_alive(pid)) && std::fs::remove_file(e.path()).is_ok() {
            removed.push(e.path());
        }
    }
    removed
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stale_temporaries_of_dead_writers_go_and_everything_else_stays() {
        let dir = std::env::temp_dir().join(format!("fsutil-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let target = dir.join("autopilot.params");
        write_bytes_atomically(&target, b"A 1\n").unwrap();
        // pid 0x7fff_fff0 is far above any pid_max: no such process.
        let dead = dir.join(".autopilot.params.tmp.2147483632.3");
        let dead_old_style = dir.join(".autopilot.params.tmp.2147483631");
        // The parent of this test process is alive (cargo's test runner or a shell).
        let live = dir.join(format!(".autopilot.params.tmp.{}", std::os::unix::process::parent_id()));
        let other = dir.join(".mission-0.waypoints.tmp.2147483632");
        let junk = dir.join(".autopilot.params.tmp.notapid");
        for f in [&dead, &dead_old_style, &live, &other, &junk] {
            std::fs::write(f, b"half").unwrap();
        }
        let mut removed = remove_stale_temporaries(&target);
        removed.sort();
        assert_eq!(removed, vec![dead_old_style.clone(), dead.clone()]);
        assert!(!dead.exists() && live.exists() && other.exists() && junk.exists());
        assert_eq!(std::fs::read(&target).unwrap(), b"A 1\n");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn saves_of_one_file_at_once_never_leave_it_empty_or_partial() {
        let dir = std::env::temp_dir().join(format!("fsutil-burst-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let target = dir.join("p.params");
        let threads: Vec<_> = (0..8u8)
            .map(|k| {
                let target = target.clone();
                std::thread::spawn(move || {
                    for _ in 0..20 {
                        write_bytes_atomically(&target, &[b'a' + k; 20_000]).unwrap();
                    }
                })
            })
            .collect();
        for t in threads {
            t.join().unwrap();
        }
        let bytes = std::fs::read(&target).unwrap();
        assert_eq!(bytes.len(), 20_000);
        assert!(bytes.iter().all(|&b| b == bytes[0]));
        let left: Vec<_> = std::fs::read_dir(&dir).unwrap().flatten().filter(|e| e.file_name() != "p.params").collect();
        assert!(left.is_empty(), "{left:?}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
