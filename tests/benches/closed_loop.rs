//! Closed-loop RK4 steps per second: plant (eqs 1-4) + the full cascade with each rate law, in
//! continuous mode (controller inside every RK4 stage, dt = 1e-5 s), as `autopilot repro` runs
//! them. Criterion reports the throughput in elements (= RK4 steps) per second.
//!
//! The `study_s1` group is the study's own unit of work: the 15 continuous scenario-1 runs of
//! `autopilot repro` (ECAA, new, new-exact, ASMC, PID × initial conditions 1-3 of eq 50; 7 s at
//! dt = 1e-5 s, time series recorded at 1 ms as the study does) spread over a two-thread rayon
//! pool (this machine's two cores); its throughput is whole 7-s runs per second.
//!
//! `cargo bench --bench closed_loop` (both groups), `cargo bench --bench closed_loop -- study_s1`

use autopilot::experiment::{paper_run, simulate, Mode, Variant};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use plant::{ActuatorInput, Plant, PlantState, Scenario};
use rayon::iter::{IntoParallelRefIterator, ParallelIterator};
use std::hint::black_box;

const SIM_SECONDS: f64 = 0.2;
const DT: f64 = 1e-5;

fn closed_loop(c: &mut Criterion) {
    let steps = (SIM_SECONDS / DT).round() as u64;
    let mut g = c.benchmark_group("closed_loop_rk4");
    g.throughput(Throughput::Elements(steps));
    g.sample_size(20);
    g.warm_up_time(std::time::Duration::from_secs(1));
    g.measurement_time(std::time::Duration::from_secs(4));
    for v in Variant::ALL {
        let mut spec = paper_run(1, 0, v, Mode::Continuous { dt: DT });
        spec.duration = SIM_SECONDS;
        spec.record_interval = SIM_SECONDS; // record two samples: measure the loop, not the log
        g.bench_function(format!("plant+{}", v.name()), |b| b.iter(|| black_box(simulate(black_box(&spec)).steps)));
    }
    // The plant alone under a constant wrench: the floor of the loop's cost.
    let scenario = Scenario::default();
    g.bench_function("plant_only", |b| {
        b.iter(|| {
            let mut p = Plant::new(&scenario, PlantState::default(), DT);
            let u = ActuatorInput::Wrench { thrust: 23.52, torque: nalgebra::Vector3::new(1e-3, 0.0, 0.0) };
            for _ in 0..steps {
                p.step(&u);
            }
            black_box(*p.state())
        })
    });
    g.finish();
}

/// Threads of the whole-run benchmark: both cores of the machine the figures are recorded on.
const STUDY_THREADS: usize = 2;

fn study_runs(c: &mut Criterion) {
    let specs: Vec<_> =
        (0..3).flat_map(|ic| Variant::ALL.map(|v| paper_run(1, ic, v, Mode::Continuous { dt: DT }))).collect();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(STUDY_THREADS).build().expect("a rayon pool");
    let mut g = c.benchmark_group("study_s1");
    g.throughput(Throughput::Elements(specs.len() as u64));
    g.sample_size(10);
    g.warm_up_time(std::time::Duration::from_secs(1));
    g.measurement_time(std::time::Duration::from_secs(30));
    g.bench_function(format!("{}_runs_7s_{STUDY_THREADS}_threads", specs.len()), |b| {
        b.iter(|| pool.install(|| specs.par_iter().map(|s| simulate(black_box(s)).steps).sum::<u64>()))
    });
    g.finish();
}

criterion_group!(benches, closed_loop, study_runs);
criterion_main!(benches);
