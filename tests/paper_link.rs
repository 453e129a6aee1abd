//! The paper's scenario flown through the two processes (sampled mode, Ts = 1e-4 s, wrench
//! actuator) matches the in-process sampled run with the same Ts.
//!
//! Documented tolerance: the link carries the state as f32 (ODOMETRY) and the torque as f32
//! (HIL_ACTUATOR_CONTROLS), a relative rounding of ~6e-8 per step, so the runs agree to
//! rounding, not bit for bit: fitness within 0.05 percentage points, rates within 1e-3 rad/s.

mod common;

use autopilot::experiment::closed_loop::initial_state;
use autopilot::experiment::metrics::FitnessAccumulator;
use autopilot::experiment::{paper_run, simulate, Mode, Variant};
use common::{read_csv, repo, run_sim_in, scratch};
use std::time::Duration;

fn scenario_toml(x0: &plant::PlantState) -> String {
    let v = |a: &nalgebra::Vector3<f64>| format!("[{:?}, {:?}, {:?}]", a.x, a.y, a.z);
    format!(
        "name = \"paper scenario 1 through the link\"\ndt = 1e-5\nground = false\n\
         [initial]\nposition = {}\nvelocity = {}\nattitude = {}\nrates = {}\n\
         [actuator]\nmodel = \"ideal\"\n[sensors]\nnoise = false\n",
        v(&x0.position),
        v(&x0.velocity),
        v(&x0.euler),
        v(&x0.rates)
    )
}

#[test]
fn paper_scenario_1_through_the_link_matches_the_in_process_sampled_run() {
    let dir = scratch("paper-link");
    let spec = paper_run(1, 0, Variant::Ecaa, Mode::Sampled { ts: 1e-4, substeps: 10 });
    let reference = simulate(&spec);
    assert!(reference.divergence.is_none());
    let scenario = dir.join("scenario.toml");
    std::fs::write(&scenario, scenario_toml(&initial_state(&spec))).unwrap();
    let plan = dir.join("plan.toml");
    std::fs::write(&plan, "[[step]]\ntime = 0.0\naction = \"arm\"\n[[step]]\ntime = 0.0\naction = \"helix\"\n")
        .unwrap();
    let log = dir.join("autopilot.csv");
    let params = repo().join("params/paper_eq45_ecaa_scenario1.params");
    run_sim_in(
        &dir,
        Duration::from_secs(300),
        &[
            "--instance",
            "6",
            "--speed",
            "max",
            "--max-time",
            "7",
            "--scenario",
            scenario.to_str().unwrap(),
            "--params",
            params.to_str().unwrap(),
            "--plan",
            plan.to_str().unwrap(),
            "--log",
            log.to_str().unwrap(),
        ],
    );
    // Autopilot log: t, x, y, z, vx, vy, vz, phi, theta, psi, p, q, r, thrust, tau(3), nu_d(3).
    let rows = read_csv(&log);
    assert!(rows.len() >= 69_000, "{} steps logged", rows.len());
    let mut fit = FitnessAccumulator::default();
    let mut worst_rate: f64 = 0.0;
    for r in &rows {
        let t = r[0];
        let rates = nalgebra::Vector3::new(r[10], r[11], r[12]);
        if (0.1 - 1e-9..=7.0 + 1e-9).contains(&t) {
            fit.add(&rates, &nalgebra::Vector3::new(r[17], r[18], r[19]));
        }
        // Compare with the in-process series where it has a sample (every 1 ms).
        let k = (t / 1e-3).round();
        if (t - k * 1e-3).abs() < 1e-9 {
            if let Some(s) = reference.series.samples.get(k as usize) {
                worst_rate = worst_rate.max((s.rates - rates).amax());
            }
        }
    }
    let (a, b) = (fit.paper(), reference.fitness);
    println!("link fitness p {:.4} q {:.4} r {:.4}; in-process p {:.4} q {:.4} r {:.4}; worst rate difference {worst_rate:.2e}", a.p, a.q, a.r, b.p, b.q, b.r);
    assert!((a.p - b.p).abs() < 0.05 && (a.q - b.q).abs() < 0.05, "fitness differs: {a:?} vs {b:?}");
    assert!(worst_rate < 1e-3, "rates differ by {worst_rate}");
}
