//! Curves, the [`Figure`] trait and the writer of PNG + SVG files.

use super::axes::{segments, usable};
use super::style::{ensure_font, Mark, MarkElement, PatternPath, Stroke, FONT};
use anyhow::{Context, Result};
use plotters::chart::SeriesAnno;
use plotters::coord::Shift;
use plotters::element::{Drawable, PointCollection};
use plotters::prelude::{
    BitMapBackend, ChartContext, Color, CoordTranslate, DrawingArea, DrawingBackend, IntoDrawingArea, IntoTextStyle,
    RGBColor, SVGBackend, ShapeStyle,
};
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters_backend::{BackendCoord, DrawingErrorKind};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Pixel size of every figure (PNG and SVG).
pub const SIZE: (u32, u32) = (1200, 900);
/// Line width of curves, px.
pub const LINE_WIDTH: u32 = 2;
/// Length of a legend's line sample, px.
pub const LEGEND_SAMPLE: i32 = 30;
/// Marks along one curve (at most: a curve of fewer points gets one per point).
const MARKS_PER_CURVE: usize = 8;
/// Size of the marks along a curve and of the end mark of a diverged run, px from the centre.
const MARK_SIZE: i32 = 4;
const END_MARK_SIZE: i32 = 9;
/// Caption font size (largest; a long caption is broken into two lines, then set smaller), px.
const CAPTION_FONT: u32 = 26;
/// Smallest caption font size, px.
const CAPTION_FONT_MIN: u32 = 14;
/// Free space left and right of a caption, px.
const CAPTION_SIDE: u32 = 16;

/// One legend entry: a line made of unbroken segments (breaks where samples are unusable).
#[derive(Clone, Debug, PartialEq)]
pub struct Curve<P> {
    pub label: String,
    pub color: RGBColor,
    pub stroke: Stroke,
    pub segments: Vec<Vec<P>>,
    /// A symbol repeated along the line (and shown in its legend sample).
    pub mark: Option<Mark>,
    /// A symbol at the last point: where a diverged run stopped.
    pub end_mark: Option<Mark>,
    /// Line width, px.
    pub width: u32,
}

impl<P> Curve<P> {
    /// A curve of unbroken `segments`, without marks, [`LINE_WIDTH`] wide.
    pub fn new(label: impl Into<String>, color: RGBColor, stroke: Stroke, segments: Vec<Vec<P>>) -> Self {
        Self { label: label.into(), color, stroke, segments, mark: None, end_mark: None, width: LINE_WIDTH }
    }

    /// With `mark` repeated along the line.
    pub fn with_mark(self, mark: Mark) -> Self {
        Self { mark: Some(mark), ..self }
    }

    /// With a large `mark` at the last point.
    pub fn with_end_mark(self, mark: Mark) -> Self {
        Self { end_mark: Some(mark), ..self }
    }

    /// `width` px wide.
    pub fn with_width(self, width: u32) -> Self {
        Self { width, ..self }
    }

    /// The same curve through other points (`map` of every point).
    pub fn map_points<Q>(&self, map: impl Fn(&P) -> Q) -> Curve<Q> {
        Curve {
            label: self.label.clone(),
            color: self.color,
            stroke: self.stroke,
            segments: self.segments.iter().map(|seg| seg.iter().map(&map).collect()).collect(),
            mark: self.mark,
            end_mark: self.end_mark,
            width: self.width,
        }
    }

    /// The points that carry the repeated marks: at most [`MARKS_PER_CURVE`], evenly spaced by
    /// sample count, shifted by the mark's phase.
    fn mark_points(&self) -> Vec<&P> {
        let Some(mark) = self.mark else { return Vec::new() };
        let points: Vec<&P> = self.segments.iter().flatten().collect();
        let n = points.len();
        let mut idx: Vec<usize> = (0..MARKS_PER_CURVE)
            .map(|k| {
                (((k as f64 + mark.phase()) * n as f64 / MARKS_PER_CURVE as f64) as usize).min(n.saturating_sub(1))
            })
            .collect();
        idx.dedup();
        if n == 0 {
            return Vec::new();
        }
        idx.into_iter().map(|i| points[i]).collect()
    }
}

impl Curve<(f64, f64)> {
    /// A curve through `points`, broken where a coordinate is unusable (NaN, infinite).
    pub fn xy(
        label: impl Into<String>,
        color: RGBColor,
        stroke: Stroke,
        points: impl Iterator<Item = (f64, f64)>,
    ) -> Self {
        let points = points.map(|(x, y)| (usable(x) && usable(y)).then_some((x, y)));
        Self::new(label, color, stroke, segments(points))
    }
}

/// Anything that can be drawn on any plotters backend.
pub trait Figure {
    fn caption(&self) -> &str;
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static;
}

/// How a curve is drawn, apart from its points: what its legend sample shows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Look {
    pub color: RGBColor,
    pub stroke: Stroke,
    pub mark: Option<Mark>,
    pub end_mark: Option<Mark>,
    pub width: u32,
}

impl<P> Curve<P> {
    pub fn look(&self) -> Look {
        Look { color: self.color, stroke: self.stroke, mark: self.mark, end_mark: self.end_mark, width: self.width }
    }
}

impl Look {
    fn line_style(&self) -> ShapeStyle {
        self.color.stroke_width(self.width)
    }

    /// The style of a diverged run's end mark: its colour, thick.
    fn end_style(&self) -> ShapeStyle {
        self.color.stroke_width(3)
    }
}

/// The legend sample of a curve drawn as `look`, starting at a backend position: its line
/// pattern, its mark in the middle, its end mark at the right end.
pub struct LegendSample {
    at: [BackendCoord; 1],
    look: Look,
}

impl LegendSample {
    pub fn new(at: BackendCoord, look: Look) -> Self {
        Self { at: [at], look }
    }
}

impl<'b> PointCollection<'b, BackendCoord> for &'b LegendSample {
    type Point = &'b BackendCoord;
    type IntoIter = &'b [BackendCoord];
    fn point_iter(self) -> &'b [BackendCoord] {
        &self.at
    }
}

impl<DB: DrawingBackend> Drawable<DB> for LegendSample {
    fn draw<I: Iterator<Item = BackendCoord>>(
        &self,
        mut points: I,
        backend: &mut DB,
        parent_dim: (u32, u32),
    ) -> Result<(), DrawingErrorKind<DB::ErrorType>> {
        let Some((x, y)) = points.next() else { return Ok(()) };
        let look = &self.look;
        let line = vec![(x, y), (x + LEGEND_SAMPLE, y)];
        PatternPath::new(line.clone(), look.stroke, look.line_style()).draw(line.into_iter(), backend, parent_dim)?;
        if let Some(m) = look.mark {
            let p = (x + LEGEND_SAMPLE / 2, y);
            MarkElement::new(p, m, MARK_SIZE, look.line_style()).draw(std::iter::once(p), backend, parent_dim)?;
        }
        if let Some(m) = look.end_mark {
            let p = (x + LEGEND_SAMPLE - END_MARK_SIZE / 2, y);
            MarkElement::new(p, m, END_MARK_SIZE / 2 + 1, look.end_style()).draw(
                std::iter::once(p),
                backend,
                parent_dim,
            )?;
        }
        Ok(())
    }
}

/// Draws every segment of `curve` with its marks and registers its legend entry (also for an
/// empty curve).
pub fn draw_curve<'a, DB, CT, P>(chart: &mut ChartContext<'a, DB, CT>, curve: &Curve<P>) -> Result<()>
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    CT: CoordTranslate<From = P>,
    P: Clone + 'static,
{
    let look = curve.look();
    let style = look.line_style();
    let stroke = curve.stroke;
    let label = |anno: &mut SeriesAnno<'a, DB>| {
        anno.label(curve.label.clone()).legend(move |at| LegendSample::new(at, look));
    };
    let mut first = true;
    for segment in &curve.segments {
        let anno = chart.draw_series(std::iter::once(PatternPath::new(segment.clone(), stroke, style)))?;
        if first {
            label(anno);
            first = false;
        }
    }
    if first {
        let anno = chart.draw_series(std::iter::empty::<PatternPath<P>>())?;
        label(anno);
    }
    if let Some(mark) = curve.mark {
        chart.draw_series(
            curve.mark_points().into_iter().map(|p| MarkElement::new(p.clone(), mark, MARK_SIZE, style)),
        )?;
    }
    if let (Some(mark), Some(last)) = (curve.end_mark, curve.segments.iter().flatten().last()) {
        chart.draw_series(std::iter::once(MarkElement::new(last.clone(), mark, END_MARK_SIZE, look.end_style())))?;
    }
    Ok(())
}

/// Draws `caption` centred at the top of `root`, on one line if it fits, else broken into two
/// lines (at " — " if that fits, else at the space nearest the middle), set smaller until it
/// fits; returns the area below it.
pub fn titled<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, caption: &str) -> Result<DrawingArea<DB, Shift>>
where
    DB::ErrorType: 'static,
{
    let width = root.dim_in_pixel().0.saturating_sub(2 * CAPTION_SIDE);
    let fits = |lines: &[&str], size: u32| -> Result<bool> {
        let style = (FONT, size).into_text_style(root);
        for line in lines {
            if root.estimate_text_size(line, &style)?.0 > width {
                return Ok(false);
            }
        }
        Ok(true)
    };
    let candidates = caption_lines(caption);
    let mut size = CAPTION_FONT;
    let lines = loop {
        let mut found = None;
        for lines in &candidates {
            let lines: Vec<&str> = lines.iter().map(|l| l.as_str()).collect();
            if fits(&lines, size)? {
                found = Some(lines);
                break;
            }
        }
        match found {
            Some(lines) => break lines,
            None if size > CAPTION_FONT_MIN => size -= 1,
            None => break candidates.last().map(|l| l.iter().map(|l| l.as_str()).collect()).unwrap_or_default(),
        }
    };
    let style = (FONT, size).into_text_style(root).pos(Pos::new(HPos::Center, VPos::Top));
    let line_height = (f64::from(size) * 1.25).ceil() as u32;
    let center = (root.dim_in_pixel().0 / 2) as i32;
    for (i, line) in lines.iter().enumerate() {
        root.draw_text(line, &style, (center, 8 + (i as u32 * line_height) as i32))?;
    }
    let height = 8 + lines.len() as u32 * line_height + 6;
    Ok(root.split_vertically(height).1)
}

/// The ways to set `caption`, best first: one line, two lines at " — ", two lines at the space
/// nearest the middle.
fn caption_lines(caption: &str) -> Vec<Vec<String>> {
    let mut out = vec![vec![caption.to_string()]];
    if let Some((a, b)) = caption.split_once(" — ") {
        out.push(vec![a.to_string(), format!("— {b}")]);
    }
    let middle = caption.chars().count() / 2;
    let split = caption
        .char_indices()
        .filter(|(_, c)| *c == ' ')
        .map(|(i, _)| i)
        .min_by_key(|&i| caption[..i].chars().count().abs_diff(middle));
    if let Some(i) = split {
        out.push(vec![caption[..i].to_string(), caption[i + 1..].to_string()]);
    }
    out
}

/// Distinguishes the temporary files of concurrent writers in one process.
static TMP_COUNTER: AtomicUsize = AtomicUsize::new(0);

/// Writes `{dir}/{stem}.png` and `{dir}/{stem}.svg` atomically; returns both paths.
pub fn write_figure(dir: &Path, stem: &str, fig: &impl Figure) -> Result<Vec<PathBuf>> {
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
