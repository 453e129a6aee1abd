//! The simulator's ground truth as the measurement (the paper assumes full state).
//!
//! HIL_STATE_QUATERNION is enough for any PX4-interface plant (position from lat/lon/alt,
//! ~1 cm; velocity in cm/s). When the plant also sends ODOMETRY for the same step (ours does),
//! its f32 position and velocity are used instead.

use super::{ned_to_paper, paper_attitude, OdometrySample, StateEstimator, TruthSample};
use crate::control::{Measurement, V3};
use crate::geo::Home;

/// Ground-truth pass-through.
#[derive(Clone, Debug)]
pub struct GroundTruth {
    home: Home,
    truth: Option<TruthSample>,
    odometry: Option<OdometrySample>,
}

impl GroundTruth {
    pub fn new(home: Home) -> Self {
        Self { home, truth: None, odometry: None }
    }
}

impl StateEstimator for GroundTruth {
    fn observe_truth(&mut self, s: &TruthSample) {
        self.truth = Some(*s);
    }

    fn observe_odometry(&mut self, s: &OdometrySample) {
        self.odometry = Some(*s);
    }

    fn estimate(&self, time_usec: u64) -> Option<Measurement> {
        if let Some(o) = self.odometry.filter(|o| o.time_usec == time_usec) {
            let (euler, r) = paper_attitude(&o.quaternion);
            return Some(Measurement {
                position: ned_to_paper(&o.position_ned),
                velocity: ned_to_paper(&(r * o.velocity_frd)),
                euler,
                rates: ned_to_paper(&o.rates_frd),
            });
        }
        let t = self.truth?;
        let (euler, _) = paper_attitude(&t.quaternion);
        let ned = self.home.to_ned(t.lat, t.lon, t.alt);
        Some(Measurement {
            position: ned_to_paper(&V3::from(ned)),
            velocity: ned_to_paper(&t.velocity_ned),
            euler,
            rates: ned_to_paper(&t.rates_frd),
        })
    }

    fn reset(&mut self) {
        self.truth = None;
        self.odometry = None;
    }
}

#[cfg(test)]
mod tests {
    use super::super::paper_to_quaternion;
    use super::*;

    #[test]
    fn odometry_and_truth_give_the_same_paper_state() {
        let home = Home::default();
        let euler = V3::new(0.1, -0.2, 0.7);
        let q = paper_to_quaternion(&euler);
        let pos_paper = V3::new(3.0, -4.0, 5.0);
        let vel_paper = V3::new(0.5, 0.25, -1.0);
        let pos_ned = ned_to_paper(&pos_paper);
        let vel_ned = ned_to_paper(&vel_paper);
        let (_, r) = paper_attitude(&q);
        let (lat, lon, alt) = home.to_global([pos_ned.x, pos_ned.y, pos_ned.z]);
        let mut est = GroundTruth::new(home);
        est.observe_truth(&TruthSample {
            time_usec: 10,
            quaternion: q,
            rates_frd: V3::new(0.1, -0.2, -0.3),
            lat,
            lon,
            alt,
            velocity_ned: vel_ned,
        });
        let m1 = est.estimate(10).unwrap();
        est.observe_odometry(&OdometrySample {
            time_usec: 10,
            position_ned: pos_ned,
            quaternion: q,
            velocity_frd: r.transpose() * vel_ned,
            rates_frd: V3::new(0.1, -0.2, -0.3),
        });
        let m2 = est.estimate(10).unwrap();
        for m in [m1, m2] {
            assert!((m.position - pos_paper).norm() < 1e-6);
            assert!((m.velocity - vel_paper).norm() < 1e-9);
            assert!((m.euler - euler).norm() < 1e-12);
            assert!((m.rates - V3::new(0.1, 0.2, 0.3)).norm() < 1e-12);
        }
    }

    #[test]
    fn a_positive_paper_pitch_is_nose_down_in_ned() {
        // Paper pitch about the left axis: positive is nose down; PX4's FRD pitch is nose up.
        let q = paper_to_quaternion(&V3::new(0.0, 0.3, 0.0));
        let (roll, pitch, _) =
            nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3])).euler_angles();
        assert!(roll.abs() < 1e-12 && (pitch + 0.3).abs() < 1e-12);
    }
}
