//! The in-process closed loop that reproduces the paper's simulation study (§IV).
//!
//! * [`setup`]: what a run is (scenario, gains, trajectory, start, continuous or sampled mode),
//! * [`closed_loop`]: the run itself (plant from the `sitl` library, controller from
//!   [`crate::control`]),
//! * [`metrics`]: fitness (47) and torque effort,
//! * [`series`], [`plots`]: recorded signals as CSV, PNG and SVG,
//! * [`report`], [`paper_tables`], [`claims`], [`study`]: `autopilot repro` and its outputs,
//! * [`sweep`]: `autopilot sweep`, the closed loop over a distribution of conditions.

pub mod claims;
pub mod closed_loop;
pub mod metrics;
pub mod paper_tables;
pub mod plots;
pub mod report;
pub mod series;
pub mod setup;
pub mod study;
pub mod sweep;

pub use closed_loop::{simulate, RunResult};
pub use setup::{paper_run, Mode, RunSpec, Start, Variant};
