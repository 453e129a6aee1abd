//! The simulator's ground truth as the measurement (the paper assumes full state).
//!
//! HIL_STATE_QUATERNION is enough for any PX4-interface plant: position from lat/lon/alt
//! (degE7 and mm, about 1 cm), velocity in cm/s. When the plant also sends ODOMETRY for the
//! same step (ours does), its f32 position and velocity are used instead.
//!
//! The origin is fixed, or (None) the first HIL_STATE_QUATERNION's position.

use super::StateEstimator;
use crate::control::{Measurement, V3};
use hil::frames::{flip_yz, paper_attitude};
use hil::geo::{Geodetic, Home, LocalTangentPlane};
use mavlink::dialects::common::{MavMessage, HIL_STATE_QUATERNION_DATA, ODOMETRY_DATA};

/// Ground-truth pass-through.
#[derive(Clone, Debug)]
pub struct GroundTruth {
    plane: Option<LocalTangentPlane>,
    truth: Option<HIL_STATE_QUATERNION_DATA>,
    odometry: Option<ODOMETRY_DATA>,
}

fn quaternion(q: [f32; 4]) -> [f64; 4] {
    q.map(f64::from)
}

fn geodetic(s: &HIL_STATE_QUATERNION_DATA) -> Geodetic {
    Geodetic { lat: f64::from(s.lat) * 1e-7, lon: f64::from(s.lon) * 1e-7, alt: f64::from(s.alt) * 1e-3 }
}

fn v3(x: f32, y: f32, z: f32) -> V3 {
    V3::new(f64::from(x), f64::from(y), f64::from(z))
}

impl GroundTruth {
    /// Positions of HIL_STATE_QUATERNION are taken relative to `origin` (None: the first
    /// one's position).
    pub fn new(origin: Option<Home>) -> Self {
        Self { plane: origin.map(|h| h.plane()), truth: None, odometry: None }
    }

    fn from_odometry(o: &ODOMETRY_DATA) -> Measurement {
        let (euler, r) = paper_attitude(&quaternion(o.q));
        Measurement {
            position: flip_yz(&v3(o.x, o.y, o.z)),
            velocity: flip_yz(&(r * v3(o.vx, o.vy, o.vz))),
            euler,
            rates: flip_yz(&v3(o.rollspeed, o.pitchspeed, o.yawspeed)),
        }
    }

    fn measure_truth(plane: &LocalTangentPlane, s: &HIL_STATE_QUATERNION_DATA) -> Measurement {
        let (euler, _) = paper_attitude(&quaternion(s.attitude_quaternion));
        let g = geodetic(s);
        let velocity_ned = V3::new(f64::from(s.vx), f64::from(s.vy), f64::from(s.vz)) * 0.01;
        Measurement {
            position: flip_yz(&V3::from(plane.to_ned(&g))),
            velocity: flip_yz(&velocity_ned),
            euler,
            rates: flip_yz(&v3(s.rollspeed, s.pitchspeed, s.yawspeed)),
        }
    }
}

impl StateEstimator for GroundTruth {
    fn observe(&mut self, message: MavMessage) {
        match message {
            MavMessage::HIL_STATE_QUATERNION(s) => {
                if self.plane.is_none() {
                    let g = geodetic(&s);
                    self.plane = Some(Home { lat: g.lat, lon: g.lon, alt: g.alt }.plane());
                }
                self.truth = Some(s);
            }
            MavMessage::ODOMETRY(o) => self.odometry = Some(o),
            _ => {}
        }
    }

    fn estimate(&self, time_usec: u64) -> Option<Measurement> {
        if let Some(o) = self.odometry.as_ref().filter(|o| o.time_usec == time_usec) {
            return Some(Self::from_odometry(o));
        }
        Some(Self::measure_truth(self.plane.as_ref()?, self.truth.as_ref()?))
    }

    fn reset(&mut self) {
        self.truth = None;
        self.odometry = None;
    }

    fn origin(&self) -> Option<Home> {
        self.plane.map(|p| *p.home())
    }

    fn position_valid(&self, _time_usec: u64) -> bool {
        self.truth.is_some() || self.odometry.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hil::frames::quaternion_ned_frd;

    #[test]
    fn odometry_and_truth_give_the_same_paper_state() {
        let home = Home::default();
        let euler = V3::new(0.1, -0.2, 0.7);
        let q = quaternion_ned_frd(&euler);
        let pos_paper = V3::new(3.0, -4.0, 5.0);
        let vel_paper = V3::new(0.5, 0.25, -1.0);
        let (pos_ned, vel_ned) = (flip_yz(&pos_paper), flip_yz(&vel_paper));
        let (_, r) = paper_attitude(&q);
        let g = home.plane().to_geodetic(pos_ned.x, pos_ned.y, pos_ned.z);
        let qf = q.map(|c| c as f32);
        let mut est = GroundTruth::new(Some(home));
        est.observe(MavMessage::HIL_STATE_QUATERNION(HIL_STATE_QUATERNION_DATA {
            time_usec: 10,
            attitude_quaternion: qf,
            rollspeed: 0.1,
            pitchspeed: -0.2,
            yawspeed: -0.3,
            lat: g.lat_e7(),
            lon: g.lon_e7(),
            alt: g.alt_mm(),
            vx: (vel_ned.x * 100.0).round() as i16,
            vy: (vel_ned.y * 100.0).round() as i16,
            vz: (vel_ned.z * 100.0).round() as i16,
            ..Default::default()
        }));
        let m1 = est.estimate(10).unwrap();
        let v_frd = r.transpose() * vel_ned;
        est.observe(MavMessage::ODOMETRY(ODOMETRY_DATA {
            time_usec: 10,
            x: pos_ned.x as f32,
            y: pos_ned.y as f32,
            z: pos_ned.z as f32,
            q: qf,
            vx: v_frd.x as f32,
            vy: v_frd.y as f32,
            vz: v_frd.z as f32,
            rollspeed: 0.1,
            pitchspeed: -0.2,
            yawspeed: -0.3,
            ..Default::default()
        }));
        let m2 = est.estimate(10).unwrap();
        // degE7 / mm quantize HIL_STATE_QUATERNION to about a centimetre; ODOMETRY is f32.
        for (m, tol) in [(m1, 0.02), (m2, 1e-5)] {
            assert!((m.position - pos_paper).norm() < tol, "{} vs {pos_paper}", m.position);
            assert!((m.velocity - vel_paper).norm() < tol, "{} vs {vel_paper}", m.velocity);
            assert!((m.euler - euler).norm() < 1e-6);
            assert!((m.rates - V3::new(0.1, 0.2, 0.3)).norm() < 1e-6);
        }
        // Odometry of another step is not used for this one.
        assert_eq!(est.estimate(11).unwrap().position, m1.position);
    }

    #[test]
    fn a_positive_paper_pitch_is_nose_down_in_ned() {
        // Paper pitch about the left axis: positive is nose down; PX4's FRD pitch is nose up.
        let q = quaternion_ned_frd(&V3::new(0.0, 0.3, 0.0));
        let (roll, pitch, _) =
            nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3])).euler_angles();
        assert!(roll.abs() < 1e-12 && (pitch + 0.3).abs() < 1e-12);
    }

    #[test]
    fn without_a_fixed_origin_the_first_state_sets_it() {
        let mut est = GroundTruth::new(None);
        assert!(est.origin().is_none() && est.estimate(0).is_none());
        let home = Home { lat: 47.5, lon: 8.5, alt: 500.0 };
        let g = home.plane().to_geodetic(0.0, 0.0, 0.0);
        let state = |lat, lon, alt| HIL_STATE_QUATERNION_DATA {
            attitude_quaternion: [1.0, 0.0, 0.0, 0.0],
            lat,
            lon,
            alt,
            ..Default::default()
        };
        est.observe(MavMessage::HIL_STATE_QUATERNION(state(g.lat_e7(), g.lon_e7(), g.alt_mm())));
        assert!(est.estimate(0).unwrap().position.norm() < 1e-9);
        let up = home.plane().to_geodetic(10.0, 0.0, -3.0);
        est.observe(MavMessage::HIL_STATE_QUATERNION(state(up.lat_e7(), up.lon_e7(), up.alt_mm())));
        let p = est.estimate(0).unwrap().position;
        assert!((p - V3::new(10.0, 0.0, 3.0)).norm() < 0.02, "{p}");
        est.reset();
        assert!((est.origin().unwrap().lat - 47.5).abs() < 1e-6, "a reset keeps the origin");
    }
}
