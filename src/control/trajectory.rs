//! Desired trajectories η1d(t), ψd(t) with their derivatives (the paper never states η1d;
//! Figure 8 shows a 3-D path, so the default is a climbing helix).

use super::V3;

/// Everything the outer loop needs from a reference at one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Reference {
    /// η1d, m.
    pub position: V3,
    /// η̇1d, m/s.
    pub velocity: V3,
    /// η̈1d, m/s² (feed-forward of eq 7).
    pub acceleration: V3,
    /// ψd, rad.
    pub yaw: f64,
    /// ψ̇d, rad/s.
    pub yaw_rate: f64,
}

impl Reference {
    /// Hold a point with a fixed heading.
    pub fn hold(position: V3, yaw: f64) -> Self {
        Self { position, yaw, ..Default::default() }
    }
}

/// Desired heading ψd(t).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum YawProfile {
    /// ψd ≡ value (the paper's implicit default is 0).
    Constant(f64),
    /// ψd = amplitude · sin(ω t). With ψd ≡ 0 the desired r is tiny and the r fitness (47) is
    /// ill-conditioned, even negative; 0.2 sin 0.5t keeps it meaningful.
    Sine { amplitude: f64, omega: f64 },
}

impl YawProfile {
    #[inline]
    fn at(&self, t: f64) -> (f64, f64) {
        match *self {
            YawProfile::Constant(v) => (v, 0.0),
            YawProfile::Sine { amplitude, omega } => {
                let (s, c) = (omega * t).sin_cos();
                (amplitude * s, amplitude * omega * c)
            }
        }
    }
}

/// A desired trajectory as a function of time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Trajectory {
    /// x = R cos ωt, y = R sin ωt, z = z0 + v_z t (default R = 1 m, ω = 0.5 rad/s, z0 = 1 m,
    /// v_z = 0.2 m/s).
    Helix { radius: f64, omega: f64, z0: f64, climb_rate: f64, yaw: YawProfile },
    /// A fixed point.
    Hold { position: V3, yaw: f64 },
}

impl Default for Trajectory {
    fn default() -> Self {
        Trajectory::Helix { radius: 1.0, omega: 0.5, z0: 1.0, climb_rate: 0.2, yaw: YawProfile::Constant(0.0) }
    }
}

impl Trajectory {
    #[inline]
    pub fn at(&self, t: f64) -> Reference {
        match *self {
            Trajectory::Helix { radius, omega, z0, climb_rate, yaw } => {
                let (s, c) = (omega * t).sin_cos();
                let (yaw, yaw_rate) = yaw.at(t);
                Reference {
                    position: V3::new(radius * c, radius * s, z0 + climb_rate * t),
                    velocity: V3::new(-radius * omega * s, radius * omega * c, climb_rate),
                    acceleration: V3::new(-radius * omega * omega * c, -radius * omega * omega * s, 0.0),
                    yaw,
                    yaw_rate,
                }
            }
            Trajectory::Hold { position, yaw } => Reference::hold(position, yaw),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn helix_derivatives_match_finite_differences() {
        let tr = Trajectory::Helix {
            radius: 1.3,
            omega: 0.7,
            z0: 2.0,
            climb_rate: 0.3,
            yaw: YawProfile::Sine { amplitude: 0.2, omega: 0.5 },
        };
        let h = 1e-6;
        for t in [0.0, 1.1, 5.3] {
            let (a, b, m) = (tr.at(t - h), tr.at(t + h), tr.at(t));
            assert!(((b.position - a.position) / (2.0 * h) - m.velocity).norm() < 1e-8);
            assert!(((b.velocity - a.velocity) / (2.0 * h) - m.acceleration).norm() < 1e-8);
            assert!(((b.yaw - a.yaw) / (2.0 * h) - m.yaw_rate).abs() < 1e-8);
        }
    }
}
