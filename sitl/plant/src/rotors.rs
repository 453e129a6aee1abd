//! Actuators: the paper's ideal wrench, or four rotors in PX4's quad-X layout.
//!
//! Rotor model: normalized command c ∈ [0, 1] → thrust set point ((1 − f)·c + f·c²)·T_max
//! (f = `thrust_model_factor`: 0 linear, the default, PX4's `THR_MDL_FAC = 0`; 1 thrust ∝ c²,
//! rotor speed ∝ c as Gazebo and jMAVSim model it), first-order lag with time constant τ_m,
//! thrust limited to [0, T_max].
//! Yaw torque is κ·T per rotor with the sign of the rotor's reaction.
//!
//! Defaults for the paper's 2.4 kg vehicle with thrust-to-weight ≈ 2: T_max = 11.76 N per rotor
//! (4·11.76 = 47.0 N = 2·m·g), arm 0.25 m (a 500 mm frame), κ = 0.016 m (typical 12-13" props),
//! τ_m = 20 ms (a 2.4 kg class motor/prop spins up in 15-30 ms).

use nalgebra::{Matrix4, Vector3, Vector4};
use serde::{Deserialize, Serialize};

/// Quad-X rotor parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RotorParams {
    /// Distance from the centre to each rotor, m.
    pub arm_length: f64,
    /// Maximum thrust of one rotor, N (normalized command 1).
    pub max_thrust: f64,
    /// κ = k_drag / k_thrust: yaw torque per newton of thrust, m.
    pub yaw_moment_ratio: f64,
    /// First-order motor time constant τ_m, s.
    pub time_constant: f64,
    /// f ∈ [0, 1] of the thrust curve T/T_max = (1 − f)·c + f·c² (0: linear, the default).
    pub thrust_model_factor: f64,
}

impl Default for RotorParams {
    fn default() -> Self {
        Self {
            arm_length: 0.25,
            max_thrust: 11.76,
            yaw_moment_ratio: 0.016,
            time_constant: 0.02,
            thrust_model_factor: 0.0,
        }
    }
}

/// Rotor positions in the body frame (Forward-Left-Up), PX4 quad-X order:
/// 1 front-right, 2 rear-left, 3 front-left, 4 rear-right, as (sign of x, sign of y).
pub const QUAD_X_POSITIONS: [(f64, f64); 4] = [(1.0, -1.0), (-1.0, 1.0), (1.0, 1.0), (-1.0, -1.0)];

/// Yaw reaction sign about body +z (up) per rotor: rotors 1 and 2 spin counter-clockwise seen
/// from above, so their reaction torque on the body is clockwise (negative about up).
pub const QUAD_X_YAW_SIGN: [f64; 4] = [-1.0, -1.0, 1.0, 1.0];

/// Which actuator model the plant applies.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActuatorModel {
    /// The paper's model: thrust u and torques τ applied exactly, unbounded.
    #[default]
    Ideal,
    /// Four rotors with lag and limits.
    Rotors,
}

/// The actuator section of a scenario.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Actuator {
    pub model: ActuatorModel,
    pub rotors: RotorParams,
}

impl RotorParams {
    /// Half the arm projected on the body x/y axes: d = L/√2.
    #[inline]
    pub fn moment_arm(&self) -> f64 {
        self.arm_length * std::f64::consts::FRAC_1_SQRT_2
    }

    /// The allocation matrix B: (u, τx, τy, τz) = B · (T1, T2, T3, T4).
    pub fn allocation(&self) -> Matrix4<f64> {
        let d = self.moment_arm();
        let k = self.yaw_moment_ratio;
        let mut b = Matrix4::zeros();
        for (i, (&(sx, sy), &yaw)) in QUAD_X_POSITIONS.iter().zip(&QUAD_X_YAW_SIGN).enumerate() {
            b[(0, i)] = 1.0;
            b[(1, i)] = sy * d; // τx = Σ y_i T_i
            b[(2, i)] = -sx * d; // τy = −Σ x_i T_i
            b[(3, i)] = yaw * k;
        }
        b
    }

    /// Total thrust and body torque produced by the rotor thrusts.
    #[inline]
    pub fn wrench(&self, thrust: &Vector4<f64>) -> (f64, Vector3<f64>) {
        let d = self.moment_arm();
        let k = self.yaw_moment_ratio;
        let [t1, t2, t3, t4] = [thrust[0], thrust[1], thrust[2], thrust[3]];
        let total = t1 + t2 + t3 + t4;
        let torque = Vector3::new(d * (-t1 + t2 + t3 - t4), d * (-t1 + t2 - t3 + t4), k * (-t1 - t2 + t3 + t4));
        (total, torque)
    }

    /// Thrust set points from normalized commands, saturated to [0, T_max]. Non-finite
    /// commands are treated as zero.
    #[inline]
    pub fn thrust_setpoint(&self, command: &Vector4<f64>) -> Vector4<f64> {
        let f = self.thrust_model_factor;
        command.map(|c| {
            if !c.is_finite() {
                return 0.0;
            }
            let c = c.clamp(0.0, 1.0);
            let fraction = if f == 0.0 { c } else { (1.0 - f) * c + f * c * c };
            fraction * self.max_thrust
        })
    }

    /// dT/dt of the first-order motor lag.
    #[inline]
    pub fn thrust_rate(&self, setpoint: &Vector4<f64>, thrust: &Vector4<f64>) -> Vector4<f64> {
        (setpoint - thrust) / self.time_constant
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn closed_form_wrench_matches_the_allocation_matrix() {
        let p = RotorParams::default();
        let t = Vector4::new(3.0, 5.5, 6.1, 4.2);
        let (u, tau) = p.wrench(&t);
        let w = p.allocation() * t;
        assert_relative_eq!(u, w[0], epsilon = 1e-12);
        assert_relative_eq!(tau, Vector3::new(w[1], w[2], w[3]), epsilon = 1e-12);
    }

    #[test]
    fn thrust_to_weight_is_about_two() {
        let p = RotorParams::default();
        let weight = 2.4 * 9.8;
        assert_relative_eq!(4.0 * p.max_thrust / weight, 2.0, epsilon = 1e-3);
    }

    #[test]
    fn front_rotors_pitch_the_nose_up_and_right_rotors_roll_left() {
        let p = RotorParams::default();
        // More thrust on the front pair (1, 3): nose up is negative pitch about body +y (left).
        let (_, tau) = p.wrench(&Vector4::new(1.0, 0.0, 1.0, 0.0));
        assert!(tau.y < 0.0 && tau.x.abs() < 1e-12);
        // More thrust on the right pair (1, 4): right side up is negative roll about +x.
        let (_, tau) = p.wrench(&Vector4::new(1.0, 0.0, 0.0, 1.0));
        assert!(tau.x < 0.0 && tau.y.abs() < 1e-12);
    }

    #[test]
    fn commands_saturate() {
        let p = RotorParams::default();
        let s = p.thrust_setpoint(&Vector4::new(-0.5, 0.5, 1.7, f64::NAN));
        assert_eq!(s, Vector4::new(0.0, 0.5 * p.max_thrust, p.max_thrust, 0.0));
    }

    #[test]
    fn the_thrust_curve_factor_bends_the_curve() {
        let p = RotorParams { thrust_model_factor: 1.0, ..Default::default() };
        let s = p.thrust_setpoint(&Vector4::new(0.0, 0.5, 1.0, 0.25));
        assert_eq!(s, Vector4::new(0.0, 0.25, 1.0, 0.0625) * p.max_thrust);
        let p = RotorParams { thrust_model_factor: 0.5, ..Default::default() };
        let s = p.thrust_setpoint(&Vector4::new(0.5, 0.0, 0.0, 0.0));
        assert_relative_eq!(s[0], (0.25 + 0.125) * p.max_thrust, epsilon = 1e-12);
    }
}
