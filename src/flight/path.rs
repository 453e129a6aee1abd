//! Straight-line moves with a trapezoidal speed profile: the reference position glides to its
//! target at a bounded speed and acceleration instead of stepping (a 20 m step through the PD
//! loop would ask for a 20 m/s² tilt).

use crate::control::trajectory::Reference;
use crate::control::V3;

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
}

impl Path {
    pub fn new(from: V3, to: V3, t0: f64, speed: f64, accel: f64) -> Self {
        Self { from, to, t0, speed: speed.max(0.05), accel: accel.max(0.05) }
    }

    /// Distance along the path, speed and acceleration at time `t`.
    fn profile(&self, t: f64) -> (f64, f64, f64) {
        let d = (self.to - self.from).norm();
        let (v, a) = (self.speed, self.accel);
        let tau = (t - self.t0).max(0.0);
        // Peak speed reached (triangular profile when the path is short).
        let vp = v.min((a * d).sqrt());
        let ta = vp / a;
        let da = 0.5 * a * ta * ta;
        let tc = if vp > 0.0 { (d - 2.0 * da).max(0.0) / vp } else { 0.0 };
        if tau < ta {
            (0.5 * a * tau * tau, a * tau, a)
        } else if tau < ta + tc {
            (da + vp * (tau - ta), vp, 0.0)
        } else if tau < 2.0 * ta + tc {
            let r = 2.0 * ta + tc - tau;
            (d - 0.5 * a * r * r, a * r, -a)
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
}
