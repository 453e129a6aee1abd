//! `autopilot sweep merge DIR... --out OUT`: shards back into one sweep.
//!
//! Every directory must come from the same spec (equal spec hash); together they must hold
//! each run index of the sweep exactly once. The merged `runs.jsonl` is the shards' lines in
//! index order, byte for byte, and the aggregate and figures are made from it as for a sweep
//! run whole.

use super::record::{read_dir, Manifest, RunLines, SweepDir};
use super::{finish, SweepOutput};
use anyhow::{bail, ensure, Result};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// At most this many missing indices are listed in an error.
const LISTED: usize = 10;

/// Merges the sweep directories `dirs` into `out`.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<SweepOutput> {
    ensure!(!dirs.is_empty(), "sweep merge: no directories given");
    let parts: Vec<SweepDir> = dirs.iter().map(|d| read_dir(d)).collect::<Result<_>>()?;
    let first = &parts[0];
    for p in &parts[1..] {
        ensure!(
            p.manifest.spec_hash == first.manifest.spec_hash && p.manifest.runs_total == first.manifest.runs_total,
            "{} (spec hash {}) and {} (spec hash {}) are not from the same sweep spec",
            first.path.display(),
            first.manifest.spec_hash,
            p.path.display(),
            p.manifest.spec_hash
        );
    }
    let total = first.manifest.runs_total;
    let mut slots: Vec<Option<(usize, &RunLines)>> = vec![None; total];
    for (k, p) in parts.iter().enumerate() {
        for r in &p.runs {
            if let Some((other, _)) = slots[r.index] {
                bail!(
                    "run {} is in both {} and {} (a shard given twice, or shards of different --shard N?)",
                    r.index,
                    parts[other].path.display(),
                    p.path.display()
                );
            }
            slots[r.index] = Some((k, r));
        }
    }
    let missing: Vec<usize> = (0..total).filter(|&i| slots[i].is_none()).collect();
    if !missing.is_empty() {
        bail!(missing_message(&missing, total, &parts));
    }
    let lines: Vec<RunLines> = slots.into_iter().flatten().map(|(_, r)| r.clone()).collect();
    let manifest = Manifest { shard: None, runs: total, ..first.manifest.clone() };
    finish(out, &manifest, &lines)
}

/// Which runs are missing and, when the shards agree on N, which shards were not given.
fn missing_message(missing: &[usize], total: usize, parts: &[SweepDir]) -> String {
    let mut listed: Vec<String> = missing.iter().take(LISTED).map(usize::to_string).collect();
    if missing.len() > LISTED {
        listed.push("…".into());
    }
    let mut msg = format!("{} of the sweep's {total} runs are missing (indices {})", missing.len(), listed.join(", "));
    let counts: BTreeSet<usize> = parts.iter().filter_map(|p| p.manifest.shard.map(|s| s.count)).collect();
    if let (1, Some(&n)) = (counts.len(), counts.first()) {
        let given: BTreeSet<usize> = parts.iter().filter_map(|p| p.manifest.shard.map(|s| s.index)).collect();
        let absent: Vec<String> = (0..n).filter(|k| !given.contains(k)).map(|k| format!("{k}/{n}")).collect();
        if !absent.is_empty() {
            msg += &format!(": shard {} not given", absent.join(", "));
        }
    }
    msg
}
