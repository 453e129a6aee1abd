//! State estimation: turns what the plant sends into the full-state [`Measurement`] the
//! paper's controllers assume: from the sensors ([`fusion::SensorFusion`], HIL_SENSOR +
//! HIL_GPS, as PX4 flies) or the simulator's ground truth ([`ground_truth::GroundTruth`]), as
//! the parameter EST_SOURCE chooses ([`Source`]).
//!
//! Frames: the messages are MAVLink's (local NED, body FRD); the controllers work in the
//! paper's North-West-Up / Forward-Left-Up (`hil::frames`).

pub mod attitude;
pub mod fusion;
pub mod ground_truth;
pub mod kalman;

use crate::control::Measurement;
use hil::geo::Home;
use mavlink::dialects::common::MavMessage;

/// Anything that produces the controllers' measurement from the plant's messages.
pub trait StateEstimator {
    /// Takes one message of the plant's step (HIL_STATE_QUATERNION, ODOMETRY, HIL_SENSOR,
    /// HIL_GPS, ...); messages it has no use for are ignored.
    fn observe(&mut self, message: MavMessage);
    /// The state at `time_usec`, if the estimator has one.
    fn estimate(&self, time_usec: u64) -> Option<Measurement>;
    /// Forget everything but the origin (the simulator restarted).
    fn reset(&mut self);
    /// The local origin of the positions: fixed at construction, or set by the first valid
    /// fix; None before.
    fn origin(&self) -> Option<Home>;
    /// True while the horizontal position at `time_usec` can be flown on.
    fn position_valid(&self, time_usec: u64) -> bool;
}

/// Where the measurement comes from: the parameter EST_SOURCE.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// The sensor estimator (0, the default).
    Sensors,
    /// The simulator's ground truth, HIL_STATE_QUATERNION / ODOMETRY (1).
    GroundTruth,
}

impl Source {
    /// EST_SOURCE's value (anything but 1 is the sensors).
    pub fn of_param(value: f64) -> Self {
        if value.round() as i32 == 1 {
            Self::GroundTruth
        } else {
            Self::Sensors
        }
    }
}

/// Both estimators, fed every message: switching source hands over to an estimate already
/// running.
#[derive(Clone, Debug)]
pub struct Estimators {
    pub sensors: fusion::SensorFusion,
    pub truth: ground_truth::GroundTruth,
}

impl Estimators {
    /// Both around `origin` (None: each sets it at its first valid fix).
    pub fn new(origin: Option<Home>) -> Self {
        Self { sensors: fusion::SensorFusion::new(origin), truth: ground_truth::GroundTruth::new(origin) }
    }

    /// The estimator of `source`.
    pub fn of(&self, source: Source) -> &dyn StateEstimator {
        match source {
            Source::Sensors => &self.sensors,
            Source::GroundTruth => &self.truth,
        }
    }
}

impl StateEstimator for Estimators {
    fn observe(&mut self, message: MavMessage) {
        match &message {
            MavMessage::HIL_SENSOR(_) | MavMessage::HIL_GPS(_) => self.sensors.observe(message),
            _ => self.truth.observe(message),
        }
    }

    /// The sensors' estimate (use [`Self::of`] to choose).
    fn estimate(&self, time_usec: u64) -> Option<Measurement> {
        self.sensors.estimate(time_usec)
    }

    fn reset(&mut self) {
        self.sensors.reset();
        self.truth.reset();
    }

    fn origin(&self) -> Option<Home> {
        self.sensors.origin()
    }

    fn position_valid(&self, time_usec: u64) -> bool {
        self.sensors.position_valid(time_usec)
    }
}
