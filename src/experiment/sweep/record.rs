//! The files of a sweep directory and their lines.
//!
//! * `runs.jsonl`: one JSON object per run, ascending `index`: `index`, `params` (the
//!   sample: every dimension's value, [`super::sample::Sample`]) and the fields of
//!   `summary.json`'s run record ([`crate::experiment::report::run_record`]) except the
//!   wall-clock ones. Keys are sorted. Everything in it is a function of the spec, so a
//!   sweep run whole and the same sweep run as shards and merged give the same bytes.
//! * `timings.jsonl`: per run `index`, `steps`, `wall_time_s`, `steps_per_second` (these
//!   differ from run to run, hence their own file).
//! * `manifest.json`: [`Manifest`].

use super::sample::Sample;
use super::shard::Shard;
use crate::experiment::report::{run_record, StudyRun};
use crate::fsutil::write_atomically;
use anyhow::{bail, ensure, Context, Result};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Version of the layout of these files.
pub const SCHEMA: u32 = 1;
pub const RUNS_FILE: &str = "runs.jsonl";
pub const TIMINGS_FILE: &str = "timings.jsonl";
pub const MANIFEST_FILE: &str = "manifest.json";
/// The run record's fields that depend on the machine and its load.
const WALL_CLOCK_FIELDS: [&str; 2] = ["wall_time_s", "steps_per_second"];

/// What a sweep directory holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    pub schema: u32,
    /// The spec's `name`.
    pub name: String,
    /// [`super::spec::Spec::hash`] of `spec`.
    pub spec_hash: String,
    /// The spec in canonical form ([`super::spec::Spec::canonical_json`]), as text.
    pub spec: String,
    /// Runs of the whole sweep.
    pub runs_total: usize,
    /// The slice this directory holds; `None`: the whole sweep (run whole or merged).
    pub shard: Option<Shard>,
    /// Runs in this directory's `runs.jsonl`.
    pub runs: usize,
}

/// One run as the lines of `runs.jsonl` and `timings.jsonl` (without their newline).
#[derive(Clone, Debug, PartialEq)]
pub struct RunLines {
    pub index: usize,
    pub run: String,
    pub timing: String,
}

/// The lines of run `index`.
pub fn run_lines(index: usize, sample: &Sample, run: &StudyRun) -> RunLines {
    let Value::Object(mut record) = run_record(run) else { unreachable!("a run record is an object") };
    let mut timing = Map::new();
    timing.insert("index".into(), index.into());
    timing.insert("steps".into(), record.get("steps").cloned().unwrap_or(Value::Null));
    for field in WALL_CLOCK_FIELDS {
        if let Some(v) = record.remove(field) {
            timing.insert(field.into(), v);
        }
    }
    record.insert("index".into(), index.into());
    record.insert("params".into(), serde_json::to_value(sample).expect("a sample serializes"));
    RunLines { index, run: Value::Object(record).to_string(), timing: Value::Object(timing).to_string() }
}

/// Writes `runs.jsonl`, `timings.jsonl` and `manifest.json` under `dir`, each atomically;
/// returns their paths.
pub fn write_dir(dir: &Path, manifest: &Manifest, runs: &[RunLines]) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut files = Vec::new();
    files.push(write_jsonl(&dir.join(RUNS_FILE), runs.iter().map(|r| &r.run))?);
    files.push(write_jsonl(&dir.join(TIMINGS_FILE), runs.iter().map(|r| &r.timing))?);
    let path = dir.join(MANIFEST_FILE);
    crate::fsutil::remove_stale_temporaries(&path);
    let text = serde_json::to_string_pretty(manifest)? + "\n";
    crate::fsutil::write_bytes_atomically(&path, text.as_bytes())
        .with_context(|| format!("writing {}", path.display()))?;
    files.push(path);
    Ok(files)
}

/// Writes one line each atomically; returns the path.
fn write_jsonl<'a>(path: &Path, lines: impl Iterator<Item = &'a String>) -> Result<PathBuf> {
    crate::fsutil::remove_stale_temporaries(path);
    write_atomically(path, |w| lines.into_iter().try_for_each(|l| writeln!(w, "{l}")))
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(path.to_path_buf())
}

/// A sweep directory as read back.
#[derive(Clone, Debug)]
pub struct SweepDir {
    pub path: PathBuf,
    pub manifest: Manifest,
    /// Ascending by index.
    pub runs: Vec<RunLines>,
}

/// Reads and checks a sweep directory: the manifest, and one line per run in both files with
/// the same indices, each of the manifest's shard.
pub fn read_dir(dir: &Path) -> Result<SweepDir> {
    let manifest_path = dir.join(MANIFEST_FILE);
    let text = std::fs::read_to_string(&manifest_path)
        .with_context(|| format!("{}: no readable {MANIFEST_FILE} (not a sweep output directory?)", dir.display()))?;
    let manifest: Manifest =
        serde_json::from_str(&text).with_context(|| format!("{}: malformed", manifest_path.display()))?;
    ensure!(
        manifest.schema == SCHEMA,
        "{}: schema {}, this version reads schema {SCHEMA}",
        manifest_path.display(),
        manifest.schema
    );
    let hash = format!("{:016x}", super::spec::fnv1a64(manifest.spec.as_bytes()));
    ensure!(
        hash == manifest.spec_hash,
        "{}: spec_hash {} does not match its spec (hash {hash}): the manifest was edited",
        manifest_path.display(),
        manifest.spec_hash
    );
    let runs = read_lines(&dir.join(RUNS_FILE))?;
    let timings = read_lines(&dir.join(TIMINGS_FILE))?;
    ensure!(
        runs.len() == manifest.runs,
        "{}: {} runs, its manifest says {} (an unfinished or truncated shard?)",
        dir.join(RUNS_FILE).display(),
        runs.len(),
        manifest.runs
    );
    ensure!(
        runs.iter().map(|r| r.0).eq(timings.iter().map(|t| t.0)),
        "{}: its {RUNS_FILE} and {TIMINGS_FILE} list different runs",
        dir.display()
    );
    for (i, _) in &runs {
        ensure!(
            *i < manifest.runs_total,
            "{}: run index {i} is beyond the sweep's {} runs",
            dir.display(),
            manifest.runs_total
        );
        if let Some(shard) = manifest.shard {
            ensure!(shard.contains(*i), "{}: run index {i} does not belong to shard {shard}", dir.display());
        }
    }
    let runs =
        runs.into_iter().zip(timings).map(|((index, run), (_, timing))| RunLines { index, run, timing }).collect();
    Ok(SweepDir { path: dir.to_path_buf(), manifest, runs })
}

/// The lines of a JSON-lines file with the `index` of each, ascending and unique.
fn read_lines(path: &Path) -> Result<Vec<(usize, String)>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut out: Vec<(usize, String)> = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let v: Value =
            serde_json::from_str(line).with_context(|| format!("{} line {}: not JSON", path.display(), n + 1))?;
        let Some(index) = v.get("index").and_then(Value::as_u64).and_then(|i| usize::try_from(i).ok()) else {
            bail!("{} line {}: no run `index`", path.display(), n + 1);
        };
        if let Some((last, _)) = out.last() {
            ensure!(index > *last, "{} line {}: index {index} after {last} (not ascending)", path.display(), n + 1);
        }
        out.push((index, line.to_string()));
    }
    Ok(out)
}
