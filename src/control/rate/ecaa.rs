//! Extended classical adaptive approach, Theorem 3.1 (eqs 23, 26, 27), per axis.
//!
//! ```text
//! e = ν − ν2d,  ν̃ = ν − ν̂,  χ = sgn(ν̃),  f = (qr, pr, pq)
//! s  = K1 e + K2 χ + ŵ1 f + ŵ2
//! τ  = −ŵ3 s                                   (26)
//! ν̂̇  = −K1 (ν̂ − ν2d)                           (23)
//! ŵ1̇ = Γ1 f ν̃,  ŵ2̇ = Γ2 ν̃,  ŵ3̇ = Γ3 ν̃ s         (27)
//! ```
//! ŵ3 estimates the inertia w3⁻¹ = I_M. The third line of (27) prints "Γ3 ν̃2 (...)"; it is read
//! as Γ3 diag(ν̃2) (...) so that the update is diagonal, axis by axis, as above. Each line of (27)
//! cancels its cross term in V̇ of (28).
//!
//! With [`Ecaa::bounds`] (flying; off in the paper's study) (27) becomes its projection onto the
//! boxes of [`EstimateBounds`]: ŵ̇ = Proj(ŵ, (27)) in continuous time, ŵ\[k+1\] = clamp(ŵ\[k\] +
//! Ts·(27)) sampled, and ν̂ of (23) is kept in the rate box (see [`super::bounds`]). Inside
//! the boxes the law is (26)-(27) unchanged.

use super::bounds::{limit_command, AtBound, EstimateBounds};
use super::{gyroscopic, hold_saturated, Chi, Estimates, RateInput, RateLaw, RateState, Saturation, V3};

/// ECAA gains and options.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ecaa {
    pub k1: V3,
    pub k2: V3,
    /// Γ1, Γ2, Γ3. Eq (45) prints them as Λ, but its sentence ties them to (26)/(27), whose
    /// gains are Γ: we follow the sentence.
    pub gamma1: V3,
    pub gamma2: V3,
    pub gamma3: V3,
    /// ŵ3(0), kg·m² (Table 1 inertia).
    pub inertia_guess: V3,
    pub chi: Chi,
    /// Optional projection: hold ŵ3 when it is at or below this value and would decrease.
    pub w3_floor: Option<f64>,
    /// Projection of ŵ1, ŵ2, ŵ3 and ν̂ onto their boxes (`None`: the paper's unbounded law).
    pub bounds: Option<EstimateBounds>,
}

impl Default for Ecaa {
    /// Scenario 1, eq (45) under the sentence attribution.
    fn default() -> Self {
        Self {
            k1: V3::new(900.0, 1200.0, 1500.0),
            k2: V3::new(0.1333, 0.4, 0.02) * 1e-3,
            gamma1: V3::repeat(100.0),
            gamma2: V3::repeat(10.0),
            gamma3: V3::repeat(100.0),
            inertia_guess: V3::new(0.16, 0.16, 0.32),
            chi: Chi::Sign,
            w3_floor: None,
            bounds: None,
        }
    }
}

impl Ecaa {
    /// The input with ν2d in the rate box of the bounds.
    #[inline]
    fn limit(&self, input: &RateInput) -> RateInput {
        limit_command(self.bounds.as_ref().map(|b| &b.nu_hat), input)
    }

    /// τ, s and ν̃ at `state`.
    #[inline]
    fn control(&self, state: &RateState, input: &RateInput) -> (V3, V3, V3, V3) {
        let e = input.rates - input.command;
        let nu_tilde = input.rates - state.nu_hat;
        let chi = self.chi.apply(&nu_tilde);
        let f = gyroscopic(&input.rates);
        let s = self.k1.component_mul(&e) + self.k2.component_mul(&chi) + state.w1.component_mul(&f) + state.w2;
        let tau = -state.w3.component_mul(&s);
        (tau, s, nu_tilde, f)
    }

    #[inline]
    fn derivative(&self, state: &RateState, input: &RateInput, s: &V3, nu_tilde: &V3, f: &V3) -> RateState {
        let mut dw3 = self.gamma3.component_mul(&nu_tilde.component_mul(s));
        if let Some(floor) = self.w3_floor {
            for i in 0..3 {
                if state.w3[i] <= floor && dw3[i] < 0.0 {
                    dw3[i] = 0.0;
                }
            }
        }
        let d = RateState {
            nu_hat: -self.k1.component_mul(&(state.nu_hat - input.command)),
            w1: self.gamma1.component_mul(&f.component_mul(nu_tilde)),
            w2: self.gamma2.component_mul(nu_tilde),
            w3: dw3,
            ..Default::default()
        };
        match &self.bounds {
            Some(b) => project_rates(b, state, d),
            None => d,
        }
    }
}

/// The continuous projection of (23) and (27): outward rates removed at a face.
/// ν̂'s line is a guard only: `limit` clamps ν2d into the same box, so at a face of it
/// ν̂̇ = −K1 (ν̂ − ν2d) of (23) never points out.
fn project_rates(b: &EstimateBounds, state: &RateState, d: RateState) -> RateState {
    RateState {
        nu_hat: b.nu_hat.project_rate(&state.nu_hat, &d.nu_hat),
        w1: b.w1.project_rate(&state.w1, &d.w1),
        w2: b.w2.project_rate(&state.w2, &d.w2),
        w3: b.w3.project_rate(&state.w3, &d.w3),
        ..d
    }
}

/// The sampled projection: ŵ1, ŵ2, ŵ3 and ν̂ clamped to their boxes.
pub(crate) fn project_state(b: &EstimateBounds, state: &mut RateState) {
    state.nu_hat = b.nu_hat.clamp(&state.nu_hat);
    state.w1 = b.w1.clamp(&state.w1);
    state.w2 = b.w2.clamp(&state.w2);
    state.w3 = b.w3.clamp(&state.w3);
}

impl RateLaw for Ecaa {
    fn initial_state(&self, input: &RateInput) -> RateState {
        let mut st = RateState { nu_hat: input.rates, w3: self.inertia_guess, ..Default::default() };
        if let Some(b) = &self.bounds {
            project_state(b, &mut st);
        }
        st
    }

    #[inline]
    fn evaluate(&self, state: &RateState, input: &RateInput) -> (V3, RateState) {
        let input = &self.limit(input);
        let (tau, s, nu_tilde, f) = self.control(state, input);
        (tau, self.derivative(state, input, &s, &nu_tilde, &f))
    }

    fn sample(&self, state: &mut RateState, input: &RateInput, ts: f64) -> V3 {
        self.sample_limited(state, input, ts, &Saturation::NONE)
    }

    /// (26)-(27) sampled, the estimates held on saturated axes, then projected.
    fn sample_limited(&self, state: &mut RateState, input: &RateInput, ts: f64, saturation: &Saturation) -> V3 {
        let input = &self.limit(input);
        let (tau, s, nu_tilde, f) = self.control(state, input);
        let d = self.derivative(state, input, &s, &nu_tilde, &f);
        let nu_hat = super::reference_model_sample(&self.k1, &state.nu_hat, &input.command, ts);
        let before = *state;
        *state = state.axpy(ts, &d);
        state.nu_hat = nu_hat;
        hold_saturated(&before, state, saturation);
        if let Some(b) = &self.bounds {
            project_state(b, state);
        }
        tau
    }

    fn estimates(&self, state: &RateState, _input: &RateInput) -> Estimates {
        Estimates { w1: state.w1, w2: state.w2, w3: state.w3 }
    }

    /// ν̂ = ν (so χ = 0), ŵ1 = 0, ŵ3 = I_guess and ŵ2 chosen so that −ŵ3 s = τ. With bounds the
    /// state is projected: a torque that needs ŵ2 outside its box is not carried over in full.
    fn bumpless_state(&self, input: &RateInput, torque: &V3) -> RateState {
        let input = &self.limit(input);
        let mut st = self.initial_state(input);
        let e = input.rates - input.command;
        st.w2 = -torque.component_div(&st.w3) - self.k1.component_mul(&e);
        if let Some(b) = &self.bounds {
            project_state(b, &mut st);
        }
        st
    }

    fn at_bound(&self, state: &RateState, _input: &RateInput) -> Option<AtBound> {
        self.bounds.as_ref()?.at_bound(&state.w1, &state.w2, &state.w3)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn torque_is_minus_w3_times_s_per_axis() {
        let law = Ecaa::default();
        let st = RateState {
            nu_hat: V3::new(0.1, -0.9, 0.0),
            w1: V3::new(-0.5, 0.2, 0.1),
            w2: V3::new(0.01, 0.02, 0.03),
            w3: V3::new(0.15, 0.2, 0.3),
            ..Default::default()
        };
        let inp = RateInput { rates: V3::new(0.12, -1.0, 0.003), command: V3::new(0.0, -0.5, 0.01) };
        let (tau, d) = law.evaluate(&st, &inp);
        // Independent per-axis calculation.
        let f = [inp.rates.y * inp.rates.z, inp.rates.x * inp.rates.z, inp.rates.x * inp.rates.y];
        for i in 0..3 {
            let e = inp.rates[i] - inp.command[i];
            let nt = inp.rates[i] - st.nu_hat[i];
            let s = law.k1[i] * e + law.k2[i] * nt.signum() + st.w1[i] * f[i] + st.w2[i];
            assert!((tau[i] + st.w3[i] * s).abs() < 1e-12);
            assert!((d.w3[i] - law.gamma3[i] * nt * s).abs() < 1e-9);
            assert!((d.w1[i] - law.gamma1[i] * f[i] * nt).abs() < 1e-12);
            assert!((d.w2[i] - law.gamma2[i] * nt).abs() < 1e-12);
            assert!((d.nu_hat[i] + law.k1[i] * (st.nu_hat[i] - inp.command[i])).abs() < 1e-9);
        }
    }

    #[test]
    fn the_w3_floor_holds_only_a_falling_estimate_at_or_below_it() {
        let floor = 0.2;
        let free = Ecaa::default();
        let floored = Ecaa { w3_floor: Some(floor), ..Ecaa::default() };
        // e > 0 on every axis, so s > 0 and the sign of ν̃ sets the sign of ŵ̇3 = Γ3 ν̃ s.
        let inp = RateInput { rates: V3::new(0.12, -0.3, 0.3), command: V3::new(0.0, -0.5, 0.0) };
        // ŵ3 at, below and above the floor on the three axes.
        let w3 = V3::new(floor, 0.1, 0.3);
        let state = |nu_tilde: f64| RateState { nu_hat: inp.rates - V3::repeat(nu_tilde), w3, ..Default::default() };

        let falling = state(-0.05);
        let (_, d_free) = free.evaluate(&falling, &inp);
        assert!(d_free.w3.iter().all(|&x| x < 0.0), "ŵ3 falls on every axis: {d_free:?}");
        let (_, d) = floored.evaluate(&falling, &inp);
        assert_eq!(d.w3[0], 0.0, "held at the floor");
        assert_eq!(d.w3[1], 0.0, "held below the floor");
        assert_eq!(d.w3[2], d_free.w3[2], "free above the floor");

        let rising = state(0.05);
        let (_, d_free) = free.evaluate(&rising, &inp);
        assert!(d_free.w3.iter().all(|&x| x > 0.0), "ŵ3 rises on every axis: {d_free:?}");
        let (_, d) = floored.evaluate(&rising, &inp);
        assert_eq!(d.w3, d_free.w3, "a rising estimate is never held");
    }
}
