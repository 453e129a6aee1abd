//! The plant state: position, velocity, attitude, body rates and rotor thrusts.

use crate::integrator::OdeState;
use nalgebra::{Vector3, Vector4};

/// Plant state of eqs (1)-(4): η1, η̇1, η2, ν2, plus the four rotor thrusts of the rotor model.
///
/// Integrated directly in the inertial frame, as eq (2) is written: the body velocity ν1 is not needed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlantState {
    /// η1 = (x, y, z), m, inertial North-West-Up.
    pub position: Vector3<f64>,
    /// η̇1, m/s, inertial.
    pub velocity: Vector3<f64>,
    /// η2 = (φ, θ, ψ), rad, ZYX Euler angles.
    pub euler: Vector3<f64>,
    /// ν2 = (p, q, r), rad/s, body Forward-Left-Up.
    pub rates: Vector3<f64>,
    /// Rotor thrusts, N (rotor model only; zero with the ideal wrench).
    pub rotor_thrust: Vector4<f64>,
}

impl PlantState {
    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.position.iter().all(|v| v.is_finite())
            && self.velocity.iter().all(|v| v.is_finite())
            && self.euler.iter().all(|v| v.is_finite())
            && self.rates.iter().all(|v| v.is_finite())
            && self.rotor_thrust.iter().all(|v| v.is_finite())
    }
}

impl OdeState for PlantState {
    #[inline]
    fn axpy(&self, h: f64, d: &Self) -> Self {
        Self {
            position: self.position + d.position * h,
            velocity: self.velocity + d.velocity * h,
            euler: self.euler + d.euler * h,
            rates: self.rates + d.rates * h,
            rotor_thrust: self.rotor_thrust + d.rotor_thrust * h,
        }
    }
}
