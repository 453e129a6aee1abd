//! Conversions from the paper's frames to PX4's.
//!
//! The plant integrates in North-West-Up (inertial) and Forward-Left-Up (body). PX4 and MAVLink
//! use North-East-Down and Forward-Right-Down. Both pairs differ by a rotation of π about the
//! north/forward axis, F = diag(1, −1, −1), so:
//!
//! * positions, velocities, accelerations: (x, y, z) → (x, −y, −z);
//! * body rates and torques: (p, q, r) → (p, −q, −r);
//! * Euler angles: (φ, θ, ψ) → (φ, −θ, −ψ), and R_NED_FRD = F·J1·F = Rz(−ψ)·Ry(−θ)·Rx(φ).

use crate::kinematics::EulerTrig;
use crate::state::PlantState;
use nalgebra::{Matrix3, Vector3};

/// F·v: NWU → NED, or FLU → FRD (and back: F is its own inverse).
#[inline]
pub fn flip_yz(v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(v.x, -v.y, -v.z)
}

/// PX4 Euler angles (roll, pitch, yaw of R_NED_FRD) from the paper's (φ, θ, ψ).
#[inline]
pub fn euler_ned(euler: &Vector3<f64>) -> Vector3<f64> {
    flip_yz(euler)
}

/// R_NED_FRD = F·J1·F (body FRD → NED), from the trigonometry of the paper's angles.
#[inline]
pub fn rotation_ned_frd(trig: &EulerTrig) -> Matrix3<f64> {
    let mut r = trig.j1();
    // (F J1 F)_ij = f_i f_j (J1)_ij with f = (1, −1, −1): flip the off-block x/yz entries.
    for (i, j) in [(0, 1), (0, 2), (1, 0), (2, 0)] {
        r[(i, j)] = -r[(i, j)];
    }
    r
}

/// The unit quaternion [w, x, y, z] of R_NED_FRD (Hamilton convention, as MAVLink's
/// `attitude_quaternion` and `ODOMETRY.q`), with w ≥ 0.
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

/// The true state expressed in PX4's frames, with everything the sensor models need.
#[derive(Clone, Copy, Debug)]
pub struct NedTruth {
    /// Position relative to home, NED, m.
    pub position: Vector3<f64>,
    /// Velocity, NED, m/s.
    pub velocity: Vector3<f64>,
    /// Acceleration (not specific force), NED, m/s².
    pub acceleration: Vector3<f64>,
    /// R_NED_FRD.
    pub rotation: Matrix3<f64>,
    /// [w, x, y, z] of R_NED_FRD.
    pub quaternion: [f64; 4],
    /// Body rates, FRD, rad/s.
    pub rates: Vector3<f64>,
    /// Velocity relative to the air, NED, m/s.
    pub air_velocity: Vector3<f64>,
}

impl NedTruth {
    /// `acceleration_nwu` is d(velocity)/dt of the plant (NWU); `wind_nwu` the air velocity.
    pub fn new(state: &PlantState, acceleration_nwu: &Vector3<f64>, wind_nwu: &Vector3<f64>) -> Self {
        let trig = EulerTrig::new(&state.euler);
        let velocity = flip_yz(&state.velocity);
        Self {
            position: flip_yz(&state.position),
            velocity,
            acceleration: flip_yz(acceleration_nwu),
            rotation: rotation_ned_frd(&trig),
            quaternion: quaternion_ned_frd(&state.euler),
            rates: flip_yz(&state.rates),
            air_velocity: velocity - flip_yz(wind_nwu),
        }
    }

    /// Specific force in body FRD, m/s²: Rᵀ (a − g) with g = (0, 0, +gravity) in NED.
    pub fn specific_force(&self, gravity: f64) -> Vector3<f64> {
        self.rotation.tr_mul(&(self.acceleration - Vector3::new(0.0, 0.0, gravity)))
    }

    /// Velocity in body FRD, m/s (ODOMETRY's `vx, vy, vz` with child frame BODY_FRD).
    pub fn body_velocity(&self) -> Vector3<f64> {
        self.rotation.tr_mul(&self.velocity)
    }

    /// A NED vector expressed in body FRD.
    pub fn to_body(&self, v_ned: &Vector3<f64>) -> Vector3<f64> {
        self.rotation.tr_mul(v_ned)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::{Rotation3, UnitQuaternion};

    fn angles() -> Vec<Vector3<f64>> {
        vec![
            Vector3::zeros(),
            Vector3::new(0.3, -0.7, 2.1),
            Vector3::new(-1.2, 0.4, -3.0),
            Vector3::new(0.05, 1.3, 0.6),
            Vector3::new(0.0, 0.0, std::f64::consts::PI),
        ]
    }

    #[test]
    fn rotation_is_rz_ry_rx_of_the_flipped_angles() {
        for a in angles() {
            let expect = Rotation3::from_euler_angles(a.x, -a.y, -a.z);
            assert_relative_eq!(rotation_ned_frd(&EulerTrig::new(&a)), *expect.matrix(), epsilon = 1e-14);
        }
    }

    #[test]
    fn rotation_is_f_j1_f() {
        let f = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
        for a in angles() {
            let j1 = *Rotation3::from_euler_angles(a.x, a.y, a.z).matrix();
            assert_relative_eq!(rotation_ned_frd(&EulerTrig::new(&a)), f * j1 * f, epsilon = 1e-14);
        }
    }

    #[test]
    fn quaternion_matches_nalgebra_and_the_rotation() {
        for a in angles() {
            let [w, x, y, z] = quaternion_ned_frd(&a);
            let q = UnitQuaternion::from_euler_angles(a.x, -a.y, -a.z);
            let s = if q.w < 0.0 { -1.0 } else { 1.0 };
            assert_relative_eq!(w, s * q.w, epsilon = 1e-14);
            assert_relative_eq!(x, s * q.i, epsilon = 1e-14);
            assert_relative_eq!(y, s * q.j, epsilon = 1e-14);
            assert_relative_eq!(z, s * q.k, epsilon = 1e-14);
            let ours = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
            assert_relative_eq!(
                *ours.to_rotation_matrix().matrix(),
                rotation_ned_frd(&EulerTrig::new(&a)),
                epsilon = 1e-14
            );
        }
    }

    #[test]
    fn nose_up_in_the_paper_is_positive_pitch_in_ned() {
        // Paper pitch θ < 0 about body +y (left) raises the nose: the body x axis gains +up.
        let a = Vector3::new(0.0, -0.2, 0.0);
        let r = rotation_ned_frd(&EulerTrig::new(&a));
        let nose = r * Vector3::x();
        assert!(nose.z < 0.0, "nose must point up (negative down)");
        let (_, pitch, _) = Rotation3::from_matrix(&r).euler_angles();
        assert_relative_eq!(pitch, 0.2, epsilon = 1e-14);
    }

    #[test]
    fn specific_force_at_rest_is_minus_g_along_body_z_for_any_attitude() {
        for a in angles() {
            let s = PlantState { euler: a, ..Default::default() };
            let t = NedTruth::new(&s, &Vector3::zeros(), &Vector3::zeros());
            let f = t.specific_force(9.8);
            // Independent: rotate world "up" (−g in NED down) into the body with nalgebra.
            let r = Rotation3::from_euler_angles(a.x, -a.y, -a.z);
            let expect = r.inverse() * Vector3::new(0.0, 0.0, -9.8);
            assert_relative_eq!(f, expect, epsilon = 1e-12);
        }
        let level = NedTruth::new(&PlantState::default(), &Vector3::zeros(), &Vector3::zeros());
        assert_relative_eq!(level.specific_force(9.8), Vector3::new(0.0, 0.0, -9.8));
    }

    #[test]
    fn body_velocity_of_a_yawed_vehicle_flying_north() {
        // Yawed 90° to the east in NED (paper ψ = −π/2), flying north: north is to the body's left.
        let s = PlantState {
            velocity: Vector3::new(2.0, 0.0, 0.0),
            euler: Vector3::new(0.0, 0.0, -std::f64::consts::FRAC_PI_2),
            ..Default::default()
        };
        let t = NedTruth::new(&s, &Vector3::zeros(), &Vector3::zeros());
        assert_relative_eq!(t.body_velocity(), Vector3::new(0.0, -2.0, 0.0), epsilon = 1e-12);
    }
}
