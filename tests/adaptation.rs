//! Closed-loop flights that tell an adaptive rate law from a fixed-gain one. ECAA and the new
//! scheme with their adaptation gains at zero (Γ = 0, Λ = 0) are the same fixed law,
//! τ = −I_guess (K1 e + K2 χ); the adaptive laws must track better than it, and their
//! disturbance estimate must approach the true value.
//!
//! The plant: the paper's scenario 1 with a constant disturbance l = (0.5, −1, 0.3) rad/s²
//! (w2 constant, σ = 0) and the Table-1 inertia throughout (no switch), so that the parameters
//! the laws estimate are constant. Rate errors are RMS |ν2 − ν2d| on [3, 7] s, after the
//! initial transient of IC1. Each flight is 7 s at dt = 1e-5.

use autopilot::control::V3;
use autopilot::experiment::{paper_run, simulate, Mode, RunSpec, Variant};

/// The constant disturbance, rad/s².
const L: [f64; 3] = [0.5, -1.0, 0.3];

/// Start of the window of the rate RMS, s.
const LATE: f64 = 3.0;

/// Scenario 1 with w2 ≡ L and no inertia switch.
fn constant_parameters(variant: Variant) -> RunSpec {
    let mut spec = paper_run(1, 0, variant, Mode::Continuous { dt: 1e-5 });
    spec.scenario.inertia_schedule.clear();
    // A sine of zero frequency at phase π/2: w2(t) = amplitude.
    spec.scenario.disturbance.frequency = 0.0;
    spec.scenario.disturbance.phase = [std::f64::consts::FRAC_PI_2; 3];
    spec.scenario.disturbance.amplitude = L;
    spec
}

/// Adaptation off: Γ = 0 (ECAA) and Λ = 0 (new scheme; ρ ≡ 0 and ŵ̇ = 0).
fn fixed_gain(mut spec: RunSpec) -> RunSpec {
    let c = &mut spec.control;
    (c.ecaa.gamma1, c.ecaa.gamma2, c.ecaa.gamma3) = (V3::zeros(), V3::zeros(), V3::zeros());
    let n = &mut c.new_scheme;
    (n.lambda1, n.lambda2, n.lambda3) = (V3::zeros(), V3::zeros(), V3::zeros());
    spec
}

/// RMS rate error on [LATE, 7] and the last θ̂2 (the estimate of l).
fn fly(spec: &RunSpec) -> (f64, V3) {
    let r = simulate(spec);
    assert!(r.divergence.is_none(), "{}: {:?}", spec.label, r.divergence);
    let (mut sum, mut n) = (0.0, 0.0);
    for s in r.series.samples.iter().filter(|s| s.t >= LATE) {
        sum += (s.rates - s.rates_d).norm_squared();
        n += 1.0;
    }
    let last = r.series.samples.last().unwrap();
    assert!((last.true_w2 - V3::from(L)).norm() < 1e-12, "the disturbance is constant");
    ((sum / n).sqrt(), last.est_w2)
}

/// With the paper's gains (45)/(46) the adaptation is slow (ŵ2 of ECAA has the time constant
/// K1/Γ2 ≈ 100 s), yet it must already beat the fixed law. Observed RMS rate errors: fixed
/// 1.024e-3 rad/s, ECAA 5.52e-4 (0.54×), new scheme 8.48e-4 (0.83×); bounds 0.7× and 0.9×.
#[test]
fn with_the_paper_gains_adaptation_beats_the_fixed_law() {
    let (fixed, _) = fly(&fixed_gain(constant_parameters(Variant::Ecaa)));
    let (ecaa, _) = fly(&constant_parameters(Variant::Ecaa));
    let (new, _) = fly(&constant_parameters(Variant::New));
    println!(
        "rms rate error on [{LATE}, 7] s: fixed {fixed:.4e}, ecaa {ecaa:.4e} ({:.3}×), new {new:.4e} ({:.3}×)",
        ecaa / fixed,
        new / fixed
    );
    assert!(ecaa < 0.7 * fixed, "ECAA {ecaa:e} vs fixed {fixed:e}");
    assert!(new < 0.9 * fixed, "new scheme {new:e} vs fixed {fixed:e}");
}

/// With a faster disturbance adaptation (ECAA Γ2 = 1e4: K1/Γ2 ≈ 0.1 s; new scheme Λ2 = 20) the
/// laws learn l and the rate error collapses. Observed: ECAA θ̂2 = (0.487, −0.937, 0.299)
/// against l = (0.5, −1, 0.3), at most 6.3 % off (bound 15 %); RMS rate error 8.3e-6 rad/s
/// for both laws against the fixed law's 1.02e-3 (bound: 30× better). The new scheme's θ̂2 =
/// ŵ2 + Λ2 ν2 carries the static term Λ2 ν2, which with Λ2 = 20 dominates on q (θ̂2_q = −1.89),
/// so only its tracking is checked.
#[test]
fn a_fast_disturbance_adaptation_learns_l_and_removes_the_rate_error() {
    let (fixed, _) = fly(&fixed_gain(constant_parameters(Variant::Ecaa)));
    let mut ecaa = constant_parameters(Variant::Ecaa);
    ecaa.control.ecaa.gamma2 = V3::repeat(1e4);
    let (ecaa_rms, ecaa_l) = fly(&ecaa);
    let mut new = constant_parameters(Variant::New);
    new.control.new_scheme.lambda2 = V3::repeat(20.0);
    let (new_rms, _) = fly(&new);
    let worst = (0..3).map(|i| ((ecaa_l[i] - L[i]) / L[i]).abs()).fold(0.0, f64::max);
    println!(
        "fixed {fixed:.4e}, ecaa {ecaa_rms:.4e}, new {new_rms:.4e} rad/s; ecaa θ̂2 {:?} ({:.1} % off)",
        ecaa_l.as_slice(),
        100.0 * worst
    );
    assert!(worst < 0.15, "ECAA θ̂2 {ecaa_l:?} vs l {L:?}");
    assert!(ecaa_rms < fixed / 30.0, "ECAA {ecaa_rms:e} vs fixed {fixed:e}");
    assert!(new_rms < fixed / 30.0, "new scheme {new_rms:e} vs fixed {fixed:e}");
}
