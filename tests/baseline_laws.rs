//! The baselines' laws checked against an independent evaluation, axis by axis, written here
//! from their formulas with plain scalars:
//!
//! * ASMC: s = ν − ν2d, τ = Î_n (−w1n f − c s − K̂ sgn(s)) with w1n = ((Iy − Iz)/Ix, (Iz − Ix)/Iy,
//!   (Ix − Iy)/Iz) and f = (q r, p r, p q); Plestan's gain law K̂̇ = γ|s| sgn(|s| − ε) above μ and
//!   μ at or below it, Huang's K̂̇ = γ|s|; the boundary layer sat(s/φ); with bounds ν2d in the
//!   rate box, K̂ projected onto [0, K_max].
//! * PID: e = ν − ν2d, τ = Î_n (−K_p e − K_i ∫e − K_d (e − y)/T_d), y the derivative filter;
//!   sampled, ∫e += e Ts within ±limit and y = e + (y − e) e^{−Ts/T_d}.
//!
//! The inertia is not symmetric (Ix ≠ Iy) so that every gyroscopic coefficient is non-zero, and
//! the three axes have errors of different sizes and signs.

use autopilot::control::rate::bounds::AT_BOUND_FRACTION;
use autopilot::control::rate::{
    Asmc, AsmcBounds, AsmcLaw, AtBound, Estimate, Interval, Pid, RateInput, RateLaw, RateState, Saturation,
};
use autopilot::control::V3;

const INERTIA: [f64; 3] = [0.11, 0.17, 0.31];

fn input() -> RateInput {
    RateInput { rates: V3::new(0.4, -0.7, 0.25), command: V3::new(0.1, -0.2, 0.45) }
}

fn asmc(law: AsmcLaw) -> Asmc {
    Asmc {
        c: V3::new(700.0, 800.0, 900.0),
        gamma: V3::new(1500.0, 2500.0, 3500.0),
        eps: V3::new(2e-4, 3e-4, 4e-4),
        mu: V3::new(0.01, 0.02, 0.03),
        gain0: V3::new(0.1, 0.2, 0.3),
        inertia_nominal: V3::from(INERTIA),
        law,
        boundary_layer: None,
        bounds: None,
    }
}

/// sgn with sgn(0) = 0.
fn sgn(x: f64) -> f64 {
    if x == 0.0 {
        0.0
    } else {
        x.signum()
    }
}

/// The ASMC torque on `axis`, from the formula.
fn asmc_torque(law: &Asmc, gain: f64, input: &RateInput, axis: usize, switching: impl Fn(f64) -> f64) -> f64 {
    let [ix, iy, iz] = INERTIA;
    let (p, q, r) = (input.rates[0], input.rates[1], input.rates[2]);
    let (w1n, f) = match axis {
        0 => ((iy - iz) / ix, q * r),
        1 => ((iz - ix) / iy, p * r),
        _ => ((ix - iy) / iz, p * q),
    };
    let s = input.rates[axis] - input.command[axis];
    INERTIA[axis] * (-w1n * f - law.c[axis] * s - gain * switching(s))
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * (1.0 + b.abs())
}

/// The error ν − ν2d on `axis`.
fn error(input: &RateInput, axis: usize) -> f64 {
    input.rates[axis] - input.command[axis]
}

/// `got` equals `want(axis)` on every axis.
fn assert_axes(what: &str, got: &V3, want: impl Fn(usize) -> f64) {
    for k in 0..3 {
        let w = want(k);
        assert!(close(got[k], w), "{what} on axis {k}: {} against {w}", got[k]);
    }
}

#[test]
fn asmc_torque_is_the_formula_on_every_axis() {
    let law = asmc(AsmcLaw::Plestan);
    let state = RateState { gain: V3::new(0.5, 1.5, 2.5), ..Default::default() };
    let (tau, _) = law.evaluate(&state, &input());
    assert_axes("τ", &tau, |k| asmc_torque(&law, state.gain[k], &input(), k, sgn));
}

#[test]
fn asmc_boundary_layer_saturates_s_over_phi() {
    let phi = 0.4;
    let law = Asmc { boundary_layer: Some(phi), ..asmc(AsmcLaw::Plestan) };
    let state = RateState { gain: V3::new(0.5, 1.5, 2.5), ..Default::default() };
    // s = (0.3, -0.5, -0.2): inside the layer, beyond it below, inside below.
    let (tau, _) = law.evaluate(&state, &input());
    assert_axes("τ", &tau, |k| asmc_torque(&law, state.gain[k], &input(), k, |s| (s / phi).clamp(-1.0, 1.0)));
}

#[test]
fn plestan_gain_law_grows_outside_the_band_shrinks_inside_and_holds_its_floor() {
    let law = asmc(AsmcLaw::Plestan);
    let state = RateState { gain: V3::new(0.5, 1.5, 2.5), ..Default::default() };
    let (_, rate) = law.evaluate(&state, &input());
    assert_axes("K̂'", &rate.gain, |k| {
        let s = error(&input(), k).abs();
        law.gamma[k] * s * sgn(s - law.eps[k])
    });
    // Inside the band the gain shrinks at γ|s|; exactly on its edge it holds.
    let inside = RateInput { rates: V3::new(1e-4, 3e-4, 0.0), command: V3::zeros() };
    let (_, rate) = law.evaluate(&state, &inside);
    assert!(close(rate.gain[0], -law.gamma[0] * 1e-4), "{}", rate.gain[0]);
    assert_eq!(rate.gain[1], 0.0, "|s| = ε");
    assert_eq!(rate.gain[2], 0.0, "s = 0");
    // At or below the floor μ the gain rises at μ, whatever s.
    let floor = RateState { gain: V3::new(law.mu[0], law.mu[1] * 0.5, 0.5), ..Default::default() };
    let (_, rate) = law.evaluate(&floor, &inside);
    assert_eq!(rate.gain[0], law.mu[0], "at μ");
    assert_eq!(rate.gain[1], law.mu[1], "below μ");
}

#[test]
fn huang_gain_law_grows_at_gamma_abs_s() {
    let law = asmc(AsmcLaw::Huang);
    let state = RateState { gain: V3::new(0.0, 1.5, 2.5), ..Default::default() };
    let (_, rate) = law.evaluate(&state, &input());
    assert_axes("K̂'", &rate.gain, |k| law.gamma[k] * error(&input(), k).abs());
}

fn bounded(law: AsmcLaw) -> Asmc {
    let rates = Interval { lo: V3::repeat(-0.3), hi: V3::repeat(0.3), nominal: V3::zeros() };
    Asmc { bounds: Some(AsmcBounds { gain_max: V3::new(1.0, 2.0, 3.0), rates }), ..asmc(law) }
}

#[test]
fn bounded_asmc_takes_the_command_within_the_rate_box() {
    let law = bounded(AsmcLaw::Huang);
    let state = RateState { gain: V3::new(0.5, 1.5, 2.5), ..Default::default() };
    let (tau, _) = law.evaluate(&state, &input());
    let clamped = RateInput { command: V3::new(0.1, -0.2, 0.3), ..input() };
    assert_axes("τ", &tau, |k| asmc_torque(&law, state.gain[k], &clamped, k, sgn));
}

#[test]
fn bounded_gain_law_stops_at_the_faces_only_when_pushing_out() {
    let law = bounded(AsmcLaw::Plestan);
    // K̂ at K_max on p with |s| > ε (pushing out): held. At 0 on q, pushing below: held. On r
    // at K_max with |s| < ε (pulling in): free.
    let state = RateState { gain: V3::new(1.0, 0.0, 3.0), ..Default::default() };
    let probe = RateInput { rates: V3::new(0.05, 0.0, 0.0), command: V3::zeros() };
    let law_q_above_floor = Asmc { mu: V3::new(0.01, -1.0, 0.03), ..law };
    let inside = RateInput { rates: V3::new(0.05, 1e-4, 1e-4), command: V3::zeros() };
    let (_, rate) = law_q_above_floor.evaluate(&state, &inside);
    assert_eq!(rate.gain[0], 0.0, "at K_max, growing");
    assert_eq!(rate.gain[1], 0.0, "at 0, shrinking");
    assert!(close(rate.gain[2], -law.gamma[2] * 1e-4), "at K_max, shrinking: {}", rate.gain[2]);
    // Below K_max the projection changes nothing.
    let below = RateState { gain: V3::new(0.5, 1.0, 1.0), ..Default::default() };
    let (_, free) = law.evaluate(&below, &probe);
    assert!(close(free.gain[0], law.gamma[0] * 0.05), "{}", free.gain[0]);
}

#[test]
fn asmc_sample_steps_the_gain_holds_it_on_saturated_axes_and_clamps_it() {
    let law = bounded(AsmcLaw::Huang);
    let ts = 1e-4;
    let start = RateState { gain: V3::new(0.5, 1.5, 2.99), ..Default::default() };
    let (tau_c, rate) = law.evaluate(&start, &input());
    let mut free = start;
    let tau = law.sample(&mut free, &input(), ts);
    assert_eq!(tau, tau_c, "the sampled torque is the continuous one");
    // s = (0.3, -0.5, -0.05) after the rate box: r would step past K_max = 3.
    assert!(close(free.gain[0], 0.5 + ts * rate.gain[0]), "{}", free.gain[0]);
    assert!(close(free.gain[1], 1.5 + ts * rate.gain[1]), "{}", free.gain[1]);
    assert!(start.gain[2] + ts * rate.gain[2] > 3.0);
    assert_eq!(free.gain[2], 3.0, "clamped at K_max");
    let mut held = start;
    let tau_held = law.sample_limited(&mut held, &input(), ts, &Saturation([0, 1, 0]));
    assert_eq!(tau_held, tau);
    assert_eq!(held.gain[1], start.gain[1], "held on the saturated axis");
    assert_eq!((held.gain[0], held.gain[2]), (free.gain[0], free.gain[2]));
    let mut unlimited = start;
    law.sample_limited(&mut unlimited, &input(), ts, &Saturation::NONE);
    assert_eq!(unlimited, free);
}

#[test]
fn asmc_starts_at_its_initial_gain_and_reports_it_as_the_estimate() {
    let law = bounded(AsmcLaw::Plestan);
    let state = law.initial_state(&input());
    assert_eq!(state, RateState { gain: law.gain0, ..Default::default() });
    let est = law.estimates(&RateState { gain: V3::new(0.7, 0.8, 0.9), ..Default::default() }, &input());
    assert_eq!((est.w1, est.w2, est.w3), (V3::zeros(), V3::new(0.7, 0.8, 0.9), V3::from(INERTIA)));
}

#[test]
fn asmc_is_at_its_bound_within_the_fraction_of_k_max() {
    let law = bounded(AsmcLaw::Plestan);
    let near = 2.0 * (1.0 - AT_BOUND_FRACTION);
    let at = |g: V3| law.at_bound(&RateState { gain: g, ..Default::default() }, &input());
    assert_eq!(at(V3::new(0.5, near, 0.5)), Some(AtBound { estimate: Estimate::Gain, axis: 1 }));
    assert_eq!(at(V3::new(0.5, near * 0.999, 0.5)), None);
    assert_eq!(at(V3::new(0.5, 0.5, 3.0)), Some(AtBound { estimate: Estimate::Gain, axis: 2 }));
    let unbounded = asmc(AsmcLaw::Plestan);
    assert_eq!(unbounded.at_bound(&RateState { gain: V3::repeat(1e9), ..Default::default() }, &input()), None);
}

fn pid() -> Pid {
    Pid {
        kp: V3::new(900.0, 1100.0, 1300.0),
        ki: V3::new(18e3, 0.0, 26e3),
        kd: V3::new(0.5, 0.7, 0.9),
        derivative_filter: 0.004,
        integral_limit: 0.02,
        inertia_nominal: V3::from(INERTIA),
    }
}

/// The PID torque on `axis` at integrator `integral` and filter state `filter`, from the formula.
fn pid_torque(law: &Pid, integral: f64, filter: f64, input: &RateInput, axis: usize) -> f64 {
    let e = input.rates[axis] - input.command[axis];
    let de = (e - filter) / law.derivative_filter;
    INERTIA[axis] * (-law.kp[axis] * e - law.ki[axis] * integral - law.kd[axis] * de)
}

#[test]
fn pid_torque_and_derivatives_are_the_formula() {
    let law = pid();
    let state =
        RateState { integral: V3::new(0.01, -0.02, 0.005), filter: V3::new(0.2, -0.1, 0.0), ..Default::default() };
    let (tau, d) = law.evaluate(&state, &input());
    for k in 0..3 {
        let want = pid_torque(&law, state.integral[k], state.filter[k], &input(), k);
        assert!(close(tau[k], want), "axis {k}: {} against {want}", tau[k]);
        let e = input().rates[k] - input().command[k];
        assert!(close(d.integral[k], e), "∫e' on axis {k}");
        assert!(close(d.filter[k], (e - state.filter[k]) / law.derivative_filter), "y' on axis {k}");
    }
}

#[test]
fn pid_starts_with_its_filter_on_the_error() {
    let law = pid();
    let state = law.initial_state(&input());
    assert_eq!(state, RateState { filter: input().rates - input().command, ..Default::default() });
}

#[test]
fn pid_sample_integrates_within_the_limit_and_filters_exactly() {
    let law = pid();
    let ts = 2e-3;
    let start =
        RateState { integral: V3::new(0.01, -0.0195, 0.0), filter: V3::new(0.2, -0.1, 0.0), ..Default::default() };
    let mut state = start;
    let tau = law.sample(&mut state, &input(), ts);
    let decay = (-ts / law.derivative_filter).exp();
    for k in 0..3 {
        let e = input().rates[k] - input().command[k];
        assert!(close(tau[k], pid_torque(&law, start.integral[k], start.filter[k], &input(), k)), "τ on axis {k}");
        let want = (start.integral[k] + e * ts).clamp(-law.integral_limit, law.integral_limit);
        assert!(close(state.integral[k], want), "∫e on axis {k}: {} against {want}", state.integral[k]);
        let want = e + (start.filter[k] - e) * decay;
        assert!(close(state.filter[k], want), "y on axis {k}: {} against {want}", state.filter[k]);
    }
    // e = (0.3, -0.5, -0.2): p stays inside ±0.02, q is clamped at -0.02.
    assert!(state.integral[0] < law.integral_limit);
    assert_eq!(state.integral[1], -law.integral_limit);
    // Saturation does not change the PID: its integrator is limited instead.
    let mut limited = start;
    assert_eq!(law.sample_limited(&mut limited, &input(), ts, &Saturation([1, 1, 1])), tau);
    assert_eq!(limited, state);
}

#[test]
fn pid_heals_a_non_finite_state() {
    let law = pid();
    let mut state = RateState {
        integral: V3::new(f64::NAN, 0.0, f64::INFINITY),
        filter: V3::new(0.0, f64::NAN, 0.0),
        ..Default::default()
    };
    law.sample(&mut state, &input(), 1e-3);
    assert_eq!(state.integral[0], 0.0);
    assert_eq!(state.integral[2], 0.0);
    assert_eq!(state.filter[1], input().rates[1] - input().command[1], "the filter restarts on the error");
    assert!(state.filter[0].is_finite() && state.filter[2].is_finite());
}

#[test]
fn pid_bumpless_state_continues_with_the_handed_over_torque() {
    let law = Pid { integral_limit: 10.0, ..pid() };
    let torque = V3::new(-20.0, 30.0, 15.0);
    let state = law.bumpless_state(&input(), &torque);
    let (tau, _) = law.evaluate(&state, &input());
    assert!(close(tau[0], torque[0]), "{}", tau[0]);
    assert!(close(tau[2], torque[2]), "{}", tau[2]);
    assert_eq!(state.integral[1], 0.0, "K_i = 0 on q: no integrator to carry the torque");
    assert_eq!(state.filter, input().rates - input().command, "no derivative kick");
    // A torque beyond the integrator's reach is carried only up to its limit.
    let small = Pid { integral_limit: 1e-3, ..pid() };
    let state = small.bumpless_state(&input(), &V3::new(-1e3, 0.0, 1e3));
    assert_eq!((state.integral[0], state.integral[2]), (1e-3, -1e-3));
}

#[test]
fn pid_reports_its_nominal_inertia_and_no_adaptation() {
    let est = pid().estimates(&RateState::default(), &input());
    assert_eq!((est.w1, est.w2, est.w3), (V3::zeros(), V3::zeros(), V3::from(INERTIA)));
}
