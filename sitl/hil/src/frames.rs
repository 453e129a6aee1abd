//! The paper's frames against MAVLink's.
//!
//! The paper writes the inertial frame with z up and the body frame with the thrust along +z.
//! This project takes them as North-West-Up (inertial) and Forward-Left-Up (body). PX4 and
//! MAVLink use North-East-Down and Forward-Right-Down. Both pairs differ by a rotation of π
//! about the north/forward axis, F = diag(1, −1, −1), which is its own inverse:
//!
//! * positions, velocities, accelerations: (x, y, z) ↔ (x, −y, −z);
//! * body rates and torques: (p, q, r) ↔ (p, −q, −r);
//! * Euler angles: (φ, θ, ψ) ↔ (φ, −θ, −ψ), because R_NED_FRD = F·J1·F = Rz(−ψ)·Ry(−θ)·Rx(φ)
//!   where J1 = Rz(ψ)·Ry(θ)·Rx(φ) is the paper's rotation of eq (1);
//! * quaternions: the Hamilton quaternion [w, x, y, z] of R_NED_FRD, as MAVLink's
//!   `attitude_quaternion` and `ODOMETRY.q` carry it.

use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector3};

/// F·v: North-West-Up ↔ North-East-Down, or Forward-Left-Up ↔ Forward-Right-Down.
#[inline]
pub fn flip_yz(v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(v.x, -v.y, -v.z)
}

/// F·M·F: a rotation between the paper's frames (J1, body FLU → NWU) ↔ the same rotation
/// between MAVLink's (body FRD → NED).
#[inline]
pub fn flip_rotation(m: &Matrix3<f64>) -> Matrix3<f64> {
    let mut r = *m;
    // (F M F)_ij = f_i f_j M_ij with f = (1, −1, −1): only the x-row/x-column off-block flips.
    for (i, j) in [(0, 1), (0, 2), (1, 0), (2, 0)] {
        r[(i, j)] = -r[(i, j)];
    }
    r
}

/// PX4's Euler angles (roll, pitch, yaw of R_NED_FRD) from the paper's (φ, θ, ψ), and back.
#[inline]
pub fn euler_ned(euler: &Vector3<f64>) -> Vector3<f64> {
    flip_yz(euler)
}

/// The unit quaternion [w, x, y, z] of R_NED_FRD for the paper's Euler angles, with w ≥ 0.
pub fn quaternion_ned_frd(euler: &Vector3<f64>) -> [f64; 4] {
    let e = euler_ned(euler);
    let (sr, cr) = (0.5 * e.x).sin_cos();
    let (sp, cp) = (0.5 * e.y).sin_cos();
    let (sy, cy) = (0.5 * e.z).sin_cos();
    let q = [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ];
    if q[0] < 0.0 {
        q.map(|c| -c)
    } else {
        q
    }
}

/// The paper's Euler angles (φ, θ, ψ) and the rotation R_NED_FRD of a NED/FRD quaternion
/// [w, x, y, z] (normalized here; any non-zero length is accepted).
pub fn paper_attitude(q: &[f64; 4]) -> (Vector3<f64>, Rotation3<f64>) {
    let uq = UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]));
    let (roll, pitch, yaw) = uq.euler_angles();
    (Vector3::new(roll, -pitch, -yaw), uq.to_rotation_matrix())
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn angles() -> Vec<Vector3<f64>> {
        vec![
            Vector3::zeros(),
            Vector3::new(0.3, -0.7, 2.1),
            Vector3::new(-1.2, 0.4, -3.0),
            Vector3::new(0.05, 1.3, 0.6),
            Vector3::new(0.0, 0.0, std::f64::consts::PI),
        ]
    }

    /// The paper's J1 = Rz(ψ) Ry(θ) Rx(φ), built independently with nalgebra.
    fn j1(a: &Vector3<f64>) -> Matrix3<f64> {
        *Rotation3::from_euler_angles(a.x, a.y, a.z).matrix()
    }

    #[test]
    fn the_flipped_j1_is_rz_ry_rx_of_the_flipped_angles() {
        let f = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
        for a in angles() {
            let expect = Rotation3::from_euler_angles(a.x, -a.y, -a.z);
            assert_relative_eq!(flip_rotation(&j1(&a)), *expect.matrix(), epsilon = 1e-14);
            assert_relative_eq!(flip_rotation(&j1(&a)), f * j1(&a) * f, epsilon = 1e-14);
        }
    }

    #[test]
    fn the_quaternion_matches_nalgebra_and_the_rotation() {
        for a in angles() {
            let [w, x, y, z] = quaternion_ned_frd(&a);
            assert!(w >= 0.0);
            let q = UnitQuaternion::from_euler_angles(a.x, -a.y, -a.z);
            let s = if q.w < 0.0 { -1.0 } else { 1.0 };
            assert_relative_eq!(w, s * q.w, epsilon = 1e-14);
            assert_relative_eq!(x, s * q.i, epsilon = 1e-14);
            assert_relative_eq!(y, s * q.j, epsilon = 1e-14);
            assert_relative_eq!(z, s * q.k, epsilon = 1e-14);
            let (_, r) = paper_attitude(&[w, x, y, z]);
            assert_relative_eq!(*r.matrix(), flip_rotation(&j1(&a)), epsilon = 1e-14);
        }
    }

    #[test]
    fn paper_attitude_inverts_the_quaternion_away_from_gimbal_lock() {
        for a in angles().into_iter().filter(|a| a.y.abs() < 1.5) {
            let (e, _) = paper_attitude(&quaternion_ned_frd(&a));
            let wrap = |d: f64| (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
            for i in 0..3 {
                assert!(wrap(e[i] - a[i]).abs() < 1e-12, "{e} vs {a}");
            }
        }
    }

    #[test]
    fn nose_up_in_the_paper_is_positive_pitch_in_ned() {
        // Paper pitch θ < 0 about body +y (left) raises the nose: the body x axis gains +up.
        let r = flip_rotation(&j1(&Vector3::new(0.0, -0.2, 0.0)));
        assert!((r * Vector3::x()).z < 0.0, "nose must point up (negative down)");
        let (_, pitch, _) = Rotation3::from_matrix(&r).euler_angles();
        assert_relative_eq!(pitch, 0.2, epsilon = 1e-14);
    }
}
