//! Virtual PD position control, eqs (5)-(7).

use super::trajectory::Reference;
use super::V3;

/// K_P and K_D of eq (7), diagonal (paper: 10·I3 in scenario 1, 7·I3 in scenario 2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionGains {
    pub kp: V3,
    pub kd: V3,
}

impl Default for PositionGains {
    fn default() -> Self {
        Self { kp: V3::repeat(10.0), kd: V3::repeat(10.0) }
    }
}

/// U = η̈1d − K_D (η̇1 − η̇1d) − K_P (η1 − η1d), eq (7): the commanded acceleration that makes
/// the position error obey eq (6).
#[inline]
pub fn virtual_control(gains: &PositionGains, reference: &Reference, position: &V3, velocity: &V3) -> V3 {
    reference.acceleration
        - gains.kd.component_mul(&(velocity - reference.velocity))
        - gains.kp.component_mul(&(position - reference.position))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn on_the_reference_the_command_is_the_feed_forward() {
        let r = Reference {
            position: V3::new(1.0, 2.0, 3.0),
            velocity: V3::new(0.1, 0.0, -0.2),
            acceleration: V3::new(0.0, 0.3, 0.0),
            ..Default::default()
        };
        let u = virtual_control(&PositionGains::default(), &r, &r.position, &r.velocity);
        assert_eq!(u, r.acceleration);
        let u = virtual_control(&PositionGains::default(), &r, &(r.position + V3::new(0.1, 0.0, 0.0)), &r.velocity);
        assert!((u - r.acceleration - V3::new(-1.0, 0.0, 0.0)).norm() < 1e-12);
    }
}
