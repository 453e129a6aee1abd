//! Flight-control math: pure functions and small state structs, no I/O, no clocks.
//!
//! The cascade of the paper (Figures 1-2), outermost first:
//! * [`position`]: virtual PD control U of eqs (5)-(7),
//! * [`thrust`]: total thrust u and desired roll/pitch from U, eqs (9)-(20),
//! * [`attitude`]: desired attitude to desired body rates ν2d by kinematic inversion with a
//!   proportional attitude loop (our choice: the paper does not say how ν2d is formed),
//! * [`rate`]: the rate loop behind one trait: ECAA (Theorem 3.1), the new scheme
//!   (Theorem 3.2), the ASMC baseline and a PID baseline,
//! * [`mixer`]: wrench (u, τ) to quad-X rotor commands, through the inverse thrust curve
//!   [`thrust_curve`] (PX4's `THR_MDL_FAC`).
//!
//! [`cascade`] chains them; [`config`] holds every option with the paper-faithful default;
//! [`guard`] watches the adaptive rate laws in flight and hands over to the PID law;
//! [`hover`] is the optional vertical integral action (PX4's `MPC_USE_HTE`), off in the paper.
//! All per-axis "matrices" of the attitude loop are diagonal and stored as 3-vectors.

pub mod attitude;
pub mod cascade;
pub mod config;
pub mod frames;
pub mod guard;
pub mod hover;
pub mod mixer;
pub mod paper_gains;
pub mod position;
pub mod rate;
pub mod thrust;
pub mod thrust_curve;
pub mod trajectory;

/// Three-vector of f64 (one entry per axis: x, y, z or p, q, r).
pub type V3 = nalgebra::Vector3<f64>;

pub use cascade::{Cascade, CascadeOutput, CascadeState, Measurement};
pub use config::ControlConfig;
pub use rate::{RateController, RateInput, RateKind, RateLaw, RateState};
pub use trajectory::{Reference, Trajectory};
