//! Attitude from the IMU and the magnetometer: a Mahony complementary filter with gyro-bias
//! estimation, in MAVLink's frames (the quaternion maps body FRD to local NED).
//!
//! The gyro is integrated; two vector observations correct it with a proportional gain
//! ([`AttitudeGains::kp`]) and their integral estimates the gyro bias ([`AttitudeGains::ki`]):
//!
//! * gravity: the accelerometer's specific force f = Rᵀ(a − g) is compared with the one the
//!   attitude predicts for the vehicle's known acceleration `a` (NED, from the GPS velocity;
//!   zero without one), so that a quadrotor's rotor drag and manoeuvres do not tilt the estimate;
//! * heading: the magnetometer, taken to NED and projected on the horizontal, is compared with
//!   the declination's direction (yaw only: the field's inclination never tilts the vehicle).
//!
//! (The `ahrs` crate has a Mahony filter but fixes its sample period, has no acceleration
//! compensation and depends on another nalgebra than ours.)

use nalgebra::{UnitQuaternion, Vector3};

/// Gravity vector magnitude assumed by the filters, m/s² (our plant's).
pub const GRAVITY: f64 = 9.8;

/// Gains of the complementary filter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeGains {
    /// Proportional gain on the gravity error, rad/s per unit error.
    pub kp: f64,
    /// Proportional gain on the heading error.
    pub kp_mag: f64,
    /// Integral gain (gyro bias), rad/s² per unit error.
    pub ki: f64,
    /// Largest gyro bias estimate per axis, rad/s.
    pub max_bias: f64,
}

impl Default for AttitudeGains {
    fn default() -> Self {
        Self { kp: 0.4, kp_mag: 0.3, ki: 0.02, max_bias: 0.1 }
    }
}

/// One IMU + magnetometer sample (body FRD).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuSample {
    /// Angular rate, rad/s.
    pub gyro: Vector3<f64>,
    /// Specific force, m/s².
    pub accel: Vector3<f64>,
    /// Magnetic field, gauss (any scale).
    pub mag: Vector3<f64>,
}

/// The filter's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeFilter {
    gains: AttitudeGains,
    /// Magnetic declination (east of north), rad.
    declination: f64,
    /// Body FRD to NED; None before the first sample.
    q: Option<UnitQuaternion<f64>>,
    bias: Vector3<f64>,
}

impl AttitudeFilter {
    /// A filter for a place of magnetic declination `declination` (rad, east positive).
    pub fn new(gains: AttitudeGains, declination: f64) -> Self {
        Self { gains, declination, q: None, bias: Vector3::zeros() }
    }

    /// Body FRD to NED, once initialised.
    pub fn attitude(&self) -> Option<UnitQuaternion<f64>> {
        self.q
    }

    /// The gyro bias estimate, rad/s (FRD).
    pub fn bias(&self) -> Vector3<f64> {
        self.bias
    }

    /// The bias-corrected rates of `gyro`, rad/s (FRD).
    pub fn rates(&self, gyro: &Vector3<f64>) -> Vector3<f64> {
        gyro - self.bias
    }

    /// The attitude of a vehicle at rest reading `s` (tilt from gravity, heading from the
    /// horizontal field): TRIAD with down = −f and north from the field and the declination.
    pub fn align(s: &ImuSample, declination: f64) -> Option<UnitQuaternion<f64>> {
        let down = (-s.accel).try_normalize(1e-6)?;
        let east_mag = down.cross(&s.mag).try_normalize(1e-9)?;
        let north_mag = east_mag.cross(&down);
        // Rows: the NED axes (magnetic) in body coordinates; then the declination about down.
        let m = nalgebra::Matrix3::from_rows(&[north_mag.transpose(), east_mag.transpose(), down.transpose()]);
        let magnetic = UnitQuaternion::from_matrix(&m);
        Some(UnitQuaternion::from_axis_angle(&Vector3::z_axis(), declination) * magnetic)
    }

    /// Advances by `dt` s with sample `s`; `accel_ned` is the vehicle's acceleration (NED,
    /// m/s²) when known: None skips the gravity correction (the gyro, its bias learnt, carries
    /// the tilt). The first sample aligns the filter.
    pub fn update(&mut self, s: &ImuSample, accel_ned: Option<&Vector3<f64>>, dt: f64) {
        let Some(q) = self.q else {
            self.q = Self::align(s, self.declination);
            return;
        };
        let g = self.gains;
        let mut error = Vector3::zeros();
        if let Some(accel) = accel_ned {
            let expected_force = accel - Vector3::new(0.0, 0.0, GRAVITY);
            if let (Some(measured), Some(expected)) =
                (s.accel.try_normalize(1e-6), (q.inverse() * expected_force).try_normalize(1e-6))
            {
                error += g.kp * measured.cross(&expected);
            }
        }
        let field = q * s.mag;
        if let Some(h) = Vector3::new(field.x, field.y, 0.0).try_normalize(1e-9) {
            let reference = Vector3::new(self.declination.cos(), self.declination.sin(), 0.0);
            error += g.kp_mag * (q.inverse() * h.cross(&reference));
        }
        if g.kp > 0.0 {
            self.bias -= g.ki / g.kp * error * dt;
            self.bias = self.bias.map(|b| b.clamp(-g.max_bias, g.max_bias));
        }
        let omega = s.gyro - self.bias + error;
        self.q = Some(q * UnitQuaternion::from_scaled_axis(omega * dt));
    }

    /// Forget everything.
    pub fn reset(&mut self) {
        self.q = None;
        self.bias = Vector3::zeros();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::SmallRng;
    use rand::{Rng, SeedableRng};

    const FIELD: [f64; 3] = [0.21, 0.015, 0.42];

    fn declination() -> f64 {
        FIELD[1].atan2(FIELD[0])
    }

    /// What ideal sensors on a vehicle of attitude `q` read, plus a constant gyro bias and noise.
    fn sample(
        q: &UnitQuaternion<f64>,
        rates: Vector3<f64>,
        accel_ned: Vector3<f64>,
        bias: Vector3<f64>,
        rng: &mut SmallRng,
    ) -> ImuSample {
        let mut n = || Vector3::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5);
        ImuSample {
            gyro: rates + bias + n() * 0.01,
            accel: q.inverse() * (accel_ned - Vector3::new(0.0, 0.0, GRAVITY)) + n() * 0.1,
            mag: q.inverse() * Vector3::from(FIELD) + n() * 0.01,
        }
    }

    fn angle(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
        a.angle_to(b).to_degrees()
    }

    #[test]
    fn aligns_at_rest_on_the_true_attitude() {
        let mut rng = SmallRng::seed_from_u64(1);
        for (r, p, y) in [(0.0, 0.0, 0.0), (0.3, -0.2, 2.0), (-0.1, 0.4, -2.5)] {
            let q = UnitQuaternion::from_euler_angles(r, p, y);
            let s = sample(&q, Vector3::zeros(), Vector3::zeros(), Vector3::zeros(), &mut rng);
            let a = AttitudeFilter::align(&s, declination()).unwrap();
            assert!(angle(&a, &q) < 1.5, "{} deg at {r} {p} {y}", angle(&a, &q));
        }
    }

    #[test]
    fn learns_a_gyro_bias_and_holds_a_tilted_attitude() {
        let mut rng = SmallRng::seed_from_u64(2);
        let q = UnitQuaternion::from_euler_angles(0.2, -0.15, 1.0);
        let bias = Vector3::new(0.02, -0.03, 0.015);
        let mut f = AttitudeFilter::new(AttitudeGains::default(), declination());
        for _ in 0..120_000 {
            let s = sample(&q, Vector3::zeros(), Vector3::zeros(), bias, &mut rng);
            f.update(&s, Some(&Vector3::zeros()), 1e-3);
        }
        assert!((f.bias() - bias).norm() < 2e-3, "bias {} vs {bias}", f.bias());
        assert!(angle(&f.attitude().unwrap(), &q) < 0.3);
    }

    #[test]
    fn follows_a_constant_rotation() {
        let mut rng = SmallRng::seed_from_u64(3);
        let rates = Vector3::new(0.3, -0.2, 0.5);
        let mut q = UnitQuaternion::from_euler_angles(0.1, 0.0, 0.0);
        let mut f = AttitudeFilter::new(AttitudeGains::default(), declination());
        let mut worst: f64 = 0.0;
        for k in 0..20_000 {
            let s = sample(&q, rates, Vector3::zeros(), Vector3::zeros(), &mut rng);
            f.update(&s, Some(&Vector3::zeros()), 1e-3);
            if k > 100 {
                worst = worst.max(angle(&f.attitude().unwrap(), &q));
            }
            q *= UnitQuaternion::from_scaled_axis(rates * 1e-3);
        }
        assert!(worst < 1.0, "worst {worst} deg");
    }

    #[test]
    fn a_known_acceleration_does_not_tilt_the_estimate() {
        let mut rng = SmallRng::seed_from_u64(4);
        // Flying level while accelerating north at 2 m/s² (the thrust tilts, not the body:
        // an independent check of the compensation with the acceleration given).
        let q = UnitQuaternion::from_euler_angles(0.0, -0.2, 0.3);
        let accel = Vector3::new(2.0, 0.0, 0.0);
        let mut f = AttitudeFilter::new(AttitudeGains::default(), declination());
        f.q = Some(q);
        let mut blind = f;
        for _ in 0..10_000 {
            let s = sample(&q, Vector3::zeros(), accel, Vector3::zeros(), &mut rng);
            f.update(&s, Some(&accel), 1e-3);
            blind.update(&s, Some(&Vector3::zeros()), 1e-3);
        }
        assert!(angle(&f.attitude().unwrap(), &q) < 0.5);
        // Without it, the filter drifts towards the apparent vertical (11 degrees off).
        assert!(angle(&blind.attitude().unwrap(), &q) > 5.0);
    }
}
