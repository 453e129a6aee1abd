//! The autopilot: flight-control math of the paper ([`control`]), the vehicle's state machine
//! ([`flight`]), the lockstep step ([`pilot`]), state estimation ([`estimator`]), parameters
//! ([`params`], [`tuning`]), MAVLink links ([`link`]) with the process around them
//! ([`runtime`], [`launcher`]), the in-process experiment harness that reproduces the
//! paper's simulation study ([`experiment`]), flight logs in PX4's ULog format ([`ulog`],
//! [`steplog`]), their replay ([`replay`]) and their figures ([`logplot`]), drawn by
//! [`plotting`] as the paper's figures are.
//!
//! What may use what: `control` is pure math (nalgebra only: no I/O, no clocks, no async);
//! `flight` uses `control`; `link` never does control math; `experiment` flies the `plant`
//! crate in process; the `hil` crate is the wire contract shared with the plant process, which
//! this crate never links.

pub mod bench;
pub mod control;
pub mod estimator;
pub mod experiment;
pub mod fleet;
pub mod flight;
pub mod fsutil;
pub mod launcher;
pub mod link;
pub mod logplot;
pub mod params;
pub mod pilot;
pub mod plotting;
pub mod replay;
pub mod runtime;
pub mod steplog;
pub mod tuning;
pub mod ulog;
