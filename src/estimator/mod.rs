//! State estimation: turns what the plant sends into the full-state [`Measurement`] the
//! paper's controllers assume. Today that is the simulator's ground truth
//! ([`ground_truth::GroundTruth`]); an estimator from HIL_SENSOR + HIL_GPS can replace it
//! behind the same trait.
//!
//! Frames: the messages are MAVLink's (local NED, body FRD); the controllers work in the
//! paper's North-West-Up / Forward-Left-Up (`hil::frames`).

pub mod ground_truth;

use crate::control::Measurement;
use mavlink::dialects::common::MavMessage;

/// Anything that produces the controllers' measurement from the plant's messages.
pub trait StateEstimator {
    /// Takes one message of the plant's step (HIL_STATE_QUATERNION, ODOMETRY, HIL_SENSOR,
    /// HIL_GPS, ...); messages it has no use for are ignored.
    fn observe(&mut self, message: MavMessage);
    /// The state at `time_usec`, if the estimator has one.
    fn estimate(&self, time_usec: u64) -> Option<Measurement>;
    /// Forget everything (the simulator restarted).
    fn reset(&mut self);
}
