//! A fixed amount of closed-loop work for instruction-count profiling (the timing benchmark is
//! `cargo bench --bench closed_loop`): one scenario-1 run, IC1, continuous mode, dt = 1e-5 s,
//! for a given simulated time, or the plant alone under a constant wrench for as many steps.
//!
//! ```text
//! cargo build --release --example closed_loop_steps
//! valgrind --tool=callgrind target/release/examples/closed_loop_steps ecaa 0.05
//! valgrind --tool=callgrind target/release/examples/closed_loop_steps plant 0.05
//! ```
//!
//! Instructions per RK4 step: callgrind's total over the printed step count (the set-up is a
//! few hundred thousand instructions, under 1 % of 5000 steps).
//!
//! `closed_loop_steps study DIR` runs `autopilot repro --no-plots --no-csv --out DIR` (the same
//! study code) without building the whole binary, to check a change against its outputs.

use autopilot::experiment::study::{run_study, StudyOptions};
use autopilot::experiment::{paper_run, simulate, Mode, Variant};
use plant::{ActuatorInput, Plant, PlantState, Scenario};

const DT: f64 = 1e-5;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let what = args.get(1).map_or("ecaa", String::as_str);
    if what == "study" {
        let out = args.get(2).expect("output directory").into();
        let opts = StudyOptions { out, plots: false, csv: false, ..Default::default() };
        run_study(&opts).expect("the study");
        return;
    }
    let seconds: f64 = args.get(2).map_or(Ok(0.05), |s| s.parse()).expect("simulated seconds");
    let started = std::time::Instant::now();
    let steps = if what == "plant" {
        let mut p = Plant::new(&Scenario::default(), PlantState::default(), DT);
        let u = ActuatorInput::Wrench { thrust: 23.52, torque: nalgebra::Vector3::new(1e-3, 0.0, 0.0) };
        for _ in 0..(seconds / DT).round() as u64 {
            p.step(&u);
        }
        std::hint::black_box(p.state());
        p.step_index()
    } else {
        let v = Variant::from_name(what).expect("ecaa, new, new-exact, asmc, pid or plant");
        let mut spec = paper_run(1, 0, v, Mode::Continuous { dt: DT });
        spec.duration = seconds;
        spec.record_interval = seconds;
        simulate(&spec).steps
    };
    let wall = started.elapsed().as_secs_f64();
    println!("{what}: {steps} RK4 steps in {wall:.3} s, {:.3} M steps/s", steps as f64 / wall / 1e6);
}
