//! The controller's own copy of the attitude kinematics it needs (it never links the plant).

use super::V3;

/// Sines and cosines of the measured ZYX Euler angles η2 = (φ, θ, ψ).
#[derive(Clone, Copy, Debug)]
pub struct Attitude {
    pub s_phi: f64,
    pub c_phi: f64,
    pub s_theta: f64,
    pub c_theta: f64,
    pub s_psi: f64,
    pub c_psi: f64,
}

impl Attitude {
    #[inline]
    pub fn new(euler: &V3) -> Self {
        let (s_phi, c_phi) = euler.x.sin_cos();
        let (s_theta, c_theta) = euler.y.sin_cos();
        let (s_psi, c_psi) = euler.z.sin_cos();
        Self { s_phi, c_phi, s_theta, c_theta, s_psi, c_psi }
    }

    /// b3 = J1(η2) e3 = (cφsθcψ + sφsψ, cφsθsψ − sφcψ, cφcθ), the body z-axis and thrust
    /// direction of eq (2) (third column of J1).
    #[inline]
    pub fn body_z(&self) -> V3 {
        let Self { s_phi: sf, c_phi: cf, s_theta: st, c_theta: ct, s_psi: sp, c_psi: cp } = *self;
        V3::new(cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct)
    }

    /// ν2 = J2(η2)⁻¹ η̇2 with J2⁻¹ = [[1, 0, −sθ], [0, cφ, sφcθ], [0, −sφ, cφcθ]].
    #[inline]
    pub fn body_rates_from_euler_rates(&self, euler_rates: &V3) -> V3 {
        let Self { s_phi: sf, c_phi: cf, s_theta: st, c_theta: ct, .. } = *self;
        let (dphi, dtheta, dpsi) = (euler_rates.x, euler_rates.y, euler_rates.z);
        V3::new(dphi - st * dpsi, cf * dtheta + sf * ct * dpsi, -sf * dtheta + cf * ct * dpsi)
    }
}

/// Wraps an angle to (−π, π].
#[inline]
pub fn wrap_pi(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    if a > -PI && a <= PI {
        return a;
    }
    let w = (a + PI).rem_euclid(TAU) - PI;
    if w <= -PI {
        w + TAU
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_pi_maps_into_the_half_open_interval() {
        use std::f64::consts::PI;
        for (a, w) in [(0.5, 0.5), (PI, PI), (-PI, PI), (3.0 * PI, PI), (2.0 * PI + 0.1, 0.1), (-2.0 * PI - 0.1, -0.1)]
        {
            assert!((wrap_pi(a) - w).abs() < 1e-12, "{a} -> {} not {w}", wrap_pi(a));
        }
    }
}
