//! The autopilot: flight-control math of the paper ([`control`]) and the in-process
//! experiment harness that reproduces its simulation study ([`experiment`]).

pub mod control;
pub mod experiment;
pub mod fsutil;
pub mod params;
pub mod tuning;
