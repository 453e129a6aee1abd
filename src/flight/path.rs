//! Straight-line moves with a trapezoidal speed profile: the reference position glides to its
//! target at a bounded speed and acceleration instead of stepping (a 20 m step through the PD
//! loop would ask for a 20 m/s² tilt). A path may start moving ([`Path::braking`]): a hold
//! entered at speed (a pause, a mode change) brakes to a stop at the set acceleration instead of
//! asking the position loop to stop dead.

use crate::control::trajectory::Reference;
use crate::control::V3;

/// The smallest speed and acceleration a path is planned with (m/s, m/s²): a zero would
/// never arrive.
pub const MIN_RATE: f64 = 0.05;

/// A move from `from` to `to` started at `t0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Path {
    pub from: V3,
    pub to: V3,
    pub t0: f64,
    /// Cruise speed, m/s.
    pub speed: f64,
    /// Acceleration and deceleration, m/s².
    pub accel: f64,
    /// Speed along the path at `t0` (0 for a start at rest), m/s.
    pub initial_speed: f64,
}

impl Path {
    pub fn new(from: V3, to: V3, t0: f64, speed: f64, accel: f64) -> Self {
        Self { from, to, t0, speed: speed.max(MIN_RATE), accel: accel.max(MIN_RATE), initial_speed: 0.0 }
    }

    /// A stop from `from` moving at `velocity`: it decelerates at `accel` along the velocity
    /// and ends where it comes to rest, v²/(2a) ahead.
    pub fn braking(from: V3, velocity: V3, t0: f64, accel: f64) -> Self {
        let accel = accel.max(MIN_RATE);
        let v = velocity.norm();
        let to = from + velocity * (v / (2.0 * accel));
        Self { from, to, t0, speed: v.max(MIN_RATE), accel, initial_speed: v }
    }

    /// Distance along the path, speed and acceleration at time `t`: up from the initial
    /// speed v0 to the peak speed, cruise, down to rest.
    fn profile(&self, t: f64) -> (f64, f64, f64) {
        let d = (self.to - self.from).norm();
        let (v, a) = (self.speed, self.accel);
        let v0 = self.initial_speed.clamp(0.0, v);
        let tau = (t - self.t0).max(0.0);
        // Peak speed reached (no cruise when the path is short): d = (vp² − v0²)/2a + vp²/2a.
        let vp = v.min((a * d + 0.5 * v0 * v0).sqrt()).max(v0);
        let ta = (vp - v0) / a;
        let da = (vp * vp - v0 * v0) / (2.0 * a);
        let td = vp / a;
        let dd = vp * vp / (2.0 * a);
        let tc = if vp > 0.0 { (d - da - dd).max(0.0) / vp } else { 0.0 };
        if tau < ta {
            (v0 * tau + 0.5 * a * tau * tau, v0 + a * tau, a)
        } else if tau < ta + tc {
            (da + vp * (tau - ta), vp, 0.0)
        } else if tau < ta + tc + td {
            let r = ta + tc + td - tau;
            ((d - 0.5 * a * r * r).max(0.0), a * r, -a)
        } else {
            (d, 0.0, 0.0)
        }
    }

    /// The reference at `t` with heading `yaw`.
    pub fn at(&self, t: f64, yaw: f64) -> Reference {
        let delta = self.to - self.from;
        let d = delta.norm();
        if d < 1e-9 {
            return Reference::hold(self.to, yaw);
        }
        let u = delta / d;
        let (s, v, a) = self.profile(t);
        Reference { position: self.from + u * s, velocity: u * v, acceleration: u * a, yaw, yaw_rate: 0.0 }
    }

    /// True once the reference has arrived.
    pub fn done(&self, t: f64) -> bool {
        self.profile(t).0 >= (self.to - self.from).norm() - 1e-9
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trapezoid_reaches_the_target_with_bounded_speed_and_is_continuous() {
        let p = Path::new(V3::zeros(), V3::new(20.0, 0.0, 0.0), 1.0, 5.0, 1.5);
        let mut last = p.at(1.0, 0.0).position;
        let mut vmax: f64 = 0.0;
        for k in 1..4000 {
            let r = p.at(1.0 + k as f64 * 0.01, 0.0);
            assert!((r.position - last).norm() <= 5.0 * 0.01 + 1e-9);
            vmax = vmax.max(r.velocity.norm());
            last = r.position;
        }
        assert!((last - V3::new(20.0, 0.0, 0.0)).norm() < 1e-9);
        assert!(vmax <= 5.0 + 1e-9 && vmax > 4.9);
        assert!(p.done(40.0) && !p.done(5.0));
        // A short move peaks below the cruise speed.
        let q = Path::new(V3::zeros(), V3::new(1.0, 0.0, 0.0), 0.0, 5.0, 1.5);
        assert!(q.at(q.t0 + (1.0f64 / 1.5).sqrt(), 0.0).velocity.norm() <= (1.5f64).sqrt() + 1e-9);
    }

    #[test]
    fn a_braking_path_starts_at_the_speed_it_was_given_and_stops_v2_over_2a_ahead() {
        let v = V3::new(3.0, 4.0, 0.0);
        let p = Path::braking(V3::new(1.0, 1.0, 5.0), v, 2.0, 2.5);
        // 5 m/s at 2.5 m/s² stops 5 m ahead after 2 s.
        assert!((p.to - V3::new(4.0, 5.0, 5.0)).norm() < 1e-12, "{}", p.to);
        let r0 = p.at(2.0, 0.0);
        assert!((r0.velocity - v).norm() < 1e-12 && (r0.position - p.from).norm() < 1e-12);
        let mid = p.at(3.0, 0.0);
        assert!((mid.velocity.norm() - 2.5).abs() < 1e-9 && (mid.acceleration.norm() - 2.5).abs() < 1e-9);
        assert!(!p.done(3.9) && p.done(4.0));
        assert_eq!(p.at(4.0, 0.0).velocity, V3::zeros());
        // At rest already: nothing to brake.
        let still = Path::braking(V3::zeros(), V3::zeros(), 0.0, 2.5);
        assert!(still.done(0.0) && still.to == V3::zeros());
    }
}
