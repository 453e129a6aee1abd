//! The rigid-body equations (1)-(4) of the paper.

use crate::kinematics::EulerTrig;
use crate::state::PlantState;
use crate::vehicle::{gyroscopic, AttitudeWeights};
use nalgebra::{Vector3, Vector4};

/// Everything the right-hand side needs that is constant over a step.
#[derive(Clone, Copy, Debug)]
pub struct RigidBody {
    pub mass: f64,
    pub gravity: f64,
    /// k_t / m.
    pub drag_per_mass: f64,
    /// Air velocity in the inertial frame; drag acts on η̇1 − wind.
    pub wind: Vector3<f64>,
}

impl RigidBody {
    /// d/dt of the rigid-body part of the state (`trig` holds the sines and cosines of
    /// `x.euler`) for thrust `u` (N), torque `tau` (N·m),
    /// attitude weights `weights` (eq 4) and angular-acceleration disturbance `w2` (rad/s²).
    ///
    /// * (1): η̇1 = velocity, η̇2 = J2(η2) ν2,
    /// * (2): η̈1 = −g e3 + J1(η2) e3 u/m − (k_t/m)(η̇1 − wind),
    /// * (4): ν̇2 = w1 ⊙ f(ν2) + w2 + w3 ⊙ τ.
    ///
    /// The rotor-thrust derivative is left at zero for the caller to fill in.
    #[inline]
    pub fn derivative(
        &self,
        x: &PlantState,
        trig: &EulerTrig,
        weights: &AttitudeWeights,
        w2: &Vector3<f64>,
        u: f64,
        tau: &Vector3<f64>,
    ) -> PlantState {
        let mut accel = trig.body_z() * (u / self.mass) - (x.velocity - self.wind) * self.drag_per_mass;
        accel.z -= self.gravity;
        PlantState {
            position: x.velocity,
            velocity: accel,
            euler: trig.euler_rates(&x.rates),
            rates: weights.w1.component_mul(&gyroscopic(&x.rates)) + w2 + weights.w3.component_mul(tau),
            rotor_thrust: Vector4::zeros(),
        }
    }

    /// Thrust that holds altitude with level attitude and no vertical speed: u = m g.
    pub fn hover_thrust(&self) -> f64 {
        self.mass * self.gravity
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn body() -> RigidBody {
        RigidBody { mass: 2.4, gravity: 9.8, drag_per_mass: 0.95 / 2.4, wind: Vector3::zeros() }
    }

    #[test]
    fn hover_is_an_equilibrium() {
        let b = body();
        let w = AttitudeWeights::from_inertia(&Vector3::new(0.16, 0.16, 0.32));
        let x = PlantState {
            position: Vector3::new(1.0, -2.0, 5.0),
            euler: Vector3::new(0.0, 0.0, 0.7),
            ..Default::default()
        };
        let d = b.derivative(&x, &EulerTrig::new(&x.euler), &w, &Vector3::zeros(), b.hover_thrust(), &Vector3::zeros());
        assert_relative_eq!(d.position, Vector3::zeros());
        assert_relative_eq!(d.velocity, Vector3::zeros(), epsilon = 1e-14);
        assert_relative_eq!(d.euler, Vector3::zeros());
        assert_relative_eq!(d.rates, Vector3::zeros());
    }

    #[test]
    fn drag_is_linear_in_inertial_velocity_and_thrust_follows_the_body_axis() {
        let b = body();
        let w = AttitudeWeights::from_inertia(&Vector3::new(0.16, 0.16, 0.32));
        let euler = Vector3::new(0.2, 0.3, -0.4);
        let x = PlantState { velocity: Vector3::new(1.0, 2.0, -1.0), euler, ..Default::default() };
        let u = 30.0;
        let d = b.derivative(&x, &EulerTrig::new(&x.euler), &w, &Vector3::zeros(), u, &Vector3::zeros());
        let j1 = EulerTrig::new(&euler).j1();
        let expect = j1 * Vector3::new(0.0, 0.0, u / 2.4) - Vector3::new(0.0, 0.0, 9.8) - x.velocity * (0.95 / 2.4);
        assert_relative_eq!(d.velocity, expect, epsilon = 1e-13);
    }
}
