//! Adaptive sliding-mode baseline. The paper's reference \[10\] is not in its text, so this is the
//! standard adaptive-switching-gain SMC, per axis on the same rate-tracking problem and with the
//! same interface as ECAA and the new scheme (ν2d in, τ out): nominal parameters, adaptive
//! switching gain.
//!
//! ```text
//! s = e = ν − ν2d
//! τ = Î_n ⊙ (−w1n ⊙ f − c ⊙ s − K̂ ⊙ sgn(s))        (Î_n: Table-1 inertia, unaware of switches)
//! Plestan et al. 2010:  K̂̇ = γ |s| sgn(|s| − ε) while K̂ > μ,  K̂̇ = μ when K̂ ≤ μ
//! Huang et al. 2008:    K̂̇ = γ |s|
//! ```
//!
//! With [`Asmc::bounds`] (flying; off in the paper's study) the gain law is projected onto
//! K̂ ≤ K_max: K̂̇ = 0 at K_max while it would grow (continuous), K̂\[k+1\] = min(K̂\[k\] + Ts K̂̇,
//! K_max) sampled (see [`super::bounds`]), and ν2d is taken within the rate box. K̂ bounds the
//! lumped uncertainty the switching term must dominate; Huang's monotone law winds K̂ up without
//! end under any persistent error (a wild set point), Plestan's while |s| > ε. Below K_max the
//! law is unchanged, bit for bit.

use super::bounds::{limit_command, AtBound, Estimate, Interval};
use super::{gyroscopic, hold_saturated, signum0, Estimates, RateInput, RateLaw, RateState, Saturation, V3};

/// The switching-gain adaptation law.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AsmcLaw {
    /// Plestan, Shtessel, Brégeault & Poznyak, IJC 83(9) 2010 (gain can decrease).
    #[default]
    Plestan,
    /// Huang, Kuo & Chang, IEEE TSMC-B 38(2) 2008 (monotone).
    Huang,
}

/// ASMC gains and options.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Asmc {
    /// Linear sliding gain c, 1/s.
    pub c: V3,
    /// Adaptation gain γ.
    pub gamma: V3,
    /// ε of Plestan's law, rad/s.
    pub eps: V3,
    /// μ, the floor of K̂, rad/s².
    pub mu: V3,
    /// K̂(0), rad/s².
    pub gain0: V3,
    /// Nominal inertia Î_n, kg·m².
    pub inertia_nominal: V3,
    pub law: AsmcLaw,
    /// `Some(φ)`: sat(s/φ) instead of sgn(s).
    pub boundary_layer: Option<f64>,
    /// K_max and the rate box (`None`: unbounded, as the cited laws).
    pub bounds: Option<AsmcBounds>,
}

/// The ASMC's bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AsmcBounds {
    /// K_max, rad/s²: the projection bound of K̂.
    pub gain_max: V3,
    /// The box ν2d is taken within, rad/s.
    pub rates: Interval,
}

impl Default for Asmc {
    fn default() -> Self {
        Self {
            c: V3::new(900.0, 1200.0, 1500.0),
            gamma: V3::repeat(2000.0),
            eps: V3::repeat(2e-4),
            mu: V3::repeat(0.01),
            gain0: V3::repeat(0.1),
            inertia_nominal: V3::new(0.16, 0.16, 0.32),
            law: AsmcLaw::Plestan,
            boundary_layer: None,
            bounds: None,
        }
    }
}

impl Asmc {
    #[inline]
    fn torque(&self, state: &RateState, input: &RateInput) -> (V3, V3) {
        let s = input.rates - input.command;
        let i = &self.inertia_nominal;
        let w1n = V3::new((i.y - i.z) / i.x, (i.z - i.x) / i.y, (i.x - i.y) / i.z);
        let switching = match self.boundary_layer {
            Some(phi) => s.map(|x| (x / phi).clamp(-1.0, 1.0)),
            None => s.map(signum0),
        };
        let accel = -w1n.component_mul(&gyroscopic(&input.rates))
            - self.c.component_mul(&s)
            - state.gain.component_mul(&switching);
        (i.component_mul(&accel), s)
    }

    #[inline]
    fn gain_rate(&self, state: &RateState, s: &V3) -> V3 {
        let rate = V3::from_fn(|k, _| {
            let a = s[k].abs();
            match self.law {
                AsmcLaw::Huang => self.gamma[k] * a,
                AsmcLaw::Plestan if state.gain[k] > self.mu[k] => self.gamma[k] * a * signum0(a - self.eps[k]),
                AsmcLaw::Plestan => self.mu[k],
            }
        });
        match self.gain_box() {
            Some(b) => b.project_rate(&state.gain, &rate),
            None => rate,
        }
    }

    /// The box of K̂: [0, K_max], restarting from K̂(0).
    fn gain_box(&self) -> Option<Interval> {
        self.bounds.map(|b| Interval { lo: V3::zeros(), hi: b.gain_max, nominal: self.gain0 })
    }

    /// The input with ν2d in the rate box of the bounds.
    #[inline]
    fn limit(&self, input: &RateInput) -> RateInput {
        limit_command(self.bounds.as_ref().map(|b| &b.rates), input)
    }
}

impl RateLaw for Asmc {
    fn initial_state(&self, _input: &RateInput) -> RateState {
        RateState { gain: self.gain0, ..Default::default() }
    }

    #[inline]
    fn evaluate(&self, state: &RateState, input: &RateInput) -> (V3, RateState) {
        let input = &self.limit(input);
        let (tau, s) = self.torque(state, input);
        (tau, RateState { gain: self.gain_rate(state, &s), ..Default::default() })
    }

    fn sample(&self, state: &mut RateState, input: &RateInput, ts: f64) -> V3 {
        self.sample_limited(state, input, ts, &Saturation::NONE)
    }

    /// The gain law sampled, K̂ held on saturated axes, then projected.
    fn sample_limited(&self, state: &mut RateState, input: &RateInput, ts: f64, saturation: &Saturation) -> V3 {
        let input = &self.limit(input);
        let (tau, s) = self.torque(state, input);
        let before = *state;
        state.gain += self.gain_rate(state, &s) * ts;
        hold_saturated(&before, state, saturation);
        if let Some(b) = self.gain_box() {
            state.gain = b.clamp(&state.gain);
        }
        tau
    }

    fn estimates(&self, state: &RateState, _input: &RateInput) -> Estimates {
        // The switching gain is ASMC's only adaptive quantity; report it in the w2 slot
        // (it bounds the lumped disturbance, as θ̂2 tracks w2).
        Estimates { w1: V3::zeros(), w2: state.gain, w3: self.inertia_nominal }
    }

    /// K̂ at K_max (its floor μ belongs to Plestan's law and is no bound).
    fn at_bound(&self, state: &RateState, _input: &RateInput) -> Option<AtBound> {
        let hi = self.bounds?.gain_max;
        (0..3)
            .find(|&i| state.gain[i] >= hi[i] * (1.0 - super::bounds::AT_BOUND_FRACTION))
            .map(|axis| AtBound { estimate: Estimate::Gain, axis })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plestan_gain_grows_outside_and_shrinks_inside_the_band() {
        let law = Asmc::default();
        let st = law.initial_state(&RateInput::default());
        let big = RateInput { rates: V3::new(1e-2, 0.0, 0.0), command: V3::zeros() };
        let small = RateInput { rates: V3::new(1e-5, 0.0, 0.0), command: V3::zeros() };
        assert!(law.evaluate(&st, &big).1.gain.x > 0.0);
        assert!(law.evaluate(&st, &small).1.gain.x < 0.0);
        let low = RateState { gain: V3::repeat(0.005), ..st };
        assert_eq!(law.evaluate(&low, &small).1.gain.x, law.mu.x);
    }

    #[test]
    fn torque_opposes_the_error() {
        let law = Asmc::default();
        let st = law.initial_state(&RateInput::default());
        let (tau, _) = law.evaluate(&st, &RateInput { rates: V3::new(0.1, -0.2, 0.05), command: V3::zeros() });
        assert!(tau.x < 0.0 && tau.y > 0.0 && tau.z < 0.0);
    }
}
