//! `autopilot sweep SPEC.toml`: the closed loop of the paper's study over a distribution of
//! conditions, to compare the laws across them.
//!
//! * [`spec`]: `SPEC.toml` (sampling, the axes and their bounds),
//! * [`sample`]: the samples in index order and the [`crate::experiment::RunSpec`] of each,
//! * [`shard`]: `--shard K/N`, the slice of a cluster task,
//! * [`record`]: `runs.jsonl`, `timings.jsonl`, `manifest.json`,
//! * [`merge`]: `autopilot sweep merge`, shards back into one sweep,
//! * [`aggregate`], [`figures`]: `aggregate.md` and the distributions per law.
//!
//! Every run is a pure function of its sample (the simulation is deterministic and a run
//! shares nothing with another), results are collected in index order whatever the threads
//! do, and the aggregate is computed from the written lines: a sweep run whole and the same
//! sweep run as shards and merged write byte-identical `runs.jsonl`, `aggregate.md`,
//! `manifest.json` and figures.

pub mod aggregate;
pub mod figures;
pub mod merge;
pub mod record;
pub mod sample;
pub mod shard;
pub mod spec;

use self::record::{run_lines, write_dir, Manifest, RunLines, SCHEMA};
use self::sample::Sample;
use self::shard::Shard;
use self::spec::Spec;
use crate::experiment::closed_loop::simulate;
use crate::experiment::report::StudyRun;
use crate::fsutil::write_bytes_atomically;
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::iter::{IntoParallelRefIterator, ParallelIterator};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

/// The aggregate table's file name.
pub const AGGREGATE_FILE: &str = "aggregate.md";
/// The figures' directory.
pub const FIGURES_DIR: &str = "figures";

/// What `autopilot sweep` runs.
#[derive(Clone, Debug)]
pub struct SweepOptions {
    pub spec: PathBuf,
    pub out: PathBuf,
    /// Only this slice (writes runs, timings and manifest; the aggregate comes with the merge).
    pub shard: Option<Shard>,
    /// No progress bar (it is also hidden when stderr is not a terminal).
    pub quiet: bool,
    /// Worker threads (default: rayon's, i.e. `RAYON_NUM_THREADS` or one per CPU).
    pub jobs: Option<usize>,
}

/// What a sweep or a merge wrote.
#[derive(Clone, Debug)]
pub struct SweepOutput {
    pub runs: usize,
    pub diverged: usize,
    pub files: Vec<PathBuf>,
}

/// Runs the sweep (or its shard) and writes its files under `opts.out`.
pub fn run_sweep(opts: &SweepOptions) -> Result<SweepOutput> {
    let spec = Spec::load(&opts.spec)?;
    let samples = sample::samples(&spec)?;
    let total = samples.len();
    let indices: Vec<usize> = match opts.shard {
        Some(s) => s.indices(total).collect(),
        None => (0..total).collect(),
    };
    let bar = progress_bar(indices.len(), opts.quiet);
    let fly_all = || -> Vec<RunLines> {
        indices
            .par_iter()
            .map(|&i| {
                let lines = fly(i, &samples[i]);
                bar.inc(1);
                lines
            })
            .collect()
    };
    let lines = match opts.jobs {
        Some(n) => rayon::ThreadPoolBuilder::new().num_threads(n).build().context("--jobs")?.install(fly_all),
        None => fly_all(),
    };
    bar.finish_and_clear();
    let manifest = Manifest {
        schema: SCHEMA,
        name: spec.name.clone(),
        spec_hash: spec.hash(),
        spec: spec.canonical_json(),
        runs_total: total,
        shard: opts.shard,
        runs: lines.len(),
    };
    match opts.shard {
        Some(_) => {
            let metrics = lines.iter().map(|l| aggregate::metrics(&l.run)).collect::<Result<Vec<_>>>()?;
            let files = write_dir(&opts.out, &manifest, &lines)?;
            Ok(SweepOutput { runs: lines.len(), diverged: metrics.iter().filter(|m| m.diverged).count(), files })
        }
        None => finish(&opts.out, &manifest, &lines),
    }
}

/// Flies sample `index`.
fn fly(index: usize, sample: &Sample) -> RunLines {
    let spec = sample.run_spec(index);
    let run = StudyRun {
        scenario: sample.scenario,
        initial_condition: sample.initial_condition(),
        controller: sample.controller.name(),
        mode: spec.mode.name(),
        period: spec.mode.period(),
        result: simulate(&spec),
    };
    run_lines(index, sample, &run)
}

/// Writes a whole sweep (run whole or merged): its lines and manifest, `aggregate.md` and the
/// figures.
fn finish(out: &Path, manifest: &Manifest, lines: &[RunLines]) -> Result<SweepOutput> {
    let metrics = lines.iter().map(|l| aggregate::metrics(&l.run)).collect::<Result<Vec<_>>>()?;
    let mut files = write_dir(out, manifest, lines)?;
    let path = out.join(AGGREGATE_FILE);
    crate::fsutil::remove_stale_temporaries(&path);
    write_bytes_atomically(&path, aggregate::markdown(manifest, &metrics)?.as_bytes())
        .with_context(|| format!("writing {}", path.display()))?;
    files.push(path);
    files.extend(figures::write_figures(&out.join(FIGURES_DIR), &manifest.name, &metrics)?);
    Ok(SweepOutput { runs: lines.len(), diverged: metrics.iter().filter(|m| m.diverged).count(), files })
}

/// A bar on stderr, hidden with `quiet` or when stderr is not a terminal.
fn progress_bar(len: usize, quiet: bool) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(len as u64), ProgressDrawTarget::stderr());
    if let Ok(style) = ProgressStyle::with_template("{bar:40} {pos}/{len} runs  {elapsed_precise} elapsed, eta {eta}") {
        bar.set_style(style);
    }
    bar
}
