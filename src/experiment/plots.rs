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
//! Each run has its own colour and line pattern (solid, dashed, dash-dot, ...). Desired / true
//! reference curves are black with long dashes and are taken from the first run; a later run
//! whose true values differ from the first run's gets its own long-dashed truth curve in its
//! colour.

use super::series::{Sample, TimeSeries};
use crate::control::V3;
use crate::plotting::{
    color, full_range, usable, write_figure, Curve, Panel, PathFigure, StackedFigure, Stroke, REFERENCE,
};
use anyhow::{ensure, Result};
use plotters::prelude::RGBColor;
use std::path::{Path, PathBuf};

/// Figures 3-11 for one scenario / initial condition, one curve per controller run.
/// Writes `{prefix}_fig03_rates.{png,svg}`, `_fig04_angles`, `_fig05_positions`, `_fig06_torques`,
/// `_fig07_errors` (rate tracking errors nu - nu_d), `_fig08_path3d` (3-D x,y,z path with desired path),
/// `_fig09_w1`, `_fig10_w2`, `_fig11_w3` (adaptive estimates est_w* with the true values true_w1, true_w2, true_inertia dashed)
/// into `dir`, returns every path written. `title` goes in each figure caption.
pub fn plot_scenario(dir: &Path, prefix: &str, title: &str, runs: &[&TimeSeries]) -> Result<Vec<PathBuf>> {
    ensure!(!runs.is_empty(), "plot_scenario: no runs to plot");
    let t_range = time_range(runs);
    let mut written = Vec::new();

    let rates = StackedFigure {
        caption: format!("{title} — Fig. 3: angular rates"),
        t_range,
        markers: Vec::new(),
        panels: stacked_panels(
            runs,
            &["p (rad/s)", "q (rad/s)", "r (rad/s)"],
            |s| s.rates,
            Some(|s: &Sample| s.rates_d),
        ),
    };
    written.extend(write_figure(dir, &format!("{prefix}_fig03_rates"), &rates)?);

    let angles = StackedFigure {
        caption: format!("{title} — Fig. 4: Euler angles"),
        t_range,
        markers: Vec::new(),
        panels: stacked_panels(runs, &["φ (rad)", "θ (rad)", "ψ (rad)"], |s| s.euler, Some(|s: &Sample| s.euler_d)),
    };
    written.extend(write_figure(dir, &format!("{prefix}_fig04_angles"), &angles)?);

    let positions = StackedFigure {
        caption: format!("{title} — Fig. 5: positions"),
        t_range,
        markers: Vec::new(),
        panels: stacked_panels(runs, &["x (m)", "y (m)", "z (m)"], |s| s.position, Some(|s: &Sample| s.position_d)),
    };
    written.extend(write_figure(dir, &format!("{prefix}_fig05_positions"), &positions)?);

    let torques = StackedFigure {
        caption: format!("{title} — Fig. 6: control torques"),
        t_range,
        markers: Vec::new(),
        panels: stacked_panels(runs, &["τ_p (N·m)", "τ_q (N·m)", "τ_r (N·m)"], |s| s.torque, NO_REFERENCE),
    };
    written.extend(write_figure(dir, &format!("{prefix}_fig06_torques"), &torques)?);

    let errors = StackedFigure {
        caption: format!("{title} — Fig. 7: rate tracking errors ν2 − ν2d"),
        t_range,
        markers: Vec::new(),
        panels: stacked_panels(
            runs,
            &["e_p (rad/s)", "e_q (rad/s)", "e_r (rad/s)"],
            |s| s.rates - s.rates_d,
            NO_REFERENCE,
        ),
    };
    written.extend(write_figure(dir, &format!("{prefix}_fig07_errors"), &errors)?);

    let path = PathFigure { caption: format!("{title} — Fig. 8: 3-D path"), curves: path_curves(runs) };
    written.extend(write_figure(dir, &format!("{prefix}_fig08_path3d"), &path)?);

    let w1 = StackedFigure {
        caption: format!("{title} — Fig. 9: adaptive estimates θ1 of w1 (true values dashed)"),
        t_range,
        markers: Vec::new(),
        panels: estimate_panels(runs, &["w1,p (–)", "w1,q (–)", "w1,r (–)"], |s| s.est_w1, |s| s.true_w1),
    };
    written.extend(write_figure(dir, &format!("{prefix}_fig09_w1"), &w1)?);

    let w2 = StackedFigure {
        caption: format!("{title} — Fig. 10: adaptive estimates θ2 of w2(t) (true values dashed)"),
        t_range,
        markers: Vec::new(),
        panels: estimate_panels(
            runs,
            &["w2,p (rad/s²)", "w2,q (rad/s²)", "w2,r (rad/s²)"],
            |s| s.est_w2,
            |s| s.true_w2,
        ),
    };
    written.extend(write_figure(dir, &format!("{prefix}_fig10_w2"), &w2)?);

    let w3 = StackedFigure {
        caption: format!("{title} — Fig. 11: adaptive estimates θ3 of I_M(t) (true values dashed)"),
        t_range,
        markers: Vec::new(),
        panels: estimate_panels(
            runs,
            &["I_M,x (kg·m²)", "I_M,y (kg·m²)", "I_M,z (kg·m²)"],
            |s| s.est_w3,
            |s| s.true_inertia,
        ),
    };
    written.extend(write_figure(dir, &format!("{prefix}_fig11_w3"), &w3)?);

    Ok(written)
}

/// Figure 12: p, q, r of one controller for several initial conditions (one curve per run, labelled by run.label).
/// Writes `{prefix}_fig12_initial_conditions.{png,svg}`.
pub fn plot_initial_conditions(dir: &Path, prefix: &str, title: &str, runs: &[&TimeSeries]) -> Result<Vec<PathBuf>> {
    ensure!(!runs.is_empty(), "plot_initial_conditions: no runs to plot");
    let fig = StackedFigure {
        caption: format!("{title} — Fig. 12: angular rates for several initial conditions"),
        t_range: time_range(runs),
        markers: Vec::new(),
        panels: stacked_panels(runs, &["p (rad/s)", "q (rad/s)", "r (rad/s)"], |s| s.rates, NO_REFERENCE),
    };
    write_figure(dir, &format!("{prefix}_fig12_initial_conditions"), &fig)
}

/// Type hint for "no reference curve" in [`stacked_panels`].
const NO_REFERENCE: Option<fn(&Sample) -> V3> = None;

/// The curve `(t, value(sample)[axis])` of one run.
fn time_curve(
    label: &str,
    color: RGBColor,
    stroke: Stroke,
    run: &TimeSeries,
    axis: usize,
    value: impl Fn(&Sample) -> V3,
) -> Curve<(f64, f64)> {
    Curve::xy(label, color, stroke, run.samples.iter().map(|s| (s.t, value(s)[axis])))
}

/// Three panels (one per axis): each run's `value`, plus the first run's `reference` (black dashed).
fn stacked_panels(
    runs: &[&TimeSeries],
    y_descs: &[&str; 3],
    value: impl Fn(&Sample) -> V3 + Copy,
    reference: Option<impl Fn(&Sample) -> V3 + Copy>,
) -> Vec<Panel> {
    (0..3)
        .map(|axis| {
            let mut curves: Vec<_> = runs
                .iter()
                .enumerate()
                .map(|(i, run)| time_curve(&run.label, color(i), Stroke::nth(i), run, axis, value))
                .collect();
            if let (Some(reference), Some(first)) = (reference, runs.first()) {
                curves.push(time_curve("desired", REFERENCE, Stroke::Reference, first, axis, reference));
            }
            Panel { y_desc: y_descs[axis].to_string(), curves }
        })
        .collect()
}

/// Three panels of adaptive estimates with the true values dashed: the first run's truth in black,
/// plus the truth of any later run whose true values differ from the first run's, in its colour.
fn estimate_panels(
    runs: &[&TimeSeries],
    y_descs: &[&str; 3],
    estimate: impl Fn(&Sample) -> V3 + Copy,
    truth: impl Fn(&Sample) -> V3 + Copy,
) -> Vec<Panel> {
    let mut panels = stacked_panels(runs, y_descs, estimate, Some(truth));
    let first_truth: Vec<V3> = runs.first().map(|r| r.samples.iter().map(truth).collect()).unwrap_or_default();
    for (axis, panel) in panels.iter_mut().enumerate() {
        if let Some(first_ref) = panel.curves.last_mut() {
            first_ref.label = "true".to_string();
        }
        for (i, run) in runs.iter().enumerate().skip(1) {
            let own: Vec<V3> = run.samples.iter().map(truth).collect();
            if own != first_truth {
                let label = format!("{} true", run.label);
                panel.curves.push(time_curve(&label, color(i), Stroke::Reference, run, axis, truth));
            }
        }
    }
    panels
}

/// The 3-D path of every run, plus the first run's desired path (black dashed).
fn path_curves(runs: &[&TimeSeries]) -> Vec<Curve<(f64, f64, f64)>> {
    let path = |label: &str, color, stroke, run: &TimeSeries, value: fn(&Sample) -> V3| {
        let points = run.samples.iter().map(|s| {
            let p = value(s);
            p.iter().all(|v| usable(*v)).then_some((p.x, p.y, p.z))
        });
        Curve { label: label.to_string(), color, stroke, segments: crate::plotting::segments(points) }
    };
    let mut curves: Vec<_> = runs
        .iter()
        .enumerate()
        .map(|(i, run)| path(&run.label, color(i), Stroke::nth(i), run, |s| s.position))
        .collect();
    if let Some(first) = runs.first() {
        curves.push(path("desired", REFERENCE, Stroke::Reference, first, |s| s.position_d));
    }
    curves
}

/// [t_first, t_last] over all runs (the full run, no margin), guarded against degenerate data.
fn time_range(runs: &[&TimeSeries]) -> (f64, f64) {
    full_range(runs.iter().flat_map(|r| r.samples.iter().map(|s| s.t)))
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
        let paths = plot_scenario(&dir, "scen", title, &[&a, &b]).unwrap();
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

        let paths = plot_initial_conditions(&dir, "ic", "Initial conditions", &[&a, &b]).unwrap();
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
        let paths = plot_scenario(&dir, "deg", "Degenerate", &[&nan, &empty, &constant]).unwrap();
        check(&paths, "Degenerate");
        let paths = plot_initial_conditions(&dir, "deg", "Degenerate", &[&constant]).unwrap();
        check(&paths, "Degenerate");
        assert!(plot_scenario(&dir, "none", "None", &[]).is_err());
        remove_test_dir(&dir);
    }
}
