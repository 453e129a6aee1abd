//! Where logs go, as PX4 names them: `<log-dir>/log/<YYYY-MM-DD>/<HH_MM_SS>.ulg`, the UTC wall
//! clock at the log's start; and the retention of `SDLOG_DIRS_MAX`: at most N date
//! directories are kept, the oldest removed when a log starts (0 = keep all).

use std::path::{Path, PathBuf};

/// The directory under `--log-dir` that holds the date directories.
pub const LOG_SUBDIR: &str = "log";
/// The file extension.
pub const EXTENSION: &str = "ulg";

/// A UTC calendar date and time of day.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UtcTime {
    pub year: i64,
    pub month: u32,
    pub day: u32,
    pub hour: u32,
    pub minute: u32,
    pub second: u32,
}

impl UtcTime {
    /// The civil date and time of a Unix time in µs (proleptic Gregorian calendar; H. Hinnant's
    /// `civil_from_days`).
    pub fn from_unix_usec(usec: u64) -> Self {
        let secs = usec / 1_000_000;
        let (days, rem) = ((secs / 86_400) as i64, secs % 86_400);
        let z = days + 719_468;
        let era = z.div_euclid(146_097);
        let doe = z.rem_euclid(146_097);
        let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
        let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
        let mp = (5 * doy + 2) / 153;
        let day = (doy - (153 * mp + 2) / 5 + 1) as u32;
        let month = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
        let year = yoe + era * 400 + i64::from(month <= 2);
        Self { year, month, day, hour: (rem / 3600) as u32, minute: (rem / 60 % 60) as u32, second: (rem % 60) as u32 }
    }

    /// `YYYY-MM-DD`.
    pub fn date_dir(&self) -> String {
        format!("{:04}-{:02}-{:02}", self.year, self.month, self.day)
    }

    /// `HH_MM_SS`.
    pub fn file_stem(&self) -> String {
        format!("{:02}_{:02}_{:02}", self.hour, self.minute, self.second)
    }
}

/// True for a `YYYY-MM-DD` directory name.
pub fn is_date_dir(name: &str) -> bool {
    let b = name.as_bytes();
    b.len() == 10 && b.iter().enumerate().all(|(i, c)| if i == 4 || i == 7 { *c == b'-' } else { c.is_ascii_digit() })
}

/// The date directories under `root`, oldest first (the names sort by date).
pub fn date_dirs(root: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(root) else { return Vec::new() };
    let mut dirs: Vec<PathBuf> = entries
        .flatten()
        .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
        .filter(|e| e.file_name().to_str().is_some_and(is_date_dir))
        .map(|e| e.path())
        .collect();
    dirs.sort();
    dirs
}

/// Removes the oldest date directories under `root` until at most `max` are left, never
/// `keep` (the one the new log goes to); `max` 0 keeps all. Returns what was removed.
pub fn apply_retention(root: &Path, max: usize, keep: &Path) -> Vec<PathBuf> {
    if max == 0 {
        return Vec::new();
    }
    let dirs = date_dirs(root);
    let excess = dirs.len().saturating_sub(max);
    let mut removed = Vec::new();
    for dir in dirs.into_iter().filter(|d| d != keep).take(excess) {
        match std::fs::remove_dir_all(&dir) {
            Ok(()) => removed.push(dir),
            Err(e) => tracing::warn!("ulog: removing the old log directory {}: {e}", dir.display()),
        }
    }
    removed
}

/// Creates the file of a log started at `unix_usec` under `log_dir` (and its date
/// directory), never over an existing one: a second log started in the same second gets
/// `HH_MM_SS_2.ulg`, and so on. Applies the retention first.
pub fn create_log_file(log_dir: &Path, unix_usec: u64, dirs_max: usize) -> std::io::Result<(PathBuf, std::fs::File)> {
    let t = UtcTime::from_unix_usec(unix_usec);
    let root = log_dir.join(LOG_SUBDIR);
    let dir = root.join(t.date_dir());
    std::fs::create_dir_all(&dir)?;
    apply_retention(&root, dirs_max, &dir);
    let stem = t.file_stem();
    for n in 1u32.. {
        let name = if n == 1 { format!("{stem}.{EXTENSION}") } else { format!("{stem}_{n}.{EXTENSION}") };
        let path = dir.join(name);
        match std::fs::OpenOptions::new().write(true).create_new(true).open(&path) {
            Ok(f) => return Ok((path, f)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
            Err(e) => return Err(e),
        }
    }
    unreachable!("u32 names run out")
}

/// The newest `.ulg` under `<log_dir>/log/` modified at or after `since` (by modification
/// time; `None` if there is none).
pub fn newest_log(log_dir: &Path, since: std::time::SystemTime) -> std::io::Result<Option<PathBuf>> {
    let mut newest: Option<(std::time::SystemTime, PathBuf)> = None;
    for dir in date_dirs(&log_dir.join("log")) {
        for entry in std::fs::read_dir(&dir)? {
            let path = entry?.path();
            if path.extension().is_some_and(|e| e == "ulg") {
                let modified = std::fs::metadata(&path)?.modified()?;
                if modified >= since && newest.as_ref().is_none_or(|(m, _)| modified > *m) {
                    newest = Some((modified, path));
                }
            }
        }
    }
    Ok(newest.map(|(_, p)| p))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unix_times_become_utc_dates_and_times() {
        let t = UtcTime::from_unix_usec(0);
        assert_eq!((t.date_dir(), t.file_stem()), ("1970-01-01".into(), "00_00_00".into()));
        // 2024-02-29 23:59:58 UTC (a leap day) = 1709251198.
        let t = UtcTime::from_unix_usec(1_709_251_198_500_000);
        assert_eq!((t.date_dir(), t.file_stem()), ("2024-02-29".into(), "23_59_58".into()));
        // 2000-03-01 00:00:00 = 951868800; 2100-12-31 12:34:56 = 4133939696.
        assert_eq!(UtcTime::from_unix_usec(951_868_800_000_000).date_dir(), "2000-03-01");
        let t = UtcTime::from_unix_usec(4_133_939_696_000_000);
        assert_eq!((t.date_dir(), t.file_stem()), ("2100-12-31".into(), "12_34_56".into()));
    }

    #[test]
    fn retention_keeps_the_newest_date_directories_and_names_never_collide() {
        let root = std::env::temp_dir().join(format!("ulog-files-test-{}", std::process::id()));
        std::fs::remove_dir_all(&root).ok();
        let log = root.join(LOG_SUBDIR);
        for d in ["2024-01-01", "2024-01-02", "2024-01-03", "not-a-date"] {
            std::fs::create_dir_all(log.join(d)).unwrap();
        }
        assert!(is_date_dir("2024-01-01") && !is_date_dir("2024-1-01") && !is_date_dir("2024_01_01"));
        // 2024-01-04 10:00:00 UTC = 1704362400.
        let usec = 1_704_362_400_000_000;
        let (a, _) = create_log_file(&root, usec, 2).unwrap();
        let (b, _) = create_log_file(&root, usec, 2).unwrap();
        assert_eq!(a, log.join("2024-01-04/10_00_00.ulg"));
        assert_eq!(b, log.join("2024-01-04/10_00_00_2.ulg"));
        let left: Vec<_> = date_dirs(&log).iter().map(|d| d.file_name().unwrap().to_owned()).collect();
        assert_eq!(left, ["2024-01-03", "2024-01-04"]);
        assert!(log.join("not-a-date").is_dir());
        // 0 = unlimited.
        std::fs::create_dir_all(log.join("2023-12-31")).unwrap();
        create_log_file(&root, usec, 0).unwrap();
        assert_eq!(date_dirs(&log).len(), 3);
        std::fs::remove_dir_all(&root).unwrap();
    }
}
