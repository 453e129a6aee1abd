//! Sticks of position mode (PX4 POSCTL, ArduCopter LOITER): each axis in [−1, 1] becomes a
//! velocity set point; centred sticks hold the position. A dead zone around the centre
//! (PX4's `MPC_HOLD_DZ`) keeps a resting stick from creeping.

use crate::control::V3;

/// Stick deflection below this (of full travel) counts as centred.
pub const DEAD_ZONE: f64 = 0.1;

/// Stick positions, each in [−1, 1]: forward (pitch), right (roll), up (throttle above or
/// below its centre), yaw to the right.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sticks {
    pub forward: f64,
    pub right: f64,
    pub up: f64,
    pub yaw: f64,
}

/// Speeds at full deflection (MPC_VEL_MANUAL, MPC_Z_VEL_MAX_UP/DN, MPC_MAN_Y_MAX).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StickLimits {
    pub horizontal: f64,
    pub up: f64,
    pub down: f64,
    /// rad/s.
    pub yaw_rate: f64,
}

impl Default for StickLimits {
    fn default() -> Self {
        Self { horizontal: 10.0, up: 3.0, down: 1.5, yaw_rate: 150f64.to_radians() }
    }
}

/// An axis clamped to [−1, 1] (NaN counts as centred), dead zone removed and rescaled so
/// that the output still reaches 1 at full travel.
fn axis(v: f64) -> f64 {
    if !v.is_finite() {
        return 0.0;
    }
    let v = v.clamp(-1.0, 1.0);
    if v.abs() <= DEAD_ZONE {
        0.0
    } else {
        v.signum() * (v.abs() - DEAD_ZONE) / (1.0 - DEAD_ZONE)
    }
}

impl Sticks {
    /// True when every stick rests in the dead zone.
    pub fn centred(&self) -> bool {
        [self.forward, self.right, self.up, self.yaw].iter().all(|v| axis(*v) == 0.0)
    }

    /// The velocity (paper frame, m/s) and yaw rate (rad/s, paper frame: positive turns left)
    /// the sticks ask for with the vehicle heading `yaw`.
    pub fn velocity(&self, yaw: f64, limits: &StickLimits) -> (V3, f64) {
        let (s, c) = yaw.sin_cos();
        let forward = axis(self.forward) * limits.horizontal;
        let right = axis(self.right) * limits.horizontal;
        let up = axis(self.up);
        let climb = if up >= 0.0 { up * limits.up } else { up * limits.down };
        // Forward is (cos ψ, sin ψ) in North-West; right is forward turned 90° clockwise.
        let v = V3::new(forward * c + right * s, forward * s - right * c, climb);
        (v, -axis(self.yaw) * limits.yaw_rate)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sticks_turn_into_velocities_in_the_heading_frame() {
        let l = StickLimits::default();
        let full = Sticks { forward: 1.0, ..Default::default() };
        let (v, r) = full.velocity(0.0, &l);
        assert!((v - V3::new(10.0, 0.0, 0.0)).norm() < 1e-12 && r == 0.0);
        // Heading west (ψ = π/2 in North-West-Up): forward is west, right is north.
        let (v, _) = full.velocity(std::f64::consts::FRAC_PI_2, &l);
        assert!((v - V3::new(0.0, 10.0, 0.0)).norm() < 1e-9);
        let (v, _) = Sticks { right: 1.0, ..Default::default() }.velocity(std::f64::consts::FRAC_PI_2, &l);
        assert!((v - V3::new(10.0, 0.0, 0.0)).norm() < 1e-9);
        let (v, r) = Sticks { up: -1.0, yaw: 1.0, ..Default::default() }.velocity(0.0, &l);
        assert!((v.z + 1.5).abs() < 1e-12 && (r + 150f64.to_radians()).abs() < 1e-12);
    }

    #[test]
    fn the_dead_zone_holds_and_nonsense_is_centred() {
        let s = Sticks { forward: 0.05, right: -0.1, up: f64::NAN, yaw: 0.0 };
        assert!(s.centred());
        assert_eq!(s.velocity(0.0, &StickLimits::default()).0, V3::zeros());
        let (v, _) = Sticks { forward: 1e9, ..Default::default() }.velocity(0.0, &StickLimits::default());
        assert!((v.x - 10.0).abs() < 1e-12);
        let (v, _) = Sticks { forward: 0.55, ..Default::default() }.velocity(0.0, &StickLimits::default());
        assert!((v.x - 5.0).abs() < 1e-9);
    }
}
