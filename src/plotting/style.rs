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
        if pattern.is_empty() {
            return backend.draw_path(points, &self.style);
        }
        let pixel = |(x, y): (f32, f32)| (x.round() as i32, y.round() as i32);
        let mut points = points.map(|(x, y)| (x as f32, y as f32));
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
                    backend.draw_path(dash.drain(..), &self.style)?;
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
            backend.draw_path(dash, &self.style)?;
        }
        Ok(())
    }
}
