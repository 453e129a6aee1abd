//! Figures as PNG and SVG: the drawing shared by the paper's figures (`autopilot repro`) and
//! the flight-log figures (`autopilot plot`).
//!
//! Every figure is written twice, as a 1200×900 PNG and as an SVG of the same size, from the
//! same drawing code (generic over the plotters `DrawingBackend`), atomically (temporary file
//! in the target directory, then rename). Text is set in the vendored DejaVu Sans, registered
//! with plotters once per process, so figures render identically on every machine without
//! system fonts.
//!
//! * [`StackedFigure`]: panels over a shared time axis, with vertical event [`Marker`]s labelled
//!   in a strip above the panels; optionally each panel again over further time [`Window`]s
//!   (columns with their own y range, e.g. past a start-up transient) and one legend for the
//!   whole figure,
//! * [`PathFigure`]: a 3-D path; [`PlaneFigure`]: a 2-D path with equal axis scales.
//!
//! Curves of one panel differ in colour and in line pattern ([`Stroke`]), and may carry a
//! [`Mark`] repeated along the line and one at their end (a diverged run); desired / true values
//! use [`Stroke::Reference`] (long dashes). A caption too wide for the figure is broken into two
//! lines, then set smaller. Unusable samples (NaN, infinite) break a line;
//! axis ranges come from the usable data with a margin and a fallback for constant or empty
//! data; the time axis spans the whole data. Legends go to the corner of each panel that hides
//! the fewest samples.

mod axes;
mod figure;
mod path3d;
mod plane;
mod stacked;
mod style;

pub use axes::{full_range, padded_range_of, segments, tick_formatter, usable};
pub use figure::{write_figure, Curve, Figure, Look, LINE_WIDTH, SIZE};
pub use path3d::PathFigure;
pub use plane::PlaneFigure;
pub use stacked::{Marker, Panel, StackedFigure, Window};
pub use style::{color, Mark, Stroke, FONT, PALETTE, REFERENCE};
