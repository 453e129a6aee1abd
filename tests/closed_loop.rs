//! Closed-loop flights of the paper's study: every controller tracks the reference in both
//! scenarios, and the same configuration gives bit-identical output twice.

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

/// Bounds: the outer loop is an exact feedback linearization started on the trajectory, so the
/// position error stays at the level the attitude loop lets through (well under a millimetre); the rate
/// loops with K1 ≈ 10³ rad/s hold |ν − ν2d| near |w2|/K1 ≈ 5e-4 rad/s, plus the transient of
/// ν2(0) = IC1 and the inertia switch at 4 s.
const POSITION_BOUND: f64 = 1e-3; // m
const RATE_RMS_BOUND: f64 = 3e-3; // rad/s

#[test]
fn every_controller_tracks_in_scenario_1() {
    for v in Variant::ALL {
        let (pos, rate) = tracking(v, 1);
        println!("scenario 1 {}: max |position error| {pos:.3e} m, rms rate error {rate:.3e} rad/s", v.name());
        assert!(pos < POSITION_BOUND && rate < RATE_RMS_BOUND, "{}: {pos} m, {rate} rad/s", v.name());
    }
}

#[test]
fn every_controller_tracks_in_scenario_2() {
    for v in Variant::ALL {
        let (pos, rate) = tracking(v, 2);
        println!("scenario 2 {}: max |position error| {pos:.3e} m, rms rate error {rate:.3e} rad/s", v.name());
        assert!(pos < POSITION_BOUND && rate < RATE_RMS_BOUND, "{}: {pos} m, {rate} rad/s", v.name());
    }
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
