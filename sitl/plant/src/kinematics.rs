//! Frame transformations J1 and J2 of eq (1), with two misprints of the paper corrected: the
//! (3,3) entry of J1 and the third row of J2 (see [`EulerTrig::j1`] and [`EulerTrig::euler_rates`]).

use nalgebra::{Matrix3, Vector3};

/// Sines and cosines of the ZYX Euler angles η2 = (φ, θ, ψ), computed once per evaluation.
///
/// They come from the `libm` crate's `sincos` (the FreeBSD msun kernels, error < 1 ulp): at the
/// small angles of flight it costs about half the C library's `sincos`, which saves and restores
/// the rounding mode on every call, and it gives the same bits on every host.
#[derive(Clone, Copy, Debug)]
pub struct EulerTrig {
    pub s_phi: f64,
    pub c_phi: f64,
    pub s_theta: f64,
    pub c_theta: f64,
    pub s_psi: f64,
    pub c_psi: f64,
}

impl EulerTrig {
    #[inline]
    pub fn new(euler: &Vector3<f64>) -> Self {
        let (s_phi, c_phi) = libm::sincos(euler.x);
        let (s_theta, c_theta) = libm::sincos(euler.y);
        let (s_psi, c_psi) = libm::sincos(euler.z);
        Self { s_phi, c_phi, s_theta, c_theta, s_psi, c_psi }
    }

    /// J1(η2) = Rz(ψ) Ry(θ) Rx(φ), body to inertial. The (3,3) entry is cφ cθ; the paper prints
    /// cφ cφ cθ, a typo: only cφ cθ gives unit-norm rows (the paper's own J1ᵀ = J1⁻¹), and it is
    /// the coefficient of (U3 + g + k_t/m ż) in eqs (12) and (18).
    pub fn j1(&self) -> Matrix3<f64> {
        let Self { s_phi: sf, c_phi: cf, s_theta: st, c_theta: ct, s_psi: sp, c_psi: cp } = *self;
        Matrix3::new(
            ct * cp,
            sf * st * cp - cf * sp,
            cf * st * cp + sf * sp,
            ct * sp,
            sf * st * sp + cf * cp,
            cf * st * sp - sf * cp,
            -st,
            sf * ct,
            cf * ct,
        )
    }

    /// J1(η2) e3, the body z axis in the inertial frame (third column of J1): the thrust direction
    /// of eq (2).
    #[inline]
    pub fn body_z(&self) -> Vector3<f64> {
        let Self { s_phi: sf, c_phi: cf, s_theta: st, c_theta: ct, s_psi: sp, c_psi: cp } = *self;
        Vector3::new(cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct)
    }

    /// η̇2 = J2(η2) ν2 (eq 1), with the third row (0, sφ/cθ, cφ/cθ). The paper prints
    /// (0, cφ/cθ, cφ/cθ), a typo: it gives J2(0) ≠ I (ψ̇ = q + r at level attitude) and makes J2
    /// singular at φ = −45°; the corrected row is the standard ψ̇ = (q sφ + r cφ)/cθ.
    #[inline]
    pub fn euler_rates(&self, body_rates: &Vector3<f64>) -> Vector3<f64> {
        let Self { s_phi: sf, c_phi: cf, s_theta: st, c_theta: ct, .. } = *self;
        let ct = guard_cos(ct);
        let (p, q, r) = (body_rates.x, body_rates.y, body_rates.z);
        let qr = q * sf + r * cf;
        Vector3::new(p + qr * st / ct, q * cf - r * sf, qr / ct)
    }

    /// J2(η2) as a matrix (tests and documentation; the hot path uses [`Self::euler_rates`]).
    pub fn j2(&self) -> Matrix3<f64> {
        let Self { s_phi: sf, c_phi: cf, s_theta: st, c_theta: ct, .. } = *self;
        let ct = guard_cos(ct);
        let tt = st / ct;
        Matrix3::new(1.0, sf * tt, cf * tt, 0.0, cf, -sf, 0.0, sf / ct, cf / ct)
    }

    /// J2(η2)⁻¹ = [[1, 0, −sθ], [0, cφ, sφcθ], [0, −sφ, cφcθ]]: Euler rates to body rates.
    pub fn j2_inverse(&self) -> Matrix3<f64> {
        let Self { s_phi: sf, c_phi: cf, s_theta: st, c_theta: ct, .. } = *self;
        Matrix3::new(1.0, 0.0, -st, 0.0, cf, sf * ct, 0.0, -sf, cf * ct)
    }
}

/// Keeps |cos θ| ≥ 1e-6, away from the J2 singularity at θ = ±90°.
#[inline]
fn guard_cos(c: f64) -> f64 {
    const MIN: f64 = 1e-6;
    if c.abs() < MIN {
        MIN.copysign(c)
    } else {
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn angles() -> Vec<Vector3<f64>> {
        vec![
            Vector3::new(0.3, -0.7, 2.1),
            Vector3::new(-1.2, 0.4, -3.0),
            Vector3::new(0.05, 1.3, 0.6),
            Vector3::zeros(),
        ]
    }

    #[test]
    fn j1_is_orthonormal_with_unit_determinant() {
        for a in angles() {
            let j1 = EulerTrig::new(&a).j1();
            assert_relative_eq!(j1.transpose() * j1, Matrix3::identity(), epsilon = 1e-14);
            assert_relative_eq!(j1.determinant(), 1.0, epsilon = 1e-14);
        }
    }

    #[test]
    fn j1_is_the_product_of_elementary_rotations() {
        for a in angles() {
            let r = nalgebra::Rotation3::from_euler_angles(a.x, a.y, a.z);
            assert_relative_eq!(EulerTrig::new(&a).j1(), *r.matrix(), epsilon = 1e-14);
        }
    }

    #[test]
    fn j2_times_its_inverse_is_identity() {
        for a in angles() {
            let t = EulerTrig::new(&a);
            assert_relative_eq!(t.j2() * t.j2_inverse(), Matrix3::identity(), epsilon = 1e-12);
            assert_relative_eq!(t.j2().determinant(), 1.0 / a.y.cos(), epsilon = 1e-12);
            let w = Vector3::new(0.3, -0.2, 0.9);
            assert_relative_eq!(t.euler_rates(&w), t.j2() * w, epsilon = 1e-14);
        }
    }

    #[test]
    fn j2_is_identity_at_level_attitude() {
        assert_relative_eq!(EulerTrig::new(&Vector3::zeros()).j2(), Matrix3::identity());
    }

    #[test]
    fn euler_rates_match_a_finite_difference_of_the_rotation() {
        // Body rates ω integrated on SO(3) for a short time must move the Euler angles by J2 ω h.
        let a = Vector3::new(0.2, -0.4, 1.0);
        let w = Vector3::new(0.5, -0.3, 0.8);
        let h = 1e-6;
        let r0 = nalgebra::Rotation3::from_euler_angles(a.x, a.y, a.z);
        let r1 = r0 * nalgebra::Rotation3::new(w * h);
        let (r, p, y) = r1.euler_angles();
        let rate = (Vector3::new(r, p, y) - a) / h;
        assert_relative_eq!(rate, EulerTrig::new(&a).euler_rates(&w), epsilon = 1e-5);
    }
}
