//! Figure writer: renders recorded runs as the paper's simulation figures (§IV).
//!
//! Every figure is written twice, as a 1200×900 PNG and as an SVG of the same size, from the
//! same drawing code (generic over the plotters [`DrawingBackend`]). All files are written
//! atomically (temporary file in the target directory, then rename).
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
//! Desired / true reference curves are black and dashed and are taken from the first run; a
//! later run whose true values differ from the first run's gets its own dashed truth curve in
//! its colour. Non-finite samples are skipped (the line is broken there), and axis ranges are
//! computed from the finite data with a margin, with a fallback for degenerate (constant or
//! empty) data. The time axis always spans the full run. Legends go to the corner of each
//! subplot that hides the fewest samples. Text is set in the vendored DejaVu Sans (registered
//! with plotters once per process), so figures render identically on every machine.

use super::series::{Sample, TimeSeries};
use crate::control::V3;
use anyhow::{ensure, Context, Result};
use plotters::chart::SeriesAnno;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::{
    BitMapBackend, ChartBuilder, ChartContext, Color, CoordTranslate, DashedLineSeries, DrawingArea, DrawingBackend,
    IntoDrawingArea, IntoTextStyle, LineSeries, PathElement, RGBColor, SVGBackend, SeriesLabelPosition, Text, BLACK,
    WHITE,
};
use plotters::style::{register_font, FontStyle};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::OnceLock;

/// Pixel size of every figure (PNG and SVG).
const SIZE: (u32, u32) = (1200, 900);
/// The font family registered for, and used by, all text.
const FONT: &str = "sans-serif";
/// Distinct run colours (the "tab10" palette).
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];
/// Colour of desired / true reference curves.
const REFERENCE: RGBColor = BLACK;
/// Values beyond this magnitude are treated like non-finite ones (a diverged run).
const MAX_ABS: f64 = 1e300;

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
        panels: stacked_panels(runs, &["φ (rad)", "θ (rad)", "ψ (rad)"], |s| s.euler, Some(|s: &Sample| s.euler_d)),
    };
    written.extend(write_figure(dir, &format!("{prefix}_fig04_angles"), &angles)?);

    let positions = StackedFigure {
        caption: format!("{title} — Fig. 5: positions"),
        t_range,
        panels: stacked_panels(runs, &["x (m)", "y (m)", "z (m)"], |s| s.position, Some(|s: &Sample| s.position_d)),
    };
    written.extend(write_figure(dir, &format!("{prefix}_fig05_positions"), &positions)?);

    let torques = StackedFigure {
        caption: format!("{title} — Fig. 6: control torques"),
        t_range,
        panels: stacked_panels(runs, &["τ_p (N·m)", "τ_q (N·m)", "τ_r (N·m)"], |s| s.torque, NO_REFERENCE),
    };
    written.extend(write_figure(dir, &format!("{prefix}_fig06_torques"), &torques)?);

    let errors = StackedFigure {
        caption: format!("{title} — Fig. 7: rate tracking errors ν2 − ν2d"),
        t_range,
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
        panels: estimate_panels(runs, &["w1,p (–)", "w1,q (–)", "w1,r (–)"], |s| s.est_w1, |s| s.true_w1),
    };
    written.extend(write_figure(dir, &format!("{prefix}_fig09_w1"), &w1)?);

    let w2 = StackedFigure {
        caption: format!("{title} — Fig. 10: adaptive estimates θ2 of w2(t) (true values dashed)"),
        t_range,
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
        panels: stacked_panels(runs, &["p (rad/s)", "q (rad/s)", "r (rad/s)"], |s| s.rates, NO_REFERENCE),
    };
    write_figure(dir, &format!("{prefix}_fig12_initial_conditions"), &fig)
}

/// Registers the vendored DejaVu Sans as `sans-serif` (once per process).
fn ensure_font() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED
        .get_or_init(|| register_font(FONT, FontStyle::Normal, include_bytes!("fonts/DejaVuSans.ttf")).is_ok());
    ensure!(ok, "the vendored font fonts/DejaVuSans.ttf could not be registered");
    Ok(())
}

/// Solid (runs) or dashed (references) line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Stroke {
    Solid,
    Dashed,
}

/// One legend entry: a line made of unbroken segments (breaks where samples are non-finite).
struct Curve<P> {
    label: String,
    color: RGBColor,
    stroke: Stroke,
    segments: Vec<Vec<P>>,
}

/// One subplot of a stacked figure.
struct Panel {
    y_desc: String,
    curves: Vec<Curve<(f64, f64)>>,
}

/// Subplots stacked vertically, sharing the time axis.
struct StackedFigure {
    caption: String,
    t_range: (f64, f64),
    panels: Vec<Panel>,
}

/// The 3-D path figure.
struct PathFigure {
    caption: String,
    curves: Vec<Curve<(f64, f64, f64)>>,
}

/// Anything that can be drawn on any plotters backend.
trait Figure {
    fn caption(&self) -> &str;
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static;
}

/// Type hint for "no reference curve" in [`stacked_panels`].
const NO_REFERENCE: Option<fn(&Sample) -> V3> = None;

fn usable(v: f64) -> bool {
    v.is_finite() && v.abs() < MAX_ABS
}

fn run_color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Splits a sequence of optional points into unbroken segments.
fn segments<P>(points: impl Iterator<Item = Option<P>>) -> Vec<Vec<P>> {
    let mut out: Vec<Vec<P>> = Vec::new();
    let mut current = Vec::new();
    for p in points {
        match p {
            Some(p) => current.push(p),
            None if !current.is_empty() => out.push(std::mem::take(&mut current)),
            None => {}
        }
    }
    if !current.is_empty() {
        out.push(current);
    }
    out
}

/// The curve `(t, value(sample)[axis])` of one run.
fn time_curve(
    label: &str,
    color: RGBColor,
    stroke: Stroke,
    run: &TimeSeries,
    axis: usize,
    value: impl Fn(&Sample) -> V3,
) -> Curve<(f64, f64)> {
    let points = run.samples.iter().map(|s| {
        let y = value(s)[axis];
        (usable(s.t) && usable(y)).then_some((s.t, y))
    });
    Curve { label: label.to_string(), color, stroke, segments: segments(points) }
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
                .map(|(i, run)| time_curve(&run.label, run_color(i), Stroke::Solid, run, axis, value))
                .collect();
            if let (Some(reference), Some(first)) = (reference, runs.first()) {
                curves.push(time_curve("desired", REFERENCE, Stroke::Dashed, first, axis, reference));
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
                panel.curves.push(time_curve(&label, run_color(i), Stroke::Dashed, run, axis, truth));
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
        Curve { label: label.to_string(), color, stroke, segments: segments(points) }
    };
    let mut curves: Vec<_> = runs
        .iter()
        .enumerate()
        .map(|(i, run)| path(&run.label, run_color(i), Stroke::Solid, run, |s| s.position))
        .collect();
    if let Some(first) = runs.first() {
        curves.push(path("desired", REFERENCE, Stroke::Dashed, first, |s| s.position_d));
    }
    curves
}

/// [t_first, t_last] over all runs (the full run, no margin), guarded against degenerate data.
fn time_range(runs: &[&TimeSeries]) -> (f64, f64) {
    let (lo, hi) = min_max(runs.iter().flat_map(|r| r.samples.iter().map(|s| s.t)));
    if lo < hi && (hi - lo).is_finite() {
        (lo, hi)
    } else {
        padded_range(lo, hi)
    }
}

/// Min and max of the usable values; (inf, -inf) if there are none.
fn min_max(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.filter(|v| usable(*v)).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
}

/// [lo, hi] widened by 5 % per side; a constant (or empty) data set gets a range around it.
fn padded_range(lo: f64, hi: f64) -> (f64, f64) {
    if lo > hi || !lo.is_finite() || !hi.is_finite() {
        return (-1.0, 1.0);
    }
    let scale = lo.abs().max(hi.abs());
    let span = hi - lo;
    if span <= 1e-9 * scale || span < 1e-280 {
        let center = 0.5 * (lo + hi);
        let half = if scale > 0.0 { (0.1 * scale).max(1e-9) } else { 1.0 };
        return (center - half, center + half);
    }
    let margin = 0.05 * span;
    (lo - margin, hi + margin)
}

/// Tick labels with a precision matching the axis span (scientific for very large/small values).
fn tick_formatter(lo: f64, hi: f64) -> impl Fn(&f64) -> String {
    let step = ((hi - lo) / 10.0).abs().max(f64::MIN_POSITIVE);
    let magnitude = lo.abs().max(hi.abs());
    let scientific = !(1e-3..1e5).contains(&magnitude);
    let digits = if scientific {
        (magnitude / step).log10().ceil().clamp(1.0, 6.0) as usize
    } else {
        (-step.log10()).ceil().clamp(0.0, 8.0) as usize
    };
    move |v: &f64| {
        let v = if v.abs() < step * 1e-6 { 0.0 } else { *v };
        if scientific && v != 0.0 {
            format!("{v:.digits$e}")
        } else {
            format!("{v:.digits$}")
        }
    }
}

/// Draws every segment of `curve` and registers its legend entry (also for an empty curve).
fn draw_curve<'a, DB, CT, P>(chart: &mut ChartContext<'a, DB, CT>, curve: &Curve<P>) -> Result<()>
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    CT: CoordTranslate<From = P>,
    P: Clone + 'static,
{
    let style = curve.color.stroke_width(2);
    let mut first = true;
    let label = |anno: &mut SeriesAnno<'a, DB>| {
        let anno = anno.label(curve.label.clone());
        match curve.stroke {
            Stroke::Solid => {
                anno.legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
            }
            Stroke::Dashed => {
                anno.legend(move |(x, y)| DashedPathElement::new(vec![(x, y), (x + 24, y)], 6, 3, style));
            }
        }
    };
    for segment in &curve.segments {
        let anno = match curve.stroke {
            Stroke::Solid => chart.draw_series(LineSeries::new(segment.iter().cloned(), style))?,
            Stroke::Dashed => chart.draw_series(DashedLineSeries::new(segment.iter().cloned(), 8, 5, style))?,
        };
        if first {
            label(anno);
            first = false;
        }
    }
    if first {
        let anno = chart.draw_series(std::iter::empty::<PathElement<P>>())?;
        label(anno);
    }
    Ok(())
}

impl Figure for StackedFigure {
    fn caption(&self) -> &str {
        &self.caption
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let body = root.titled(&self.caption, (FONT, 26))?;
        let (t0, t1) = self.t_range;
        let t_fmt = tick_formatter(t0, t1);
        for (panel, area) in self.panels.iter().zip(body.split_evenly((self.panels.len().max(1), 1))) {
            let (lo, hi) = min_max(panel.curves.iter().flat_map(|c| c.segments.iter().flatten().map(|p| p.1)));
            let (y0, y1) = padded_range(lo, hi);
            let y_fmt = tick_formatter(y0, y1);
            let mut chart = ChartBuilder::on(&area)
                .margin_top(6)
                .margin_bottom(4)
                .margin_left(10)
                .margin_right(24)
                .x_label_area_size(42)
                .y_label_area_size(96)
                .build_cartesian_2d(t0..t1, y0..y1)?;
            chart
                .configure_mesh()
                .x_desc("t (s)")
                .y_desc(panel.y_desc.as_str())
                .x_label_formatter(&t_fmt)
                .y_label_formatter(&y_fmt)
                .x_labels(12)
                .y_labels(6)
                .label_style((FONT, 14))
                .axis_desc_style((FONT, 16))
                .light_line_style(RGBColor(238, 238, 238))
                .bold_line_style(RGBColor(205, 205, 205))
                .draw()?;
            for curve in &panel.curves {
                draw_curve(&mut chart, curve)?;
            }
            let position = legend_position(panel, (t0, t1), (y0, y1), chart.plotting_area().dim_in_pixel());
            chart
                .configure_series_labels()
                .position(position)
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(160, 160, 160))
                .label_font((FONT, 14))
                .margin(8)
                .legend_area_size(30)
                .draw()?;
        }
        root.present()?;
        Ok(())
    }
}

impl Figure for PathFigure {
    fn caption(&self) -> &str {
        &self.caption
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let body = root.titled(&self.caption, (FONT, 26))?;
        let points = || self.curves.iter().flat_map(|c| c.segments.iter().flatten());
        let (x0, x1) = padded_range_of(points().map(|p| p.0));
        let (y0, y1) = padded_range_of(points().map(|p| p.1));
        let (z0, z1) = padded_range_of(points().map(|p| p.2));
        let (x_fmt, y_fmt, z_fmt) = (tick_formatter(x0, x1), tick_formatter(y0, y1), tick_formatter(z0, z1));
        // plotters' 3-D y axis is vertical, and (x, y_up, z) is left-handed in its projection:
        // chart coordinates are (x, z, −y) so that the path is shown right-handed, not mirrored.
        let y_fmt = move |v: &f64| y_fmt(&-v);
        let mut chart = ChartBuilder::on(&body).margin(20).build_cartesian_3d(x0..x1, z0..z1, -y1..-y0)?;
        chart.with_projection(|mut pb| {
            pb.yaw = 0.65;
            pb.pitch = 0.35;
            pb.scale = 0.8;
            pb.into_matrix()
        });
        chart
            .configure_axes()
            .x_formatter(&x_fmt)
            .y_formatter(&z_fmt)
            .z_formatter(&y_fmt)
            .x_labels(6)
            .y_labels(6)
            .z_labels(6)
            .label_style((FONT, 13))
            .light_grid_style(RGBColor(238, 238, 238))
            .max_light_lines(2)
            .draw()?;
        // Axis names beside the edges that carry the tick labels (this projection: the x ticks
        // on the front edge at y = y0, the y ticks on the front edge at x = x1, the z ticks on
        // the vertical edge at (x0, y0)).
        let desc = (FONT, 18).into_text_style(&body);
        let (xm, ym) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let axis_names = [
            ("x (m)", (xm, z0, -y0 + 0.22 * (y1 - y0))),
            ("y (m)", (x1 + 0.22 * (x1 - x0), z0, -ym)),
            ("z (m)", (x0, z1 + 0.06 * (z1 - z0), -y0)),
        ];
        chart.draw_series(axis_names.iter().map(|(name, pos)| Text::new(name.to_string(), *pos, desc.clone())))?;
        for curve in &self.curves {
            let curve = Curve {
                label: curve.label.clone(),
                color: curve.color,
                stroke: curve.stroke,
                segments: curve.segments.iter().map(|seg| seg.iter().map(|&(x, y, z)| (x, z, -y)).collect()).collect(),
            };
            draw_curve(&mut chart, &curve)?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font((FONT, 16))
            .margin(12)
            .legend_area_size(30)
            .draw()?;
        root.present()?;
        Ok(())
    }
}

fn padded_range_of(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = min_max(values);
    padded_range(lo, hi)
}

/// The legend corner (of eight candidates, upper right first) that hides the fewest data points.
fn legend_position(
    panel: &Panel,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    (w, h): (u32, u32),
) -> SeriesLabelPosition {
    use SeriesLabelPosition::{
        LowerLeft, LowerMiddle, LowerRight, MiddleLeft, MiddleRight, UpperLeft, UpperMiddle, UpperRight,
    };
    // Estimated legend box in pixels (14 px labels, 30 px legend icons, 8 px margins), as a
    // fraction of the plotting area.
    let chars = panel.curves.iter().map(|c| c.label.chars().count()).max().unwrap_or(0) as f64;
    let (w, h) = (f64::from(w.max(1)), f64::from(h.max(1)));
    let bw = ((52.0 + 8.0 * chars) / w).min(1.0);
    let bh = ((12.0 + 20.0 * panel.curves.len() as f64) / h).min(1.0);
    let (mx, my) = (8.0 / w, 8.0 / h);
    // Boxes in normalized coordinates (u right, v up): (u_min, v_min).
    let (left, center, right) = (mx, 0.5 - 0.5 * bw, 1.0 - mx - bw);
    let (bottom, middle, top) = (my, 0.5 - 0.5 * bh, 1.0 - my - bh);
    let candidates = [
        (UpperRight, right, top),
        (UpperLeft, left, top),
        (LowerRight, right, bottom),
        (LowerLeft, left, bottom),
        (UpperMiddle, center, top),
        (LowerMiddle, center, bottom),
        (MiddleRight, right, middle),
        (MiddleLeft, left, middle),
    ];
    let (sx, sy) = ((x1 - x0).max(f64::MIN_POSITIVE), (y1 - y0).max(f64::MIN_POSITIVE));
    let mut counts = [0usize; 8];
    let mut count = |u: f64, v: f64| {
        for (n, (_, bu, bv)) in counts.iter_mut().zip(&candidates) {
            if u >= *bu && u <= bu + bw && v >= *bv && v <= bv + bh {
                *n += 1;
            }
        }
    };
    for segment in panel.curves.iter().flat_map(|c| &c.segments) {
        let normalized = segment.iter().map(|&(x, y)| ((x - x0) / sx, (y - y0) / sy));
        let mut previous: Option<(f64, f64)> = None;
        for (u, v) in normalized {
            count(u, v);
            if let Some((pu, pv)) = previous {
                // The midpoint too, so that sparse samples still mark the line between them.
                count(0.5 * (u + pu), 0.5 * (v + pv));
            }
            previous = Some((u, v));
        }
    }
    let best = (0..candidates.len()).min_by_key(|&i| (counts[i], i)).unwrap_or(0);
    candidates[best].0.clone()
}

/// Distinguishes the temporary files of concurrent writers in one process.
static TMP_COUNTER: AtomicUsize = AtomicUsize::new(0);

/// Writes `{dir}/{stem}.png` and `{dir}/{stem}.svg` atomically; returns both paths.
fn write_figure(dir: &Path, stem: &str, fig: &impl Figure) -> Result<Vec<PathBuf>> {
    ensure_font()?;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;

    let png = dir.join(format!("{stem}.png"));
    let n = TMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    // The extension must stay `.png`: the bitmap backend picks the encoder from it.
    let tmp = dir.join(format!(".{stem}.{}.{n}.tmp.png", std::process::id()));
    let drawn = (|| {
        {
            let root = BitMapBackend::new(&tmp, SIZE).into_drawing_area();
            fig.draw(&root)?;
        }
        std::fs::rename(&tmp, &png).with_context(|| format!("renaming {} to {}", tmp.display(), png.display()))
    })();
    if let Err(e) = drawn {
        // Best-effort cleanup: the drawing error is the one to report, and the temporary file
        // may never have been created.
        #[allow(clippy::let_underscore_must_use)]
        let _ = std::fs::remove_file(&tmp);
        return Err(e.context(format!("writing {} ({})", png.display(), fig.caption())));
    }

    let svg = dir.join(format!("{stem}.svg"));
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, SIZE).into_drawing_area();
        fig.draw(&root).with_context(|| format!("drawing {} ({})", svg.display(), fig.caption()))?;
    }
    crate::fsutil::write_bytes_atomically(&svg, text.as_bytes())
        .with_context(|| format!("writing {}", svg.display()))?;

    Ok(vec![png, svg])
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

    #[test]
    fn ranges_are_guarded() {
        assert_eq!(padded_range(f64::INFINITY, f64::NEG_INFINITY), (-1.0, 1.0));
        assert_eq!(padded_range(0.0, 0.0), (-1.0, 1.0));
        let (lo, hi) = padded_range(2.0, 2.0);
        assert!(lo < 2.0 && hi > 2.0);
        let (lo, hi) = padded_range(0.0, 10.0);
        assert!((lo + 0.5).abs() < 1e-12 && (hi - 10.5).abs() < 1e-12);
        assert_eq!(min_max([1.0, f64::NAN, -2.0, f64::INFINITY].into_iter()), (-2.0, 1.0));
        assert_eq!(segments([Some(1), None, None, Some(2), Some(3), None].into_iter()), vec![vec![1], vec![2, 3]]);
    }
}
