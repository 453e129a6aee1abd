//! Tables in the layout of the paper's Tables 2-5, claim checks, and `summary.json`.
//!
//! `summary.json` layout (schema 1):
//! ```text
//! { "schema": 1,
//!   "settings": { "dt", "ts", "substeps", "duration", "fitness_window": [t0, t1], "trajectory" },
//!   "runs": [ { "label", "scenario" (1|2), "initial_condition" (1..3), "controller"
//!               ("ecaa"|"new"|"new-exact"|"asmc"|"pid"), "mode" ("continuous"|"sampled"),
//!               "period" (s), "steps", "wall_time_s", "steps_per_second",
//!               "diverged": null | { "time", "controller", "message" },
//!               "fitness": { "p", "q", "r", "average" },            (eq 47, mean of the state)
//!               "fitness_desired_mean": { ... },                   (usual NRMSE)
//!               "effort_0_T": { "integral_abs", "integral_sq", "sum_sq", "sum_abs", "l2",
//!                               "total_variation" },  each { "p", "q", "r", "total" }
//!               "effort_window": { same, on the fitness window } } ],
//!   "claims": [ { "claim", "mode", "paper", "ours",
//!                 "verdict" ("reproduced"|"direction_only"|"not_reproduced"),
//!                 "reproduced" (verdict = "reproduced") } ] }
//! ```

use super::claims::Claim;
use super::closed_loop::RunResult;
use super::metrics::{AxisTotals, Fitness};
use super::paper_tables::{lookup, Row4, TABLE2_FITNESS_S1, TABLE3_EFFORT_S1, TABLE4_FITNESS_S2, TABLE5_EFFORT_S2};
use serde::Serialize;
use std::fmt::{self, Write};

/// One run with its place in the study.
#[derive(Clone, Debug)]
pub struct StudyRun {
    pub scenario: u8,
    /// 1..=3.
    pub initial_condition: usize,
    pub controller: &'static str,
    pub mode: &'static str,
    pub period: f64,
    pub result: RunResult,
}

#[derive(Serialize)]
struct RunJson<'a> {
    label: &'a str,
    scenario: u8,
    initial_condition: usize,
    controller: &'a str,
    mode: &'a str,
    period: f64,
    steps: u64,
    wall_time_s: f64,
    steps_per_second: f64,
    diverged: Option<&'a super::closed_loop::Divergence>,
    fitness: Fitness,
    fitness_desired_mean: Fitness,
    /// Documented (and written) as `effort_0_T`: the effort over [0, T].
    #[serde(rename = "effort_0_T")]
    effort_0_t: super::metrics::Effort,
    effort_window: super::metrics::Effort,
}

/// Settings recorded in `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Settings {
    pub dt: f64,
    pub ts: f64,
    pub substeps: u32,
    pub duration: f64,
    pub fitness_window: [f64; 2],
    pub trajectory: String,
}

pub(super) fn find<'a>(
    runs: &'a [StudyRun],
    scenario: u8,
    ic: usize,
    controller: &str,
    mode: &str,
) -> Option<&'a StudyRun> {
    runs.iter()
        .find(|r| r.scenario == scenario && r.initial_condition == ic && r.controller == controller && r.mode == mode)
}

fn fitness_row(f: &Fitness, row: usize) -> f64 {
    [f.p, f.q, f.r, f.average][row]
}

fn effort_row(e: &AxisTotals, row: usize) -> f64 {
    [e.p, e.q, e.r, e.total][row]
}

fn fmt_value(v: Option<f64>) -> String {
    match v {
        None => "—".into(),
        Some(x) if !x.is_finite() => "diverged".into(),
        Some(x) if x.abs() >= 1e4 || (x != 0.0 && x.abs() < 1e-2) => format!("{x:.4e}"),
        Some(x) => format!("{x:.4}"),
    }
}

/// Which runs one table shows.
struct TableOf<'a> {
    scenario: u8,
    mode: &'a str,
    controllers: &'a [&'a str],
}

/// Appends a Markdown table to `s`: rows p, q, r, `last_row`; for each controller "ours", then
/// "paper" when the paper prints a value.
fn write_table(
    s: &mut String,
    title: &str,
    runs: &[StudyRun],
    of: &TableOf,
    paper: &[(&str, Row4)],
    last_row: &str,
    value: impl Fn(&RunResult, usize) -> f64,
) -> fmt::Result {
    let TableOf { scenario, mode, controllers } = *of;
    write!(s, "### {title}\n\n| variable |")?;
    for c in controllers {
        write!(s, " {c} (ours) |")?;
        if paper.iter().any(|(p, _)| p == c) {
            write!(s, " {c} (paper) |")?;
        }
    }
    s.push_str("\n|---|");
    for c in controllers {
        s.push_str("---:|");
        if paper.iter().any(|(p, _)| p == c) {
            s.push_str("---:|");
        }
    }
    s.push('\n');
    for (row, name) in ["p", "q", "r", last_row].iter().enumerate() {
        write!(s, "| {name} |")?;
        for c in controllers {
            let ours = find(runs, scenario, 1, c, mode).map(|r| {
                if r.result.divergence.is_some() {
                    f64::NAN
                } else {
                    value(&r.result, row)
                }
            });
            write!(s, " {} |", fmt_value(ours))?;
            if paper.iter().any(|(p, _)| p == c) {
                write!(s, " {} |", fmt_value(lookup(paper, c, row)))?;
            }
        }
        s.push('\n');
    }
    s.push('\n');
    Ok(())
}

/// Appends the four tables of the paper for one mode, with our extra controllers appended.
pub fn write_paper_tables(out: &mut String, runs: &[StudyRun], mode: &str, mode_text: &str) -> fmt::Result {
    let s1 = ["asmc", "ecaa", "new", "new-exact", "pid"];
    let s2 = ["ecaa", "new", "new-exact", "asmc", "pid"];
    let fit = |r: &RunResult, row| fitness_row(&r.fitness, row);
    let eff = |r: &RunResult, row| effort_row(&r.effort_full.integral_sq, row);
    let (one, two) = (TableOf { scenario: 1, mode, controllers: &s1 }, TableOf { scenario: 2, mode, controllers: &s2 });
    write_table(
        out,
        &format!("Table 2: fitness (%) of the rotational states, scenario 1, IC1, {mode_text}"),
        runs,
        &one,
        &TABLE2_FITNESS_S1,
        "average",
        fit,
    )?;
    write_table(
        out,
        &format!("Table 3: torque effort ∫τ² dt over [0, 7] s, scenario 1, IC1, {mode_text}"),
        runs,
        &one,
        &TABLE3_EFFORT_S1,
        "total",
        eff,
    )?;
    write_table(
        out,
        &format!("Table 4: fitness (%), scenario 2 (w2 × 1.5), IC1, {mode_text}"),
        runs,
        &two,
        &TABLE4_FITNESS_S2,
        "average",
        fit,
    )?;
    write_table(
        out,
        &format!("Table 5: torque effort ∫τ² dt over [0, 7] s, scenario 2, IC1, {mode_text}"),
        runs,
        &two,
        &TABLE5_EFFORT_S2,
        "total",
        eff,
    )?;
    Ok(())
}

/// Appends every run in one table: fitness per axis and average, effort totals, divergence.
pub fn write_all_runs_table(s: &mut String, runs: &[StudyRun]) -> fmt::Result {
    s.push_str(
        "### All runs\n\n| scenario | IC | controller | mode | fit p | fit q | fit r | fit avg | ∫τ² total [0,7] | ∫τ² total [0.1,7] | ∫|τ| total | TV total | wall (s) | status |\n|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n",
    );
    for r in runs {
        let x = &r.result;
        let ok = x.divergence.is_none();
        let v = |f: f64| if ok { fmt_value(Some(f)) } else { "—".into() };
        writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.3} | {} |",
            r.scenario,
            r.initial_condition,
            r.controller,
            r.mode,
            v(x.fitness.p),
            v(x.fitness.q),
            v(x.fitness.r),
            v(x.fitness.average),
            v(x.effort_full.integral_sq.total),
            v(x.effort_window.integral_sq.total),
            v(x.effort_full.integral_abs.total),
            v(x.effort_full.total_variation.total),
            x.wall_time,
            match &x.divergence {
                None => "ok".to_string(),
                Some(d) => format!("diverged at t = {:.4} s", d.time),
            }
        )?;
    }
    s.push('\n');
    Ok(())
}

/// One run's record: an element of `summary.json`'s `runs` (layout above).
pub fn run_record(r: &StudyRun) -> serde_json::Value {
    let x = &r.result;
    serde_json::to_value(RunJson {
        label: &x.label,
        scenario: r.scenario,
        initial_condition: r.initial_condition,
        controller: r.controller,
        mode: r.mode,
        period: r.period,
        steps: x.steps,
        wall_time_s: x.wall_time,
        steps_per_second: x.steps as f64 / x.wall_time.max(1e-12),
        diverged: x.divergence.as_ref(),
        fitness: x.fitness,
        fitness_desired_mean: x.fitness_desired_mean,
        effort_0_t: x.effort_full,
        effort_window: x.effort_window,
    })
    .expect("run serializes")
}

/// The `summary.json` document.
pub fn summary_json(settings: &Settings, runs: &[StudyRun], claims: &[Claim]) -> serde_json::Value {
    let runs: Vec<_> = runs.iter().map(run_record).collect();
    serde_json::json!({ "schema": 1, "settings": settings, "runs": runs, "claims": claims })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::closed_loop::simulate;
    use crate::experiment::setup::{paper_run, Mode, Variant};

    fn keys(v: &serde_json::Value) -> Vec<&str> {
        let mut k: Vec<&str> = v.as_object().expect("an object").keys().map(String::as_str).collect();
        k.sort_unstable();
        k
    }

    #[test]
    fn summary_json_has_the_documented_layout() {
        let mut spec = paper_run(1, 0, Variant::Ecaa, Mode::Continuous { dt: 1e-4 });
        (spec.duration, spec.fitness_window) = (0.02, (0.0, 0.02));
        let run = StudyRun {
            scenario: 1,
            initial_condition: 1,
            controller: "ecaa",
            mode: "continuous",
            period: 1e-4,
            result: simulate(&spec),
        };
        let settings = Settings {
            dt: 1e-4,
            ts: 1e-3,
            substeps: 10,
            duration: 0.02,
            fitness_window: [0.0, 0.02],
            trajectory: "helix".into(),
        };
        let claim = Claim {
            claim: "c".into(),
            mode: "continuous".into(),
            paper: "p".into(),
            ours: "o".into(),
            verdict: crate::experiment::claims::Verdict::DirectionOnly,
            reproduced: false,
        };
        let doc = summary_json(&settings, &[run], &[claim]);
        // The layout in this module's documentation, key for key.
        assert_eq!(keys(&doc), ["claims", "runs", "schema", "settings"]);
        assert_eq!(doc["schema"], 1);
        assert_eq!(keys(&doc["settings"]), ["dt", "duration", "fitness_window", "substeps", "trajectory", "ts"]);
        let r = &doc["runs"][0];
        let mut documented = [
            "label",
            "scenario",
            "initial_condition",
            "controller",
            "mode",
            "period",
            "steps",
            "wall_time_s",
            "steps_per_second",
            "diverged",
            "fitness",
            "fitness_desired_mean",
            "effort_0_T",
            "effort_window",
        ];
        documented.sort_unstable();
        assert_eq!(keys(r), documented);
        assert_eq!(keys(&r["fitness"]), ["average", "p", "q", "r"]);
        for effort in ["effort_0_T", "effort_window"] {
            let e = &r[effort];
            assert_eq!(
                keys(e),
                ["integral_abs", "integral_sq", "l2", "sum_abs", "sum_sq", "total_variation"],
                "{effort}"
            );
            assert_eq!(keys(&e["integral_sq"]), ["p", "q", "r", "total"], "{effort}");
        }
        assert!(r["diverged"].is_null());
        assert_eq!(keys(&doc["claims"][0]), ["claim", "mode", "ours", "paper", "reproduced", "verdict"]);
        assert_eq!(doc["claims"][0]["verdict"], "direction_only");
    }
}
