//! Finite differences through `NewScheme::evaluate` (the `RateLaw` method that calls the update
//! law (34)): the derivative terms it integrates against central differences of the ρ functions
//! (35) it is built from, along the solution.
//!
//! The I&I mechanism of Theorem 3.2: θ̂ = ŵ − ρ, and (34) sets ŵ̇ = (∂ρ/∂ν2) κ (+ the ∂ρ3/∂ŵ1,
//! ∂ρ3/∂ŵ2 chain terms for ŵ3), with κ = −K1 e − K2 χ the known part of ν̇2. Drive ν2 by
//! exactly its known part, ν̇2 = κ (constant ν2d, χ constant on the window): then
//! dρ/dt = J κ + (∂ρ3/∂ŵ) ŵ̇ with J the true Jacobian, so
//!
//! ```text
//! dρ1/dt − ŵ1̇ = (J1 − D1) κ,   dρ2/dt − ŵ2̇ = 0,   dρ3/dt − ŵ3̇ = (J3 − D3) κ
//! ```
//!
//! with D the partials (34) uses (own-axis, S frozen for `Paper`; D = J for `Full`, where the
//! effective estimates stay constant). dρ/dt is a central difference of `NewScheme::rho` over
//! RK4 steps of ±h from the solution, J a central difference of `rho` in ν2, ŵ̇ what
//! `evaluate` returns. A flipped ŵ2 law or a dropped ∂ρ3/∂ŵ1 or ∂ρ3/∂ŵ2 term shows up as the
//! size of that term, far above the finite-difference error.
//!
//! Observed (mismatch over the size of the smallest chain term, |∂ρ3/∂ŵ2 ŵ2̇| ≤ 1e-2 here;
//! tolerance 1e-3): `Paper` and `ExactOwnAxis` 1.6e-5 (the finite-difference Jacobian's
//! error), `Full` 7.0e-7. Mutations of `NewScheme::update` applied by hand: ŵ2's sign flipped
//! 4.2e4, ∂ρ3/∂ŵ1 ŵ1̇ dropped 32, ∂ρ3/∂ŵ2 ŵ2̇ dropped 42. The `Full` variant's effective
//! estimates drift by ≤ 1.1e-13 over 3 ms while ρ moves by up to 1.6 (limit 1e-9 of ρ's move);
//! with the mutations θ̂2 drifts 0.30 (sign flip), θ̂3 1.9e-4 and 2.0e-4 (terms dropped).

mod partials;
mod rate_loop;

use autopilot::control::rate::{Drho3, NewScheme, RateInput, RateLaw};
use autopilot::control::V3;
use partials::{designed_partials, fd_jacobian};
use plant::integrator::rk4_step;
use rate_loop::Loop;

const COMMAND: V3 = V3::new(0.1, -0.5, 0.2);

fn input(nu: &V3) -> RateInput {
    RateInput { rates: *nu, command: COMMAND }
}

/// κ = −K1 e − K2 χ, computed here from its definition.
fn kappa(law: &NewScheme, s: &Loop) -> V3 {
    let chi = law.chi.apply(&(s.nu - s.law.nu_hat));
    -law.k1.component_mul(&(s.nu - COMMAND)) - law.k2.component_mul(&chi)
}

/// ν̇2 = κ, the law's state by `evaluate`.
fn known_part_flow(law: &NewScheme, s: &Loop) -> Loop {
    let (_, d) = law.evaluate(&s.law, &input(&s.nu));
    Loop { nu: kappa(law, s), law: d }
}

/// (ρ1, ρ2, ρ3) of (35) at a state.
fn rhos(law: &NewScheme, s: &Loop) -> [V3; 3] {
    let chi = law.chi.apply(&(s.nu - s.law.nu_hat));
    let r = law.rho(&s.nu, &s.law.w1, &s.law.w2, &(s.nu - COMMAND), &chi);
    [r.rho1, r.rho2, r.rho3]
}

/// dρ/dt by central differences with one Richardson step: (4 D(h) − D(2h)) / 3, error O(h⁴).
fn richardson(d: impl Fn(f64) -> [V3; 3]) -> [V3; 3] {
    let (a, b) = (d(FD_STEP), d(2.0 * FD_STEP));
    [0, 1, 2].map(|m| (a[m] * 4.0 - b[m]) / 3.0)
}

/// The time step of the central differences, s (the fastest mode, K1 = 1500 /s, moves 1.5e-3
/// of itself per step).
const FD_STEP: f64 = 1e-6;

/// Largest mismatch of dρ/dt − ŵ̇ − (J − D)κ over the window, relative to the size of the
/// smallest term of ŵ3̇ (34) (the ∂ρ3/∂ŵ2 ŵ2̇ term), and that term's size.
struct Worst {
    /// max |mismatch| / |(∂ρ3/∂ŵ2) ŵ2̇| over ρ1, ρ2, ρ3.
    relative: f64,
    /// The smallest chain term, max over the window, for the report.
    chain_term: f64,
}

fn check(law: &NewScheme) -> Worst {
    let nu0 = V3::new(0.4, -0.9, 0.7);
    let mut s = Loop { nu: nu0, law: law.initial_state(&input(&nu0)) };
    // ν̃(0) ≠ 0, so χ = sgn ν̃ is ±1 and stays so over the window (checked below).
    s.law.nu_hat -= V3::new(0.05, -0.05, 0.05);
    let chi0 = law.chi.apply(&(s.nu - s.law.nu_hat));
    let dt = 1e-6;
    let mut worst = Worst { relative: 0.0, chain_term: 0.0 };
    for k in 0..3000 {
        if k % 100 == 50 {
            let (_, d) = law.evaluate(&s.law, &input(&s.nu));
            let rate = richardson(|h| {
                let fwd = rk4_step(&s, 0.0, h, |_, x| known_part_flow(law, x));
                let back = rk4_step(&s, 0.0, -h, |_, x| known_part_flow(law, x));
                let (rf, rb) = (rhos(law, &fwd), rhos(law, &back));
                [0, 1, 2].map(|m| (rf[m] - rb[m]) / (2.0 * h))
            });
            let chi = law.chi.apply(&(s.nu - s.law.nu_hat));
            let rho_at = |n: &V3| law.rho(n, &s.law.w1, &s.law.w2, &(n - COMMAND), &chi);
            let r = rho_at(&s.nu);
            let j1 = fd_jacobian(|n| rho_at(n).rho1, &s.nu, 1e-6);
            let j3 = fd_jacobian(|n| rho_at(n).rho3, &s.nu, 1e-6);
            let (d1, d3) = designed_partials(law, &s.nu, &r, &j1, &j3);
            let kap = kappa(law, &s);
            let expected = [(j1 - d1) * kap, V3::zeros(), (j3 - d3) * kap];
            // ∂ρ3/∂ŵ2 ŵ2̇ = −Λ3 ν Λ2 (K1 e + K2 χ) per axis: the term a dropped chain term leaves.
            let chain = law.lambda3.component_mul(&s.nu).component_mul(&law.lambda2.component_mul(&kap)).abs();
            let scale = chain.min();
            worst.chain_term = worst.chain_term.max(scale);
            for (m, w_dot) in [d.w1, d.w2, d.w3].iter().enumerate() {
                let fd = rate[m];
                let mismatch = (fd - w_dot - expected[m]).amax();
                worst.relative = worst.relative.max(mismatch / scale);
            }
        }
        s = rk4_step(&s, 0.0, dt, |_, x| known_part_flow(law, x));
        assert_eq!(law.chi.apply(&(s.nu - s.law.nu_hat)), chi0, "χ changed at step {k}");
    }
    worst
}

/// Scenario-1 gains with larger Λ1, Λ2 (the unit tests' choice) so that every term of (34) is
/// well above the finite-difference error.
fn law(drho3: Drho3) -> NewScheme {
    NewScheme {
        lambda1: V3::new(5.0, 3.0, 2.0),
        lambda2: V3::new(0.1, 0.2, 0.3),
        lambda3: V3::new(1e-3, 2e-3, 3e-3),
        drho3,
        ..Default::default()
    }
}

/// The mismatch must stay far below the smallest chain term of ŵ3̇.
const TOLERANCE: f64 = 1e-3;

#[test]
fn evaluate_integrates_the_derivatives_of_rho_for_every_variant() {
    for drho3 in [Drho3::Paper, Drho3::ExactOwnAxis, Drho3::Full] {
        let w = check(&law(drho3));
        println!(
            "{drho3:?}: worst |dρ/dt − ŵ̇ − (J − D)κ| = {:.3e} of |∂ρ3/∂ŵ2 ŵ2̇| (≤ {:.3e})",
            w.relative, w.chain_term
        );
        assert!(w.relative < TOLERANCE, "{drho3:?}: {}", w.relative);
    }
}

#[test]
fn the_full_variant_keeps_the_effective_estimates_constant_when_nu_dot_is_its_known_part() {
    let law = law(Drho3::Full);
    let nu0 = V3::new(0.4, -0.9, 0.7);
    let mut s = Loop { nu: nu0, law: law.initial_state(&input(&nu0)) };
    s.law.nu_hat -= V3::new(0.05, -0.05, 0.05);
    let e0 = law.estimates(&s.law, &input(&s.nu));
    let rho0 = rhos(&law, &s);
    for _ in 0..3000 {
        s = rk4_step(&s, 0.0, 1e-6, |_, x| known_part_flow(&law, x));
    }
    let e1 = law.estimates(&s.law, &input(&s.nu));
    let rho1 = rhos(&law, &s);
    let drift = [(e1.w1 - e0.w1).amax(), (e1.w2 - e0.w2).amax(), (e1.w3 - e0.w3).amax()];
    let moved = [(rho1[0] - rho0[0]).amax(), (rho1[1] - rho0[1]).amax(), (rho1[2] - rho0[2]).amax()];
    println!("θ̂ drift over 3 ms {drift:?}, while ρ moved {moved:?}");
    for m in 0..3 {
        assert!(drift[m] < 1e-9 * moved[m].max(1e-6), "θ̂{} drifted {} (ρ moved {})", m + 1, drift[m], moved[m]);
    }
}
