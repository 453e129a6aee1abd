//! The projection of the adaptive estimates, law by law with the flying bounds the
//! default parameters give: inside the boxes the projected laws are the paper's laws bit for
//! bit; a wild set point or measurement leaves every estimate in its box; on an axis the
//! actuators cut, the estimates hold.

use autopilot::control::rate::{Asmc, Ecaa, EstimateBounds, NewScheme, RateInput, RateLaw, RateState, Saturation};
use autopilot::control::{ControlConfig, V3};
use autopilot::params::ParamStore;
use autopilot::tuning::control_config;

const TS: f64 = 1e-3;

fn flying() -> ControlConfig {
    control_config(&ParamStore::default())
}

/// A smooth, moderate input at sample k: set points of a few tenths of rad/s, rates of a rigid
/// body flown by the law (the open-loop `calm_rates` stand in where no plant runs).
fn calm(k: usize) -> RateInput {
    let t = k as f64 * TS;
    RateInput { rates: calm_rates(t), command: V3::new(0.2 * (2.1 * t).sin(), -0.1, 0.3 * (1.1 * t).cos()) }
}

fn calm_rates(t: f64) -> V3 {
    V3::new(0.3 * (2.0 * t).sin(), -0.2 * (3.0 * t).cos(), 0.25 * (1.3 * t).sin())
}

/// Table 1's inertia and the paper's disturbance w2(t), rad/s².
const INERTIA: [f64; 3] = [0.16, 0.16, 0.32];

fn disturbance(t: f64) -> V3 {
    V3::new(0.1 * t.sin(), 0.4 * t.cos(), 0.2 * t.sin())
}

/// Runs `bounded` and `free` side by side, each closing the loop on its own copy of the rate
/// dynamics of eq (4) (Euler at the sample period); every torque and state must be identical,
/// and `bounded` never at a bound (so the comparison is inside the boxes).
fn same_inside<L: RateLaw>(bounded: &L, free: &L) -> RateState {
    let i = V3::from(INERTIA);
    let w1 = V3::new((i.y - i.z) / i.x, (i.z - i.x) / i.y, (i.x - i.y) / i.z);
    let mut nu = V3::new(0.12, -1.0, 0.003);
    let input = |k: usize, nu: V3| RateInput { rates: nu, command: calm(k).command };
    let mut a = bounded.initial_state(&input(0, nu));
    let mut b = free.initial_state(&input(0, nu));
    assert_eq!(a, b);
    for k in 0..20_000 {
        let inp = input(k, nu);
        assert_eq!(bounded.evaluate(&a, &inp), free.evaluate(&b, &inp), "torque and derivative at {k}");
        let (ta, tb) = (bounded.sample(&mut a, &inp, TS), free.sample(&mut b, &inp, TS));
        assert_eq!(ta, tb, "torque at sample {k}");
        assert_eq!(a, b, "state at sample {k}");
        assert_eq!(bounded.at_bound(&a, &inp), None, "sample {k} is inside");
        let f = autopilot::control::rate::gyroscopic(&nu);
        nu += (w1.component_mul(&f) + disturbance(k as f64 * TS) + ta.component_div(&i)) * TS;
    }
    assert!(nu.amax() < 1.0, "the loop flies: ν = {nu}");
    a
}

#[test]
fn inside_the_boxes_the_projected_laws_are_the_papers_bit_for_bit() {
    let c = flying();
    assert!(c.ecaa.bounds.is_some() && c.new_scheme.bounds.is_some() && c.asmc.bounds.is_some());
    let initial = c.ecaa.initial_state(&calm(0));
    let end = same_inside(&c.ecaa, &Ecaa { bounds: None, ..c.ecaa });
    assert_ne!((end.w1, end.w2, end.w3), (initial.w1, initial.w2, initial.w3), "the estimates moved");
    same_inside(&c.new_scheme, &NewScheme { bounds: None, ..c.new_scheme });
    let end = same_inside(&c.asmc, &Asmc { bounds: None, ..c.asmc });
    assert_ne!(end.gain, c.asmc.gain0, "the switching gain moved");
}

/// The wild inputs that once drove the unbounded laws away, and worse, each for one sample between calm ones.
fn wild_inputs() -> Vec<RateInput> {
    let zero = V3::zeros();
    let rates = |v: V3| RateInput { rates: v, command: zero };
    let command = |v: V3| RateInput { rates: zero, command: v };
    vec![
        command(V3::new(0.0, 0.0, 3.4e38)),
        command(V3::new(0.0, 0.0, -3.4e38)),
        command(V3::new(100.0, -100.0, 100.0)),
        rates(V3::new(1e6, -1e6, 1e6)),
        rates(V3::new(-1e38, 1e38, -1e38)),
        rates(V3::new(f64::NAN, 0.0, 0.0)),
        command(V3::new(f64::INFINITY, f64::NEG_INFINITY, f64::NAN)),
    ]
}

fn in_boxes(b: &EstimateBounds, w1: &V3, w2: &V3, w3: &V3) -> bool {
    b.w1.contains(w1) && b.w2.contains(w2) && b.w3.contains(w3)
}

#[test]
fn a_wild_set_point_or_measurement_leaves_every_ecaa_estimate_in_its_box() {
    let law = flying().ecaa;
    let b = law.bounds.unwrap();
    let mut st = law.initial_state(&calm(0));
    for (n, wild) in wild_inputs().into_iter().enumerate() {
        for input in [wild, calm(n)] {
            law.sample(&mut st, &input, TS);
            assert!(st.is_finite() && in_boxes(&b, &st.w1, &st.w2, &st.w3), "after {input:?}: {st:?}");
            assert!(b.nu_hat.contains(&st.nu_hat), "ν̂ {:?}", st.nu_hat);
        }
    }
    // The unbounded law of the paper runs away on the first of them.
    let free = Ecaa { bounds: None, ..law };
    let mut st = free.initial_state(&calm(0));
    free.sample(&mut st, &wild_inputs()[0], TS);
    free.sample(&mut st, &calm(0), TS);
    assert!(st.w3.amax() > 1e30, "ŵ3 {:?}", st.w3);
}

#[test]
fn a_wild_set_point_or_measurement_leaves_the_new_schemes_estimates_in_their_boxes() {
    let law = flying().new_scheme;
    let b = law.bounds.unwrap();
    let mut st = law.initial_state(&calm(0));
    for (n, wild) in wild_inputs().into_iter().enumerate() {
        // θ̂ = ŵ − ρ(ν) is projected at the sample's ν, where ρ may be 1e17 (ν = 1e6, so θ̂ is
        // not representable next to it) or overflow (ν = 1e38, NaN): the check is one calm
        // sample later, when the state must be healthy again whatever the wild one did.
        law.sample(&mut st, &wild, TS);
        let input = calm(n);
        let tau = law.sample(&mut st, &input, TS);
        let est = law.estimates(&st, &input);
        assert!(st.is_finite() && tau.iter().all(|x| x.is_finite()), "after {wild:?}: {st:?}");
        assert!(in_boxes(&b, &est.w1, &est.w2, &est.w3) && b.nu_hat.contains(&st.nu_hat), "after {wild:?}: {est:?}");
    }
}

#[test]
fn a_wild_set_point_or_measurement_leaves_the_asmc_gain_below_its_bound() {
    let law = flying().asmc;
    let hi = law.bounds.unwrap().gain_max;
    let mut st = law.initial_state(&calm(0));
    for (n, wild) in wild_inputs().into_iter().enumerate() {
        for input in [wild, calm(n)] {
            law.sample(&mut st, &input, TS);
            assert!(st.gain.iter().zip(hi.iter()).all(|(k, h)| k.is_finite() && *k >= 0.0 && k <= h), "{:?}", st.gain);
        }
    }
    // Huang's monotone law without the bound winds up under the same input.
    let free = Asmc { bounds: None, law: autopilot::control::rate::AsmcLaw::Huang, ..law };
    let mut st = free.initial_state(&calm(0));
    free.sample(&mut st, &wild_inputs()[3], TS);
    assert!(st.gain.amax() > 100.0 * hi.amax(), "{:?}", st.gain);
}

#[test]
fn on_an_axis_the_actuators_cut_the_estimates_hold() {
    let c = flying();
    let input = RateInput { rates: V3::new(0.5, -0.4, 1.0), command: V3::new(0.0, 0.3, 3.0) };
    let cut = Saturation([0, 0, 1]);
    let laws: [&dyn RateLaw; 3] = [&c.ecaa, &c.new_scheme, &c.asmc];
    for law in laws {
        let mut st0 = law.initial_state(&input);
        st0.nu_hat -= V3::repeat(0.2); // ν̃ ≠ 0, so ECAA adapts
        st0.gain = V3::repeat(0.5);
        let (mut free, mut held) = (st0, st0);
        let tau_free = law.sample_limited(&mut free, &input, TS, &Saturation::NONE);
        let tau_held = law.sample_limited(&mut held, &input, TS, &cut);
        assert_eq!(tau_free, tau_held, "this sample's torque does not depend on the saturation");
        let mut plain = st0;
        law.sample(&mut plain, &input, TS);
        assert_eq!(free, plain, "NONE is sample()");
        let r = |s: &RateState| (s.w1.z, s.w2.z, s.w3.z, s.gain.z);
        let pq = |s: &RateState| (s.w1.xy(), s.w2.xy(), s.w3.xy(), s.gain.xy());
        assert_eq!(r(&held), r(&st0), "r held");
        assert_ne!(r(&free), r(&st0), "r adapts when delivered");
        assert_eq!(pq(&held), pq(&free), "p and q adapt as usual");
        assert_eq!(held.nu_hat, free.nu_hat, "the reference model runs on");
    }
}

#[test]
fn the_continuous_projection_stops_only_the_outward_rates_at_a_face() {
    let law = flying().ecaa;
    let b = law.bounds.unwrap();
    let input = RateInput { rates: V3::new(0.5, -0.4, 1.0), command: V3::new(0.0, 0.3, 0.0) };
    let free = Ecaa { bounds: None, ..law };
    let mut st = law.initial_state(&input);
    st.nu_hat = V3::new(0.2, -0.1, 0.5);
    // ŵ3 on r at its ceiling, pushed up by (27) (ν̃ s > 0 there): the projection stops it.
    st.w3.z = b.w3.hi.z;
    let (_, d_free) = free.evaluate(&st, &input);
    let (_, d) = law.evaluate(&st, &input);
    assert!(d_free.w3.z > 0.0, "{}", d_free.w3.z);
    assert_eq!(d.w3.z, 0.0);
    assert_eq!((d.w3.x, d.w3.y, d.w1, d.w2, d.nu_hat), (d_free.w3.x, d_free.w3.y, d_free.w1, d_free.w2, d_free.nu_hat));
}
