//! `autopilot sweep`: a small sweep run whole and as 4 shards + merge writes the same bytes;
//! bad specs and incomplete merges are refused with errors that say what is wrong.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// 2 scenarios × 2 gain scales × 2 laws = 8 runs of 0.5 s at dt = 1e-4 s.
const SPEC: &str = r#"
name = "test"
sampling = "cartesian"
[axes]
scenario = [1, 2]
controller = ["ecaa", "new"]
mode = [{ dt = 1e-4 }]
duration = 0.5
k1_scale = [1.0, 1.25]
yaw = ["sine"]
"#;
const RUNS: usize = 8;
/// Files that must be identical however the sweep was run.
const DETERMINISTIC: [&str; 7] = [
    "runs.jsonl",
    "aggregate.md",
    "manifest.json",
    "figures/fitness.png",
    "figures/fitness.svg",
    "figures/effort.png",
    "figures/effort.svg",
];

/// A fresh scratch directory for one test.
fn scratch(test: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("sweep-{test}"));
    if dir.exists() {
        std::fs::remove_dir_all(&dir).unwrap();
    }
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn autopilot(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_autopilot")).args(args).output().expect("autopilot runs")
}

fn ok(args: &[&str]) {
    let out = autopilot(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "autopilot {args:?} failed: {stderr}");
    // stderr is a pipe here: no progress bar, and nothing else to say.
    assert!(stderr.is_empty(), "autopilot {args:?} wrote to stderr: {stderr}");
}

fn refused(args: &[&str]) -> String {
    let out = autopilot(args);
    assert!(!out.status.success(), "autopilot {args:?} should fail");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Writes the spec and runs its 4 shards into `dir/shard-K`; returns the spec and shard paths.
fn shards(dir: &Path, spec_text: &str) -> (PathBuf, Vec<PathBuf>) {
    let spec = dir.join("spec.toml");
    std::fs::write(&spec, spec_text).unwrap();
    let outs: Vec<PathBuf> = (0..4).map(|k| dir.join(format!("shard-{k}"))).collect();
    for (k, out) in outs.iter().enumerate() {
        ok(&["sweep", s(&spec), "--shard", &format!("{k}/4"), "--out", s(out)]);
    }
    (spec, outs)
}

#[test]
fn four_shards_and_a_merge_write_the_same_bytes_as_one_run() {
    let dir = scratch("identical");
    let (spec, parts) = shards(&dir, SPEC);
    let whole = dir.join("whole");
    ok(&["sweep", s(&spec), "--out", s(&whole)]);
    let merged = dir.join("merged");
    // Out of order on purpose: the merge orders by run index.
    ok(&["sweep", "merge", s(&parts[2]), s(&parts[0]), s(&parts[3]), s(&parts[1]), "--out", s(&merged)]);
    let one_thread = dir.join("one-thread");
    ok(&["sweep", s(&spec), "--jobs", "1", "--out", s(&one_thread)]);
    for file in DETERMINISTIC {
        let a = std::fs::read(whole.join(file)).unwrap();
        assert!(!a.is_empty(), "{file} is empty");
        assert!(a == std::fs::read(merged.join(file)).unwrap(), "{file}: whole and merged differ");
        assert!(a == std::fs::read(one_thread.join(file)).unwrap(), "{file}: 2 threads and 1 thread differ");
    }

    // One line per run in index order, with its parameters and without wall-clock fields.
    let text = std::fs::read_to_string(whole.join("runs.jsonl")).unwrap();
    let runs: Vec<serde_json::Value> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(runs.len(), RUNS);
    for (i, r) in runs.iter().enumerate() {
        assert_eq!(r["index"], i);
        assert!(r.get("wall_time_s").is_none() && r.get("steps_per_second").is_none());
        assert_eq!(r["params"]["duration"], 0.5);
        assert_eq!(r["controller"], if i % 2 == 0 { "ecaa" } else { "new" });
        assert_eq!(r["params"]["controller"], r["controller"]);
        assert_eq!(r["scenario"], if i < 4 { 1 } else { 2 });
        assert_eq!(r["params"]["k1_scale"], if i % 4 < 2 { 1.0 } else { 1.25 });
        assert_eq!(r["params"]["disturbance_scale"], if i < 4 { 1.0 } else { 1.5 });
        assert_eq!(r["steps"], 5000);
        assert!(r["diverged"].is_null(), "run {i} diverged: {}", r["diverged"]);
        assert!(r["fitness"]["average"].as_f64().is_some_and(|f| f > 50.0), "run {i}: {}", r["fitness"]);
    }
    // The two laws flew different loops; the two gain scales too.
    assert_ne!(runs[0]["fitness"], runs[1]["fitness"]);
    assert_ne!(runs[0]["fitness"], runs[2]["fitness"]);
    let timings = std::fs::read_to_string(whole.join("timings.jsonl")).unwrap();
    assert_eq!(timings.lines().count(), RUNS);
    assert!(timings.lines().all(|l| l.contains("wall_time_s")));

    let aggregate = std::fs::read_to_string(whole.join("aggregate.md")).unwrap();
    assert!(aggregate.contains("| ecaa | 4 | 0 | 0.0 % |"), "{aggregate}");
    assert!(aggregate.contains("| new | 4 | 0 | 0.0 % |"), "{aggregate}");
    assert!(aggregate.contains("| ecaa | 2 | continuous | 2 |"), "{aggregate}");
    // Shards carry no aggregate of their own.
    assert!(!parts[0].join("aggregate.md").exists());
}

#[test]
fn a_bad_spec_field_is_named() {
    let dir = scratch("bad-spec");
    let spec = dir.join("spec.toml");
    std::fs::write(&spec, SPEC.replace("k1_scale", "k1_scael")).unwrap();
    let e = refused(&["sweep", s(&spec), "--out", s(&dir.join("out"))]);
    assert!(e.contains("unknown field `k1_scael`"), "{e}");
    std::fs::write(&spec, SPEC.replace("duration = 0.5", "duration = -1")).unwrap();
    let e = refused(&["sweep", s(&spec), "--out", s(&dir.join("out"))]);
    assert!(e.contains("axes.duration[0] = -1"), "{e}");
    assert!(!dir.join("out").exists(), "a refused spec wrote output");
    let e = refused(&["sweep", s(&spec), "--shard", "4/4"]);
    assert!(e.contains("--shard 4/4"), "{e}");
}

#[test]
fn a_merge_with_a_missing_or_foreign_shard_is_refused() {
    let dir = scratch("merge-refused");
    let (_, parts) = shards(&dir, SPEC);
    let out = dir.join("merged");
    let e = refused(&["sweep", "merge", s(&parts[0]), s(&parts[1]), s(&parts[3]), "--out", s(&out)]);
    assert!(e.contains("2 of the sweep's 8 runs are missing (indices 2, 6)"), "{e}");
    assert!(e.contains("shard 2/4 not given"), "{e}");
    let e = refused(&["sweep", "merge", s(&parts[0]), s(&parts[0]), "--out", s(&out)]);
    assert!(e.contains("run 0 is in both"), "{e}");
    // A shard of another spec.
    let other = dir.join("other");
    std::fs::create_dir_all(&other).unwrap();
    let other_spec = other.join("spec.toml");
    std::fs::write(&other_spec, SPEC.replace("[1.0, 1.25]", "[1.0, 1.5]")).unwrap();
    let foreign = other.join("shard-2");
    ok(&["sweep", s(&other_spec), "--shard", "2/4", "--out", s(&foreign)]);
    let e = refused(&["sweep", "merge", s(&parts[0]), s(&parts[1]), s(&foreign), s(&parts[3]), "--out", s(&out)]);
    assert!(e.contains("are not from the same sweep spec"), "{e}");
    // A truncated shard (a task killed while writing would leave the old file, but a copy can
    // be cut short).
    let runs = parts[1].join("runs.jsonl");
    let text = std::fs::read_to_string(&runs).unwrap();
    std::fs::write(&runs, text.lines().next().unwrap().to_string() + "\n").unwrap();
    let e = refused(&["sweep", "merge", s(&parts[0]), s(&parts[1]), s(&parts[2]), s(&parts[3]), "--out", s(&out)]);
    assert!(e.contains("1 runs, its manifest says 2"), "{e}");
    assert!(!out.exists(), "a refused merge wrote output");
}
