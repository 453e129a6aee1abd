//! The true state expressed in MAVLink's frames (NED / FRD), with what the sensor models
//! need. The frame conversions themselves are `hil::frames`.

use hil::frames::{flip_rotation, flip_yz, quaternion_ned_frd};
use nalgebra::{Matrix3, Vector3};
use plant::kinematics::EulerTrig;
use plant::PlantState;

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
            rotation: flip_rotation(&trig.j1()),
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
    use nalgebra::Rotation3;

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
