//! Colours, line patterns and the vendored font.

use anyhow::{ensure, Result};
use plotters::element::{Drawable, PointCollection};
use plotters::prelude::{DrawingBackend, RGBColor, ShapeStyle, BLACK};
use plotters::style::{register_font, FontStyle};
use plotters_backend::{BackendCoord, DrawingErrorKind};
use std::sync::OnceLock;

/// The font family registered for, and used by, all text.
pub const FONT: &str = "sans-serif";
/// Distinct curve colours (the "tab10" palette).
pub const PALETTE: [RGBColor; 10] = [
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
pub const REFERENCE: RGBColor = BLACK;

/// Registers the vendored DejaVu Sans as [`FONT`] (once per process), so that figures render
/// identically on every machine, without system fonts.
pub fn ensure_font() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED
        .get_or_init(|| register_font(FONT, FontStyle::Normal, include_bytes!("fonts/DejaVuSans.ttf")).is_ok());
    ensure!(ok, "the vendored font fonts/DejaVuSans.ttf could not be registered");
    Ok(())
}

/// The colour of curve `i`.
pub fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// A line pattern. Curves of one panel get different patterns as well as colours, so that they
/// stay apart in grey print; [`Stroke::Reference`] is kept for desired / true values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stroke {
    Solid,
    Dashed,
    DashDot,
    Dotted,
    DashDotDot,
    /// Long dashes: desired and true values.
    Reference,
    /// Fine dots: event markers.
    Marker,
}

impl Stroke {
    /// The patterns given to curves in turn.
    pub const CYCLE: [Stroke; 5] = [Stroke::Solid, Stroke::Dashed, Stroke::DashDot, Stroke::Dotted, Stroke::DashDotDot];

    /// The pattern of curve `i`.
    pub fn nth(i: usize) -> Self {
        Self::CYCLE[i % Self::CYCLE.len()]
    }

    /// Alternating on / off lengths in pixels (empty: solid).
    fn pattern(self) -> &'static [f32] {
        match self {
            Self::Solid => &[],
            Self::Dashed => &[7.0, 4.0],
            Self::DashDot => &[10.0, 4.0, 2.0, 4.0],
            Self::Dotted => &[2.0, 3.0],
            Self::DashDotDot => &[10.0, 3.0, 2.0, 3.0, 2.0, 3.0],
            Self::Reference => &[14.0, 6.0],
            Self::Marker => &[3.0, 3.0],
        }
    }
}

/// Shortest segment drawn, px: a finely sampled curve (a 7 s run at 1 ms has a point every
/// 0.1 px) would otherwise be drawn as a staircase of 1-px segments, each with its own wide-line
/// corners, which looks jagged.
const MIN_SEGMENT_PX: i32 = 3;

/// The points of a polyline (backend pixels) that are at least `min_px` from the last point kept;
/// the first and the last point are always kept.
fn thin(points: impl Iterator<Item = BackendCoord>, min_px: i32) -> Vec<BackendCoord> {
    let mut out: Vec<BackendCoord> = Vec::new();
    let mut last = None;
    for p in points {
        match out.last() {
            Some(&q) if (p.0 - q.0).pow(2) + (p.1 - q.1).pow(2) < min_px * min_px => last = Some(p),
            _ => {
                out.push(p);
                last = None;
            }
        }
    }
    out.extend(last);
    out
}

/// Draws `points` as polylines split at the vertices where the line turns by more than 90°: the
/// bitmap backend joins the segments of a wide polyline with miter joins, which at a near
/// reversal (a chattering torque) reach far out of the panel.
fn draw_polyline<DB: DrawingBackend>(
    backend: &mut DB,
    points: &[BackendCoord],
    style: &ShapeStyle,
) -> Result<(), DrawingErrorKind<DB::ErrorType>> {
    let mut start = 0;
    for i in 1..points.len().saturating_sub(1) {
        let (a, b, c) = (points[i - 1], points[i], points[i + 1]);
        let (u, v) = ((b.0 - a.0, b.1 - a.1), (c.0 - b.0, c.1 - b.1));
        let dot = i64::from(u.0) * i64::from(v.0) + i64::from(u.1) * i64::from(v.1);
        if dot < 0 {
            backend.draw_path(points[start..=i].iter().copied(), style)?;
            start = i;
        }
    }
    if points.len() > start + 1 || start == 0 {
        backend.draw_path(points[start..].iter().copied(), style)?;
    }
    Ok(())
}

/// A polyline drawn with a [`Stroke`] pattern that runs on across its vertices (in pixels, so
/// it looks the same at any sampling rate).
pub struct PatternPath<P> {
    points: Vec<P>,
    stroke: Stroke,
    style: ShapeStyle,
}

impl<P> PatternPath<P> {
    pub fn new(points: Vec<P>, stroke: Stroke, style: impl Into<ShapeStyle>) -> Self {
        Self { points, stroke, style: style.into() }
    }
}

impl<'a, P: 'a> PointCollection<'a, P> for &'a PatternPath<P> {
    type Point = &'a P;
    type IntoIter = &'a [P];
    fn point_iter(self) -> &'a [P] {
        &self.points
    }
}

impl<P, DB: DrawingBackend> Drawable<DB> for PatternPath<P> {
    fn draw<I: Iterator<Item = BackendCoord>>(
        &self,
        points: I,
        backend: &mut DB,
        _parent_dim: (u32, u32),
    ) -> Result<(), DrawingErrorKind<DB::ErrorType>> {
        let pattern = self.stroke.pattern();
        let points = thin(points, MIN_SEGMENT_PX);
        if pattern.is_empty() {
            return draw_polyline(backend, &points, &self.style);
        }
        let pixel = |(x, y): (f32, f32)| (x.round() as i32, y.round() as i32);
        let mut points = points.into_iter().map(|(x, y)| (x as f32, y as f32));
        let Some(mut a) = points.next() else { return Ok(()) };
        let (mut k, mut left, mut on) = (0, pattern[0], true);
        let mut dash = vec![pixel(a)];
        for b in points {
            let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
            let mut s = 0.0;
            while len - s > left {
                s += left;
                let p = pixel((a.0 + (b.0 - a.0) * s / len, a.1 + (b.1 - a.1) * s / len));
                if on {
                    dash.push(p);
                    draw_polyline(backend, &dash, &self.style)?;
                    dash.clear();
                } else {
                    dash.push(p);
                }
                on = !on;
                k = (k + 1) % pattern.len();
                left = pattern[k];
            }
            left -= len - s;
            if on {
                dash.push(pixel(b));
            }
            a = b;
        }
        if on && dash.len() > 1 {
            draw_polyline(backend, &dash, &self.style)?;
        }
        Ok(())
    }
}

/// A point symbol: drawn at intervals along a curve (so that curves that lie on top of each
/// other stay apart) and, larger, where a diverged run stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mark {
    Circle,
    Square,
    Triangle,
    Diamond,
    Plus,
    /// A cross: the end of a diverged run.
    Cross,
}

impl Mark {
    /// The symbols given to curves in turn (the cross is kept for divergences).
    pub const CYCLE: [Mark; 5] = [Mark::Circle, Mark::Square, Mark::Triangle, Mark::Diamond, Mark::Plus];

    /// The symbol of curve `i`.
    pub fn nth(i: usize) -> Self {
        Self::CYCLE[i % Self::CYCLE.len()]
    }

    /// Where along a curve this symbol's first mark goes, as a fraction of the spacing between
    /// marks: curves with different symbols put their marks at different times.
    pub fn phase(self) -> f64 {
        let i = Self::CYCLE.iter().position(|&m| m == self).unwrap_or(0);
        (i as f64 + 0.5) / Self::CYCLE.len() as f64
    }
}

/// One [`Mark`] at a point, `size` px from its centre to its edge.
pub struct MarkElement<P> {
    point: [P; 1],
    mark: Mark,
    size: i32,
    style: ShapeStyle,
}

impl<P> MarkElement<P> {
    pub fn new(point: P, mark: Mark, size: i32, style: impl Into<ShapeStyle>) -> Self {
        Self { point: [point], mark, size, style: style.into() }
    }
}

impl<P: Copy> MarkElement<P> {
    pub fn point(&self) -> P {
        self.point[0]
    }
}

impl<'a, P: 'a> PointCollection<'a, P> for &'a MarkElement<P> {
    type Point = &'a P;
    type IntoIter = &'a [P];
    fn point_iter(self) -> &'a [P] {
        &self.point
    }
}

impl<P, DB: DrawingBackend> Drawable<DB> for MarkElement<P> {
    fn draw<I: Iterator<Item = BackendCoord>>(
        &self,
        mut points: I,
        backend: &mut DB,
        _parent_dim: (u32, u32),
    ) -> Result<(), DrawingErrorKind<DB::ErrorType>> {
        let Some((x, y)) = points.next() else { return Ok(()) };
        let s = self.size;
        let fill = ShapeStyle { filled: true, ..self.style };
        match self.mark {
            Mark::Circle => backend.draw_circle((x, y), s as u32, &fill, true),
            Mark::Square => backend.draw_rect((x - s, y - s), (x + s, y + s), &fill, true),
            Mark::Triangle => backend.fill_polygon([(x, y - s - 1), (x + s + 1, y + s), (x - s - 1, y + s)], &fill),
            Mark::Diamond => {
                backend.fill_polygon([(x, y - s - 1), (x + s + 1, y), (x, y + s + 1), (x - s - 1, y)], &fill)
            }
            Mark::Plus => {
                backend.draw_path([(x - s - 1, y), (x + s + 1, y)], &self.style)?;
                backend.draw_path([(x, y - s - 1), (x, y + s + 1)], &self.style)
            }
            Mark::Cross => {
                backend.draw_path([(x - s, y - s), (x + s, y + s)], &self.style)?;
                backend.draw_path([(x - s, y + s), (x + s, y - s)], &self.style)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thinning_drops_sub_pixel_steps_and_keeps_the_ends() {
        let staircase = (0..100).map(|i| (i / 3, i % 2));
        let kept = thin(staircase, MIN_SEGMENT_PX);
        assert_eq!(kept.first(), Some(&(0, 0)));
        assert_eq!(kept.last(), Some(&(33, 1)));
        assert!(kept.windows(2).rev().skip(1).all(|w| (w[1].0 - w[0].0).pow(2) + (w[1].1 - w[0].1).pow(2) >= 9));
        assert!(kept.len() < 20, "{} points kept", kept.len());
        assert_eq!(thin([(5, 5)].into_iter(), 3), vec![(5, 5)]);
        assert!(thin(std::iter::empty(), 3).is_empty());
        assert_eq!(Mark::nth(6), Mark::Square);
        assert!(Mark::CYCLE.iter().all(|m| m.phase() > 0.0 && m.phase() < 1.0));
    }
}
