//! Curves, the [`Figure`] trait and the writer of PNG + SVG files.

use super::axes::{segments, usable};
use super::style::{ensure_font, PatternPath, Stroke};
use anyhow::{Context, Result};
use plotters::chart::SeriesAnno;
use plotters::coord::Shift;
use plotters::prelude::{
    BitMapBackend, ChartContext, Color, CoordTranslate, DrawingArea, DrawingBackend, IntoDrawingArea, RGBColor,
    SVGBackend,
};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Pixel size of every figure (PNG and SVG).
pub const SIZE: (u32, u32) = (1200, 900);
/// Line width of curves, px.
const LINE_WIDTH: u32 = 2;
/// Length of a legend's line sample, px.
const LEGEND_SAMPLE: i32 = 30;

/// One legend entry: a line made of unbroken segments (breaks where samples are unusable).
#[derive(Clone, Debug, PartialEq)]
pub struct Curve<P> {
    pub label: String,
    pub color: RGBColor,
    pub stroke: Stroke,
    pub segments: Vec<Vec<P>>,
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
        Self { label: label.into(), color, stroke, segments: segments(points) }
    }
}

/// Anything that can be drawn on any plotters backend.
pub trait Figure {
    fn caption(&self) -> &str;
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static;
}

/// Draws every segment of `curve` and registers its legend entry (also for an empty curve).
pub fn draw_curve<'a, DB, CT, P>(chart: &mut ChartContext<'a, DB, CT>, curve: &Curve<P>) -> Result<()>
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    CT: CoordTranslate<From = P>,
    P: Clone + 'static,
{
    let style = curve.color.stroke_width(LINE_WIDTH);
    let stroke = curve.stroke;
    let label = |anno: &mut SeriesAnno<'a, DB>| {
        anno.label(curve.label.clone())
            .legend(move |(x, y)| PatternPath::new(vec![(x, y), (x + LEGEND_SAMPLE, y)], stroke, style));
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
    Ok(())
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
