//! The pure half of log download (no files, no clocks): which logs there are, their ids, and
//! which LOG_ENTRY and LOG_DATA messages answer a request. The I/O thread
//! ([`crate::link::io::logs`]) scans the directory, reads the bytes and sends what this module
//! decides.
//!
//! As PX4 (`mavlink_log_handler.cpp`):
//!
//! * logs are `<log-dir>/log/<YYYY-MM-DD>/<HH_MM_SS>.ulg`; a listing is a snapshot taken at
//!   LOG_REQUEST_LIST, with each log's size at that moment (the log being written included), and
//!   LOG_REQUEST_DATA is answered from that snapshot: never a byte past the listed size;
//! * ids are 0-based and contiguous (MAVSDK's `log_files` collects ids `0..num_logs`); PX4
//!   numbers the logs in directory order, here they are sorted oldest first (by the time in
//!   their name, then by path), so id 0 is the oldest and the newest is `num_logs - 1`;
//! * `time_utc` is the UTC time in the log's name (PX4 takes the file's mtime, which for a
//!   log written in place is its end, not its start); a name that does not parse falls back to
//!   the mtime;
//! * an empty list is answered with one LOG_ENTRY of all zeros (the MAVLink spec; PX4's
//!   handler did so before its 2024 rewrite, which sends nothing); MAVSDK and MAVProxy end
//!   their listing on it at once;
//! * LOG_DATA carries 90-byte chunks from the asked offset on, the last one partial; a count
//!   of 0xFFFFFFFF means to the end of the log; an offset at or past the end gets one LOG_DATA
//!   of 0 bytes at that offset (PX4 before its 2024 rewrite; since then it sends nothing);
//! * an unknown id, or a request before any listing, gets the same 0-byte LOG_DATA plus a
//!   STATUSTEXT saying why (PX4 stays silent, so clients wait for their timeout).

use mavlink::dialects::common::{LOG_DATA_DATA, LOG_ENTRY_DATA};
use std::ops::Range;
use std::path::PathBuf;

/// LOG_DATA.data's length: the bytes of one chunk.
pub const LOG_DATA_LEN: usize = 90;
/// The directory under `--log-dir` that holds the date directories.
pub const LOGS_SUBDIR: &str = "log";
/// The extension of a log file.
pub const LOG_EXTENSION: &str = "ulg";
/// LOG_REQUEST_DATA.count that asks for everything to the end of the log.
pub const TO_THE_END: u32 = u32::MAX;
/// LOG_REQUEST_LIST.end that asks for every log up to the last.
pub const LAST_LOG: u16 = u16::MAX;
/// At most this many logs are listed: ids are u16, and 0xFFFF means "the last" in a request.
pub const MAX_LOGS: usize = LAST_LOG as usize;

/// Seconds in a day.
const DAY_S: i64 = 86_400;

/// One log file of a listing.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LogFile {
    pub path: PathBuf,
    /// Bytes at the time of the listing (clamped to u32, LOG_ENTRY.size's type).
    pub size: u32,
    /// Unix time of its start, s.
    pub time_utc: u32,
}

/// The Unix time of a log named `<date>/<file>` (`YYYY-MM-DD`, `HH_MM_SS.ulg`, UTC), or `None`
/// when the names are not PX4's.
pub fn time_from_name(date: &str, file: &str) -> Option<u32> {
    let stem = file.strip_suffix(LOG_EXTENSION)?.strip_suffix('.')?;
    let ymd = fields(date, '-', [4, 2, 2])?;
    let hms = fields(stem, '_', [2, 2, 2])?;
    let (month, day) = (ymd[1], ymd[2]);
    if !(1..=12).contains(&month) || !(1..=31).contains(&day) || hms[0] > 23 || hms[1] > 59 || hms[2] > 60 {
        return None;
    }
    let days = days_from_civil(ymd[0], month, day);
    let t = days * DAY_S + hms[0] * 3600 + hms[1] * 60 + hms[2];
    u32::try_from(t).ok()
}

/// The three numbers of `text` split at `sep`, each of exactly its number of digits.
fn fields(text: &str, sep: char, widths: [usize; 3]) -> Option<[i64; 3]> {
    let mut out = [0i64; 3];
    let mut parts = text.split(sep);
    for (slot, width) in out.iter_mut().zip(widths) {
        let p = parts.next()?;
        if p.len() != width || !p.bytes().all(|b| b.is_ascii_digit()) {
            return None;
        }
        *slot = p.parse().ok()?;
    }
    parts.next().is_none().then_some(out)
}

/// Days since 1970-01-01 of a proleptic Gregorian date (Howard Hinnant's `days_from_civil`).
fn days_from_civil(year: i64, month: i64, day: i64) -> i64 {
    let y = if month <= 2 { year - 1 } else { year };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (month + 9) % 12;
    let doy = (153 * mp + 2) / 5 + day - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// What answers a LOG_REQUEST_DATA.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DataPlan {
    /// Send the bytes `range` of log `id`, in [`LOG_DATA_LEN`] chunks from `range.start`.
    Send { id: u16, range: Range<u32> },
    /// Nothing to send from `ofs` (at or past the end, or a count of 0): one LOG_DATA of 0 bytes.
    End { id: u16, ofs: u32 },
    /// No such log (or no listing yet): a LOG_DATA of 0 bytes and a STATUSTEXT saying `why`.
    Refused { id: u16, ofs: u32, why: String },
}

/// The logs of one LOG_REQUEST_LIST, by id.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Listing {
    logs: Vec<LogFile>,
}

impl Listing {
    /// The listing of `logs` in id order: oldest first (time in the name, then path), at most
    /// [`MAX_LOGS`] (the newest are kept).
    pub fn new(mut logs: Vec<LogFile>) -> Self {
        logs.sort_by(|a, b| (a.time_utc, &a.path).cmp(&(b.time_utc, &b.path)));
        if logs.len() > MAX_LOGS {
            logs.drain(..logs.len() - MAX_LOGS);
        }
        Self { logs }
    }

    pub fn len(&self) -> usize {
        self.logs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.logs.is_empty()
    }

    /// The log of `id`.
    pub fn get(&self, id: u16) -> Option<&LogFile> {
        self.logs.get(usize::from(id))
    }

    /// The number of logs as LOG_ENTRY.num_logs says it.
    fn count(&self) -> u16 {
        self.logs.len() as u16
    }

    /// The LOG_ENTRY messages answering LOG_REQUEST_LIST(`start`, `end`): ids `start..=end`,
    /// both clamped to the last log (a range past the end still gets the last entry, as PX4
    /// clamped it before its 2024 rewrite), or the one all-zero entry of an empty list.
    pub fn entries(&self, start: u16, end: u16) -> Vec<LOG_ENTRY_DATA> {
        let Some(last) = self.count().checked_sub(1) else {
            return vec![LOG_ENTRY_DATA { time_utc: 0, size: 0, id: 0, num_logs: 0, last_log_num: 0 }];
        };
        let first = start.min(last);
        let until = end.min(last).max(first);
        (first..=until)
            .map(|id| {
                let log = &self.logs[usize::from(id)];
                LOG_ENTRY_DATA {
                    time_utc: log.time_utc,
                    size: log.size,
                    id,
                    num_logs: self.count(),
                    last_log_num: last,
                }
            })
            .collect()
    }

    /// What answers LOG_REQUEST_DATA(`id`, `ofs`, `count`): never a byte past the listed size.
    pub fn plan(&self, id: u16, ofs: u32, count: u32) -> DataPlan {
        let Some(log) = self.get(id) else {
            let why = match self.len() {
                0 => format!("Log {id}: there are no logs"),
                n => format!("Log {id}: no such log (ids 0-{})", n - 1),
            };
            return DataPlan::Refused { id, ofs, why };
        };
        let end = ofs.saturating_add(count).min(log.size);
        if ofs >= end {
            return DataPlan::End { id, ofs };
        }
        DataPlan::Send { id, range: ofs..end }
    }
}

/// The plan of a LOG_REQUEST_DATA when there is no listing yet (PX4 also needs one first).
pub fn plan_unlisted(id: u16, ofs: u32) -> DataPlan {
    DataPlan::Refused { id, ofs, why: format!("Log {id}: request the log list first") }
}

/// The LOG_DATA messages carrying `bytes`, which start at offset `ofs` of log `id`: full
/// [`LOG_DATA_LEN`] chunks, the last one partial (unused bytes zero).
pub fn chunks(id: u16, ofs: u32, bytes: &[u8]) -> impl Iterator<Item = LOG_DATA_DATA> + '_ {
    bytes.chunks(LOG_DATA_LEN).enumerate().map(move |(i, chunk)| {
        let mut data = [0u8; LOG_DATA_LEN];
        data[..chunk.len()].copy_from_slice(chunk);
        LOG_DATA_DATA { ofs: ofs + (i * LOG_DATA_LEN) as u32, id, count: chunk.len() as u8, data }
    })
}

/// The LOG_DATA of 0 bytes at `ofs`: the end of the log (or a refusal).
pub fn no_data(id: u16, ofs: u32) -> LOG_DATA_DATA {
    LOG_DATA_DATA { ofs, id, count: 0, data: [0; LOG_DATA_LEN] }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn log(name: &str, size: u32) -> LogFile {
        let (date, file) = name.split_once('/').unwrap();
        LogFile { path: PathBuf::from(name), size, time_utc: time_from_name(date, file).unwrap() }
    }

    #[test]
    fn the_time_comes_from_px4_names_in_utc_and_anything_else_is_refused() {
        assert_eq!(time_from_name("1970-01-01", "00_00_00.ulg"), Some(0));
        assert_eq!(time_from_name("2024-01-01", "00_00_00.ulg"), Some(1_704_067_200));
        assert_eq!(time_from_name("2024-02-29", "23_59_59.ulg"), Some(1_709_251_199));
        assert_eq!(time_from_name("2038-01-19", "03_14_07.ulg"), Some(i32::MAX as u32));
        for (date, file) in [
            ("2024-1-01", "00_00_00.ulg"),
            ("2024-01-01", "00_00_00.ulog"),
            ("2024-01-01", "00-00-00.ulg"),
            ("2024-13-01", "00_00_00.ulg"),
            ("2024-01-01", "24_00_00.ulg"),
            ("2024-01-01", "00_00_00_1.ulg"),
            ("sess001", "log001.ulg"),
            ("1969-12-31", "23_59_59.ulg"),
        ] {
            assert_eq!(time_from_name(date, file), None, "{date}/{file}");
        }
    }

    #[test]
    fn logs_are_listed_oldest_first_with_contiguous_ids_from_zero() {
        let l = Listing::new(vec![
            log("2024-03-02/10_00_00.ulg", 30),
            log("2024-03-01/23_59_59.ulg", 10),
            log("2024-03-02/09_00_00.ulg", 20),
        ]);
        let e = l.entries(0, LAST_LOG);
        let ids: Vec<_> = e.iter().map(|e| (e.id, e.size, e.num_logs, e.last_log_num)).collect();
        assert_eq!(ids, [(0, 10, 3, 2), (1, 20, 3, 2), (2, 30, 3, 2)]);
        assert!(e.windows(2).all(|w| w[0].time_utc < w[1].time_utc));
        assert_eq!(l.get(2).unwrap().path, PathBuf::from("2024-03-02/10_00_00.ulg"));
        // A part of the list, and ranges past the end clamped to the last log.
        assert_eq!(l.entries(1, 1).iter().map(|e| e.id).collect::<Vec<_>>(), [1]);
        assert_eq!(l.entries(1, 9).iter().map(|e| e.id).collect::<Vec<_>>(), [1, 2]);
        assert_eq!(l.entries(7, 9).iter().map(|e| e.id).collect::<Vec<_>>(), [2]);
        assert_eq!(l.entries(2, 0).iter().map(|e| e.id).collect::<Vec<_>>(), [2]);
    }

    #[test]
    fn an_empty_list_is_one_entry_of_zeros() {
        let e = Listing::default().entries(0, LAST_LOG);
        assert_eq!(e, [LOG_ENTRY_DATA { time_utc: 0, size: 0, id: 0, num_logs: 0, last_log_num: 0 }]);
    }

    #[test]
    fn at_most_the_newest_max_logs_are_listed() {
        let logs = (0..MAX_LOGS as u32 + 5).map(|i| LogFile { path: PathBuf::new(), size: i, time_utc: i }).collect();
        let l = Listing::new(logs);
        assert_eq!(l.len(), MAX_LOGS);
        assert_eq!(l.get(0).unwrap().time_utc, 5);
        assert_eq!(l.entries(0, LAST_LOG).len(), MAX_LOGS);
        assert_eq!(l.entries(0, LAST_LOG).last().unwrap().id, LAST_LOG - 1);
    }

    #[test]
    fn data_requests_are_kept_inside_the_listed_size() {
        let l = Listing::new(vec![log("2024-03-01/10_00_00.ulg", 1000)]);
        assert_eq!(l.plan(0, 0, TO_THE_END), DataPlan::Send { id: 0, range: 0..1000 });
        assert_eq!(l.plan(0, 900, 90), DataPlan::Send { id: 0, range: 900..990 });
        assert_eq!(l.plan(0, 990, 90), DataPlan::Send { id: 0, range: 990..1000 });
        assert_eq!(l.plan(0, 999, TO_THE_END), DataPlan::Send { id: 0, range: 999..1000 });
        assert_eq!(l.plan(0, 1000, 90), DataPlan::End { id: 0, ofs: 1000 });
        assert_eq!(l.plan(0, u32::MAX, TO_THE_END), DataPlan::End { id: 0, ofs: u32::MAX });
        assert_eq!(l.plan(0, 10, 0), DataPlan::End { id: 0, ofs: 10 });
        let DataPlan::Refused { id: 1, ofs: 5, why } = l.plan(1, 5, 90) else { panic!("{:?}", l.plan(1, 5, 90)) };
        assert!(why.contains("no such log (ids 0-0)"), "{why}");
        let DataPlan::Refused { why, .. } = Listing::default().plan(0, 0, 90) else { panic!() };
        assert!(why.contains("no logs"), "{why}");
        assert!(matches!(plan_unlisted(0, 0), DataPlan::Refused { .. }));
    }

    #[test]
    fn bytes_are_cut_into_chunks_of_ninety_with_a_partial_last_one() {
        let bytes: Vec<u8> = (0..=255u8).cycle().take(200).collect();
        let c: Vec<_> = chunks(4, 1000, &bytes).collect();
        assert_eq!(
            c.iter().map(|d| (d.id, d.ofs, d.count)).collect::<Vec<_>>(),
            [(4, 1000, 90), (4, 1090, 90), (4, 1180, 20)]
        );
        let back: Vec<u8> = c.iter().flat_map(|d| d.data[..usize::from(d.count)].to_vec()).collect();
        assert_eq!(back, bytes);
        assert!(c[2].data[20..].iter().all(|&b| b == 0));
        assert_eq!(chunks(0, 0, &[]).count(), 0);
        assert_eq!(chunks(0, 0, &[7; 90]).count(), 1);
        assert_eq!(no_data(3, 77), LOG_DATA_DATA { ofs: 77, id: 3, count: 0, data: [0; LOG_DATA_LEN] });
    }
}
