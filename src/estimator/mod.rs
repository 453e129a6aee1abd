//! State estimation: turns what the vehicle receives into the full-state [`Measurement`] the
//! paper's controllers assume. Today that is the simulator's ground truth; an estimator from
//! HIL_SENSOR + HIL_GPS can replace it behind the same trait.
//!
//! Frames: the messages are PX4's (local NED, body FRD); the controllers work in the paper's
//! North-West-Up / Forward-Left-Up, so y and z change sign and R_NED_FRD = Rz(−ψ) Ry(−θ) Rx(φ).

pub mod ground_truth;

use crate::control::{Measurement, V3};

/// Ground truth as HIL_STATE_QUATERNION carries it (PX4 frames, SI units).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TruthSample {
    pub time_usec: u64,
    /// Attitude quaternion (w, x, y, z) of body FRD in NED.
    pub quaternion: [f64; 4],
    /// Body rates, FRD, rad/s.
    pub rates_frd: V3,
    /// Degrees, degrees, metres AMSL.
    pub lat: f64,
    pub lon: f64,
    pub alt: f64,
    /// NED velocity, m/s.
    pub velocity_ned: V3,
}

/// Full-precision odometry (ODOMETRY, local NED position, body-FRD velocity).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OdometrySample {
    pub time_usec: u64,
    pub position_ned: V3,
    pub quaternion: [f64; 4],
    pub velocity_frd: V3,
    pub rates_frd: V3,
}

/// Anything that produces the controllers' measurement.
pub trait StateEstimator {
    fn observe_truth(&mut self, sample: &TruthSample);
    fn observe_odometry(&mut self, sample: &OdometrySample);
    /// The state at `time_usec`, if the estimator has one.
    fn estimate(&self, time_usec: u64) -> Option<Measurement>;
    /// Forget everything (the simulator restarted).
    fn reset(&mut self);
}

/// NED/FRD quaternion → paper Euler angles (φ, θ, ψ) and the rotation R_NED_FRD.
pub fn paper_attitude(q: &[f64; 4]) -> (V3, nalgebra::Rotation3<f64>) {
    let uq = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]));
    let (roll, pitch, yaw) = uq.euler_angles();
    (V3::new(roll, -pitch, -yaw), uq.to_rotation_matrix())
}

/// NED ↔ North-West-Up (the map is its own inverse).
#[inline]
pub fn ned_to_paper(v: &V3) -> V3 {
    V3::new(v.x, -v.y, -v.z)
}

/// Paper Euler angles → the NED/FRD quaternion (w, x, y, z).
pub fn paper_to_quaternion(euler: &V3) -> [f64; 4] {
    let q = nalgebra::UnitQuaternion::from_euler_angles(euler.x, -euler.y, -euler.z);
    [q.w, q.i, q.j, q.k]
}
