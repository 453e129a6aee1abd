//! The autopilot: flight-control math of the paper ([`control`]), the vehicle's state machine
//! ([`flight`]), parameters ([`params`]), MAVLink links ([`link`]) and the in-process experiment
//! harness that reproduces the paper's simulation study ([`experiment`]).

pub mod bench;
pub mod control;
pub mod estimator;
pub mod experiment;
pub mod flight;
pub mod fsutil;
pub mod geo;
pub mod launcher;
pub mod link;
pub mod params;
pub mod pilot;
pub mod runtime;
pub mod tuning;
