//! The state from the sensors, as PX4 flies: HIL_SENSOR (gyro, accelerometer, magnetometer,
//! barometer) and HIL_GPS, fused by an attitude filter ([`super::attitude`]) and one Kalman
//! filter per NED axis ([`super::kalman`]). Pure: time comes only from the messages'
//! `time_usec`.
//!
//! * Each HIL_SENSOR (id 0) advances the filters to its time: the attitude with the gyro, the
//!   axes with the specific force rotated to NED plus gravity; then the barometer's height
//!   corrects the vertical axis, and an HIL_GPS that arrived since (fix_type ≥ 3) corrects all
//!   three axes with its position and velocity.
//! * The local origin is fixed (`Some` home) or set by the first 3D fix, as EKF2's. The
//!   barometer's height is anchored to the GPS altitude at that fix.
//! * There is no estimate before the first HIL_SENSOR and the first fix. Without GPS the axes
//!   dead-reckon; the horizontal position stays valid for [`NO_AID_TIMEOUT_US`] (PX4's
//!   EKF2_NOAID_TOUT) after the last fix, and jumps back to the GPS when a fix returns after
//!   that.
//! * The attitude filter's gravity reference needs the vehicle's acceleration, taken from the
//!   GPS velocities: while the GPS is silent the gyro alone (its bias learnt) carries the tilt
//!   through the dead reckoning; once the position is invalid (the vehicle lands in place,
//!   hardly accelerating) gravity corrects it again, taken as the whole specific force.
//! * Rates are the gyro's minus the estimated bias, unfiltered (the rate loop sees no lag).

use super::attitude::{AttitudeFilter, AttitudeGains, ImuSample, GRAVITY};
use super::kalman::{AxisFilter, AxisNoise};
use super::StateEstimator;
use crate::control::{Measurement, V3};
use hil::frames::{flip_yz, paper_attitude};
use hil::geo::{Geodetic, Home, LocalTangentPlane};
use mavlink::dialects::common::{MavMessage, HIL_GPS_DATA, HIL_SENSOR_DATA};
use nalgebra::Vector3;

/// Horizontal position stays valid this long after the last 3D fix, µs (EKF2_NOAID_TOUT).
pub const NO_AID_TIMEOUT_US: u64 = 5_000_000;
/// HIL_GPS `fix_type` of a 3D fix.
pub const FIX_3D: u8 = 3;
/// Magnetic declination, rad: that of our plant's field model (0.21, 0.015, 0.42) G NED at
/// PX4's default home (PX4 looks it up in the World Magnetic Model by position).
pub const DECLINATION: f64 = 0.071_307_465;
/// GPS user range error, m: σ of a position is this times the DOP (eph, epv / 100).
const GPS_UERE: f64 = 0.3;
/// Smallest σ of a GPS position, m (degE7 and mm quantize at about 1 cm).
const GPS_MIN_SIGMA: f64 = 0.05;
/// σ of a GPS velocity, m/s.
const GPS_VEL_SIGMA: f64 = 0.1;
/// σ of the barometer's height, m (0.01 hPa is about 8 cm near sea level).
const BARO_SIGMA: f64 = 0.3;
/// A step longer than this (a pause of the plant) is not integrated, s.
const MAX_DT: f64 = 0.1;
/// The GPS-derived acceleration is forgotten after this long without a fix, µs.
const GPS_ACCEL_STALE_US: u64 = 500_000;
/// Low-pass weight of a new GPS acceleration sample.
const GPS_ACCEL_ALPHA: f64 = 0.5;
/// The model noises: horizontal axes and the vertical one.
const HORIZONTAL: AxisNoise = AxisNoise { accel: 0.3, bias_walk: 0.005, max_bias: 1.0 };
const VERTICAL: AxisNoise = AxisNoise { accel: 0.3, bias_walk: 0.005, max_bias: 1.0 };
/// Initial σ of position, velocity and bias at the first fix.
const INITIAL_SIGMAS: [f64; 3] = [0.5, 0.3, 0.2];

/// ISA pressure altitude (m) of a static pressure in hPa (the plant's own relation).
pub fn pressure_altitude(pressure_hpa: f64) -> f64 {
    288.15 / 0.0065 * (1.0 - (pressure_hpa / 1013.25).powf(1.0 / 5.255_877))
}

/// The sensor estimator.
#[derive(Clone, Debug)]
pub struct SensorFusion {
    fixed_origin: Option<Home>,
    plane: Option<LocalTangentPlane>,
    attitude: AttitudeFilter,
    /// North, east, down; None before the first fix.
    axes: Option<[AxisFilter; 3]>,
    /// The last HIL_SENSOR used (id 0).
    last_sensor: Option<HIL_SENSOR_DATA>,
    /// A fix waiting for the next HIL_SENSOR (applied after its prediction).
    pending_gps: Option<HIL_GPS_DATA>,
    /// The last fix's time and NED velocity.
    last_fix: Option<(u64, Vector3<f64>)>,
    /// The vehicle's NED acceleration from the GPS velocities.
    gps_accel: Vector3<f64>,
    /// Pressure altitude minus the local height, m (set at the first fix).
    baro_offset: Option<f64>,
    /// The horizontal position went invalid: the next fix resets it.
    horizontal_lost: bool,
}

fn v3(x: f32, y: f32, z: f32) -> Vector3<f64> {
    Vector3::new(f64::from(x), f64::from(y), f64::from(z))
}

/// The barometer's pressure altitude of a sample, m (its own field, else from the pressure).
fn baro_altitude(s: &HIL_SENSOR_DATA) -> Option<f64> {
    let alt = f64::from(s.pressure_alt);
    if alt.is_finite() && alt != 0.0 {
        return Some(alt);
    }
    let p = f64::from(s.abs_pressure);
    (p.is_finite() && p > 0.0).then(|| pressure_altitude(p))
}

impl SensorFusion {
    /// Positions relative to `origin`; None: the first 3D fix sets it.
    pub fn new(origin: Option<Home>) -> Self {
        Self {
            fixed_origin: origin,
            plane: origin.map(|h| h.plane()),
            attitude: AttitudeFilter::new(AttitudeGains::default(), DECLINATION),
            axes: None,
            last_sensor: None,
            pending_gps: None,
            last_fix: None,
            gps_accel: Vector3::zeros(),
            baro_offset: None,
            horizontal_lost: false,
        }
    }

    /// The attitude filter (its gyro bias).
    pub fn attitude_filter(&self) -> &AttitudeFilter {
        &self.attitude
    }

    /// The estimated accelerometer bias, NED m/s², once the axes run.
    pub fn accel_bias(&self) -> Option<Vector3<f64>> {
        self.axes.map(|a| Vector3::new(a[0].bias(), a[1].bias(), a[2].bias()))
    }

    fn on_sensor(&mut self, s: HIL_SENSOR_DATA) {
        let dt = match &self.last_sensor {
            Some(prev) if s.time_usec > prev.time_usec => (s.time_usec - prev.time_usec) as f64 * 1e-6,
            Some(_) => return,
            None => 0.0,
        };
        let dt = if dt > MAX_DT { 0.0 } else { dt };
        let imu = ImuSample {
            gyro: v3(s.xgyro, s.ygyro, s.zgyro),
            accel: v3(s.xacc, s.yacc, s.zacc),
            mag: v3(s.xmag, s.ymag, s.zmag),
        };
        if !(imu.gyro.iter().chain(imu.accel.iter()).chain(imu.mag.iter()).all(|c| c.is_finite())) {
            return;
        }
        let gps_silent = self.last_fix.is_some_and(|(t, _)| s.time_usec.saturating_sub(t) > GPS_ACCEL_STALE_US);
        if gps_silent {
            self.gps_accel = Vector3::zeros();
        }
        let reckoning = gps_silent && !self.horizontal_lost;
        self.attitude.update(&imu, (!reckoning).then_some(&self.gps_accel), dt);
        let (baro, now) = (baro_altitude(&s), s.time_usec);
        self.last_sensor = Some(s);
        let Some(q) = self.attitude.attitude() else { return };
        if let Some(axes) = self.axes.as_mut() {
            let accel = q * imu.accel + Vector3::new(0.0, 0.0, GRAVITY);
            for (axis, u) in axes.iter_mut().zip(accel.iter()) {
                axis.predict(*u, dt);
            }
            if let (Some(alt), Some(offset)) = (baro, self.baro_offset) {
                axes[2].correct(0, offset - alt, BARO_SIGMA);
            }
        }
        if self.last_fix.is_some_and(|(t, _)| now.saturating_sub(t) > NO_AID_TIMEOUT_US) {
            self.horizontal_lost = true;
        }
        if let Some(g) = self.pending_gps.take() {
            self.on_fix(&g);
        }
    }

    /// A 3D fix, after the prediction to the step's time.
    fn on_fix(&mut self, g: &HIL_GPS_DATA) {
        let geodetic =
            Geodetic { lat: f64::from(g.lat) * 1e-7, lon: f64::from(g.lon) * 1e-7, alt: f64::from(g.alt) * 1e-3 };
        let plane =
            *self.plane.get_or_insert_with(|| Home { lat: geodetic.lat, lon: geodetic.lon, alt: geodetic.alt }.plane());
        let ned = Vector3::from(plane.to_ned(&geodetic));
        let vel = Vector3::new(f64::from(g.vn), f64::from(g.ve), f64::from(g.vd)) * 0.01;
        if let Some((t0, v0)) = self.last_fix {
            let dt = g.time_usec.saturating_sub(t0) as f64 * 1e-6;
            if dt > 0.0 && g.time_usec - t0 <= GPS_ACCEL_STALE_US {
                self.gps_accel += GPS_ACCEL_ALPHA * ((vel - v0) / dt - self.gps_accel);
            }
        }
        self.last_fix = Some((g.time_usec, vel));
        let sigma_h = (GPS_UERE * f64::from(g.eph) * 0.01).max(GPS_MIN_SIGMA);
        let sigma_v = (GPS_UERE * f64::from(g.epv) * 0.01).max(GPS_MIN_SIGMA);
        let Some(axes) = self.axes.as_mut() else {
            let [s_p, s_v, s_b] = INITIAL_SIGMAS;
            let axis = |noise, i: usize| AxisFilter::new(noise, ned[i], vel[i], [s_p, s_v, s_b]);
            self.axes = Some([axis(HORIZONTAL, 0), axis(HORIZONTAL, 1), axis(VERTICAL, 2)]);
            if let Some(alt) = self.last_sensor.as_ref().and_then(baro_altitude) {
                self.baro_offset = Some(alt + ned.z);
            }
            return;
        };
        if std::mem::take(&mut self.horizontal_lost) {
            for i in 0..2 {
                axes[i].reset_to(ned[i], vel[i], [INITIAL_SIGMAS[0], INITIAL_SIGMAS[1]]);
            }
        }
        for (i, axis) in axes.iter_mut().enumerate() {
            axis.correct(0, ned[i], if i == 2 { sigma_v } else { sigma_h });
            axis.correct(1, vel[i], GPS_VEL_SIGMA);
        }
        if self.baro_offset.is_none() {
            self.baro_offset = self.last_sensor.as_ref().and_then(baro_altitude).map(|alt| alt + ned.z);
        }
    }
}

impl StateEstimator for SensorFusion {
    fn observe(&mut self, message: MavMessage) {
        match message {
            MavMessage::HIL_SENSOR(s) if s.id == 0 => self.on_sensor(s),
            MavMessage::HIL_GPS(g) if g.fix_type >= FIX_3D && g.id == 0 => self.pending_gps = Some(g),
            _ => {}
        }
    }

    fn estimate(&self, _time_usec: u64) -> Option<Measurement> {
        let (q, axes, s) = (self.attitude.attitude()?, self.axes.as_ref()?, self.last_sensor.as_ref()?);
        let (euler, _) = paper_attitude(&[q.w, q.i, q.j, q.k]);
        let position = V3::new(axes[0].position(), axes[1].position(), axes[2].position());
        let velocity = V3::new(axes[0].velocity(), axes[1].velocity(), axes[2].velocity());
        Some(Measurement {
            position: flip_yz(&position),
            velocity: flip_yz(&velocity),
            euler,
            rates: flip_yz(&self.attitude.rates(&v3(s.xgyro, s.ygyro, s.zgyro))),
        })
    }

    /// Forgets the state but keeps the origin (the flight resumes where it is).
    fn reset(&mut self) {
        let plane = self.plane;
        *self = Self::new(self.fixed_origin);
        self.plane = plane;
    }

    fn origin(&self) -> Option<Home> {
        self.plane.map(|p| *p.home())
    }

    fn position_valid(&self, time_usec: u64) -> bool {
        self.axes.is_some()
            && !self.horizontal_lost
            && self.last_fix.is_some_and(|(t, _)| time_usec.saturating_sub(t) <= NO_AID_TIMEOUT_US)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    const FIELD: [f64; 3] = [0.21, 0.015, 0.42];

    /// Ideal HIL_SENSOR of a vehicle of attitude `q` accelerating at `accel` (NED), with an
    /// accelerometer bias `bias` (body), at height `height` above home.
    fn sensor(
        t: u64,
        q: &UnitQuaternion<f64>,
        accel: Vector3<f64>,
        bias: Vector3<f64>,
        height: f64,
    ) -> HIL_SENSOR_DATA {
        let f = q.inverse() * (accel - Vector3::new(0.0, 0.0, GRAVITY)) + bias;
        let m = q.inverse() * Vector3::from(FIELD);
        HIL_SENSOR_DATA {
            time_usec: t,
            xacc: f.x as f32,
            yacc: f.y as f32,
            zacc: f.z as f32,
            xmag: m.x as f32,
            ymag: m.y as f32,
            zmag: m.z as f32,
            pressure_alt: (Home::default().alt + height) as f32,
            ..Default::default()
        }
    }

    fn gps(t: u64, ned: Vector3<f64>, vel: Vector3<f64>) -> HIL_GPS_DATA {
        let g = Home::default().plane().to_geodetic(ned.x, ned.y, ned.z);
        let cm = |v: f64| (v * 100.0).round() as i16;
        HIL_GPS_DATA {
            time_usec: t,
            lat: g.lat_e7(),
            lon: g.lon_e7(),
            alt: g.alt_mm(),
            eph: 30,
            epv: 30,
            vn: cm(vel.x),
            ve: cm(vel.y),
            vd: cm(vel.z),
            fix_type: 3,
            ..Default::default()
        }
    }

    #[test]
    fn the_declination_is_that_of_the_plant_field() {
        assert!((DECLINATION - FIELD[1].atan2(FIELD[0])).abs() < 1e-9);
    }

    #[test]
    fn tracks_a_constant_acceleration_learns_the_vertical_bias_and_dead_reckons() {
        let q = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.5);
        let (a, bias) = (Vector3::new(0.5, -0.2, 0.0), Vector3::new(0.0, 0.0, 0.15));
        let mut est = SensorFusion::new(None);
        assert!(est.estimate(0).is_none());
        let truth = |t: f64| (a * t * t / 2.0, a * t);
        let mut lost_at = None;
        for k in 0..=30_000u64 {
            let t = k as f64 * 1e-3;
            let (p, v) = truth(t);
            // GPS at 10 Hz for 20 s, then lost.
            if k % 100 == 0 && k <= 20_000 {
                est.observe(MavMessage::HIL_GPS(gps(k * 1000, p, v)));
            }
            est.observe(MavMessage::HIL_SENSOR(sensor(k * 1000, &q, a, bias, -p.z)));
            if k == 20_000 {
                let e = est.estimate(k * 1000).unwrap();
                assert!((e.position - flip_yz(&p)).norm() < 0.05, "{} vs {p}", e.position);
                assert!((e.velocity - flip_yz(&v)).norm() < 0.02, "{} vs {v}", e.velocity);
                assert!((e.euler.z + 0.5).abs() < 0.01, "paper yaw {}", e.euler.z);
                // A body-down bias on a level vehicle is a NED-down one.
                let b = est.accel_bias().unwrap();
                assert!((b.z - 0.15).abs() < 0.03, "bias {b}");
                assert!(est.position_valid(k * 1000));
            }
            if lost_at.is_none() && k > 20_000 && !est.position_valid(k * 1000) {
                lost_at = Some(t);
                let e = est.estimate(k * 1000).unwrap();
                assert!((e.position - flip_yz(&p)).norm() < 1.0, "5 s of dead reckoning: {} vs {p}", e.position);
            }
        }
        // Dead reckoning holds for EKF2_NOAID_TOUT, then the position is declared invalid.
        let lost = lost_at.expect("declared invalid");
        assert!((lost - 25.0).abs() < 0.02, "invalid at {lost} s");
        // The origin is the first fix: home.
        let o = est.origin().unwrap();
        assert!((o.lat - Home::default().lat).abs() < 1e-7 && (o.alt - Home::default().alt).abs() < 1e-3);
    }

    #[test]
    fn a_fixed_origin_and_fixes_below_3d_are_respected() {
        let origin = Home { lat: 47.0, lon: 8.0, alt: 400.0 };
        let mut est = SensorFusion::new(Some(origin));
        assert_eq!(est.origin(), Some(origin));
        let q = UnitQuaternion::identity();
        let mut no_fix = gps(0, Vector3::zeros(), Vector3::zeros());
        no_fix.fix_type = 2;
        est.observe(MavMessage::HIL_GPS(no_fix));
        est.observe(MavMessage::HIL_SENSOR(sensor(0, &q, Vector3::zeros(), Vector3::zeros(), 0.0)));
        assert!(est.estimate(0).is_none(), "a 2D fix gives no position");
        est.observe(MavMessage::HIL_GPS(gps(1000, Vector3::zeros(), Vector3::zeros())));
        est.observe(MavMessage::HIL_SENSOR(sensor(1000, &q, Vector3::zeros(), Vector3::zeros(), 0.0)));
        let e = est.estimate(1000).unwrap();
        // Home is 88 m higher and about 44 km north of that origin.
        assert!((e.position.z - 88.0).abs() < 0.01 && e.position.x > 40_000.0, "{}", e.position);
        est.reset();
        assert_eq!(est.origin(), Some(origin));
        assert!(est.estimate(1000).is_none());
    }
}
