//! Figure writer: renders recorded runs as the paper's simulation figures (§IV).
//!
//! The drawing itself (PNG + SVG, fonts, ranges, legends) is [`crate::plotting`]'s.
//!
//! [`plot_scenario`] writes, for one scenario / initial condition and one curve per controller:
//!
//! | file                       | paper figure | content                                             |
//! |----------------------------|--------------|-----------------------------------------------------|
//! | `{prefix}_fig03_rates`     | Fig. 3       | body rates p, q, r with the desired rates           |
//! | `{prefix}_fig04_angles`    | Fig. 4       | Euler angles φ, θ, ψ with the desired angles        |
//! | `{prefix}_fig05_positions` | Fig. 5       | positions x, y, z with the desired position         |
//! | `{prefix}_fig06_torques`   | Fig. 6       | control torques τ_p, τ_q, τ_r                       |
//! | `{prefix}_fig07_errors`    | Fig. 7       | rate tracking errors ν2 − ν2d                       |
//! | `{prefix}_fig08_path3d`    | Fig. 8       | 3-D path (x, y, z) with the desired path            |
//! | `{prefix}_fig09_w1`        | Fig. 9       | estimates θ̂1 (`est_w1`) with the true w1 dashed      |
//! | `{prefix}_fig10_w2`        | Fig. 10      | estimates θ̂2 (`est_w2`) with the true w2(t) dashed   |
//! | `{prefix}_fig11_w3`        | Fig. 11      | estimates θ̂3 (`est_w3`) with the true I_M(t) dashed  |
//!
//! [`plot_initial_conditions`] writes `{prefix}_fig12_initial_conditions` (Fig. 12): p, q, r of
//! one controller for several initial conditions.
//!
//! Readability:
//!
//! * At t = 0 the rates start off the command (eq (50): q(0) = −1 rad/s) and the torques peak
//!   (|τ_q| ≈ 190 N·m) for a few milliseconds; the rest of the run is orders of magnitude
//!   smaller. Figures 3, 6, 7 and 12 therefore show each panel twice: the full run, and
//!   t ≥ [`STEADY_FROM`] with its own y range (Fig. 12 also the first [`START_UNTIL`], where the
//!   initial conditions differ).
//! * Each run has its own colour, line pattern (solid, dashed, dash-dot, ...) and mark (circle,
//!   square, triangle, ...; the marks of different runs at different times), the same in every
//!   figure; one legend per figure.
//! * Desired / true values are long-dashed: one black curve where every run's are identical,
//!   else one per group of runs with identical values, in the colour of the group's first run.
//! * A diverged run (its series stops at the divergence) is labelled "… (diverged at t = …)"
//!   and ends in a cross.
//! * Figures 9-11 show only the laws that estimate the paper's parameters w1, w2, I_M (ECAA,
//!   the new scheme): the ASMC's switching gain and the PID's constants are not estimates of
//!   them.

use super::series::{Sample, TimeSeries};
use crate::control::V3;
use crate::plotting::{
    color, full_range, usable, write_figure, Curve, Mark, Panel, PathFigure, StackedFigure, Stroke, Window, REFERENCE,
};
use anyhow::{ensure, Result};
use std::path::{Path, PathBuf};

/// Start of the "steady" window of Figures 3, 6, 7 and 12, s: the t = 0 transient of the rate
/// loop (K1 ≈ 10³ rad/s) has long decayed, the helix, w2(t) and the inertia step at t = 4 s remain.
pub const STEADY_FROM: f64 = 0.5;
/// End of the "start" window of Figure 12, s: the transient from the initial rates of eq (50).
pub const START_UNTIL: f64 = 0.02;
/// Width of desired / true curves drawn per run (thinner than the runs' own), px.
const REFERENCE_WIDTH: u32 = 1;
/// Relative tolerance under which two runs' desired (or true) signals count as identical.
const SAME_SIGNAL: f64 = 1e-9;

/// One run as drawn.
#[derive(Clone, Copy, Debug)]
pub struct PlotRun<'a> {
    /// Its samples; `series.label` names it in the legends.
    pub series: &'a TimeSeries,
    /// Simulated time at which the run diverged (its series stops there), s.
    pub diverged_at: Option<f64>,
    /// Whether the law estimates the paper's parameters w1, w2, I_M (ECAA and the new scheme):
    /// only such runs appear in Figures 9-11.
    pub estimates_parameters: bool,
}

impl<'a> PlotRun<'a> {
    /// A run that did not diverge and estimates the paper's parameters.
    pub fn adaptive(series: &'a TimeSeries) -> Self {
        Self { series, diverged_at: None, estimates_parameters: true }
    }
}

/// A run with its fixed look: the i-th run of a figure set gets colour, pattern and mark i,
/// whichever figure it appears in.
#[derive(Clone, Copy)]
struct Styled<'a> {
    run: PlotRun<'a>,
    index: usize,
}

impl Styled<'_> {
    /// The legend label: the run's label, with the divergence time if it diverged.
    fn label(&self) -> String {
        match self.run.diverged_at {
            Some(t) => format!("{} (diverged at t = {})", self.run.series.label, seconds(t)),
            None => self.run.series.label.clone(),
        }
    }

    /// The curve `(t, value(sample)[axis])` of this run, in its colour, pattern and mark.
    fn curve(&self, axis: usize, value: impl Fn(&Sample) -> V3) -> Curve<(f64, f64)> {
        let samples = &self.run.series.samples;
        let curve = Curve::xy(
            self.label(),
            color(self.index),
            Stroke::nth(self.index),
            samples.iter().map(|s| (s.t, value(s)[axis])),
        )
        .with_mark(Mark::nth(self.index));
        self.with_end(curve)
    }

    /// `curve` with a cross at its last point if the run diverged.
    fn with_end<P>(&self, curve: Curve<P>) -> Curve<P> {
        if self.run.diverged_at.is_some() {
            curve.with_end_mark(Mark::Cross)
        } else {
            curve
        }
    }
}

/// `t` in s or ms, to three significant digits or so.
fn seconds(t: f64) -> String {
    if t >= 1.0 {
        format!("{t:.2} s")
    } else if t >= 0.1 {
        format!("{t:.3} s")
    } else {
        format!("{:.2} ms", t * 1e3)
    }
}

fn styled<'a>(runs: &[PlotRun<'a>]) -> Vec<Styled<'a>> {
    runs.iter().enumerate().map(|(index, &run)| Styled { run, index }).collect()
}

/// Figures 3-11 for one scenario / initial condition, one curve per controller run.
/// Writes `{prefix}_fig03_rates.{png,svg}`, `_fig04_angles`, `_fig05_positions`, `_fig06_torques`,
/// `_fig07_errors` (rate tracking errors nu - nu_d), `_fig08_path3d` (3-D x,y,z path with desired path),
/// `_fig09_w1`, `_fig10_w2`, `_fig11_w3` (adaptive estimates est_w* with the true values true_w1, true_w2,
/// true_inertia dashed; only the runs with `estimates_parameters`) into `dir`, returns every path
/// written. `title` goes in each figure caption.
pub fn plot_scenario(dir: &Path, prefix: &str, title: &str, runs: &[PlotRun]) -> Result<Vec<PathBuf>> {
    ensure!(!runs.is_empty(), "plot_scenario: no runs to plot");
    let all = styled(runs);
    let adaptive: Vec<Styled> = all.iter().copied().filter(|s| s.run.estimates_parameters).collect();
    let t_range = time_range(runs);
    let steady = steady_window(t_range);
    let mut written = Vec::new();
    let figure = |name: &str, panels: Vec<Panel>, windows: Vec<Window>| StackedFigure {
        windows,
        shared_legend: true,
        ..StackedFigure::new(format!("{title} — {name}"), t_range, panels)
    };

    let rates = figure(
        "Fig. 3: angular rates",
        stacked_panels(&all, &["p (rad/s)", "q (rad/s)", "r (rad/s)"], |s| s.rates, Some(|s: &Sample| s.rates_d)),
        steady.clone(),
    );
    written.extend(write_figure(dir, &format!("{prefix}_fig03_rates"), &rates)?);

    let angles = figure(
        "Fig. 4: Euler angles",
        stacked_panels(&all, &["φ (rad)", "θ (rad)", "ψ (rad)"], |s| s.euler, Some(|s: &Sample| s.euler_d)),
        Vec::new(),
    );
    written.extend(write_figure(dir, &format!("{prefix}_fig04_angles"), &angles)?);

    let positions = figure(
        "Fig. 5: positions",
        stacked_panels(&all, &["x (m)", "y (m)", "z (m)"], |s| s.position, Some(|s: &Sample| s.position_d)),
        Vec::new(),
    );
    written.extend(write_figure(dir, &format!("{prefix}_fig05_positions"), &positions)?);

    let torques = figure(
        "Fig. 6: control torques",
        stacked_panels(&all, &["τ_p (N·m)", "τ_q (N·m)", "τ_r (N·m)"], |s| s.torque, NO_REFERENCE),
        steady.clone(),
    );
    written.extend(write_figure(dir, &format!("{prefix}_fig06_torques"), &torques)?);

    let errors = figure(
        "Fig. 7: rate tracking errors ν2 − ν2d",
        stacked_panels(&all, &["e_p (rad/s)", "e_q (rad/s)", "e_r (rad/s)"], |s| s.rates - s.rates_d, NO_REFERENCE),
        steady,
    );
    written.extend(write_figure(dir, &format!("{prefix}_fig07_errors"), &errors)?);

    let path = PathFigure { caption: format!("{title} — Fig. 8: 3-D path"), curves: path_curves(&all) };
    written.extend(write_figure(dir, &format!("{prefix}_fig08_path3d"), &path)?);

    let w1 = figure(
        "Fig. 9: adaptive estimates θ1 of w1 (true values dashed)",
        estimate_panels(&adaptive, &["w1,p (–)", "w1,q (–)", "w1,r (–)"], |s| s.est_w1, |s| s.true_w1),
        Vec::new(),
    );
    written.extend(write_figure(dir, &format!("{prefix}_fig09_w1"), &w1)?);

    let w2 = figure(
        "Fig. 10: adaptive estimates θ2 of w2(t) (true values dashed)",
        estimate_panels(&adaptive, &["w2,p (rad/s²)", "w2,q (rad/s²)", "w2,r (rad/s²)"], |s| s.est_w2, |s| s.true_w2),
        Vec::new(),
    );
    written.extend(write_figure(dir, &format!("{prefix}_fig10_w2"), &w2)?);

    let w3 = figure(
        "Fig. 11: adaptive estimates θ3 of I_M(t) (true values dashed)",
        estimate_panels(
            &adaptive,
            &["I_M,x (kg·m²)", "I_M,y (kg·m²)", "I_M,z (kg·m²)"],
            |s| s.est_w3,
            |s| s.true_inertia,
        ),
        Vec::new(),
    );
    written.extend(write_figure(dir, &format!("{prefix}_fig11_w3"), &w3)?);

    Ok(written)
}

/// Figure 12: p, q, r of one controller for several initial conditions (one curve per run, labelled by
/// its label), over the full run, its first [`START_UNTIL`] and t ≥ [`STEADY_FROM`].
/// Writes `{prefix}_fig12_initial_conditions.{png,svg}`.
pub fn plot_initial_conditions(dir: &Path, prefix: &str, title: &str, runs: &[PlotRun]) -> Result<Vec<PathBuf>> {
    ensure!(!runs.is_empty(), "plot_initial_conditions: no runs to plot");
    let t_range = time_range(runs);
    let mut windows = Vec::new();
    if t_range.1 > START_UNTIL {
        windows
            .push(Window {
                t_range: (t_range.0, START_UNTIL), title: format!("start: t ≤ {} ms", START_UNTIL * 1e3)
            });
    }
    windows.extend(steady_window(t_range));
    let fig = StackedFigure {
        windows,
        shared_legend: true,
        ..StackedFigure::new(
            format!("{title} — Fig. 12: angular rates for several initial conditions"),
            t_range,
            stacked_panels(&styled(runs), &["p (rad/s)", "q (rad/s)", "r (rad/s)"], |s| s.rates, NO_REFERENCE),
        )
    };
    write_figure(dir, &format!("{prefix}_fig12_initial_conditions"), &fig)
}

/// The window t ≥ [`STEADY_FROM`] if the runs last longer.
fn steady_window((t0, t1): (f64, f64)) -> Vec<Window> {
    if t1 > STEADY_FROM && t0 < STEADY_FROM {
        vec![Window { t_range: (STEADY_FROM, t1), title: format!("zoom: t ≥ {STEADY_FROM} s") }]
    } else {
        Vec::new()
    }
}

/// Type hint for "no reference curve" in [`stacked_panels`].
const NO_REFERENCE: Option<fn(&Sample) -> V3> = None;

/// Three panels (one per axis): each run's `value`, plus the runs' `reference` ("desired").
fn stacked_panels(
    runs: &[Styled],
    y_descs: &[&str; 3],
    value: impl Fn(&Sample) -> V3 + Copy,
    reference: Option<impl Fn(&Sample) -> V3 + Copy>,
) -> Vec<Panel> {
    (0..3)
        .map(|axis| {
            let mut curves: Vec<_> = runs.iter().map(|r| r.curve(axis, value)).collect();
            if let Some(reference) = reference {
                curves.extend(reference_curves(runs, "desired", |s| reference(s)[axis]));
            }
            Panel { y_desc: y_descs[axis].to_string(), curves }
        })
        .collect()
}

/// Three panels of adaptive estimates with the true values dashed.
fn estimate_panels(
    runs: &[Styled],
    y_descs: &[&str; 3],
    estimate: impl Fn(&Sample) -> V3 + Copy,
    truth: impl Fn(&Sample) -> V3 + Copy,
) -> Vec<Panel> {
    (0..3)
        .map(|axis| {
            let mut curves: Vec<_> = runs.iter().map(|r| r.curve(axis, estimate)).collect();
            curves.extend(reference_curves(runs, "true", |s| truth(s)[axis]));
            Panel { y_desc: y_descs[axis].to_string(), curves }
        })
        .collect()
}

/// Whether two signals agree sample by sample where both exist (a diverged run's series is
/// shorter), to [`SAME_SIGNAL`] of their magnitude.
fn same_signal<P: Copy>(a: &[P], b: &[P], distance: impl Fn(P, P) -> f64, magnitude: impl Fn(P) -> f64) -> bool {
    let scale = a.iter().chain(b).map(|&p| magnitude(p)).filter(|m| usable(*m)).fold(0.0, f64::max);
    a.iter().zip(b).all(|(&p, &q)| {
        let d = distance(p, q);
        d <= SAME_SIGNAL * scale.max(1e-300) || (!usable(magnitude(p)) && !usable(magnitude(q)))
    })
}

/// Groups of runs (indices into `signals`) whose signals are identical ([`same_signal`]), in
/// order of their first run.
fn identical_groups<P: Copy>(
    signals: &[Vec<P>],
    distance: impl Fn(P, P) -> f64 + Copy,
    magnitude: impl Fn(P) -> f64 + Copy,
) -> Vec<Vec<usize>> {
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for (i, s) in signals.iter().enumerate() {
        match groups.iter_mut().find(|g| same_signal(&signals[g[0]], s, distance, magnitude)) {
            Some(g) => g.push(i),
            None => groups.push(vec![i]),
        }
    }
    groups
}

/// The reference curves (`name` = "desired" or "true") of `runs`: one black curve if every run's
/// is the same, else one per group of identical ones, thin, in the colour of its first run and
/// labelled with the group's runs. Each group is drawn from its longest run.
fn reference_curves(runs: &[Styled], name: &str, reference: impl Fn(&Sample) -> f64 + Copy) -> Vec<Curve<(f64, f64)>> {
    let signals: Vec<Vec<(f64, f64)>> =
        runs.iter().map(|r| r.run.series.samples.iter().map(|s| (s.t, reference(s))).collect()).collect();
    let groups =
        identical_groups(&signals, |a, b| (a.0 - b.0).abs().max((a.1 - b.1).abs()), |p| p.1.abs().max(p.0.abs()));
    let longest = |g: &[usize]| g.iter().copied().max_by_key(|&i| signals[i].len()).unwrap_or(g[0]);
    if groups.len() == 1 {
        let i = longest(&groups[0]);
        return vec![Curve::xy(name, REFERENCE, Stroke::Reference, signals[i].iter().copied())];
    }
    groups
        .iter()
        .map(|g| {
            let names: Vec<&str> = g.iter().map(|&i| runs[i].run.series.label.as_str()).collect();
            let first = &runs[g[0]];
            Curve::xy(
                format!("{name} ({})", names.join(", ")),
                color(first.index),
                Stroke::Reference,
                signals[longest(g)].iter().copied(),
            )
            .with_width(REFERENCE_WIDTH)
        })
        .collect()
}

/// The 3-D path of every run, plus the desired paths (as [`reference_curves`]).
fn path_curves(runs: &[Styled]) -> Vec<Curve<(f64, f64, f64)>> {
    let points = |run: &TimeSeries, value: fn(&Sample) -> V3| -> Vec<Option<(f64, f64, f64)>> {
        run.samples
            .iter()
            .map(|s| {
                let p = value(s);
                p.iter().all(|v| usable(*v)).then_some((p.x, p.y, p.z))
            })
            .collect()
    };
    let mut curves: Vec<_> = runs
        .iter()
        .map(|r| {
            let segments = crate::plotting::segments(points(r.run.series, |s| s.position).into_iter());
            r.with_end(
                Curve::new(r.label(), color(r.index), Stroke::nth(r.index), segments).with_mark(Mark::nth(r.index)),
            )
        })
        .collect();
    let desired: Vec<Vec<(f64, f64, f64)>> = runs
        .iter()
        .map(|r| r.run.series.samples.iter().map(|s| (s.position_d.x, s.position_d.y, s.position_d.z)).collect())
        .collect();
    let distance =
        |a: (f64, f64, f64), b: (f64, f64, f64)| (a.0 - b.0).abs().max((a.1 - b.1).abs()).max((a.2 - b.2).abs());
    let magnitude = |a: (f64, f64, f64)| a.0.abs().max(a.1.abs()).max(a.2.abs());
    let groups = identical_groups(&desired, distance, magnitude);
    let single = groups.len() == 1;
    for g in &groups {
        let longest = g.iter().copied().max_by_key(|&i| desired[i].len()).unwrap_or(g[0]);
        let segments = crate::plotting::segments(points(runs[longest].run.series, |s| s.position_d).into_iter());
        let curve = if single {
            Curve::new("desired", REFERENCE, Stroke::Reference, segments)
        } else {
            let names: Vec<&str> = g.iter().map(|&i| runs[i].run.series.label.as_str()).collect();
            Curve::new(format!("desired ({})", names.join(", ")), color(runs[g[0]].index), Stroke::Reference, segments)
                .with_width(REFERENCE_WIDTH)
        };
        curves.push(curve);
    }
    curves
}

/// [t_first, t_last] over all runs (the full run, no margin), guarded against degenerate data.
fn time_range(runs: &[PlotRun]) -> (f64, f64) {
    full_range(runs.iter().flat_map(|r| r.series.samples.iter().map(|s| s.t)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn synthetic(label: &str, phase: f64, gain: f64) -> TimeSeries {
        let samples = (0..400)
            .map(|k| {
                let t = k as f64 * 0.025;
                let w = |a: f64, f: f64| {
                    V3::new(a * (f * t + phase).sin(), a * (f * t + phase + 1.0).sin(), a * (f * t + phase + 2.0).cos())
                };
                let decay = (-t).exp();
                Sample {
                    t,
                    position: V3::new(t.cos() * (1.0 + 0.1 * decay), t.sin(), 0.2 * t) * gain,
                    position_d: V3::new(t.cos(), t.sin(), 0.2 * t),
                    euler: w(0.3 * gain, 1.0),
                    euler_d: w(0.3, 1.0),
                    rates: w(gain, 2.0) + V3::repeat(decay),
                    rates_d: w(1.0, 2.0),
                    torque: w(0.05 * gain, 3.0),
                    thrust: 9.81,
                    est_w1: V3::new(0.5, -0.5, 0.1) * (1.0 - decay),
                    est_w2: w(0.8, 0.7) * (1.0 - decay),
                    est_w3: V3::new(0.0082, 0.0082, 0.0149) * (1.0 + 0.2 * decay * gain),
                    true_w1: V3::new(0.5, -0.5, 0.1),
                    true_w2: w(1.0, 0.7),
                    // Constant truth: exercises the degenerate-range guard.
                    true_inertia: V3::new(0.0082, 0.0082, 0.0149),
                }
            })
            .collect();
        TimeSeries { label: label.to_string(), samples }
    }

    /// Removes a test directory. It may not exist (before the first run), and one left behind in
    /// the temporary directory is harmless, so a failure is ignored.
    #[allow(clippy::let_underscore_must_use)]
    fn remove_test_dir(dir: &Path) {
        let _ = std::fs::remove_dir_all(dir);
    }

    fn check(paths: &[PathBuf], caption: &str) {
        for p in paths {
            assert!(p.exists(), "{} missing", p.display());
            match p.extension().and_then(|e| e.to_str()) {
                Some("png") => {
                    let len = std::fs::metadata(p).unwrap().len();
                    assert!(len > 10_000, "{} is only {len} bytes", p.display());
                }
                Some("svg") => {
                    let text = std::fs::read_to_string(p).unwrap();
                    assert!(text.contains(caption), "{} lacks the caption", p.display());
                }
                other => panic!("unexpected extension {other:?} of {}", p.display()),
            }
        }
    }

    #[test]
    fn writes_all_figures() {
        let dir = std::env::temp_dir().join(format!("autopilot-plots-test-{}", std::process::id()));
        remove_test_dir(&dir);
        let a = synthetic("ecaa", 0.0, 1.0);
        let mut b = synthetic("new", 0.4, 1.2);
        // A non-finite sample must be skipped, not break the figure.
        b.samples[100].rates.x = f64::NAN;
        b.samples[101].position.y = f64::INFINITY;

        let title = "Synthetic scenario";
        let paths = plot_scenario(&dir, "scen", title, &[PlotRun::adaptive(&a), PlotRun::adaptive(&b)]).unwrap();
        assert_eq!(paths.len(), 18);
        for fig in [
            "fig03_rates",
            "fig04_angles",
            "fig05_positions",
            "fig06_torques",
            "fig07_errors",
            "fig08_path3d",
            "fig09_w1",
            "fig10_w2",
            "fig11_w3",
        ] {
            for ext in ["png", "svg"] {
                assert!(paths.contains(&dir.join(format!("scen_{fig}.{ext}"))), "{fig}.{ext} not returned");
            }
        }
        check(&paths, title);

        let paths =
            plot_initial_conditions(&dir, "ic", "Initial conditions", &[PlotRun::adaptive(&a), PlotRun::adaptive(&b)])
                .unwrap();
        assert_eq!(
            paths,
            vec![dir.join("ic_fig12_initial_conditions.png"), dir.join("ic_fig12_initial_conditions.svg")]
        );
        check(&paths, "Initial conditions");

        // No temporary files are left behind.
        let leftovers: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
            .collect();
        assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
        remove_test_dir(&dir);
    }

    #[test]
    fn degenerate_runs_still_plot() {
        let dir = std::env::temp_dir().join(format!("autopilot-plots-degenerate-{}", std::process::id()));
        remove_test_dir(&dir);
        let empty = TimeSeries { label: "empty".to_string(), samples: Vec::new() };
        let mut nan = synthetic("nan", 0.0, 1.0);
        for s in &mut nan.samples {
            s.rates = V3::repeat(f64::NAN);
            s.position = V3::repeat(f64::INFINITY);
            s.est_w1 = V3::zeros();
        }
        let constant = TimeSeries { label: "single".to_string(), samples: vec![Sample::default()] };
        let runs = [PlotRun::adaptive(&nan), PlotRun::adaptive(&empty), PlotRun::adaptive(&constant)];
        let paths = plot_scenario(&dir, "deg", "Degenerate", &runs).unwrap();
        check(&paths, "Degenerate");
        let paths = plot_initial_conditions(&dir, "deg", "Degenerate", &[PlotRun::adaptive(&constant)]).unwrap();
        check(&paths, "Degenerate");
        assert!(plot_scenario(&dir, "none", "None", &[]).is_err());
        remove_test_dir(&dir);
    }

    /// Whether an SVG has a text element that reads exactly `text`.
    fn has_text(svg: &str, text: &str) -> bool {
        svg.contains(&format!("\n{text}\n</text>"))
    }

    /// The SVG text of figure `stem` in `dir`.
    fn svg(dir: &Path, stem: &str) -> String {
        std::fs::read_to_string(dir.join(format!("{stem}.svg"))).unwrap()
    }

    #[test]
    fn a_diverged_run_is_labelled_and_ends_in_a_cross() {
        let ok = synthetic("new", 0.0, 1.0);
        let mut bad = synthetic("ecaa", 0.4, 1.2);
        bad.samples.truncate(3);
        let runs = styled(&[
            PlotRun::adaptive(&ok),
            PlotRun { series: &bad, diverged_at: Some(0.0625), estimates_parameters: true },
        ]);
        let panels = stacked_panels(&runs, &["p", "q", "r"], |s| s.rates, NO_REFERENCE);
        for panel in &panels {
            assert_eq!(panel.curves[0].label, "new");
            assert_eq!(panel.curves[0].end_mark, None);
            assert_eq!(panel.curves[1].label, "ecaa (diverged at t = 62.50 ms)");
            assert_eq!(panel.curves[1].end_mark, Some(Mark::Cross));
            assert_eq!(panel.curves[1].segments.iter().flatten().count(), 3);
        }
        let path = path_curves(&runs);
        assert_eq!(path[1].end_mark, Some(Mark::Cross));
        assert_eq!(seconds(2.5), "2.50 s");
        assert_eq!(seconds(0.25), "0.250 s");

        let dir = std::env::temp_dir().join(format!("autopilot-plots-diverged-{}", std::process::id()));
        remove_test_dir(&dir);
        let paths = plot_scenario(&dir, "div", "Diverged", &[runs[0].run, runs[1].run]).unwrap();
        check(&paths, "Diverged");
        assert!(svg(&dir, "div_fig03_rates").contains("ecaa (diverged at t = 62.50 ms)"));
        remove_test_dir(&dir);
    }

    #[test]
    fn estimates_figures_show_only_laws_that_estimate_the_parameters() {
        let ecaa = synthetic("ecaa", 0.0, 1.0);
        let asmc = synthetic("asmc", 0.4, 1.2);
        let pid = synthetic("pid", 0.8, 0.8);
        let baseline = |series| PlotRun { series, diverged_at: None, estimates_parameters: false };
        let runs = [baseline(&asmc), PlotRun::adaptive(&ecaa), baseline(&pid)];
        let dir = std::env::temp_dir().join(format!("autopilot-plots-estimates-{}", std::process::id()));
        remove_test_dir(&dir);
        plot_scenario(&dir, "est", "Estimates", &runs).unwrap();
        for fig in ["est_fig09_w1", "est_fig10_w2", "est_fig11_w3"] {
            let text = svg(&dir, fig);
            assert!(has_text(&text, "ecaa"), "{fig} lacks ecaa");
            assert!(!has_text(&text, "asmc") && !has_text(&text, "pid"), "{fig} shows asmc or pid");
        }
        let rates = svg(&dir, "est_fig03_rates");
        assert!(["asmc", "pid", "ecaa"].iter().all(|l| has_text(&rates, l)));
        remove_test_dir(&dir);

        // ECAA keeps its colour (the second run's) in the estimates figures.
        let all = styled(&runs);
        let adaptive: Vec<Styled> = all.iter().copied().filter(|s| s.run.estimates_parameters).collect();
        let panels = estimate_panels(&adaptive, &["a", "b", "c"], |s| s.est_w2, |s| s.true_w2);
        assert_eq!(panels[0].curves[0].color, color(1));
        assert_eq!(panels[0].curves.len(), 2, "ecaa and one truth");
    }

    #[test]
    fn each_run_has_its_own_desired_signal_unless_they_are_identical() {
        // The same phase: the same commands, different responses.
        let a = synthetic("ecaa", 0.0, 1.0);
        let mut b = synthetic("new", 0.0, 1.2);
        let c = synthetic("pid", 0.0, 1.1);
        let runs = styled(&[PlotRun::adaptive(&a), PlotRun::adaptive(&b), PlotRun::adaptive(&c)]);
        let desired = |p: &Panel| p.curves.iter().skip(3).map(|c| c.label.clone()).collect::<Vec<_>>();
        let panels = stacked_panels(&runs, &["p", "q", "r"], |s| s.rates, Some(|s: &Sample| s.rates_d));
        assert_eq!(desired(&panels[0]), vec!["desired"]);
        assert_eq!(panels[0].curves[3].color, REFERENCE);

        for s in &mut b.samples {
            s.rates_d.x += 0.1 * s.t;
        }
        let runs = styled(&[PlotRun::adaptive(&a), PlotRun::adaptive(&b), PlotRun::adaptive(&c)]);
        let panels = stacked_panels(&runs, &["p", "q", "r"], |s| s.rates, Some(|s: &Sample| s.rates_d));
        assert_eq!(desired(&panels[0]), vec!["desired (ecaa, pid)", "desired (new)"]);
        assert_eq!(panels[0].curves[4].color, color(1));
        let (t, v) = panels[0].curves[4].segments[0][200];
        assert!((v - b.samples[200].rates_d.x).abs() < 1e-12 && t == b.samples[200].t, "new's own command");
        // The other axes are identical.
        assert_eq!(desired(&panels[1]), vec!["desired"]);

        // A diverged run's shorter command still matches the others where it exists.
        let mut short = synthetic("asmc", 0.0, 1.3);
        short.samples.truncate(10);
        let runs = styled(&[PlotRun::adaptive(&short), PlotRun::adaptive(&a)]);
        let panels = stacked_panels(&runs, &["p", "q", "r"], |s| s.rates, Some(|s: &Sample| s.rates_d));
        assert_eq!(panels[0].curves.len(), 3);
        assert_eq!(panels[0].curves[2].label, "desired");
        assert_eq!(panels[0].curves[2].segments[0].len(), a.samples.len(), "drawn from the longest run");
    }

    #[test]
    fn transient_figures_have_a_zoomed_column() {
        let a = synthetic("ecaa", 0.0, 1.0);
        let dir = std::env::temp_dir().join(format!("autopilot-plots-zoom-{}", std::process::id()));
        remove_test_dir(&dir);
        plot_scenario(&dir, "zoom", "Zoom", &[PlotRun::adaptive(&a)]).unwrap();
        plot_initial_conditions(&dir, "zoom", "Zoom", &[PlotRun::adaptive(&a)]).unwrap();
        for fig in ["zoom_fig03_rates", "zoom_fig06_torques", "zoom_fig07_errors", "zoom_fig12_initial_conditions"] {
            assert!(svg(&dir, fig).contains("zoom: t ≥ 0.5 s"), "{fig} has no zoom");
        }
        assert!(svg(&dir, "zoom_fig12_initial_conditions").contains("start: t ≤ 20 ms"));
        assert!(!svg(&dir, "zoom_fig04_angles").contains("zoom:"));
        remove_test_dir(&dir);
        assert!(steady_window((0.0, 0.002)).is_empty(), "no zoom into a run that ended early");
    }
}
