//! Physical parameters of the vehicle (Table 1) and the inertia-derived weights of eq (4).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Mass properties and drag (Table 1 of the paper).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Vehicle {
    /// m, kg.
    pub mass: f64,
    /// g, m/s².
    pub gravity: f64,
    /// k_t, N·s/m: linear translational drag on the inertial velocity (eq 2).
    pub drag: f64,
    /// I_M = diag(Ix, Iy, Iz), kg·m², before any inertia switch.
    pub inertia: [f64; 3],
}

impl Default for Vehicle {
    fn default() -> Self {
        Self { mass: 2.4, gravity: 9.8, drag: 0.95, inertia: [0.16, 0.16, 0.32] }
    }
}

/// The attitude-dynamics weights of eq (4) for one inertia I_M.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeWeights {
    /// w1 = ((Iy−Iz)/Ix, (Iz−Ix)/Iy, (Ix−Iy)/Iz).
    pub w1: Vector3<f64>,
    /// w3 = diag(I_M⁻¹).
    pub w3: Vector3<f64>,
}

impl AttitudeWeights {
    pub fn from_inertia(i: &Vector3<f64>) -> Self {
        Self {
            w1: Vector3::new((i.y - i.z) / i.x, (i.z - i.x) / i.y, (i.x - i.y) / i.z),
            w3: Vector3::new(1.0 / i.x, 1.0 / i.y, 1.0 / i.z),
        }
    }
}

/// f(ν2) = (q r, p r, p q) of eq (4).
#[inline]
pub fn gyroscopic(rates: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(rates.y * rates.z, rates.x * rates.z, rates.x * rates.y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn w1_is_unchanged_by_a_uniform_inertia_switch_and_w3_scales_by_two_thirds() {
        let i0 = Vector3::new(0.16, 0.16, 0.32);
        let before = AttitudeWeights::from_inertia(&i0);
        let after = AttitudeWeights::from_inertia(&(i0 * 1.5));
        assert_relative_eq!(before.w1, Vector3::new(-1.0, 1.0, 0.0), epsilon = 1e-15);
        assert_relative_eq!(after.w1, before.w1, epsilon = 1e-15);
        assert_relative_eq!(before.w3, Vector3::new(6.25, 6.25, 3.125), epsilon = 1e-12);
        assert_relative_eq!(after.w3, before.w3 * (2.0 / 3.0), epsilon = 1e-12);
    }

    #[test]
    fn linear_form_equals_euler_equation() {
        // ν̇2 = I⁻¹(−ν2 × Iν2 + τ) must equal w1 ⊙ f(ν2) + w3 ⊙ τ (eq 3 vs eq 4).
        let i = Vector3::new(0.16, 0.21, 0.32);
        let w = AttitudeWeights::from_inertia(&i);
        let nu = Vector3::new(0.7, -1.1, 0.4);
        let tau = Vector3::new(0.02, -0.3, 0.05);
        let im = nalgebra::Matrix3::from_diagonal(&i);
        let euler = im.try_inverse().unwrap() * (-nu.cross(&(im * nu)) + tau);
        let linear = w.w1.component_mul(&gyroscopic(&nu)) + w.w3.component_mul(&tau);
        assert_relative_eq!(euler, linear, epsilon = 1e-12);
    }
}
