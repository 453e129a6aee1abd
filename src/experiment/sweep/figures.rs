//! The sweep's figures: the distributions of fitness and effort per law, as box plots.
//!
//! `figures/fitness.{png,svg}` (average fitness of eq (47), %) and `figures/effort.{png,svg}`
//! (log₁₀ of ∫τ² dt over [0, T]: the laws differ by orders of magnitude). Each law is a box
//! from the first to the third quartile with its median, whiskers to the minimum and maximum,
//! and every run as a dot (spread sideways by a fixed pattern, so the figure is the same every
//! time). Diverged runs are left out; the x labels give each law's count.

use super::aggregate::{by_law, percentile, RunMetrics};
use crate::plotting::{color, padded_range_of, tick_formatter, write_figure, Figure, FONT};
use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::{
    ChartBuilder, Circle, Color, DrawingArea, DrawingBackend, PathElement, RGBColor, Rectangle, WHITE,
};
use std::path::{Path, PathBuf};

/// Half the width of a box, in law slots.
const BOX_HALF_WIDTH: f64 = 0.3;
/// Half the sideways spread of the dots, in law slots.
const DOT_SPREAD: f64 = 0.25;
/// Laws with more runs than this get no dots (the box says it all).
const MAX_DOTS: usize = 2000;

/// One box plot: a box per group.
pub struct BoxFigure {
    pub caption: String,
    pub y_desc: String,
    /// Label and values (any order; non-finite values are left out).
    pub groups: Vec<(String, Vec<f64>)>,
}

impl Figure for BoxFigure {
    fn caption(&self) -> &str {
        &self.caption
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let body = root.titled(&self.caption, (FONT, 24))?;
        let n = self.groups.len().max(1);
        let (y0, y1) = padded_range_of(self.groups.iter().flat_map(|g| g.1.iter().copied()));
        let y_fmt = tick_formatter(y0, y1);
        let labels: Vec<String> = self.groups.iter().map(|(l, v)| format!("{l} (n = {})", v.len())).collect();
        let x_fmt = |x: &f64| {
            let i = x.round();
            let slot = (i >= 0.0 && (x - i).abs() < 1e-6).then_some(i as usize);
            slot.and_then(|i| labels.get(i)).cloned().unwrap_or_default()
        };
        let mut chart = ChartBuilder::on(&body)
            .margin(20)
            .x_label_area_size(50)
            .y_label_area_size(90)
            .build_cartesian_2d(-0.5..n as f64 - 0.5, y0..y1)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n + 1)
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .y_desc(self.y_desc.as_str())
            .label_style((FONT, 16))
            .axis_desc_style((FONT, 16))
            .light_line_style(RGBColor(238, 238, 238))
            .bold_line_style(RGBColor(205, 205, 205))
            .draw()?;
        for (i, (_, values)) in self.groups.iter().enumerate() {
            let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
            v.sort_by(f64::total_cmp);
            let (Some(q1), Some(med), Some(q3)) = (percentile(&v, 0.25), percentile(&v, 0.5), percentile(&v, 0.75))
            else {
                continue;
            };
            let (lo, hi) = (v[0], v[v.len() - 1]);
            let (x, c) = (i as f64, color(i));
            let (l, r) = (x - BOX_HALF_WIDTH, x + BOX_HALF_WIDTH);
            chart.draw_series(std::iter::once(Rectangle::new([(l, q1), (r, q3)], c.mix(0.25).filled())))?;
            chart.draw_series(std::iter::once(Rectangle::new([(l, q1), (r, q3)], c.stroke_width(2))))?;
            let lines = [
                vec![(l, med), (r, med)],
                vec![(x, q3), (x, hi)],
                vec![(x, q1), (x, lo)],
                vec![(x - BOX_HALF_WIDTH / 2.0, hi), (x + BOX_HALF_WIDTH / 2.0, hi)],
                vec![(x - BOX_HALF_WIDTH / 2.0, lo), (x + BOX_HALF_WIDTH / 2.0, lo)],
            ];
            for (k, line) in lines.into_iter().enumerate() {
                chart
                    .draw_series(std::iter::once(PathElement::new(line, c.stroke_width(if k == 0 { 4 } else { 2 }))))?;
            }
            if values.len() <= MAX_DOTS {
                let dots = values.iter().filter(|y| y.is_finite()).enumerate().map(|(k, &y)| {
                    // Golden-ratio steps fill [−1, 1) evenly for any count.
                    let spread = ((k as f64 * 0.618_033_988_75).fract() * 2.0 - 1.0) * DOT_SPREAD;
                    Circle::new((x + spread, y), 3, RGBColor(40, 40, 40).mix(0.6).filled())
                });
                chart.draw_series(dots)?;
            }
        }
        root.present()?;
        Ok(())
    }
}

/// Writes `fitness` and `effort` (PNG + SVG) into `dir`; returns the paths.
pub fn write_figures(dir: &Path, name: &str, runs: &[RunMetrics]) -> Result<Vec<PathBuf>> {
    let laws = by_law(runs);
    let ok = |f: fn(&RunMetrics) -> Option<f64>| -> Vec<(String, Vec<f64>)> {
        laws.iter()
            .map(|(law, group)| (law.clone(), group.iter().filter(|r| !r.diverged).filter_map(|r| f(r)).collect()))
            .collect()
    };
    let diverged = runs.iter().filter(|r| r.diverged).count();
    let title = if name.is_empty() { "sweep".to_string() } else { format!("sweep {name}") };
    let note = format!("{} runs, {diverged} diverged and left out", runs.len());
    let fitness = BoxFigure {
        caption: format!("{title}: fitness per law ({note})"),
        y_desc: "average fitness of eq (47), %".into(),
        groups: ok(|r| r.fitness),
    };
    let effort = BoxFigure {
        caption: format!("{title}: torque effort per law ({note})"),
        y_desc: "log₁₀ ∫τ² dt over [0, T] (N²·m²·s)".into(),
        groups: ok(|r| r.effort.filter(|e| *e > 0.0).map(f64::log10)),
    };
    let mut files = write_figure(dir, "fitness", &fitness)?;
    files.extend(write_figure(dir, "effort", &effort)?);
    Ok(files)
}
