//! A plain PID rate loop, the conventional baseline (what PX4's rate controller does).
//!
//! τ = Î_n ⊙ (−K_p e − K_i ∫e − K_d ė_f), e = ν − ν2d, with ė_f from a first-order filter
//! ẏ = (e − y)/T_d, ė_f = (e − y)/T_d. Gains are in angular-acceleration units, scaled by the
//! nominal inertia, so the same K_p gives the same bandwidth as ECAA's K1.
//!
//! It is the fallback of the rate-law guard (`control::guard`), so in sampled mode it heals
//! itself: a non-finite integrator or filter state (a NaN measurement reached it) restarts
//! from zero and from the error, and a bumpless hand-over never sets the integrator beyond its
//! limit.

use super::{Estimates, RateInput, RateLaw, RateState, V3};

/// PID gains.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pid {
    /// K_p, 1/s.
    pub kp: V3,
    /// K_i, 1/s².
    pub ki: V3,
    /// K_d (dimensionless).
    pub kd: V3,
    /// T_d, s, of the derivative filter.
    pub derivative_filter: f64,
    /// |∫e| limit in sampled mode (anti-windup), rad.
    pub integral_limit: f64,
    /// Î_n, kg·m².
    pub inertia_nominal: V3,
}

impl Default for Pid {
    /// Same proportional bandwidth as the paper's K1; integral time K_p/K_i = 50 ms.
    fn default() -> Self {
        let kp = V3::new(900.0, 1200.0, 1500.0);
        Self {
            kp,
            ki: kp * 20.0,
            kd: V3::zeros(),
            derivative_filter: 0.002,
            integral_limit: 0.5,
            inertia_nominal: V3::new(0.16, 0.16, 0.32),
        }
    }
}

impl Pid {
    #[inline]
    fn torque(&self, state: &RateState, e: &V3) -> (V3, V3) {
        let de = (e - state.filter) / self.derivative_filter;
        let accel = -self.kp.component_mul(e) - self.ki.component_mul(&state.integral) - self.kd.component_mul(&de);
        (self.inertia_nominal.component_mul(&accel), de)
    }
}

impl RateLaw for Pid {
    fn initial_state(&self, input: &RateInput) -> RateState {
        RateState { filter: input.rates - input.command, ..Default::default() }
    }

    #[inline]
    fn evaluate(&self, state: &RateState, input: &RateInput) -> (V3, RateState) {
        let e = input.rates - input.command;
        let (tau, de) = self.torque(state, &e);
        (tau, RateState { integral: e, filter: de, ..Default::default() })
    }

    fn sample(&self, state: &mut RateState, input: &RateInput, ts: f64) -> V3 {
        let e = input.rates - input.command;
        let (tau, _) = self.torque(state, &e);
        let lim = self.integral_limit;
        state.integral = (state.integral + e * ts).map(|x| if x.is_finite() { x.clamp(-lim, lim) } else { 0.0 });
        let decay = (-ts / self.derivative_filter).exp();
        state.filter = e + (state.filter - e) * decay;
        state.filter = V3::from_fn(|i, _| if state.filter[i].is_finite() { state.filter[i] } else { e[i] });
        tau
    }

    /// The integrator chosen so that the torque is `torque` (with a zero derivative term),
    /// within the integrator limit (a larger torque is not carried over in full).
    fn bumpless_state(&self, input: &RateInput, torque: &V3) -> RateState {
        let mut st = self.initial_state(input);
        let e = input.rates - input.command;
        let need = -torque.component_div(&self.inertia_nominal) - self.kp.component_mul(&e);
        let lim = self.integral_limit;
        st.integral = V3::from_fn(|i, _| {
            let x = if self.ki[i] > 0.0 { need[i] / self.ki[i] } else { 0.0 };
            if x.is_finite() {
                x.clamp(-lim, lim)
            } else {
                0.0
            }
        });
        st
    }

    fn estimates(&self, _state: &RateState, _input: &RateInput) -> Estimates {
        Estimates { w3: self.inertia_nominal, ..Default::default() }
    }
}
