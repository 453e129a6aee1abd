//! The paper's claims about its simulation study, checked against our runs.
//!
//! Every claim gets one of three verdicts:
//! * **reproduced**: the direction holds and the magnitude is within a factor of
//!   [`MAGNITUDE_FACTOR`] of the paper's (for ratios and differences), or the stated bound holds;
//! * **direction only**: the ordering the paper reports holds, but its size does not;
//! * **not reproduced**: the ordering does not hold, or a run diverged.
//!
//! The paper's effort totals (Tables 3 and 5) do not all add up: ECAA's 8.6303 + 1089.6 + 7.0189 =
//! 1105.2 matches its printed total, but the New column sums to 465.18 against a printed 496.08
//! (Table 3), ASMC's to 75 343 against 75 374, and Table 5's New to 1903.5 against 1934.4: each
//! printed total is about 31 above the sum. Effort ratios are therefore given from both the
//! printed totals and the per-axis sums.

use super::closed_loop::RunResult;
use super::metrics::Fitness;
use super::paper_tables::{lookup, Row4, TABLE2_FITNESS_S1, TABLE3_EFFORT_S1, TABLE4_FITNESS_S2, TABLE5_EFFORT_S2};
use super::report::{find, StudyRun};
use super::series::TimeSeries;
use serde::Serialize;
use std::fmt::{self, Write};

/// A ratio or difference counts as reproduced when ours is within this factor of the paper's.
pub const MAGNITUDE_FACTOR: f64 = 1.5;

/// "On the trajectory": the worst position error of every ECAA and new-scheme run on the fitness
/// window stays below this, m. The helix has a 1 m radius, so 5 cm is 5 % of it.
pub const TRACKING_BOUND_M: f64 = 0.05;

/// An estimate counts as bounded while its largest magnitude stays below this multiple of the
/// largest magnitude of the quantity it estimates (plus one, so that a zero true value is allowed).
pub const ESTIMATE_BOUND_FACTOR: f64 = 10.0;

/// The fitness window of eq (47), s.
const WINDOW: (f64, f64) = (0.1, 7.0);

/// How a claim fared.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Reproduced,
    DirectionOnly,
    NotReproduced,
}

impl Verdict {
    fn text(self) -> &'static str {
        match self {
            Verdict::Reproduced => "reproduces",
            Verdict::DirectionOnly => "same direction, magnitude does NOT reproduce",
            Verdict::NotReproduced => "does NOT reproduce",
        }
    }

    /// The verdict of a quantity whose paper value is `paper` and ours `ours`, both of the sign the
    /// claim's direction requires when `direction_holds`.
    fn of_magnitude(direction_holds: bool, ours: f64, paper: f64) -> Self {
        if !direction_holds {
            Verdict::NotReproduced
        } else if (ours / paper).abs().ln().abs() <= MAGNITUDE_FACTOR.ln() {
            Verdict::Reproduced
        } else {
            Verdict::DirectionOnly
        }
    }
}

/// A claim of the paper checked against our runs.
#[derive(Clone, Debug, Serialize)]
pub struct Claim {
    pub claim: String,
    pub mode: String,
    pub paper: String,
    pub ours: String,
    pub verdict: Verdict,
    /// `verdict == Reproduced`.
    pub reproduced: bool,
}

/// RMS and maximum of |η1 − η1d| over the fitness window, m.
pub fn position_error(series: &TimeSeries) -> (f64, f64) {
    let (mut sum_sq, mut max, mut n) = (0.0, 0.0_f64, 0usize);
    for s in series.samples.iter().filter(|s| s.t >= WINDOW.0 && s.t <= WINDOW.1) {
        let e = (s.position - s.position_d).norm();
        sum_sq += e * e;
        max = max.max(e);
        n += 1;
    }
    ((sum_sq / n.max(1) as f64).sqrt(), max)
}

/// How far the estimates of one run are from the truth: the relative error |θ̂ − θ| / |θ| of
/// θ̂1 → w1, θ̂2 → w2(t) and θ̂3 → I_M(t), at the first and the last sample, and whether every
/// estimate stayed within [`ESTIMATE_BOUND_FACTOR`] of its true value's scale.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimateErrors {
    pub start: [f64; 3],
    pub end: [f64; 3],
    pub bounded: bool,
}

/// [`EstimateErrors`] of a recorded run; `None` without samples.
pub fn estimate_errors(series: &TimeSeries) -> Option<EstimateErrors> {
    let rel = |s: &super::series::Sample| {
        [
            (s.est_w1 - s.true_w1).norm() / s.true_w1.norm().max(1e-12),
            (s.est_w2 - s.true_w2).norm() / s.true_w2.norm().max(1e-12),
            (s.est_w3 - s.true_inertia).norm() / s.true_inertia.norm().max(1e-12),
        ]
    };
    let (first, last) = (series.samples.first()?, series.samples.last()?);
    let scale = |f: fn(&super::series::Sample) -> f64| series.samples.iter().map(f).fold(0.0, f64::max);
    let bounded = [
        (scale(|s| s.est_w1.amax()), scale(|s| s.true_w1.amax())),
        (scale(|s| s.est_w2.amax()), scale(|s| s.true_w2.amax())),
        (scale(|s| s.est_w3.amax()), scale(|s| s.true_inertia.amax())),
    ]
    .iter()
    .all(|&(est, truth)| est.is_finite() && est <= ESTIMATE_BOUND_FACTOR * (truth + 1.0));
    Some(EstimateErrors { start: rel(first), end: rel(last), bounded })
}

struct Claims<'a> {
    runs: &'a [StudyRun],
    mode: &'a str,
    out: Vec<Claim>,
}

impl Claims<'_> {
    /// The IC1 run of `controller` in `scenario`, if it did not diverge.
    fn get(&self, scenario: u8, controller: &str) -> Option<&RunResult> {
        find(self.runs, scenario, 1, controller, self.mode).filter(|r| r.result.divergence.is_none()).map(|r| &r.result)
    }

    /// Whether every one of `controllers` has an IC1 run in `scenario`: a claim about runs the
    /// study did not make (`--scenario 1`, `--controllers ecaa,new`) is left out, not failed.
    fn ran(&self, scenario: u8, controllers: &[&str]) -> bool {
        controllers.iter().all(|c| find(self.runs, scenario, 1, c, self.mode).is_some())
    }

    fn push(&mut self, claim: String, paper: String, ours: Option<(String, Verdict)>) {
        let (ours, verdict) = ours.unwrap_or(("a run diverged".into(), Verdict::NotReproduced));
        self.out.push(Claim {
            claim,
            mode: self.mode.into(),
            paper,
            ours,
            verdict,
            reproduced: verdict == Verdict::Reproduced,
        });
    }

    /// "New has a higher fitness than ECAA" on the average (`row` 3), or the paper's ordering of
    /// the two on one axis (`row` 0 = p, 1 = q), judged by the size of the difference.
    fn fitness(&mut self, sc: u8, table: &[(&str, Row4)], row: usize) {
        if !self.ran(sc, &["new", "ecaa"]) {
            return;
        }
        let paper_new = lookup(table, "new", row).unwrap_or(f64::NAN);
        let paper_ecaa = lookup(table, "ecaa", row).unwrap_or(f64::NAN);
        let paper_gain = paper_new - paper_ecaa;
        let of = |f: &Fitness| [f.p, f.q, f.r, f.average][row];
        let ours = self.get(sc, "new").zip(self.get(sc, "ecaa")).map(|(n, e)| {
            let (n, e) = (of(&n.fitness), of(&e.fitness));
            (
                format!("New {n:.4} % vs ECAA {e:.4} %, a difference of {:+.4} points", n - e),
                Verdict::of_magnitude((n - e) * paper_gain > 0.0, n - e, paper_gain),
            )
        });
        let claim = if row == 3 {
            format!("scenario {sc}: the new scheme has a higher average fitness than ECAA")
        } else {
            let better = if paper_gain > 0.0 { "the new scheme" } else { "ECAA" };
            format!("scenario {sc}, {} alone (ψd ≡ 0): {better} has the higher fitness", ["p", "q"][row])
        };
        self.push(
            claim,
            format!("New {paper_new:.4} % vs ECAA {paper_ecaa:.4} %, a difference of {paper_gain:+.4} points"),
            ours,
        );
    }

    /// "New needs much less effort than ECAA" (Tables 3 and 5), by magnitude.
    fn effort_new_over_ecaa(&mut self, sc: u8, table: &[(&str, Row4)]) {
        if !self.ran(sc, &["new", "ecaa"]) {
            return;
        }
        let row = |c: &str| -> (f64, f64) {
            let total = lookup(table, c, 3).unwrap_or(f64::NAN);
            let sum: f64 = (0..3).map(|i| lookup(table, c, i).unwrap_or(f64::NAN)).sum();
            (total, sum)
        };
        let ((new_total, new_sum), (ecaa_total, ecaa_sum)) = (row("new"), row("ecaa"));
        let (paper_printed, paper_summed) = (new_total / ecaa_total, new_sum / ecaa_sum);
        let ours = self.get(sc, "new").zip(self.get(sc, "ecaa")).map(|(n, e)| {
            let r = n.effort_full.integral_sq.total / e.effort_full.integral_sq.total;
            let q = n.effort_full.integral_sq.q / e.effort_full.integral_sq.q;
            let verdict = Verdict::of_magnitude(r < 1.0, r, paper_printed).max_with(Verdict::of_magnitude(
                r < 1.0,
                r,
                paper_summed,
            ));
            (format!("ratio {r:.3} of ∫τ² over [0, 7] s ({q:.3} on q alone)"), verdict)
        });
        self.push(
            format!(
                "scenario {sc}: the new scheme needs much less torque effort than ECAA (Table {} ratio New/ECAA)",
                if sc == 1 { 3 } else { 5 }
            ),
            format!("ratio {paper_printed:.3} of the printed totals, {paper_summed:.3} of the per-axis sums"),
            ours,
        );
    }

    fn effort_asmc_over_ecaa(&mut self) {
        if !self.ran(1, &["asmc", "ecaa"]) {
            return;
        }
        let paper = lookup(&TABLE3_EFFORT_S1, "asmc", 3).unwrap_or(f64::NAN)
            / lookup(&TABLE3_EFFORT_S1, "ecaa", 3).unwrap_or(f64::NAN);
        let ours = self.get(1, "asmc").zip(self.get(1, "ecaa")).map(|(a, e)| {
            let r = a.effort_full.integral_sq.total / e.effort_full.integral_sq.total;
            (format!("ratio {r:.3} (our ASMC is a stand-in)"), Verdict::of_magnitude(r > 1.0, r, paper))
        });
        self.push(
            "scenario 1: ASMC needs far more torque effort than ECAA (Table 3 ratio ASMC/ECAA)".into(),
            format!("ratio {paper:.1}"),
            ours,
        );
    }

    fn asmc_lowest_fitness(&mut self) {
        if !self.ran(1, &["asmc", "ecaa", "new"]) {
            return;
        }
        let ours = self.get(1, "asmc").zip(self.get(1, "ecaa")).zip(self.get(1, "new")).map(|((a, e), n)| {
            let (a, e, n) = (a.fitness.average, e.fitness.average, n.fitness.average);
            let verdict = if a < e && a < n { Verdict::Reproduced } else { Verdict::NotReproduced };
            (format!("ASMC {a:.4} %, ECAA {e:.4} %, New {n:.4} %"), verdict)
        });
        self.push(
            "scenario 1: ASMC has the lowest average fitness of the three".into(),
            "96.6451 % < 97.4221 % < 98.0373 %".into(),
            ours,
        );
    }

    /// The adaptive runs (ECAA and the new scheme, every scenario and initial condition).
    fn adaptive_runs(&self) -> impl Iterator<Item = &StudyRun> + '_ {
        self.runs.iter().filter(|r| r.mode == self.mode && (r.controller == "ecaa" || r.controller == "new"))
    }

    /// "Keeps the vehicle on the trajectory": the position error, not only non-divergence.
    fn on_trajectory(&mut self) {
        if self.adaptive_runs().next().is_none() {
            return;
        }
        let diverged: Vec<String> =
            self.adaptive_runs().filter(|r| r.result.divergence.is_some()).map(|r| r.result.label.clone()).collect();
        let errors: Vec<(f64, f64, &str)> = self
            .adaptive_runs()
            .filter(|r| r.result.divergence.is_none())
            .map(|r| {
                let (rms, max) = position_error(&r.result.series);
                (rms, max, r.result.label.as_str())
            })
            .collect();
        let worst = errors.iter().copied().fold((0.0, 0.0, "none"), |w, e| if e.1 > w.1 { e } else { w });
        let worst_rms = errors.iter().map(|e| e.0).fold(0.0, f64::max);
        let mut ours = format!(
            "worst |η1 − η1d| on [{}, {}] s: {:.2} mm max ({}), {:.2} mm RMS, over {} runs",
            WINDOW.0,
            WINDOW.1,
            worst.1 * 1e3,
            worst.2,
            worst_rms * 1e3,
            errors.len()
        );
        if !diverged.is_empty() {
            write!(ours, "; diverged: {}", diverged.join(", ")).ok();
        }
        let verdict = if diverged.is_empty() && worst.1 < TRACKING_BOUND_M {
            Verdict::Reproduced
        } else {
            Verdict::NotReproduced
        };
        self.push(
            format!(
                "both schemes keep the vehicle on the trajectory in both scenarios and for all three initial \
                 conditions (position error below {} mm)",
                TRACKING_BOUND_M * 1e3
            ),
            "Figures 3-12 (shown, not measured)".into(),
            Some((ours, verdict)),
        );
    }

    /// Figures 9-11: the estimates stay bounded but need not converge to the true values.
    fn estimates(&mut self) {
        let mut parts = Vec::new();
        let mut all_bounded = true;
        let mut any = false;
        for sc in [1u8, 2] {
            for c in ["ecaa", "new"] {
                if !self.ran(sc, &[c]) {
                    continue;
                }
                any = true;
                let Some(e) = self.get(sc, c).and_then(|r| estimate_errors(&r.series)) else {
                    all_bounded = false;
                    parts.push(format!("S{sc} {c}: diverged"));
                    continue;
                };
                all_bounded &= e.bounded;
                parts.push(format!(
                    "S{sc} {c}: w1 {:.0}→{:.0} %, w2 {:.0}→{:.0} %, I {:.1}→{:.1} %{}",
                    e.start[0] * 100.0,
                    e.end[0] * 100.0,
                    e.start[1] * 100.0,
                    e.end[1] * 100.0,
                    e.start[2] * 100.0,
                    e.end[2] * 100.0,
                    if e.bounded { "" } else { " (unbounded)" }
                ));
            }
        }
        let ours = any.then(|| {
            (
                format!("relative error of the effective estimates at t = 0 → 7 s: {}", parts.join("; ")),
                if all_bounded { Verdict::Reproduced } else { Verdict::NotReproduced },
            )
        });
        self.push(
            "the estimates stay bounded and need not converge to the true values (Figures 9-11)".into(),
            "\"each estimated parameter is not necessarily converging to its actual value\"".into(),
            ours,
        );
    }
}

impl Verdict {
    /// The better of two verdicts.
    fn max_with(self, other: Self) -> Self {
        let rank = |v: Verdict| match v {
            Verdict::Reproduced => 2,
            Verdict::DirectionOnly => 1,
            Verdict::NotReproduced => 0,
        };
        if rank(other) > rank(self) {
            other
        } else {
            self
        }
    }
}

/// Checks the paper's claims against our runs for one mode. With `yaw_zero` (ψd ≡ 0, where the r
/// fitness of eq (47) is ill-conditioned) the fitness claims are also judged on p and q alone, each
/// against the paper's ordering on that axis.
pub fn check_claims(runs: &[StudyRun], mode: &str, yaw_zero: bool) -> Vec<Claim> {
    let mut c = Claims { runs, mode, out: Vec::new() };
    for (sc, fitness, effort) in
        [(1u8, &TABLE2_FITNESS_S1[..], &TABLE3_EFFORT_S1[..]), (2, &TABLE4_FITNESS_S2[..], &TABLE5_EFFORT_S2[..])]
    {
        c.fitness(sc, fitness, 3);
        if yaw_zero {
            c.fitness(sc, fitness, 0);
            c.fitness(sc, fitness, 1);
        }
        c.effort_new_over_ecaa(sc, effort);
    }
    c.effort_asmc_over_ecaa();
    c.asmc_lowest_fitness();
    c.on_trajectory();
    c.estimates();
    c.out
}

/// Appends the claims as a Markdown list, with the rules of the verdicts.
pub fn write_claims(s: &mut String, claims: &[Claim]) -> fmt::Result {
    s.push_str("### Claims of the paper\n\n");
    writeln!(
        s,
        "A claim *reproduces* when its direction holds and its size (a ratio or a difference) is within \
         a factor of {MAGNITUDE_FACTOR} of the paper's; *same direction* when only the ordering holds. The \
         paper's effort totals do not all add up (Table 3: New's rows sum to 465.18, not 496.08, \
         ASMC's to 75 343, not 75 374; Table 5: New's to 1903.5, not 1934.4; ECAA's do), so effort \
         ratios are compared with both.\n"
    )?;
    for c in claims {
        writeln!(s, "- **{}** ({}) — {}: paper {}, ours {}.", c.claim, c.mode, c.verdict.text(), c.paper, c.ours)?;
    }
    s.push('\n');
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::V3;
    use crate::experiment::series::Sample;

    #[test]
    fn magnitude_verdicts_use_the_stated_factor() {
        assert_eq!(Verdict::of_magnitude(true, 0.61, 0.118), Verdict::DirectionOnly);
        assert_eq!(Verdict::of_magnitude(true, 0.57, 0.449), Verdict::Reproduced);
        assert_eq!(Verdict::of_magnitude(true, 0.449 * 1.49, 0.449), Verdict::Reproduced);
        assert_eq!(Verdict::of_magnitude(true, 0.449 * 1.51, 0.449), Verdict::DirectionOnly);
        assert_eq!(Verdict::of_magnitude(true, 0.449 / 1.51, 0.449), Verdict::DirectionOnly);
        assert_eq!(Verdict::of_magnitude(false, 0.449, 0.449), Verdict::NotReproduced);
        assert_eq!(Verdict::DirectionOnly.max_with(Verdict::Reproduced), Verdict::Reproduced);
        assert_eq!(Verdict::Reproduced.max_with(Verdict::NotReproduced), Verdict::Reproduced);
    }

    fn sample(t: f64, offset: f64) -> Sample {
        Sample {
            t,
            position: V3::new(1.0 + offset, 0.0, 1.0),
            position_d: V3::new(1.0, 0.0, 1.0),
            est_w1: V3::new(0.5, 0.0, 0.0),
            true_w1: V3::new(1.0, 0.0, 0.0),
            est_w2: V3::zeros(),
            true_w2: V3::new(0.1, 0.0, 0.0),
            est_w3: V3::new(0.2, 0.2, 0.4),
            true_inertia: V3::new(0.16, 0.16, 0.32),
            ..Sample::default()
        }
    }

    #[test]
    fn position_error_is_taken_on_the_fitness_window() {
        // 3 mm inside the window, 1 m outside it (t = 0.05 and 8 s): the outside must not count.
        let series = TimeSeries {
            label: "x".into(),
            samples: vec![sample(0.05, 1.0), sample(0.2, 0.003), sample(1.0, -0.004), sample(8.0, 1.0)],
        };
        let (rms, max) = position_error(&series);
        assert!((max - 0.004).abs() < 1e-12, "{max}");
        assert!((rms - (0.5_f64 * (0.003_f64.powi(2) + 0.004_f64.powi(2))).sqrt()).abs() < 1e-12, "{rms}");
    }

    #[test]
    fn estimate_errors_are_relative_and_flag_runaway_estimates() {
        let mut series = TimeSeries { label: "x".into(), samples: vec![sample(0.0, 0.0), sample(7.0, 0.0)] };
        let e = estimate_errors(&series).expect("samples");
        assert!((e.start[0] - 0.5).abs() < 1e-12);
        assert!((e.end[1] - 1.0).abs() < 1e-12);
        let want = (V3::new(0.04, 0.04, 0.08)).norm() / V3::new(0.16, 0.16, 0.32).norm();
        assert!((e.end[2] - want).abs() < 1e-12);
        assert!(e.bounded);
        series.samples[1].est_w1 = V3::new(100.0, 0.0, 0.0);
        assert!(!estimate_errors(&series).expect("samples").bounded);
    }
}
