//! The external angular-acceleration disturbance w2(t) of eq (4) and §IV.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// w2(t)·1 = scale · (a_p sin(ωt + φ_p), a_q sin(ωt + φ_q), a_r sin(ωt + φ_r)), rad/s².
///
/// The defaults are the paper's (§IV): (0.1 sin t, 0.4 cos t, 0.2 sin t). Scenario 2 uses
/// `scale = 1.5`. It is an angular acceleration added to ν̇2, not a torque: in the linear form (4),
/// ν̇2 = w1 ⊙ f(ν2) + w2(t) + w3 ⊙ τ, it enters without the factor w3 = I_M⁻¹.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Disturbance {
    /// Per-axis amplitudes, rad/s².
    pub amplitude: [f64; 3],
    /// Common angular frequency ω, rad/s.
    pub frequency: f64,
    /// Per-axis phases, rad (π/2 turns the sine into the paper's cosine on q).
    pub phase: [f64; 3],
    /// Overall factor (1 for scenario 1, 1.5 for scenario 2, 0 to switch it off).
    pub scale: f64,
}

impl Default for Disturbance {
    fn default() -> Self {
        Self { amplitude: [0.1, 0.4, 0.2], frequency: 1.0, phase: [0.0, std::f64::consts::FRAC_PI_2, 0.0], scale: 1.0 }
    }
}

impl Disturbance {
    /// Precomputes the phase rotation so that each evaluation costs one `sin_cos`.
    pub fn compile(&self) -> CompiledDisturbance {
        self.compile_with_offset(0.0)
    }

    /// [`Self::compile`] with `offset` added to ωt: w2(t) = A sin(ωt + offset + φ). A caller
    /// that changes ω at time t0 keeps w2 continuous with offset' = offset + (ω − ω')·t0.
    pub fn compile_with_offset(&self, offset: f64) -> CompiledDisturbance {
        let mut c = [0.0; 3];
        let mut s = [0.0; 3];
        for i in 0..3 {
            let (sp, cp) = self.phase[i].sin_cos();
            c[i] = self.scale * self.amplitude[i] * cp;
            s[i] = self.scale * self.amplitude[i] * sp;
        }
        CompiledDisturbance { omega: self.frequency, offset, cos_part: c.into(), sin_part: s.into() }
    }

    /// The bound δ of Assumption 2 / Remark 2.1: ½|w̄2 − w̲2| = scale·|a| per axis.
    pub fn delta(&self) -> Vector3<f64> {
        Vector3::from(self.amplitude).abs() * self.scale.abs()
    }
}

/// w2(t) = A cos φ sin(ωt + offset) + A sin φ cos(ωt + offset), ready to evaluate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CompiledDisturbance {
    omega: f64,
    offset: f64,
    cos_part: Vector3<f64>,
    sin_part: Vector3<f64>,
}

impl CompiledDisturbance {
    #[inline]
    pub fn at(&self, t: f64) -> Vector3<f64> {
        let (s, c) = (self.omega * t + self.offset).sin_cos();
        self.cos_part * s + self.sin_part * c
    }
}

impl CompiledDisturbance {
    /// ω, rad/s.
    pub fn omega(&self) -> f64 {
        self.omega
    }

    /// The phase offset added to ωt, rad.
    pub fn offset(&self) -> f64 {
        self.offset
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn default_is_the_papers_disturbance() {
        let w = Disturbance::default().compile();
        for t in [0.0, 0.3, 1.7, 4.0, 6.9] {
            let expect = Vector3::new(0.1 * f64::sin(t), 0.4 * f64::cos(t), 0.2 * f64::sin(t));
            assert_relative_eq!(w.at(t), expect, epsilon = 1e-15);
        }
    }

    #[test]
    fn an_offset_keeps_w2_continuous_across_a_change_of_frequency() {
        let d = Disturbance::default();
        let before = d.compile();
        let t0 = 2.5;
        let faster = Disturbance { frequency: 3.0, ..d };
        let after = faster.compile_with_offset(before.offset() + (before.omega() - 3.0) * t0);
        assert_relative_eq!(after.at(t0), before.at(t0), epsilon = 1e-12);
        assert!((after.at(t0 + 0.3) - before.at(t0 + 0.3)).norm() > 1e-3);
    }

    #[test]
    fn scenario_two_scales_by_one_and_a_half() {
        let d = Disturbance { scale: 1.5, ..Default::default() };
        assert_relative_eq!(d.compile().at(0.0), Vector3::new(0.0, 0.6, 0.0), epsilon = 1e-15);
        assert_relative_eq!(d.delta(), Vector3::new(0.15, 0.6, 0.3), epsilon = 1e-15);
    }
}
