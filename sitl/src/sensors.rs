//! Sensor models: the MAVLink messages the plant sends, computed from the true state.
//!
//! * `HIL_SENSOR` (id 0, every step): accelerometer = specific force Rᵀ(a − g) in body FRD,
//!   gyro = body rates FRD, magnetometer = Rᵀ·B with the Earth field B_NED of
//!   [`EARTH_FIELD_NED`], barometer from the ISA at altitude `home.alt + up`, 15 °C, no
//!   differential pressure. Gaussian white noise of the configured σ on each axis, drawn from
//!   one seeded `SmallRng` per sensor (stream ids [`STREAM_ACCEL`]..): the same seed gives the
//!   same noise, and switching `noise` off gives the truth.
//! * `HIL_GPS`: position and NED velocity, no noise, fix 3D, 12 satellites.
//! * `HIL_STATE_QUATERNION` and `ODOMETRY`: ground truth, never noisy.

use crate::ned_truth::NedTruth;
use hil::geo::{Home, LocalTangentPlane};
use mavlink::dialects::common::{
    HilSensorUpdatedFlags, MavEstimatorType, MavFrame, HIL_GPS_DATA, HIL_SENSOR_DATA, HIL_STATE_QUATERNION_DATA,
    ODOMETRY_DATA,
};
use nalgebra::Vector3;
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// Earth magnetic field in NED, gauss (about Zurich's).
pub const EARTH_FIELD_NED: [f64; 3] = [0.21, 0.015, 0.42];
/// Standard gravity for the milli-g fields of `HIL_STATE_QUATERNION`, m/s².
pub const STANDARD_GRAVITY: f64 = 9.80665;
/// Noise stream ids, mixed with the scenario seed.
pub const STREAM_ACCEL: u64 = 1;
pub const STREAM_GYRO: u64 = 2;
pub const STREAM_MAG: u64 = 3;
pub const STREAM_BARO: u64 = 4;
/// `HIL_SENSOR.fields_updated`: accel, gyro, mag, baro (abs, diff, altitude) and temperature.
pub const ALL_SENSOR_FIELDS: u32 = 0x1FFF;
/// Simulated air temperature, °C.
pub const TEMPERATURE_C: f32 = 15.0;

/// The `[sensors]` section of a scenario.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorConfig {
    /// Add white noise to the IMU, magnetometer and barometer.
    pub noise: bool,
    /// Accelerometer σ per axis, m/s².
    pub accel_sigma: f64,
    /// Gyro σ per axis, rad/s.
    pub gyro_sigma: f64,
    /// Magnetometer σ per axis, gauss.
    pub mag_sigma: f64,
    /// Barometer σ, hPa.
    pub baro_sigma_hpa: f64,
    /// `HIL_GPS` rate in simulated time, Hz (1..=50).
    pub gps_rate_hz: f64,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self {
            noise: true,
            accel_sigma: 0.05,
            gyro_sigma: 0.005,
            mag_sigma: 0.005,
            baro_sigma_hpa: 0.01,
            gps_rate_hz: 10.0,
        }
    }
}

/// ISA static pressure, hPa, at geometric altitude `alt` m AMSL (troposphere).
pub fn isa_pressure_hpa(alt: f64) -> f64 {
    1013.25 * (1.0 - 0.0065 * alt / 288.15).powf(5.255_877)
}

/// Inverse of [`isa_pressure_hpa`]: pressure altitude, m.
pub fn isa_altitude(pressure_hpa: f64) -> f64 {
    288.15 / 0.0065 * (1.0 - (pressure_hpa / 1013.25).powf(1.0 / 5.255_877))
}

/// One seeded Gaussian noise source.
#[derive(Clone, Debug)]
struct Noise {
    rng: SmallRng,
    sigma: f64,
}

impl Noise {
    fn new(seed: u64, stream: u64, sigma: f64, on: bool) -> Self {
        let rng = SmallRng::seed_from_u64(seed.wrapping_add(stream.wrapping_mul(0x9E37_79B9_7F4A_7C15)));
        Self { rng, sigma: if on { sigma } else { 0.0 } }
    }

    #[inline]
    fn sample(&mut self) -> f64 {
        if self.sigma == 0.0 {
            return 0.0;
        }
        let z: f64 = self.rng.sample(StandardNormal);
        self.sigma * z
    }

    #[inline]
    fn sample3(&mut self) -> Vector3<f64> {
        Vector3::new(self.sample(), self.sample(), self.sample())
    }
}

/// All sensor models of one vehicle.
#[derive(Clone, Debug)]
pub struct SensorSuite {
    ltp: LocalTangentPlane,
    gravity: f64,
    field_ned: Vector3<f64>,
    accel: Noise,
    gyro: Noise,
    mag: Noise,
    baro: Noise,
}

impl SensorSuite {
    /// Sensors around `home` for a plant with gravity `gravity` (m/s²); noise seeded by `seed`.
    pub fn new(cfg: &SensorConfig, home: Home, seed: u64, gravity: f64) -> Self {
        Self {
            ltp: LocalTangentPlane::new(home),
            gravity,
            field_ned: Vector3::from(EARTH_FIELD_NED),
            accel: Noise::new(seed, STREAM_ACCEL, cfg.accel_sigma, cfg.noise),
            gyro: Noise::new(seed, STREAM_GYRO, cfg.gyro_sigma, cfg.noise),
            mag: Noise::new(seed, STREAM_MAG, cfg.mag_sigma, cfg.noise),
            baro: Noise::new(seed, STREAM_BARO, cfg.baro_sigma_hpa, cfg.noise),
        }
    }

    /// `HIL_SENSOR` (instance 0, the lockstep clock) at `time_usec`; draws the step's noise.
    pub fn hil_sensor(&mut self, time_usec: u64, truth: &NedTruth) -> HIL_SENSOR_DATA {
        let acc = truth.specific_force(self.gravity) + self.accel.sample3();
        let gyro = truth.rates + self.gyro.sample3();
        let mag = truth.to_body(&self.field_ned) + self.mag.sample3();
        let alt = self.ltp.home().alt - truth.position.z;
        let pressure = isa_pressure_hpa(alt) + self.baro.sample();
        HIL_SENSOR_DATA {
            time_usec,
            xacc: acc.x as f32,
            yacc: acc.y as f32,
            zacc: acc.z as f32,
            xgyro: gyro.x as f32,
            ygyro: gyro.y as f32,
            zgyro: gyro.z as f32,
            xmag: mag.x as f32,
            ymag: mag.y as f32,
            zmag: mag.z as f32,
            abs_pressure: pressure as f32,
            diff_pressure: 0.0,
            pressure_alt: isa_altitude(pressure) as f32,
            temperature: TEMPERATURE_C,
            fields_updated: HilSensorUpdatedFlags::from_bits_retain(ALL_SENSOR_FIELDS),
            id: 0,
        }
    }

    /// `HIL_GPS` at `time_usec` (the caller decides when it is due).
    pub fn hil_gps(&self, time_usec: u64, truth: &NedTruth) -> HIL_GPS_DATA {
        let p = &truth.position;
        let g = self.ltp.to_geodetic(p.x, p.y, p.z);
        let v = &truth.velocity;
        let vel = (v.x.hypot(v.y) * 100.0).round();
        let cog = if vel >= 1.0 {
            (v.y.atan2(v.x).to_degrees().rem_euclid(360.0) * 100.0).round() as u16 % 36000
        } else {
            u16::MAX
        };
        HIL_GPS_DATA {
            time_usec,
            lat: g.lat_e7(),
            lon: g.lon_e7(),
            alt: g.alt_mm(),
            eph: 30,
            epv: 30,
            vel: vel as u16,
            vn: cm(v.x),
            ve: cm(v.y),
            vd: cm(v.z),
            cog,
            fix_type: 3,
            satellites_visible: 12,
            id: 0,
            yaw: 0,
        }
    }

    /// `HIL_STATE_QUATERNION`: the truth, at `time_usec`.
    pub fn hil_state_quaternion(&self, time_usec: u64, truth: &NedTruth) -> HIL_STATE_QUATERNION_DATA {
        let p = &truth.position;
        let g = self.ltp.to_geodetic(p.x, p.y, p.z);
        let airspeed = (truth.air_velocity.norm() * 100.0).round() as u16;
        let milli_g = truth.specific_force(self.gravity) * (1000.0 / STANDARD_GRAVITY);
        HIL_STATE_QUATERNION_DATA {
            time_usec,
            attitude_quaternion: truth.quaternion.map(|c| c as f32),
            rollspeed: truth.rates.x as f32,
            pitchspeed: truth.rates.y as f32,
            yawspeed: truth.rates.z as f32,
            lat: g.lat_e7(),
            lon: g.lon_e7(),
            alt: g.alt_mm(),
            vx: cm(truth.velocity.x),
            vy: cm(truth.velocity.y),
            vz: cm(truth.velocity.z),
            ind_airspeed: airspeed,
            true_airspeed: airspeed,
            xacc: milli_g.x.round() as i16,
            yacc: milli_g.y.round() as i16,
            zacc: milli_g.z.round() as i16,
        }
    }

    /// `ODOMETRY`: the truth in full f32 precision; pose in LOCAL_NED relative to home,
    /// velocity and rates in BODY_FRD (the MAVLink spec: twist in `child_frame_id`).
    pub fn odometry(&self, time_usec: u64, truth: &NedTruth) -> ODOMETRY_DATA {
        let v = truth.body_velocity();
        let mut unknown = [0.0f32; 21];
        unknown[0] = f32::NAN;
        ODOMETRY_DATA {
            time_usec,
            x: truth.position.x as f32,
            y: truth.position.y as f32,
            z: truth.position.z as f32,
            q: truth.quaternion.map(|c| c as f32),
            vx: v.x as f32,
            vy: v.y as f32,
            vz: v.z as f32,
            rollspeed: truth.rates.x as f32,
            pitchspeed: truth.rates.y as f32,
            yawspeed: truth.rates.z as f32,
            pose_covariance: unknown,
            velocity_covariance: unknown,
            frame_id: MavFrame::MAV_FRAME_LOCAL_NED,
            child_frame_id: MavFrame::MAV_FRAME_BODY_FRD,
            reset_counter: 0,
            estimator_type: MavEstimatorType::MAV_ESTIMATOR_TYPE_NAIVE,
            quality: 100,
        }
    }
}

/// m/s → cm/s, saturated to i16 (float-to-int `as` saturates; NaN gives 0).
#[inline]
fn cm(v: f64) -> i16 {
    (v * 100.0).round() as i16
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::{Rotation3, UnitQuaternion};
    use plant::PlantState;

    fn quiet() -> SensorConfig {
        SensorConfig { noise: false, ..Default::default() }
    }

    fn truth(s: &PlantState, acc_nwu: Vector3<f64>) -> NedTruth {
        NedTruth::new(s, &acc_nwu, &Vector3::zeros())
    }

    #[test]
    fn isa_round_trips_and_matches_sea_level() {
        assert_relative_eq!(isa_pressure_hpa(0.0), 1013.25);
        assert_relative_eq!(isa_pressure_hpa(488.0), 955.98, epsilon = 0.01);
        for h in [0.0, 488.0, 1500.0] {
            assert_relative_eq!(isa_altitude(isa_pressure_hpa(h)), h, epsilon = 1e-6);
        }
    }

    #[test]
    fn level_vehicle_at_rest_reads_minus_g_and_the_earth_field() {
        let mut s = SensorSuite::new(&quiet(), Home::default(), 0, 9.8);
        let m = s.hil_sensor(7, &truth(&PlantState::default(), Vector3::zeros()));
        assert_eq!((m.time_usec, m.id, m.fields_updated.bits()), (7, 0, 0x1FFF));
        assert_eq!((m.xacc, m.yacc, m.zacc), (0.0, 0.0, -9.8));
        assert_eq!((m.xmag, m.ymag, m.zmag), (0.21, 0.015, 0.42));
        assert_relative_eq!(m.pressure_alt, 488.0, epsilon = 1e-2);
        assert_eq!(m.temperature, 15.0);
    }

    #[test]
    fn imu_and_mag_match_an_independent_nalgebra_rotation() {
        let mut s = SensorSuite::new(&quiet(), Home::default(), 0, 9.8);
        let x = PlantState {
            euler: Vector3::new(0.3, -0.5, 1.1),
            rates: Vector3::new(0.1, 0.2, -0.3),
            ..Default::default()
        };
        let acc_nwu = Vector3::new(1.0, 2.0, 0.5);
        let m = s.hil_sensor(0, &truth(&x, acc_nwu));
        let r = Rotation3::from_euler_angles(0.3, 0.5, -1.1); // (φ, −θ, −ψ)
        let a_ned = Vector3::new(1.0, -2.0, -0.5);
        let f = r.inverse() * (a_ned - Vector3::new(0.0, 0.0, 9.8));
        let b = r.inverse() * Vector3::from(EARTH_FIELD_NED);
        assert_relative_eq!(Vector3::new(m.xacc, m.yacc, m.zacc).cast::<f64>(), f, epsilon = 1e-5);
        assert_relative_eq!(Vector3::new(m.xmag, m.ymag, m.zmag).cast::<f64>(), b, epsilon = 1e-6);
        assert_relative_eq!(
            Vector3::new(m.xgyro, m.ygyro, m.zgyro).cast::<f64>(),
            Vector3::new(0.1, -0.2, 0.3),
            epsilon = 1e-7
        );
    }

    #[test]
    fn noise_is_seeded_and_has_the_configured_sigma() {
        let cfg = SensorConfig::default();
        let t = truth(&PlantState::default(), Vector3::zeros());
        let mut a = SensorSuite::new(&cfg, Home::default(), 42, 9.8);
        let mut b = SensorSuite::new(&cfg, Home::default(), 42, 9.8);
        let mut c = SensorSuite::new(&cfg, Home::default(), 43, 9.8);
        let (mut sum2, n) = (0.0, 20_000);
        let mut differs = false;
        for _ in 0..n {
            let (ma, mb, mc) = (a.hil_sensor(0, &t), b.hil_sensor(0, &t), c.hil_sensor(0, &t));
            assert_eq!(ma, mb);
            differs |= ma.xacc != mc.xacc;
            sum2 += f64::from(ma.xgyro).powi(2);
        }
        assert!(differs);
        assert_relative_eq!((sum2 / n as f64).sqrt(), 0.005, max_relative = 0.03);
    }

    #[test]
    fn gps_reports_home_and_ned_velocity() {
        let s = SensorSuite::new(&quiet(), Home::default(), 0, 9.8);
        // NWU velocity (3, 4, 1): north 3, east −4, down −1.
        let x = PlantState {
            position: Vector3::new(0.0, 0.0, 10.0),
            velocity: Vector3::new(3.0, 4.0, 1.0),
            ..Default::default()
        };
        let g = s.hil_gps(5, &truth(&x, Vector3::zeros()));
        assert_eq!((g.lat, g.lon, g.alt), (473_977_420, 85_455_940, 498_000));
        assert_eq!((g.vn, g.ve, g.vd, g.vel), (300, -400, -100, 500));
        assert_eq!((g.fix_type, g.satellites_visible, g.eph, g.epv), (3, 12, 30, 30));
        // Course: atan2(−4, 3) = −53.13° → 306.87°.
        assert_eq!(g.cog, 30687);
    }

    #[test]
    fn truth_messages_carry_the_quaternion_of_the_flipped_euler_angles() {
        let s = SensorSuite::new(&quiet(), Home::default(), 0, 9.8);
        let x = PlantState {
            position: Vector3::new(1.0, 2.0, 3.0),
            velocity: Vector3::new(0.5, -0.25, 0.125),
            euler: Vector3::new(0.1, 0.2, 0.3),
            rates: Vector3::new(0.01, 0.02, 0.03),
            ..Default::default()
        };
        let t = truth(&x, Vector3::zeros());
        let q = UnitQuaternion::from_euler_angles(0.1, -0.2, -0.3);
        let expect = [q.w, q.i, q.j, q.k].map(|c| c as f32);
        let hq = s.hil_state_quaternion(9, &t);
        let od = s.odometry(9, &t);
        for (i, e) in expect.iter().enumerate() {
            assert_relative_eq!(hq.attitude_quaternion[i], e, epsilon = 1e-6);
            assert_relative_eq!(od.q[i], e, epsilon = 1e-6);
        }
        assert_eq!((od.x, od.y, od.z), (1.0, -2.0, -3.0));
        assert_eq!((hq.vx, hq.vy, hq.vz), (50, 25, -13));
        assert_eq!((od.rollspeed, od.pitchspeed, od.yawspeed), (0.01, -0.02, -0.03));
        assert!(od.pose_covariance[0].is_nan() && od.velocity_covariance[0].is_nan());
        let vb = q.inverse() * Vector3::new(0.5, 0.25, -0.125);
        assert_relative_eq!(Vector3::new(od.vx, od.vy, od.vz).cast::<f64>(), vb, epsilon = 1e-6);
        assert_eq!((od.frame_id, od.child_frame_id), (MavFrame::MAV_FRAME_LOCAL_NED, MavFrame::MAV_FRAME_BODY_FRD));
        // Level at rest: 1 g up in milli-g.
        let level = s.hil_state_quaternion(9, &truth(&PlantState::default(), Vector3::zeros()));
        assert_eq!((level.xacc, level.yacc, level.zacc), (0, 0, (-9.8 / STANDARD_GRAVITY * 1000.0_f64).round() as i16));
    }
}
