//! A 2-D figure with equal scales on both axes (a top view of a path).

use super::axes::{padded_range_of, tick_formatter};
use super::figure::{draw_curve, titled, Curve, Figure, SIZE};
use super::style::FONT;
use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::{
    ChartBuilder, Circle, Color, DrawingArea, DrawingBackend, RGBColor, SeriesLabelPosition, WHITE,
};

/// Pixels around the plotting area (caption, margins, label areas), for the aspect ratio.
const FRAME: (u32, u32) = (40 + 80, 40 + 60 + 60);
/// Radius of the start-of-curve dot, px.
const START_DOT: i32 = 5;

/// Curves in a plane, one metre as long on both axes; each curve's start marked by a dot.
#[derive(Clone, Debug, PartialEq)]
pub struct PlaneFigure {
    pub caption: String,
    pub x_desc: String,
    pub y_desc: String,
    pub curves: Vec<Curve<(f64, f64)>>,
}

/// Widens the narrower of two ranges so that both have the same length per pixel.
fn equal_scale((x0, x1): (f64, f64), (y0, y1): (f64, f64), (w, h): (u32, u32)) -> ((f64, f64), (f64, f64)) {
    let (w, h) = (f64::from(w.max(1)), f64::from(h.max(1)));
    let per_px = ((x1 - x0) / w).max((y1 - y0) / h);
    let widen = |(a, b): (f64, f64), px: f64| {
        let (c, half) = (0.5 * (a + b), 0.5 * per_px * px);
        (c - half, c + half)
    };
    (widen((x0, x1), w), widen((y0, y1), h))
}

impl Figure for PlaneFigure {
    fn caption(&self) -> &str {
        &self.caption
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let body = titled(root, &self.caption)?;
        let points = || self.curves.iter().flat_map(|c| c.segments.iter().flatten());
        let x = padded_range_of(points().map(|p| p.0));
        let y = padded_range_of(points().map(|p| p.1));
        let ((x0, x1), (y0, y1)) = equal_scale(x, y, (SIZE.0 - FRAME.0, SIZE.1 - FRAME.1));
        let (x_fmt, y_fmt) = (tick_formatter(x0, x1), tick_formatter(y0, y1));
        let mut chart = ChartBuilder::on(&body)
            .margin(20)
            .x_label_area_size(60)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc(self.x_desc.as_str())
            .y_desc(self.y_desc.as_str())
            .x_label_formatter(&x_fmt)
            .y_label_formatter(&y_fmt)
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 16))
            .light_line_style(RGBColor(238, 238, 238))
            .bold_line_style(RGBColor(205, 205, 205))
            .draw()?;
        for curve in &self.curves {
            draw_curve(&mut chart, curve)?;
            if let Some(&start) = curve.segments.first().and_then(|s| s.first()) {
                chart.draw_series(std::iter::once(Circle::new(start, START_DOT, curve.color.filled())))?;
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font((FONT, 16))
            .margin(12)
            .legend_area_size(36)
            .draw()?;
        root.present()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_scale_widens_the_narrow_axis() {
        let ((x0, x1), (y0, y1)) = equal_scale((0.0, 10.0), (0.0, 1.0), (1000, 500));
        assert!(((x1 - x0) - 10.0).abs() < 1e-12);
        assert!(((y1 - y0) - 5.0).abs() < 1e-12 && (y0 + y1 - 1.0).abs() < 1e-12);
    }
}
