//! A 3-D path figure.

use super::axes::{padded_range_of, tick_formatter};
use super::figure::{draw_curve, titled, Curve, Figure};
use super::style::FONT;
use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::{
    ChartBuilder, Color, DrawingArea, DrawingBackend, IntoTextStyle, RGBColor, SeriesLabelPosition, Text, WHITE,
};

/// Curves in (x, y, z), right-handed, z up.
#[derive(Clone, Debug, PartialEq)]
pub struct PathFigure {
    pub caption: String,
    pub curves: Vec<Curve<(f64, f64, f64)>>,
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
        let body = titled(root, &self.caption)?;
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
            draw_curve(&mut chart, &curve.map_points(|&(x, y, z)| (x, z, -y)))?;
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
