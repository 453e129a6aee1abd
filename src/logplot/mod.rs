//! `autopilot plot FILE`: figures of one flight, from a ULog file (`.ulg`, the topics of the
//! ULog writer) or from the per-step CSV of `--log`.
//!
//! * [`from_ulog`], [`from_csv`]: the file into [`flight::FlightData`] (ULog: PX4's NED / FRD
//!   frames; CSV: the paper's NWU / FLU),
//! * [`events`]: the moments to mark (every logged STATUSTEXT: faults, mode changes,
//!   failsafes; `vehicle_status` changes; guard trips),
//! * [`figures`]: attitude and rate tracking, rate errors, torques and motor commands, the
//!   adaptive estimates with the true values, position, the path from above, the battery.
//!
//! A figure whose data the log lacks is skipped with a note; a file that is neither a ULog nor
//! a step-log CSV, or is empty, is refused with an error naming it.

pub mod events;
pub mod figures;
pub mod flight;
pub mod from_csv;
pub mod from_ulog;

pub use figures::Report;

use crate::ulog::reader::{ULog, MAGIC};
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

/// The default output directory: `<file without extension>_plots` beside the file.
pub fn default_out_dir(file: &Path) -> PathBuf {
    let stem = file.file_stem().map_or_else(|| "log".into(), |s| s.to_string_lossy().into_owned());
    file.with_file_name(format!("{stem}_plots"))
}

/// Reads `file` and writes its figures into `out`.
pub fn plot_file(file: &Path, out: &Path) -> Result<Report> {
    let bytes = std::fs::read(file).with_context(|| format!("reading {}", file.display()))?;
    let name = file.file_name().map_or_else(|| file.display().to_string(), |n| n.to_string_lossy().into_owned());
    let stem = file.file_stem().map_or_else(|| "log".into(), |s| s.to_string_lossy().into_owned());
    if bytes.is_empty() {
        bail!("{}: the file is empty", file.display());
    }
    let mut notes = Vec::new();
    let data = if bytes.starts_with(&MAGIC[..4]) {
        let log = ULog::read(file)?;
        if log.topics.iter().all(|t| t.is_empty()) {
            bail!("{}: the ULog file holds no data records", file.display());
        }
        if let Some(at) = log.truncated {
            notes.push(format!("{name} is cut short at byte {at}: read up to its last whole message"));
        }
        if !log.warnings.is_empty() {
            notes.push(format!("{name}: {} malformed messages skipped ({})", log.warnings.len(), log.warnings[0]));
        }
        from_ulog::flight_data(&log, &name)
    } else {
        let text = std::str::from_utf8(&bytes).ok().filter(|t| t.starts_with("t,")).with_context(|| {
            format!("{}: neither a ULog file nor a step-log CSV (header `{}`)", file.display(), crate::steplog::HEADER)
        })?;
        from_csv::flight_data(text, &name).with_context(|| format!("{}: a bad step-log CSV", file.display()))?
    };
    let mut report = figures::write_all(&data, out, &stem)?;
    report.notes = notes;
    Ok(report)
}
