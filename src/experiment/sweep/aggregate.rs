//! `aggregate.md`: per law, runs, divergence rate, fitness mean / median / min and effort
//! median / 90th percentile.
//!
//! Fitness is the average over p, q, r of eq (47) on [0.1 s, T]; effort is ∫τ² dt over [0, T]
//! summed over the axes (the headline effort of `autopilot repro`). Both are taken over the
//! runs that did not diverge. Percentiles interpolate linearly between ranks (the median of an
//! even count is the mean of the middle two). The numbers are read back from the lines of
//! `runs.jsonl`, so a sweep run whole and one merged from shards aggregate the same bytes.

use super::record::Manifest;
use crate::experiment::setup::Variant;
use anyhow::{Context, Result};
use serde_json::Value;
use std::collections::BTreeMap;
use std::fmt::Write;

/// What the aggregate needs of one run.
#[derive(Clone, Debug, PartialEq)]
pub struct RunMetrics {
    pub controller: String,
    pub scenario: u64,
    pub mode: String,
    pub diverged: bool,
    /// Average fitness, %; `None` when not finite (JSON null).
    pub fitness: Option<f64>,
    /// ∫τ² dt over [0, T], all axes.
    pub effort: Option<f64>,
}

/// The metrics of one `runs.jsonl` line.
pub fn metrics(line: &str) -> Result<RunMetrics> {
    let v: Value = serde_json::from_str(line).context("a runs.jsonl line is not JSON")?;
    let text = |key: &str| v.get(key).and_then(Value::as_str).map(str::to_string);
    let number =
        |path: &[&str]| path.iter().try_fold(&v, |v, k| v.get(k)).and_then(Value::as_f64).filter(|x| x.is_finite());
    Ok(RunMetrics {
        controller: text("controller").context("a run without `controller`")?,
        scenario: v.get("scenario").and_then(Value::as_u64).context("a run without `scenario`")?,
        mode: text("mode").context("a run without `mode`")?,
        diverged: !v.get("diverged").is_none_or(Value::is_null),
        fitness: number(&["fitness", "average"]),
        effort: number(&["effort_0_T", "integral_sq", "total"]),
    })
}

/// The statistics of one group of runs.
#[derive(Clone, Debug, PartialEq)]
pub struct Stats {
    pub runs: usize,
    pub diverged: usize,
    /// Runs that did not diverge but whose fitness is not finite (eq (47) with a constant
    /// desired rate).
    pub fitness_undefined: usize,
    pub fitness_mean: Option<f64>,
    pub fitness_median: Option<f64>,
    pub fitness_min: Option<f64>,
    pub effort_median: Option<f64>,
    pub effort_p90: Option<f64>,
}

/// Percentile `p` ∈ [0, 1] of ascending `x`, interpolated linearly between ranks.
pub fn percentile(x: &[f64], p: f64) -> Option<f64> {
    let last = x.len().checked_sub(1)?;
    let h = last as f64 * p;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(last);
    Some(x[lo] + (h - lo as f64) * (x[hi] - x[lo]))
}

impl Stats {
    pub fn of<'a>(runs: impl Iterator<Item = &'a RunMetrics>) -> Self {
        let runs: Vec<_> = runs.collect();
        let ok: Vec<_> = runs.iter().filter(|r| !r.diverged).collect();
        let sorted = |f: fn(&RunMetrics) -> Option<f64>| {
            let mut v: Vec<f64> = ok.iter().filter_map(|r| f(r)).collect();
            v.sort_by(f64::total_cmp);
            v
        };
        let fitness = sorted(|r| r.fitness);
        let effort = sorted(|r| r.effort);
        Self {
            runs: runs.len(),
            diverged: runs.len() - ok.len(),
            fitness_undefined: ok.len() - fitness.len(),
            fitness_mean: (!fitness.is_empty()).then(|| fitness.iter().sum::<f64>() / fitness.len() as f64),
            fitness_median: percentile(&fitness, 0.5),
            fitness_min: fitness.first().copied(),
            effort_median: percentile(&effort, 0.5),
            effort_p90: percentile(&effort, 0.9),
        }
    }

    pub fn divergence_rate(&self) -> f64 {
        if self.runs == 0 {
            0.0
        } else {
            self.diverged as f64 / self.runs as f64
        }
    }
}

/// Where a law goes in tables and figures: the order of [`Variant::ALL`], unknown names last.
pub fn law_rank(name: &str) -> usize {
    Variant::ALL.iter().position(|v| v.name() == name).unwrap_or(Variant::ALL.len())
}

/// The runs of each law, in [`law_rank`] order.
pub fn by_law(runs: &[RunMetrics]) -> Vec<(String, Vec<&RunMetrics>)> {
    let mut groups: BTreeMap<(usize, &str), Vec<&RunMetrics>> = BTreeMap::new();
    for r in runs {
        groups.entry((law_rank(&r.controller), &r.controller)).or_default().push(r);
    }
    groups.into_iter().map(|((_, law), v)| (law.to_string(), v)).collect()
}

fn fmt(v: Option<f64>) -> String {
    match v {
        None => "—".into(),
        Some(x) if x.abs() >= 1e4 || (x != 0.0 && x.abs() < 1e-2) => format!("{x:.4e}"),
        Some(x) => format!("{x:.4}"),
    }
}

const COLUMNS: &str = "runs | diverged | divergence rate | fitness mean (%) | fitness median (%) | fitness min (%) | effort median | effort p90 |";

fn row(s: &mut String, lead: &str, st: &Stats) -> std::fmt::Result {
    writeln!(
        s,
        "| {lead} | {} | {} | {:.1} % | {} | {} | {} | {} | {} |",
        st.runs,
        st.diverged,
        100.0 * st.divergence_rate(),
        fmt(st.fitness_mean),
        fmt(st.fitness_median),
        fmt(st.fitness_min),
        fmt(st.effort_median),
        fmt(st.effort_p90)
    )
}

/// The whole `aggregate.md`.
pub fn markdown(manifest: &Manifest, runs: &[RunMetrics]) -> Result<String> {
    let mut s = String::new();
    let name = if manifest.name.is_empty() { "(unnamed)" } else { manifest.name.as_str() };
    writeln!(s, "# Sweep {name}\n")?;
    writeln!(
        s,
        "{} runs, spec hash `{}`. Fitness: the average over p, q, r of eq (47) on [0.1 s, T]; \
         effort: ∫τ² dt over [0, T] summed over the axes. Both over the runs that did not diverge; \
         percentiles interpolate linearly between ranks.\n",
        runs.len(),
        manifest.spec_hash
    )?;
    writeln!(s, "## Per law\n\n| law | {COLUMNS}\n|---|---:|---:|---:|---:|---:|---:|---:|---:|")?;
    let mut undefined = 0;
    for (law, group) in by_law(runs) {
        let st = Stats::of(group.into_iter());
        undefined += st.fitness_undefined;
        row(&mut s, &law, &st)?;
    }
    writeln!(s, "\n## Per law, scenario and mode\n")?;
    writeln!(s, "| law | scenario | mode | {COLUMNS}\n|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|")?;
    for (law, group) in by_law(runs) {
        let mut cells: BTreeMap<(u64, &str), Vec<&RunMetrics>> = BTreeMap::new();
        for r in group {
            cells.entry((r.scenario, &r.mode)).or_default().push(r);
        }
        for ((scenario, mode), cell) in cells {
            row(&mut s, &format!("{law} | {scenario} | {mode}"), &Stats::of(cell.into_iter()))?;
        }
    }
    if undefined > 0 {
        writeln!(
            s,
            "\n{undefined} runs that did not diverge have no finite fitness and are left out of its statistics."
        )?;
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(controller: &str, diverged: bool, fitness: f64, effort: f64) -> RunMetrics {
        RunMetrics {
            controller: controller.into(),
            scenario: 1,
            mode: "continuous".into(),
            diverged,
            fitness: Some(fitness),
            effort: Some(effort),
        }
    }

    #[test]
    fn percentiles_interpolate_between_ranks() {
        let x = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(percentile(&x, 0.5), Some(2.5));
        assert_eq!(percentile(&x, 0.0), Some(1.0));
        assert_eq!(percentile(&x, 1.0), Some(4.0));
        assert!((percentile(&x, 0.9).unwrap() - 3.7).abs() < 1e-12);
        assert_eq!(percentile(&[5.0], 0.9), Some(5.0));
        assert_eq!(percentile(&[], 0.5), None);
    }

    #[test]
    fn stats_leave_diverged_runs_out_and_laws_keep_the_papers_order() {
        let runs = [
            run("pid", false, 90.0, 1.0),
            run("ecaa", false, 99.0, 10.0),
            run("ecaa", true, f64::NAN, f64::NAN),
            run("ecaa", false, 97.0, 30.0),
            run("ecaa", false, 98.0, 20.0),
        ];
        let laws = by_law(&runs);
        assert_eq!(laws.iter().map(|l| l.0.as_str()).collect::<Vec<_>>(), ["ecaa", "pid"]);
        let st = Stats::of(laws[0].1.iter().copied());
        assert_eq!((st.runs, st.diverged), (4, 1));
        assert_eq!(st.divergence_rate(), 0.25);
        assert_eq!((st.fitness_mean, st.fitness_median, st.fitness_min), (Some(98.0), Some(98.0), Some(97.0)));
        assert_eq!(st.effort_median, Some(20.0));
        assert!((st.effort_p90.unwrap() - 28.0).abs() < 1e-12);
    }

    #[test]
    fn metrics_read_a_run_line() {
        let line = r#"{"controller":"new","scenario":2,"mode":"sampled","diverged":null,
            "fitness":{"average":97.5},"effort_0_T":{"integral_sq":{"total":12.5}}}"#;
        let m = metrics(&line.replace('\n', "")).unwrap();
        assert_eq!((m.controller.as_str(), m.scenario, m.mode.as_str(), m.diverged), ("new", 2, "sampled", false));
        assert_eq!((m.fitness, m.effort), (Some(97.5), Some(12.5)));
        let diverged = metrics(
            r#"{"controller":"new","scenario":2,"mode":"sampled","diverged":{"time":1.0},"fitness":{"average":null}}"#,
        )
        .unwrap();
        assert!(diverged.diverged && diverged.fitness.is_none() && diverged.effort.is_none());
    }
}
