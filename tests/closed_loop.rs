//! Closed-loop flights of the paper's study: every controller tracks the reference in both
//! scenarios within 2.5× of its observed errors, and the same configuration gives
//! bit-identical output twice.

use autopilot::experiment::{paper_run, simulate, Mode, Variant};

/// Worst position error after the initial transient and RMS rate error on the fitness window.
fn tracking(variant: Variant, scenario: u8) -> (f64, f64) {
    let spec = paper_run(scenario, 0, variant, Mode::Continuous { dt: 1e-5 });
    let r = simulate(&spec);
    assert!(r.divergence.is_none(), "{:?}", r.divergence);
    let mut worst_pos: f64 = 0.0;
    let (mut sum, mut n) = (0.0, 0.0);
    for s in &r.series.samples {
        if s.t >= 1.0 {
            worst_pos = worst_pos.max((s.position - s.position_d).norm());
        }
        if s.t >= 0.1 {
            sum += (s.rates - s.rates_d).norm_squared();
            n += 1.0;
        }
    }
    assert!((r.series.samples.last().unwrap().t - 7.0).abs() < 1e-9, "the run covers 7 s");
    (worst_pos, (sum / n).sqrt())
}

/// Bounds per controller and scenario, about 2.5× the observed values (max |position error| on
/// [1, 7] s, m; RMS |ν2 − ν2d| on [0.1, 7] s, rad/s), so that a law that tracks markedly worse
/// than it does now fails, not only one that diverges. Observed (dt = 1e-5, IC1):
///
/// | controller | s1 position | s1 rate  | s2 position | s2 rate  |
/// |------------|-------------|----------|-------------|----------|
/// | ecaa       | 1.717e-5    | 2.933e-4 | 3.874e-5    | 5.298e-4 |
/// | new        | 3.695e-5    | 5.572e-4 | 9.942e-5    | 1.098e-3 |
/// | new-exact  | 2.125e-5    | 3.362e-4 | 5.730e-5    | 6.695e-4 |
/// | asmc       | 1.825e-5    | 1.057e-4 | 3.714e-5    | 1.630e-4 |
/// | pid        | 4.138e-6    | 1.365e-4 | 6.772e-6    | 1.846e-4 |
///
/// The PID (integral action, no adaptation) tracks best here: these bounds do not tell adaptive
/// from fixed-gain laws; `tests/adaptation.rs` does.
fn bounds(variant: Variant, scenario: u8) -> (f64, f64) {
    match (variant, scenario) {
        (Variant::Ecaa, 1) => (4e-5, 7e-4),
        (Variant::New, 1) => (9e-5, 1.4e-3),
        (Variant::NewExact, 1) => (5e-5, 8e-4),
        (Variant::Asmc, 1) => (4.5e-5, 2.5e-4),
        (Variant::Pid, 1) => (1e-5, 3.4e-4),
        (Variant::Ecaa, _) => (1e-4, 1.3e-3),
        (Variant::New, _) => (2.5e-4, 2.7e-3),
        (Variant::NewExact, _) => (1.4e-4, 1.7e-3),
        (Variant::Asmc, _) => (9e-5, 4e-4),
        (Variant::Pid, _) => (1.7e-5, 4.6e-4),
    }
}

fn every_controller_tracks(scenario: u8) {
    for v in Variant::ALL {
        let (pos, rate) = tracking(v, scenario);
        let (pos_bound, rate_bound) = bounds(v, scenario);
        println!(
            "scenario {scenario} {}: max |position error| {pos:.3e} m (bound {pos_bound:.1e}), rms rate error {rate:.3e} rad/s (bound {rate_bound:.1e})",
            v.name()
        );
        assert!(pos < pos_bound && rate < rate_bound, "{}: {pos} m, {rate} rad/s", v.name());
    }
}

#[test]
fn every_controller_tracks_in_scenario_1() {
    every_controller_tracks(1);
}

#[test]
fn every_controller_tracks_in_scenario_2() {
    every_controller_tracks(2);
}

#[test]
fn the_same_configuration_gives_bit_identical_output() {
    let spec = paper_run(1, 2, Variant::New, Mode::Sampled { ts: 1e-4, substeps: 10 });
    let (a, b) = (simulate(&spec), simulate(&spec));
    let (mut ca, mut cb) = (Vec::new(), Vec::new());
    a.series.write_csv(&mut ca).unwrap();
    b.series.write_csv(&mut cb).unwrap();
    assert!(ca == cb, "CSV differs between two identical runs");
    assert_eq!(a.fitness, b.fitness);
    assert_eq!(a.effort_full, b.effort_full);
}

#[test]
fn a_diverging_run_stops_and_names_time_controller_and_state() {
    // ECAA with the scenario-2 gains diverges when sampled at Ts = 1e-4 s. Forward Euler on
    // ECAA's lightly damped (ν̃, ŵ3) adaptation mode, ω = |s|√(Γ3 w3), is stable only for a small
    // Ts: with the scenario-1 gains it already diverges at Ts = 2e-4 s.
    let spec = paper_run(2, 0, Variant::Ecaa, Mode::Sampled { ts: 1e-4, substeps: 10 });
    let r = simulate(&spec);
    let d = r.divergence.expect("this configuration diverges");
    assert!(d.time > 0.0 && d.time < 0.1, "{}", d.time);
    assert_eq!(d.controller, "ecaa");
    assert!(d.message.contains("diverged at t =") && d.message.contains("rates"), "{}", d.message);
    assert!(r.steps < 7_000_000 / 100, "the run stopped early");
}
