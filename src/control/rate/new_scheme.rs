//! The paper's new adaptive scheme, Theorem 3.2 (eqs 32-35), per axis.
//!
//! ```text
//! ρ1 = −Λ1 f ν,  ρ2 = −Λ2 ν                                   (35)
//! S  = K1 e + K2 χ − (ρ1 − ŵ1) f − (ρ2 − ŵ2)                   bracket of (33)
//! ρ3 = −Λ3 ν S                                                 (35)
//! τ  = (ρ3 − ŵ3) S                                             (33)
//! κ  = −K1 e − K2 χ                                            known part of ν̇2
//! ŵ1̇ = ∂ρ1/∂ν κ,  ŵ2̇ = ∂ρ2/∂ν κ,
//! ŵ3̇ = ∂ρ3/∂ν κ + ∂ρ3/∂ŵ1 ŵ1̇ + ∂ρ3/∂ŵ2 ŵ2̇                    (34)
//! ```
//! The effective estimates are θ̂1 = ŵ1 − ρ1 → w1, θ̂2 = ŵ2 − ρ2 → l, θ̂3 = ŵ3 − ρ3 → I_M, so
//! τ = −θ̂3 (K1 e + K2 χ + θ̂1 f + θ̂2): ECAA's structure with immersion-and-invariance estimates.
//!
//! With [`NewScheme::bounds`] (flying; off in the paper's study) the effective estimates θ̂ are
//! projected onto the boxes of [`EstimateBounds`] (see [`super::bounds`]):
//! * in the torque (33), θ̂1, θ̂2 and θ̂3 are clamped to their boxes (S and ρ3 follow);
//! * sampled, after the step of (34) the integrator is reset to ŵ = ρ(ν) + clamp(ŵ − ρ(ν)) at the
//!   sample's ν (ŵ1, ŵ2 first, then ŵ3 with the ρ3 of the projected ŵ1, ŵ2), and ν̂ is kept in
//!   the rate box;
//! * in continuous time, ŵ̇ of (34) is removed on a component whose θ̂ is at a face and which
//!   would push it further out.
//!
//! Inside the boxes the law is (33)-(35) unchanged, bit for bit.

use super::bounds::{limit_command, AtBound, EstimateBounds, Interval};
use super::{gyroscopic, hold_saturated, Chi, Estimates, RateInput, RateLaw, RateState, Saturation, V3};
use nalgebra::Matrix3;

/// Which ∂ρ3/∂ν2 the update law (34) uses. ν̇2 is not measured, so (34) multiplies every ∂ρ/∂ν
/// by the known part κ = −K1 e − K2 χ of ν̇2 only; the variants differ in ∂ρ3/∂ν2 alone.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Drho3 {
    /// −Λ3 S, with S frozen: what makes the paper's (43) close.
    #[default]
    Paper,
    /// −Λ3 [S + ν (K1 + Λ1 f² + Λ2)], the exact own-axis derivative.
    ExactOwnAxis,
    /// The full 3×3 Jacobians of ρ1 and ρ3 in ν2 (cross-axis terms are O(rate²)).
    Full,
}

/// Gains and options of the new scheme.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewScheme {
    pub k1: V3,
    pub k2: V3,
    /// Λ1, Λ2, Λ3. Eq (46) prints them as Γ, but its sentence ties them to (33)/(34), whose
    /// gains are Λ: we follow the sentence.
    pub lambda1: V3,
    pub lambda2: V3,
    pub lambda3: V3,
    /// Initial θ̂3, kg·m².
    pub inertia_guess: V3,
    pub chi: Chi,
    pub drho3: Drho3,
    /// Optional safeguard: θ̂3 ≥ floor in the torque only (off in the paper). θ̂3 = ŵ3 + Λ3 ν S
    /// turns negative when ν S < 0 and Λ3 |ν S| > ŵ3, which reverses the torque.
    pub w3_floor: Option<f64>,
    /// Projection of θ̂1, θ̂2, θ̂3 and ν̂ onto their boxes (`None`: the paper's unbounded law).
    pub bounds: Option<EstimateBounds>,
}

impl Default for NewScheme {
    /// Scenario 1, eq (46) under the sentence attribution.
    fn default() -> Self {
        Self {
            k1: V3::new(900.0, 1200.0, 1500.0),
            k2: V3::new(0.1333, 0.4, 0.02) * 1e-3,
            lambda1: V3::repeat(5.0),
            lambda2: V3::repeat(0.1),
            lambda3: V3::repeat(1e-3),
            inertia_guess: V3::new(0.16, 0.16, 0.32),
            chi: Chi::Sign,
            drho3: Drho3::Paper,
            w3_floor: None,
            bounds: None,
        }
    }
}

/// The ρ functions of (35) and the bracket S at one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rho {
    pub rho1: V3,
    pub rho2: V3,
    pub rho3: V3,
    pub s: V3,
    /// κ = −K1 e − K2 χ.
    pub kappa: V3,
    pub f: V3,
}

impl NewScheme {
    /// ρ1, ρ2, S, ρ3 of (35) at rates ν, integrator states ŵ1, ŵ2, tracking error e and χ.
    #[inline]
    pub fn rho(&self, nu: &V3, w1: &V3, w2: &V3, e: &V3, chi: &V3) -> Rho {
        let f = gyroscopic(nu);
        let (rho1, rho2) = self.rho12(nu, &f);
        let robust = self.k1.component_mul(e) + self.k2.component_mul(chi);
        let s = robust - (rho1 - w1).component_mul(&f) - (rho2 - w2);
        let rho3 = -self.lambda3.component_mul(&nu.component_mul(&s));
        Rho { rho1, rho2, rho3, s, kappa: -robust, f }
    }

    /// ρ1 = −Λ1 ⊙ f ⊙ ν2 and ρ2 = −Λ2 ⊙ ν2 of (35), functions of the rates alone (f = f(ν2)).
    #[inline]
    fn rho12(&self, nu: &V3, f: &V3) -> (V3, V3) {
        (-self.lambda1.component_mul(&f.component_mul(nu)), -self.lambda2.component_mul(nu))
    }

    /// ∂ρ1/∂ν2 as a 3×3 Jacobian (own-axis entries −Λ1 f; off-diagonal from ρ1_i = −Λ1_i pqr).
    pub fn drho1_dnu(&self, nu: &V3) -> Matrix3<f64> {
        let f = gyroscopic(nu);
        Matrix3::from_fn(|i, j| -self.lambda1[i] * f[j])
    }

    /// ∂ρ3/∂ν2 as a 3×3 Jacobian at fixed ŵ1, ŵ2, e-offset (ν2d) and χ, the "Full" variant.
    pub fn drho3_dnu(&self, nu: &V3, w1: &V3, r: &Rho) -> Matrix3<f64> {
        // ∂f_i/∂ν_j: f1 = qr, f2 = pr, f3 = pq.
        let df = Matrix3::new(0.0, nu.z, nu.y, nu.z, 0.0, nu.x, nu.y, nu.x, 0.0);
        let pqr = nu.x * nu.y * nu.z;
        Matrix3::from_fn(|i, j| {
            let delta = if i == j { 1.0 } else { 0.0 };
            // S_i = K1 e_i + K2 χ_i + Λ1_i pqr f_i + ŵ1_i f_i + Λ2_i ν_i + ŵ2_i.
            let ds = (self.k1[i] + self.lambda2[i]) * delta
                + self.lambda1[i] * (r.f[j] * r.f[i] + pqr * df[(i, j)])
                + w1[i] * df[(i, j)];
            -self.lambda3[i] * (delta * r.s[i] + nu[i] * ds)
        })
    }

    /// dŵ/dt of (34) for the configured ∂ρ3/∂ν variant.
    #[inline]
    fn update(&self, nu: &V3, w1: &V3, r: &Rho) -> (V3, V3, V3) {
        let (dw1, d3_kappa) = match self.drho3 {
            Drho3::Paper => (
                -self.lambda1.component_mul(&r.f.component_mul(&r.kappa)),
                -self.lambda3.component_mul(&r.s.component_mul(&r.kappa)),
            ),
            Drho3::ExactOwnAxis => {
                let f2 = r.f.component_mul(&r.f);
                let ds = self.k1 + self.lambda1.component_mul(&f2) + self.lambda2;
                (
                    -self.lambda1.component_mul(&r.f.component_mul(&r.kappa)),
                    -self.lambda3.component_mul(&(r.s + nu.component_mul(&ds)).component_mul(&r.kappa)),
                )
            }
            Drho3::Full => (self.drho1_dnu(nu) * r.kappa, self.drho3_dnu(nu, w1, r) * r.kappa),
        };
        let dw2 = -self.lambda2.component_mul(&r.kappa);
        // ∂ρ3/∂ŵ1 = −Λ3 ν f, ∂ρ3/∂ŵ2 = −Λ3 ν (S contains +ŵ1 f + ŵ2).
        let l3nu = self.lambda3.component_mul(nu);
        let dw3 = d3_kappa - l3nu.component_mul(&r.f).component_mul(&dw1) - l3nu.component_mul(&dw2);
        (dw1, dw2, dw3)
    }

    /// The input with ν2d in the rate box of the bounds.
    #[inline]
    fn limit(&self, input: &RateInput) -> RateInput {
        limit_command(self.bounds.as_ref().map(|b| &b.nu_hat), input)
    }

    #[inline]
    fn rho_at(&self, state: &RateState, input: &RateInput) -> Rho {
        self.rho_with(state, input, &state.w1, &state.w2)
    }

    /// [`Self::rho`] at this input and ν̂ with integrator states `w1`, `w2`.
    #[inline]
    fn rho_with(&self, state: &RateState, input: &RateInput, w1: &V3, w2: &V3) -> Rho {
        let e = input.rates - input.command;
        let chi = self.chi.apply(&(input.rates - state.nu_hat));
        self.rho(&input.rates, w1, w2, &e, &chi)
    }

    /// ρ and θ̂3 of the torque (33): with bounds, from θ̂1, θ̂2, θ̂3 clamped to their boxes.
    #[inline]
    fn torque_terms(&self, state: &RateState, input: &RateInput) -> (Rho, V3) {
        let r = self.rho_at(state, input);
        let Some(b) = &self.bounds else { return (r, self.theta3(state, &r)) };
        let (t1, t2) = (state.w1 - r.rho1, state.w2 - r.rho2);
        let r = if b.w1.contains(&t1) && b.w2.contains(&t2) {
            r
        } else {
            // S = K1 e + K2 χ + θ̂1 f + θ̂2 with the clamped θ̂: ŵ = ρ + clamp(θ̂).
            self.rho_with(state, input, &(r.rho1 + b.w1.clamp(&t1)), &(r.rho2 + b.w2.clamp(&t2)))
        };
        let theta3 = b.w3.clamp(&self.theta3(state, &r));
        (r, theta3)
    }

    /// The sampled projection: ν̂ into its box, then ŵ1, ŵ2 and ŵ3 reset so that θ̂ = ŵ − ρ at
    /// this input lies in its box.
    fn project_state(&self, b: &EstimateBounds, state: &mut RateState, input: &RateInput) {
        state.nu_hat = b.nu_hat.clamp(&state.nu_hat);
        let r = self.rho_at(state, input);
        state.w1 = reset_into(&b.w1, &state.w1, &r.rho1);
        state.w2 = reset_into(&b.w2, &state.w2, &r.rho2);
        let r = self.rho_at(state, input);
        state.w3 = reset_into(&b.w3, &state.w3, &r.rho3);
    }

    /// The continuous projection of (34): ŵ̇ removed where θ̂ = ŵ − ρ is at a face and ŵ̇ points out.
    /// ν̂'s line is a guard only: `limit` clamps ν2d into the same box, so at a face of it
    /// ν̂̇ = −K1 (ν̂ − ν2d) of (23) never points out.
    fn project_rates(b: &EstimateBounds, state: &RateState, r: &Rho, d: RateState) -> RateState {
        RateState {
            nu_hat: b.nu_hat.project_rate(&state.nu_hat, &d.nu_hat),
            w1: b.w1.project_rate(&(state.w1 - r.rho1), &d.w1),
            w2: b.w2.project_rate(&(state.w2 - r.rho2), &d.w2),
            w3: b.w3.project_rate(&(state.w3 - r.rho3), &d.w3),
            ..d
        }
    }

    /// θ̂3 = ŵ3 − ρ3, with the optional floor.
    #[inline]
    fn theta3(&self, state: &RateState, r: &Rho) -> V3 {
        let t = state.w3 - r.rho3;
        match self.w3_floor {
            Some(floor) => t.map(|x| x.max(floor)),
            None => t,
        }
    }
}

impl RateLaw for NewScheme {
    /// The consistent initialization ŵ1(0) = ρ1, ŵ2(0) = ρ2, ŵ3(0) = I_guess + ρ3, so that
    /// θ̂1(0) = 0, θ̂2(0) = 0, θ̂3(0) = I_guess like ECAA; otherwise ŵ(0) = 0 would start with a
    /// spurious θ̂2(0) = Λ2 ν2(0).
    fn initial_state(&self, input: &RateInput) -> RateState {
        let input = &self.limit(input);
        let mut st = RateState { nu_hat: input.rates, ..Default::default() };
        (st.w1, st.w2) = self.rho12(&input.rates, &gyroscopic(&input.rates));
        // With ŵ1 = ρ1 and ŵ2 = ρ2 the bracket S is K1 e + K2 χ (χ(0) = 0 since ν̂ = ν).
        let r = self.rho_at(&st, input);
        st.w3 = self.inertia_guess + r.rho3;
        if let Some(b) = &self.bounds {
            self.project_state(b, &mut st, input);
        }
        st
    }

    #[inline]
    fn evaluate(&self, state: &RateState, input: &RateInput) -> (V3, RateState) {
        let input = &self.limit(input);
        let (r, theta3) = self.torque_terms(state, input);
        let tau = -theta3.component_mul(&r.s);
        let (w1, w2, w3) = self.update(&input.rates, &state.w1, &r);
        let nu_hat = -self.k1.component_mul(&(state.nu_hat - input.command));
        let d = RateState { nu_hat, w1, w2, w3, ..Default::default() };
        match &self.bounds {
            Some(b) => (tau, Self::project_rates(b, state, &r, d)),
            None => (tau, d),
        }
    }

    fn sample(&self, state: &mut RateState, input: &RateInput, ts: f64) -> V3 {
        self.sample_limited(state, input, ts, &Saturation::NONE)
    }

    /// (33)-(35) sampled, the integrators held on saturated axes, then projected.
    fn sample_limited(&self, state: &mut RateState, input: &RateInput, ts: f64, saturation: &Saturation) -> V3 {
        let input = &self.limit(input);
        let (tau, d) = self.evaluate(state, input);
        let nu_hat = super::reference_model_sample(&self.k1, &state.nu_hat, &input.command, ts);
        let before = *state;
        *state = state.axpy(ts, &d);
        state.nu_hat = nu_hat;
        hold_saturated(&before, state, saturation);
        if let Some(b) = &self.bounds {
            self.project_state(b, state, input);
        }
        tau
    }

    fn estimates(&self, state: &RateState, input: &RateInput) -> Estimates {
        let input = &self.limit(input);
        let r = self.rho_at(state, input);
        Estimates { w1: state.w1 - r.rho1, w2: state.w2 - r.rho2, w3: state.w3 - r.rho3 }
    }

    /// θ̂1 = 0, θ̂3 = I_guess and θ̂2 chosen so that −θ̂3 (K1 e + θ̂2) = τ.
    fn bumpless_state(&self, input: &RateInput, torque: &V3) -> RateState {
        let input = &self.limit(input);
        let mut st = self.initial_state(input);
        let e = input.rates - input.command;
        st.w2 += -torque.component_div(&self.inertia_guess) - self.k1.component_mul(&e);
        let r = self.rho_at(&st, input);
        st.w3 = self.inertia_guess + r.rho3;
        if let Some(b) = &self.bounds {
            self.project_state(b, &mut st, input);
        }
        st
    }

    fn at_bound(&self, state: &RateState, input: &RateInput) -> Option<AtBound> {
        let b = self.bounds.as_ref()?;
        let est = self.estimates(state, input);
        b.at_bound(&est.w1, &est.w2, &est.w3)
    }
}

/// ŵ unchanged when θ̂ = ŵ − ρ is in the box (bit for bit), else ρ + clamp(θ̂), per axis.
#[inline]
fn reset_into(b: &Interval, w: &V3, rho: &V3) -> V3 {
    let theta = w - rho;
    let clamped = b.clamp(&theta);
    V3::from_fn(|i, _| if clamped[i] == theta[i] { w[i] } else { rho[i] + clamped[i] })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law() -> NewScheme {
        // Large Λ so that every term matters numerically.
        NewScheme {
            lambda1: V3::new(5.0, 3.0, 2.0),
            lambda2: V3::new(0.1, 0.2, 0.3),
            lambda3: V3::new(1e-3, 2e-3, 3e-3),
            ..Default::default()
        }
    }

    fn point() -> (V3, V3, V3, V3, V3) {
        let nu = V3::new(0.4, -0.9, 0.7);
        let cmd = V3::new(0.1, -0.5, 0.2);
        (nu, V3::new(0.3, -0.2, 0.1), V3::new(0.05, -0.04, 0.02), cmd, V3::new(1.0, -1.0, 1.0))
    }

    /// Central finite difference of `g` in ν_j with e = ν − ν2d moving with ν.
    fn fd_nu(g: impl Fn(&V3) -> V3, nu: &V3, j: usize) -> V3 {
        let h = 1e-6;
        let mut a = *nu;
        let mut b = *nu;
        a[j] -= h;
        b[j] += h;
        (g(&b) - g(&a)) / (2.0 * h)
    }

    #[test]
    fn rho1_and_rho2_partials_match_finite_differences() {
        let l = law();
        let (nu, w1, w2, cmd, chi) = point();
        let j1 = l.drho1_dnu(&nu);
        for j in 0..3 {
            let d1 = fd_nu(|n| l.rho(n, &w1, &w2, &(n - cmd), &chi).rho1, &nu, j);
            let d2 = fd_nu(|n| l.rho(n, &w1, &w2, &(n - cmd), &chi).rho2, &nu, j);
            for i in 0..3 {
                assert!((d1[i] - j1[(i, j)]).abs() < 1e-7, "drho1[{i}]/dnu[{j}]");
                let expect2 = if i == j { -l.lambda2[i] } else { 0.0 };
                assert!((d2[i] - expect2).abs() < 1e-8);
            }
            // Own-axis entry is −Λ1 f.
            assert!((j1[(j, j)] + l.lambda1[j] * gyroscopic(&nu)[j]).abs() < 1e-12);
        }
    }

    #[test]
    fn rho3_partials_match_finite_differences() {
        let l = law();
        let (nu, w1, w2, cmd, chi) = point();
        let r = l.rho(&nu, &w1, &w2, &(nu - cmd), &chi);
        let full = l.drho3_dnu(&nu, &w1, &r);
        let f2 = r.f.component_mul(&r.f);
        for j in 0..3 {
            let d = fd_nu(|n| l.rho(n, &w1, &w2, &(n - cmd), &chi).rho3, &nu, j);
            for i in 0..3 {
                assert!(
                    (d[i] - full[(i, j)]).abs() < 1e-6 * (1.0 + d[i].abs()),
                    "full drho3[{i}]/dnu[{j}]: {} vs {}",
                    d[i],
                    full[(i, j)]
                );
            }
            // The exact own-axis formula is the diagonal of the full Jacobian.
            let own = -l.lambda3[j] * (r.s[j] + nu[j] * (l.k1[j] + l.lambda1[j] * f2[j] + l.lambda2[j]));
            assert!((own - full[(j, j)]).abs() < 1e-9 * (1.0 + own.abs()));
        }
        // ∂ρ3/∂ŵ1 = −Λ3 ν f and ∂ρ3/∂ŵ2 = −Λ3 ν, own-axis.
        let h = 1e-6;
        for i in 0..3 {
            let mut a = w1;
            let mut b = w1;
            a[i] -= h;
            b[i] += h;
            let d =
                (l.rho(&nu, &b, &w2, &(nu - cmd), &chi).rho3 - l.rho(&nu, &a, &w2, &(nu - cmd), &chi).rho3) / (2.0 * h);
            assert!((d[i] + l.lambda3[i] * nu[i] * r.f[i]).abs() < 1e-9);
            let mut a = w2;
            let mut b = w2;
            a[i] -= h;
            b[i] += h;
            let d =
                (l.rho(&nu, &w1, &b, &(nu - cmd), &chi).rho3 - l.rho(&nu, &w1, &a, &(nu - cmd), &chi).rho3) / (2.0 * h);
            assert!((d[i] + l.lambda3[i] * nu[i]).abs() < 1e-9);
        }
    }

    #[test]
    fn initial_effective_estimates_are_the_guesses() {
        let l = law();
        let inp = RateInput { rates: V3::new(0.12, -1.0, 0.003), command: V3::new(0.0, 0.1, 0.0) };
        let st = l.initial_state(&inp);
        let est = l.estimates(&st, &inp);
        assert!(est.w1.norm() < 1e-15 && est.w2.norm() < 1e-15);
        assert!((est.w3 - l.inertia_guess).norm() < 1e-15);
        // The reference model starts on the plant (ν̂ = ν, χ = 0), so τ(0) = −I_guess ⊙ K1 e.
        assert_eq!(st.nu_hat, inp.rates);
        let (tau, _) = l.evaluate(&st, &inp);
        let expected = -l.inertia_guess.component_mul(&l.k1.component_mul(&(inp.rates - inp.command)));
        assert!((tau - expected).norm() < 1e-12 * expected.norm(), "τ(0) {tau:?}, expected {expected:?}");
    }

    /// A state with every estimate and ν̂ away from their initial values, and its input.
    fn off_nominal() -> (RateInput, RateState) {
        let inp = RateInput { rates: V3::new(0.3, -0.6, 0.2), command: V3::new(0.1, -0.1, 0.0) };
        let st = RateState {
            nu_hat: V3::new(0.25, -0.5, 0.1),
            w1: V3::new(0.1, 0.2, 0.3),
            w2: V3::new(0.01, 0.0, -0.01),
            w3: V3::new(0.2, 0.1, 0.3),
            ..Default::default()
        };
        (inp, st)
    }

    #[test]
    fn torque_equals_minus_theta3_times_the_certainty_equivalent_bracket() {
        let l = law();
        let (inp, st) = off_nominal();
        let (tau, _) = l.evaluate(&st, &inp);
        let est = l.estimates(&st, &inp);
        let e = inp.rates - inp.command;
        let chi = (inp.rates - st.nu_hat).map(f64::signum);
        let f = gyroscopic(&inp.rates);
        let bracket = l.k1.component_mul(&e) + l.k2.component_mul(&chi) + est.w1.component_mul(&f) + est.w2;
        assert!((tau + est.w3.component_mul(&bracket)).norm() < 1e-9);
    }

    #[test]
    fn with_bounds_the_torque_takes_the_clamped_estimates() {
        // Λ large enough that ρ moves θ̂ = ŵ − ρ well away from ŵ.
        let free = NewScheme {
            lambda1: V3::repeat(1.0),
            lambda2: V3::repeat(0.1),
            lambda3: V3::repeat(0.01),
            chi: Chi::Sign,
            ..NewScheme::default()
        };
        let (inp, st) = off_nominal();
        let wide = Interval::symmetric(V3::repeat(1.0));
        let w3_box = Interval::within_factor(V3::new(0.16, 0.16, 0.32), 4.0);
        let nu_hat = Interval::symmetric(V3::repeat(4.0));
        // θ̂1 = ŵ1 − ρ1 ≈ (0.064, 0.164, 0.264): out on two axes of ±0.15; θ̂2 = ŵ2 − ρ2 ≈
        // (0.04, −0.06, 0.01): out of ±0.005 on every axis. One box at a time, then both.
        let cases = [
            EstimateBounds { w1: Interval::symmetric(V3::repeat(0.15)), w2: wide, w3: w3_box, nu_hat },
            EstimateBounds { w1: wide, w2: Interval::symmetric(V3::repeat(0.005)), w3: w3_box, nu_hat },
            EstimateBounds {
                w1: Interval::symmetric(V3::repeat(0.15)),
                w2: Interval::symmetric(V3::repeat(0.005)),
                w3: w3_box,
                nu_hat,
            },
        ];
        let est = free.estimates(&st, &inp);
        let e = inp.rates - inp.command;
        let chi = (inp.rates - st.nu_hat).map(f64::signum);
        let f = gyroscopic(&inp.rates);
        for b in cases {
            let law = NewScheme { bounds: Some(b), ..free };
            let (tau, _) = law.evaluate(&st, &inp);
            // Independently: S of (35) with the clamped θ̂1, θ̂2; ρ3 = −Λ3 ν S; θ̂3 = ŵ3 − ρ3 clamped.
            let (t1, t2) = (b.w1.clamp(&est.w1), b.w2.clamp(&est.w2));
            assert!(t1 != est.w1 || t2 != est.w2, "the case clamps something");
            let s = free.k1.component_mul(&e) + free.k2.component_mul(&chi) + t1.component_mul(&f) + t2;
            let rho3 = -free.lambda3.component_mul(&inp.rates.component_mul(&s));
            let t3 = b.w3.clamp(&(st.w3 - rho3));
            let expected = -t3.component_mul(&s);
            assert!((tau - expected).norm() < 1e-12 * expected.norm(), "τ {tau:?}, expected {expected:?}");
        }
    }
}
