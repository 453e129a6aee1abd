//! The Lyapunov functions of eqs (28) and (36) along the closed loops of ECAA, (4)+(26)+(27), and
//! of the new scheme, (4)+(33)+(34), with constant parameters (no inertia switch, w2 ≡ l so
//! σ = 0).
//!
//! ECAA: Theorem 3.1 gives V̇ ≤ −ν̃ᵀ K1 ν̃ − ν̃ᵀ K2 χ ≤ 0. With constant parameters that bound is
//! an equality, so the change of V over a run equals the integrated dissipation to integration
//! accuracy (2e-9 relative here). The estimates start away from zero so that every term of s
//! weighs in: a sign error in an adaptation law (ŵ1's flipped gives 9e-5) or in s (−ŵ1 f for
//! +ŵ1 f gives 8e-5) breaks it.
//!
//! New scheme: (37) is an inequality (Young's on ν̃ᵀΦ); the identity before it, with the
//! residual of (34)'s approximate partials, is checked exactly (see
//! [`new_scheme_energy_balance`]).

use autopilot::control::rate::new_scheme::Rho;
use autopilot::control::rate::{gyroscopic, Chi, Drho3, Ecaa, NewScheme, RateInput, RateLaw, RateState};
use autopilot::control::V3;
use partials::designed_partials;
use plant::integrator::{rk4_step, OdeState};
use plant::vehicle::AttitudeWeights;
use rate_loop::Loop;

mod partials;
mod rate_loop;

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
    // Estimates away from zero, so that every term of s = K1 e + K2 χ + ŵ1 f + ŵ2 weighs in.
    s.law.w1 = V3::new(-0.4, 0.5, 0.2);
    s.law.w2 = V3::new(0.03, -0.04, 0.05);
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

/// ν̇2d of [`command`].
fn command_rate(t: f64) -> V3 {
    V3::new(0.6 * (3.0 * t).cos(), -0.6 * (2.0 * t).sin(), 0.1 * t.cos())
}

/// The true parameters of the plant: w1, l (= w2, constant), w3.
struct Truth {
    weights: AttitudeWeights,
    l: V3,
}

impl Truth {
    /// z1, z2, z3 of eq (32): z = ρ − ŵ + (w1, l, w3⁻¹) = (true value) − θ̂.
    fn z(&self, r: &Rho, st: &RateState) -> (V3, V3, V3) {
        (r.rho1 - st.w1 + self.weights.w1, r.rho2 - st.w2 + self.l, r.rho3 - st.w3 + self.weights.w3.map(|x| 1.0 / x))
    }
}

/// ρ and S of (35) at the loop's state and time.
fn rho_of(law: &NewScheme, s: &Loop, t: f64) -> Rho {
    let chi = law.chi.apply(&(s.nu - s.law.nu_hat));
    law.rho(&s.nu, &s.law.w1, &s.law.w2, &(s.nu - command(t)), &chi)
}

/// V of eq (36): ½|ν̃|² + Σ_i [ z1²/(2Λ1) + z2²/(2Λ2) + w3 z3²/(2Λ3) ].
fn lyapunov_new(law: &NewScheme, s: &Loop, t: f64, truth: &Truth) -> f64 {
    let (z1, z2, z3) = truth.z(&rho_of(law, s, t), &s.law);
    let mut v = 0.5 * (s.nu - s.law.nu_hat).norm_squared();
    for i in 0..3 {
        v += 0.5 * z1[i] * z1[i] / law.lambda1[i]
            + 0.5 * z2[i] * z2[i] / law.lambda2[i]
            + 0.5 * truth.weights.w3[i] * z3[i] * z3[i] / law.lambda3[i];
    }
    v
}

/// The two sides of the new scheme's energy balance over `seconds`.
struct BalanceNew {
    v0: f64,
    /// V(T) − V(0) of eq (36) along the RK4 solution of (4)+(33)+(34).
    change: f64,
    /// ∫(−ν̃ᵀK1ν̃ − ν̃ᵀK2χ + ν̃ᵀΦ − |Φ|²) dt, the terms of the proof of Theorem 3.2.
    paper_terms: f64,
    /// ∫R dt, what the approximations of (34) leave out (see [`new_scheme_energy_balance`]).
    residual: f64,
}

/// The exact identity behind (37). Φ = ν̇2 − κ, with κ = −K1 e − K2 χ the known part of ν̇2
/// (the proof's rewriting of the closed loop, after (40)); with σ = 0, Φ = z1 f + z2 + w3 z3 S
/// and ν̃̇ = −K1ν̃ − K2χ + Φ. With P the partials the proof uses (own-axis ∂ρ1/∂ν2 = −Λ1 f,
/// ∂ρ2/∂ν2 = −Λ2, ∂ρ3/∂ν2 = −Λ3 S with S frozen), ż1 = P1 Φ, ż2 = P2 Φ, ż3 = P3 Φ would make the
/// z-terms of V̇ sum to −(z1 f + z2 + w3 z3 S)ᵀΦ = −|Φ|²: the proof's identity
/// V̇ = −ν̃ᵀK1ν̃ − ν̃ᵀK2χ + ν̃ᵀΦ − |Φ|², to which Young's inequality on ν̃ᵀΦ gives (37).
/// The true ż carries more: ż = J ν̇2 − D κ (+ ∂ρ3/∂t, ∂ρ3/∂χ for z3), J the true Jacobian of ρ,
/// D the partials of the variant's (34) (D = P for `Paper`, D = J for `Full`). So
/// V̇ = −ν̃ᵀK1ν̃ − ν̃ᵀK2χ + ν̃ᵀΦ − |Φ|² + R exactly, with
/// R = z1ᵀΛ1⁻¹(J1ν̇2 − D1κ − P1Φ) + (w3 z3)ᵀΛ3⁻¹[J3ν̇2 − D3κ − P3Φ + Λ3 ν (K1 ν̇2d − K2 χ̇)]
/// (z2's part is zero: J2 = D2 = P2). Every term is computed here from the plant's ν̇2, the
/// true parameters and the formulas of (34)-(35), none from the ŵ̇ the law integrates; the
/// ∂ρ3/∂ŵ1 ŵ1̇ and ∂ρ3/∂ŵ2 ŵ2̇ of (34) cancel exactly against the same terms of dρ3/dt, so a
/// wrong or missing one shows in ΔV.
fn new_scheme_energy_balance(law: &NewScheme, truth: &Truth, seconds: f64) -> BalanceNew {
    let nu0 = NEW_NU0;
    let mut s = Loop { nu: nu0, law: law.initial_state(&RateInput { rates: nu0, command: command(0.0) }) };
    s.law.nu_hat += V3::new(0.05, -0.05, 0.02);
    let v0 = lyapunov_new(law, &s, 0.0, truth);
    let w = &truth.weights;
    let eps = match law.chi {
        Chi::Sat(eps) => eps,
        Chi::Sign => panic!("χ̇ is needed: use a boundary layer"),
    };
    #[derive(Clone, Copy)]
    struct Acc {
        state: Loop,
        paper: f64,
        residual: f64,
    }
    impl OdeState for Acc {
        fn axpy(&self, h: f64, d: &Self) -> Self {
            Acc {
                state: self.state.axpy(h, &d.state),
                paper: self.paper + d.paper * h,
                residual: self.residual + d.residual * h,
            }
        }
    }
    let mut b = Acc { state: s, paper: 0.0, residual: 0.0 };
    let dt = 5e-7;
    for k in 0..(seconds / dt).round() as u64 {
        let t = k as f64 * dt;
        b = rk4_step(&b, t, dt, |t, x| {
            let (nu, st) = (x.state.nu, x.state.law);
            let (tau, d_law) = law.evaluate(&st, &RateInput { rates: nu, command: command(t) });
            let nu_dot = w.w1.component_mul(&gyroscopic(&nu)) + truth.l + w.w3.component_mul(&tau);
            let r = rho_of(law, &x.state, t);
            let phi = nu_dot - r.kappa;
            let nu_tilde = nu - st.nu_hat;
            let chi = law.chi.apply(&nu_tilde);
            let paper = -nu_tilde.dot(&law.k1.component_mul(&nu_tilde)) - nu_tilde.dot(&law.k2.component_mul(&chi))
                + nu_tilde.dot(&phi)
                - phi.norm_squared();
            let nu_hat_dot = -law.k1.component_mul(&(st.nu_hat - command(t)));
            let nu_tilde_dot = nu_dot - nu_hat_dot;
            let chi_dot = V3::from_fn(|i, _| if nu_tilde[i].abs() < eps { nu_tilde_dot[i] / eps } else { 0.0 });
            let j1 = law.drho1_dnu(&nu);
            let j3 = law.drho3_dnu(&nu, &st.w1, &r);
            let (d1, d3) = designed_partials(law, &nu, &r, &j1, &j3);
            let (p1, p3) = designed_partials(&NewScheme { drho3: Drho3::Paper, ..*law }, &nu, &r, &j1, &j3);
            let exo = law
                .lambda3
                .component_mul(&nu)
                .component_mul(&(law.k1.component_mul(&command_rate(t)) - law.k2.component_mul(&chi_dot)));
            // ż = J ν̇2 − D κ (+ exo for z3); the proof's part is P Φ.
            let (z1, _, z3) = truth.z(&r, &st);
            let residual = z1.component_div(&law.lambda1).dot(&(j1 * nu_dot - d1 * r.kappa - p1 * phi))
                + w.w3
                    .component_mul(&z3)
                    .component_div(&law.lambda3)
                    .dot(&(j3 * nu_dot - d3 * r.kappa - p3 * phi + exo));
            Acc { state: Loop { nu: nu_dot, law: d_law }, paper, residual }
        });
    }
    let change = lyapunov_new(law, &b.state, seconds, truth) - v0;
    BalanceNew { v0, change, paper_terms: b.paper, residual: b.residual }
}

/// ΔV of (36) equals the integral of V̇ = (the proof's terms) + R to 1e-8 relative, for each
/// ∂ρ3/∂ν2 variant of (34), over 0.1 s at dt = 5e-7 from ν2(0) = (0.6, −1, 0.8) with the true
/// inertia 25 % off the guess and l ≠ 0. Observed: `Paper` 5.9e-11, `ExactOwnAxis` 2.8e-10,
/// `Full` 2.4e-10 (RK4: 16× less than at dt = 1e-6). Mutations of `NewScheme::update` applied
/// by hand: ŵ2's law with its sign flipped gives 2.6e-2; ∂ρ3/∂ŵ1 ŵ1̇ dropped from ŵ3̇ 4.7e-3;
/// ∂ρ3/∂ŵ2 ŵ2̇ dropped 1.0e-3.
///
/// With the paper's S-frozen ∂ρ3/∂ν2, V of (36) is not monotone: it rises from 6.6 to 68 here,
/// the residual (+477) outweighing the proof's terms (−415); with the exact partials it falls.
#[test]
fn new_scheme_energy_balance_is_exact_with_constant_parameters() {
    let truth =
        Truth { weights: AttitudeWeights::from_inertia(&V3::new(0.2, 0.18, 0.35)), l: V3::new(0.05, -0.1, 0.02) };
    for drho3 in [Drho3::Paper, Drho3::ExactOwnAxis, Drho3::Full] {
        let law = NewScheme { chi: Chi::Sat(CHI_LAYER), drho3, ..NewScheme::default() };
        let b = new_scheme_energy_balance(&law, &truth, 0.1);
        let rhs = b.paper_terms + b.residual;
        let err = (b.change - rhs).abs() / b.change.abs();
        println!(
            "{drho3:?}: V(0) = {:.6e}, ΔV = {:.9e}, paper terms {:.9e} + residual {:.9e}: relative error {err:.3e}",
            b.v0, b.change, b.paper_terms, b.residual
        );
        assert!(err <= NEW_BALANCE_TOLERANCE, "{drho3:?}: ΔV {:e} vs {rhs:e}", b.change);
        if drho3 != Drho3::Paper {
            assert!(b.change < -0.5 * b.v0, "{drho3:?}: with exact partials V falls: {} of {}", b.change, b.v0);
        }
    }
}

/// Relative tolerance of the new scheme's balance.
const NEW_BALANCE_TOLERANCE: f64 = 1e-8;

/// A boundary layer wider than |ν̃| along the run: χ = ν̃/ε stays smooth, so the integrand
/// (which has χ̇) is smooth and RK4 keeps its order.
const CHI_LAYER: f64 = 1.0;

/// ν2(0) of the new scheme's balance: all three rates large, so that f = (qr, pr, pq) and with
/// it ŵ1̇ and the ∂ρ3/∂ŵ1 ŵ1̇ term of (34) are not small.
const NEW_NU0: V3 = V3::new(0.6, -1.0, 0.8);
