//! The Lyapunov function of eq (28) does not increase along ECAA's closed loop (4)+(26)+(27)
//! when the parameters are constant (no inertia switch, w2 ≡ l so σ = 0): Theorem 3.1 gives
//! V̇ ≤ −ν̃ᵀ K1 ν̃ − ν̃ᵀ K2 χ ≤ 0. With constant parameters that bound is an equality, so the
//! change of V over a run equals the integrated dissipation to integration accuracy (2e-9
//! relative here): a sign error in any adaptation law (ŵ1's flipped gives 7e-6) breaks it.

use autopilot::control::rate::{gyroscopic, Ecaa, RateInput, RateLaw, RateState};
use autopilot::control::V3;
use plant::integrator::{rk4_step, OdeState};
use plant::vehicle::AttitudeWeights;

#[derive(Clone, Copy)]
struct Loop {
    nu: V3,
    law: RateState,
}

impl OdeState for Loop {
    fn axpy(&self, h: f64, d: &Self) -> Self {
        Loop { nu: self.nu + d.nu * h, law: self.law.axpy(h, &d.law) }
    }
}

fn command(t: f64) -> V3 {
    V3::new(0.2 * (3.0 * t).sin(), 0.3 * (2.0 * t).cos(), 0.1 * t.sin())
}

/// V of eq (28): ½|ν̃|² + Σ_i [ w̃1²/(2Γ1) + w̃2²/(2Γ2) + w3 w̃3²/(2Γ3) ].
fn lyapunov(law: &Ecaa, s: &Loop, w: &AttitudeWeights, l: &V3) -> f64 {
    let nu_tilde = s.nu - s.law.nu_hat;
    let w1t = s.law.w1 - w.w1;
    let w2t = s.law.w2 - l;
    let w3t = s.law.w3 - w.w3.map(|x| 1.0 / x);
    let mut v = 0.5 * nu_tilde.norm_squared();
    for i in 0..3 {
        v += 0.5 * w1t[i] * w1t[i] / law.gamma1[i]
            + 0.5 * w2t[i] * w2t[i] / law.gamma2[i]
            + 0.5 * w.w3[i] * w3t[i] * w3t[i] / law.gamma3[i];
    }
    v
}

#[test]
fn ecaa_lyapunov_function_is_non_increasing_with_constant_parameters() {
    let law = Ecaa::default();
    // True inertia differs from the guess, so the estimates have something to learn.
    let weights = AttitudeWeights::from_inertia(&V3::new(0.2, 0.18, 0.35));
    let l = V3::new(0.05, -0.1, 0.02);
    let nu0 = V3::new(0.12, -1.0, 0.003);
    let mut s = Loop { nu: nu0, law: law.initial_state(&RateInput { rates: nu0, command: command(0.0) }) };
    // Start the reference model off the plant so that ν̃(0) ≠ 0.
    s.law.nu_hat += V3::new(0.05, -0.05, 0.02);
    let dt = 1e-6;
    let v0 = lyapunov(&law, &s, &weights, &l);
    let mut v_prev = v0;
    let mut worst_rise: f64 = 0.0;
    for k in 0..200_000 {
        let t = k as f64 * dt;
        s = rk4_step(&s, t, dt, |t, x| {
            let input = RateInput { rates: x.nu, command: command(t) };
            let (tau, d_law) = law.evaluate(&x.law, &input);
            let nu_dot = weights.w1.component_mul(&gyroscopic(&x.nu)) + l + weights.w3.component_mul(&tau);
            Loop { nu: nu_dot, law: d_law }
        });
        let v = lyapunov(&law, &s, &weights, &l);
        worst_rise = worst_rise.max(v - v_prev);
        v_prev = v;
    }
    println!("V(0) = {v0:.6e}, V(0.2 s) = {v_prev:.6e}, largest one-step rise {worst_rise:.3e}");
    // Integration error only: far below the decrease the theorem guarantees.
    assert!(worst_rise <= 1e-12 * v0, "V rose by {worst_rise:.3e} in one step (V0 = {v0:.3e})");
    assert!(v_prev < 0.9 * v0, "V decreased: {v_prev} vs {v0}");
}

/// The loop with the dissipation ∫(−ν̃ᵀK1ν̃ − ν̃ᵀK2χ) dt integrated alongside.
#[derive(Clone, Copy)]
struct Balance {
    state: Loop,
    dissipated: f64,
}

impl OdeState for Balance {
    fn axpy(&self, h: f64, d: &Self) -> Self {
        Balance { state: self.state.axpy(h, &d.state), dissipated: self.dissipated + d.dissipated * h }
    }
}

/// V(T) − V(0) of eq (28) and ∫₀ᵀ(−ν̃ᵀK1ν̃ − ν̃ᵀK2χ) dt, the change Theorem 3.1's proof finds
/// (V̇ equals that exactly when the parameters are constant), for `law` flying a plant of
/// inertia `inertia` with w2 ≡ `l`.
fn energy_balance(law: &Ecaa, inertia: V3, l: V3, seconds: f64) -> (f64, f64, f64) {
    let weights = AttitudeWeights::from_inertia(&inertia);
    let nu0 = V3::new(0.12, -1.0, 0.003);
    let mut s = Loop { nu: nu0, law: law.initial_state(&RateInput { rates: nu0, command: command(0.0) }) };
    s.law.nu_hat += V3::new(0.05, -0.05, 0.02);
    let v0 = lyapunov(law, &s, &weights, &l);
    let mut b = Balance { state: s, dissipated: 0.0 };
    let dt = 1e-6;
    for k in 0..(seconds / dt).round() as u64 {
        let t = k as f64 * dt;
        b = rk4_step(&b, t, dt, |t, x| {
            let input = RateInput { rates: x.state.nu, command: command(t) };
            let (tau, d_law) = law.evaluate(&x.state.law, &input);
            let nu_dot = weights.w1.component_mul(&gyroscopic(&x.state.nu)) + l + weights.w3.component_mul(&tau);
            let nu_tilde = x.state.nu - x.state.law.nu_hat;
            let chi = law.chi.apply(&nu_tilde);
            let v_dot = -nu_tilde.dot(&law.k1.component_mul(&nu_tilde)) - nu_tilde.dot(&law.k2.component_mul(&chi));
            Balance { state: Loop { nu: nu_dot, law: d_law }, dissipated: v_dot }
        });
    }
    (v0, lyapunov(law, &b.state, &weights, &l) - v0, b.dissipated)
}

#[test]
fn ecaa_energy_balance_is_exact_with_constant_parameters() {
    // χ with a thin boundary layer keeps the right-hand side Lipschitz, so RK4 keeps its order.
    let law = Ecaa { chi: autopilot::control::rate::Chi::Sat(1e-3), ..Ecaa::default() };
    let (v0, change, dissipated) = energy_balance(&law, V3::new(0.2, 0.18, 0.35), V3::new(0.05, -0.1, 0.02), 0.1);
    println!("V(0) = {v0:.6e}: ΔV = {change:.9e}, ∫(−ν̃ᵀK1ν̃ − ν̃ᵀK2χ) = {dissipated:.9e}");
    assert!(dissipated < -0.05 * v0, "the loop dissipates: {dissipated} of {v0}");
    assert!(
        (change - dissipated).abs() <= 1e-7 * dissipated.abs(),
        "ΔV {change:e} equals the dissipation {dissipated:e} to integration accuracy"
    );
}
