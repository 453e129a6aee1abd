//! Closed-loop RK4 steps per second: plant (eqs 1-4) + the full cascade with each rate law, in
//! continuous mode (controller inside every RK4 stage, dt = 1e-5 s), as `autopilot repro` runs
//! them. Criterion reports the throughput in elements (= RK4 steps) per second.
//!
//! `cargo bench --bench closed_loop`

use autopilot::experiment::{paper_run, simulate, Mode, Variant};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use plant::{ActuatorInput, Plant, PlantState, Scenario};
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

criterion_group!(benches, closed_loop);
criterion_main!(benches);
