//! Subplots stacked vertically over a shared time axis, with event markers; optionally each
//! panel again over further time windows (columns), and one legend for the whole figure.

use super::axes::{min_max, padded_range, tick_formatter};
use super::figure::{draw_curve, titled, Curve, Figure, LegendSample, Look, LEGEND_SAMPLE};
use super::style::{PatternPath, Stroke, FONT};
use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::{
    ChartBuilder, Color, DrawingArea, DrawingBackend, IntoTextStyle, RGBColor, SeriesLabelPosition, Text, WHITE,
};
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Legend font size and row height of a shared legend, px.
const LEGEND_FONT: u32 = 14;
const LEGEND_ROW: u32 = 21;
/// Space between the entries of a shared legend, px.
const LEGEND_GAP: u32 = 26;
/// Panel title font size (when the figure has time windows), px.
const PANEL_TITLE_FONT: u32 = 15;
/// Left margin and y-label area of every panel (the event strip uses the same, so that its
/// time axis lines up with the panels'), px.
const MARGIN_LEFT: u32 = 10;
const Y_LABEL_AREA: u32 = 96;
const MARGIN_RIGHT: u32 = 24;
/// Event label font size and row height, px.
const EVENT_FONT: u32 = 13;
const EVENT_ROW: u32 = 17;
/// Event label rows at most (later labels share the last row).
const EVENT_ROWS: usize = 4;
/// Longest event label, characters.
const EVENT_LABEL_CHARS: usize = 48;
/// Estimated width of one label character, px.
const EVENT_CHAR_WIDTH: f64 = 7.5;

/// One subplot.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    pub y_desc: String,
    pub curves: Vec<Curve<(f64, f64)>>,
}

/// A moment to mark with a vertical line across every panel (fault, mode change, failsafe).
#[derive(Clone, Debug, PartialEq)]
pub struct Marker {
    /// s, on the figure's time axis.
    pub t: f64,
    pub label: String,
    pub color: RGBColor,
}

/// A further column of a [`StackedFigure`]: every panel again over `t_range`, its y range from
/// the data in that window only (so that a large transient does not hide the rest).
#[derive(Clone, Debug, PartialEq)]
pub struct Window {
    pub t_range: (f64, f64),
    /// Title of each panel of the column, e.g. "zoom: t ≥ 0.5 s".
    pub title: String,
}

/// Subplots stacked vertically, sharing the time axis; markers labelled in a strip on top.
#[derive(Clone, Debug, PartialEq)]
pub struct StackedFigure {
    pub caption: String,
    pub t_range: (f64, f64),
    pub panels: Vec<Panel>,
    pub markers: Vec<Marker>,
    /// Further columns over time windows (none: one column over `t_range`). With windows, each
    /// panel of the first column is titled "full run".
    pub windows: Vec<Window>,
    /// One legend above the panels for every curve label of the figure, instead of one legend
    /// per panel.
    pub shared_legend: bool,
}

impl StackedFigure {
    /// Panels over `t_range`, no markers, no windows, one legend per panel.
    pub fn new(caption: impl Into<String>, t_range: (f64, f64), panels: Vec<Panel>) -> Self {
        Self {
            caption: caption.into(),
            t_range,
            panels,
            markers: Vec::new(),
            windows: Vec::new(),
            shared_legend: false,
        }
    }
}

/// The points of `curve` with t in `[t0, t1]` (broken where they leave it); the end mark only if
/// the curve's last point lies in the window.
fn clip(curve: &Curve<(f64, f64)>, (t0, t1): (f64, f64)) -> Curve<(f64, f64)> {
    let inside = |p: &(f64, f64)| p.0 >= t0 && p.0 <= t1;
    let mut segments = Vec::new();
    for seg in &curve.segments {
        segments.extend(super::axes::segments(seg.iter().map(|p| inside(p).then_some(*p))));
    }
    let ends_inside = curve.segments.iter().flatten().last().is_some_and(inside);
    Curve { segments, end_mark: curve.end_mark.filter(|_| ends_inside), ..curve.map_points(|p| *p) }
}

/// The curve labels and looks of the figure, each label once, in order of appearance.
fn legend_entries(panels: &[Panel]) -> Vec<(String, Look)> {
    let mut out: Vec<(String, Look)> = Vec::new();
    for c in panels.iter().flat_map(|p| &p.curves) {
        if !out.iter().any(|(l, _)| *l == c.label) {
            out.push((c.label.clone(), c.look()));
        }
    }
    out
}

/// Rows of a shared legend: the entries' (row, x offset) on an area `width` px wide, given
/// each entry's width.
fn legend_layout(widths: &[u32], width: u32) -> Vec<(u32, u32)> {
    let (mut row, mut x) = (0, 0);
    widths
        .iter()
        .map(|&w| {
            if x > 0 && x + w > width {
                row += 1;
                x = 0;
            }
            let at = (row, x);
            x += w + LEGEND_GAP;
            at
        })
        .collect()
}

/// Draws one legend for every curve label of `panels` at the top of `area`; returns the area below.
fn draw_shared_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panels: &[Panel],
) -> Result<DrawingArea<DB, Shift>>
where
    DB::ErrorType: 'static,
{
    let entries = legend_entries(panels);
    if entries.is_empty() {
        return Ok(area.clone());
    }
    let style = (FONT, LEGEND_FONT).into_text_style(area).pos(Pos::new(HPos::Left, VPos::Center));
    let side = MARGIN_LEFT + 12;
    let width = area.dim_in_pixel().0.saturating_sub(2 * side);
    let mut widths = Vec::new();
    for (label, _) in &entries {
        widths.push(LEGEND_SAMPLE as u32 + 8 + area.estimate_text_size(label, &style)?.0);
    }
    let layout = legend_layout(&widths, width);
    let rows = layout.iter().map(|(r, _)| r + 1).max().unwrap_or(1);
    // Centre each row.
    for ((label, look), &(row, x)) in entries.iter().zip(&layout) {
        let row_width: u32 =
            layout.iter().zip(&widths).filter(|((r, _), _)| *r == row).map(|((_, x), w)| x + w).max().unwrap_or(0);
        let left = (side + width.saturating_sub(row_width) / 2 + x) as i32;
        let y = (4 + row * LEGEND_ROW + LEGEND_ROW / 2) as i32;
        area.draw(&LegendSample::new((left, y), *look))?;
        area.draw_text(label, &style, (left + LEGEND_SAMPLE + 8, y))?;
    }
    Ok(area.split_vertically(rows * LEGEND_ROW + 10).1)
}

/// Greedy rows for labels starting at `starts` (sorted by time) of `widths` (time units):
/// the first row whose last label ends before this one starts.
fn label_rows(starts: &[f64], widths: &[f64]) -> Vec<usize> {
    let mut row_end = [f64::NEG_INFINITY; EVENT_ROWS];
    starts
        .iter()
        .zip(widths)
        .map(|(&t, &w)| {
            let row = row_end.iter().position(|&end| end < t).unwrap_or(EVENT_ROWS - 1);
            row_end[row] = t + w;
            row
        })
        .collect()
}

fn short(label: &str) -> String {
    if label.chars().count() <= EVENT_LABEL_CHARS {
        label.to_string()
    } else {
        format!("{}…", label.chars().take(EVENT_LABEL_CHARS - 1).collect::<String>())
    }
}

impl StackedFigure {
    fn visible_markers(&self) -> Vec<&Marker> {
        let (t0, t1) = self.t_range;
        let mut m: Vec<&Marker> = self.markers.iter().filter(|m| m.t >= t0 && m.t <= t1).collect();
        m.sort_by(|a, b| a.t.total_cmp(&b.t));
        m
    }

    /// Label texts and rows of `markers` on a time axis `width_px` wide.
    fn layout_labels(&self, markers: &[&Marker], width_px: f64) -> (Vec<String>, Vec<usize>) {
        let (t0, t1) = self.t_range;
        let per_px = (t1 - t0) / width_px.max(1.0);
        let labels: Vec<String> = markers.iter().map(|m| short(&m.label)).collect();
        let widths: Vec<f64> =
            labels.iter().map(|l| (l.chars().count() as f64 * EVENT_CHAR_WIDTH + 10.0) * per_px).collect();
        let starts: Vec<f64> = markers.iter().map(|m| m.t).collect();
        let rows = label_rows(&starts, &widths);
        (labels, rows)
    }

    /// The strip of marker labels above the panels, `rows` label rows high.
    fn draw_event_strip<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        markers: &[&Marker],
        rows: usize,
    ) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let (t0, t1) = self.t_range;
        let mut chart = ChartBuilder::on(area)
            .margin_left(MARGIN_LEFT)
            .margin_right(MARGIN_RIGHT)
            .y_label_area_size(Y_LABEL_AREA)
            .build_cartesian_2d(t0..t1, 0.0..rows as f64)?;
        let width_px = f64::from(chart.plotting_area().dim_in_pixel().0.max(1));
        let per_px = (t1 - t0) / width_px;
        let (labels, label_rows) = self.layout_labels(markers, width_px);
        for ((m, label), row) in markers.iter().zip(&labels).zip(label_rows) {
            let style = (FONT, EVENT_FONT).into_text_style(area).color(&m.color);
            let top = rows as f64 - row as f64;
            chart.draw_series(std::iter::once(PatternPath::new(
                vec![(m.t, 0.0), (m.t, top)],
                Stroke::Marker,
                m.color.stroke_width(1),
            )))?;
            chart.draw_series(std::iter::once(Text::new(label.clone(), (m.t + 3.0 * per_px, top), style)))?;
        }
        Ok(())
    }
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
        let mut body = titled(root, &self.caption)?;
        if self.shared_legend {
            body = draw_shared_legend(&body, &self.panels)?;
        }
        let columns = 1 + self.windows.len();
        let markers = self.visible_markers();
        if !markers.is_empty() {
            // The rows the labels need, on the time axis width the first column's panels will have.
            let column = body.dim_in_pixel().0 / columns as u32;
            let width = f64::from(column.saturating_sub(MARGIN_LEFT + Y_LABEL_AREA + MARGIN_RIGHT));
            let rows = self.layout_labels(&markers, width).1.into_iter().max().unwrap_or(0) + 1;
            let (strip, rest) = body.split_vertically(rows as u32 * EVENT_ROW + 6);
            let strip = strip.split_evenly((1, columns)).swap_remove(0);
            self.draw_event_strip(&strip, &markers, rows)?;
            body = rest;
        }
        let mut ranges = vec![(self.t_range, None)];
        ranges.extend(self.windows.iter().map(|w| (w.t_range, Some(w.title.as_str()))));
        let areas = body.split_evenly((self.panels.len().max(1), columns));
        for (i, panel) in self.panels.iter().enumerate() {
            for (j, &(t_range, title)) in ranges.iter().enumerate() {
                let title = match title {
                    Some(t) => Some(t),
                    None if columns > 1 => Some("full run"),
                    None => None,
                };
                if let Some(area) = areas.get(i * columns + j) {
                    self.draw_panel(area, panel, t_range, title, &markers)?;
                }
            }
        }
        root.present()?;
        Ok(())
    }
}

impl StackedFigure {
    /// One panel over `t_range` (curves clipped to it, y range from what is left).
    fn draw_panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        panel: &Panel,
        (t0, t1): (f64, f64),
        title: Option<&str>,
        markers: &[&Marker],
    ) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let clipped;
        let panel = if (t0, t1) == self.t_range {
            panel
        } else {
            clipped = Panel {
                y_desc: panel.y_desc.clone(),
                curves: panel.curves.iter().map(|c| clip(c, (t0, t1))).collect(),
            };
            &clipped
        };
        let t_fmt = tick_formatter(t0, t1);
        let (lo, hi) = min_max(panel.curves.iter().flat_map(|c| c.segments.iter().flatten().map(|p| p.1)));
        let (y0, y1) = padded_range(lo, hi);
        let y_fmt = tick_formatter(y0, y1);
        let mut builder = ChartBuilder::on(area);
        builder
            .margin_top(6)
            .margin_bottom(4)
            .margin_left(MARGIN_LEFT)
            .margin_right(MARGIN_RIGHT)
            .x_label_area_size(42)
            .y_label_area_size(Y_LABEL_AREA);
        if let Some(title) = title {
            builder.caption(title, (FONT, PANEL_TITLE_FONT));
        }
        let mut chart = builder.build_cartesian_2d(t0..t1, y0..y1)?;
        let x_labels = if self.windows.is_empty() { 12 } else { 7 };
        chart
            .configure_mesh()
            .x_desc("t (s)")
            .y_desc(panel.y_desc.as_str())
            .x_label_formatter(&t_fmt)
            .y_label_formatter(&y_fmt)
            .x_labels(x_labels)
            .y_labels(6)
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 16))
            .light_line_style(RGBColor(238, 238, 238))
            .bold_line_style(RGBColor(205, 205, 205))
            .draw()?;
        chart.draw_series(
            markers.iter().filter(|m| m.t >= t0 && m.t <= t1).map(|m| {
                PatternPath::new(vec![(m.t, y0), (m.t, y1)], Stroke::Marker, m.color.mix(0.8).stroke_width(1))
            }),
        )?;
        for curve in &panel.curves {
            draw_curve(&mut chart, curve)?;
        }
        if !self.shared_legend {
            let position = legend_position(panel, (t0, t1), (y0, y1), chart.plotting_area().dim_in_pixel());
            chart
                .configure_series_labels()
                .position(position)
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(160, 160, 160))
                .label_font((FONT, 14))
                .margin(8)
                .legend_area_size(36)
                .draw()?;
        }
        Ok(())
    }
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
    // Estimated legend box in pixels (14 px labels, 36 px legend icons, 8 px margins), as a
    // fraction of the plotting area.
    let chars = panel.curves.iter().map(|c| c.label.chars().count()).max().unwrap_or(0) as f64;
    let (w, h) = (f64::from(w.max(1)), f64::from(h.max(1)));
    let bw = ((58.0 + 8.0 * chars) / w).min(1.0);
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn event_labels_take_the_first_free_row() {
        // Two overlapping labels, then one after both, then many at once.
        assert_eq!(label_rows(&[0.0, 1.0, 5.0], &[2.0, 2.0, 1.0]), vec![0, 1, 0]);
        let rows = label_rows(&[0.0; 6], &[1.0; 6]);
        assert_eq!(rows, vec![0, 1, 2, 3, 3, 3]);
        assert_eq!(short("abc"), "abc");
        assert_eq!(short(&"x".repeat(100)).chars().count(), EVENT_LABEL_CHARS);
    }
}
