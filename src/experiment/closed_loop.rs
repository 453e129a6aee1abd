//! One closed-loop run: plant (sitl library) + cascade, continuous or sampled.

use super::metrics::{Effort, EffortSums, Fitness, FitnessAccumulator};
use super::series::{Sample, TimeSeries};
use super::setup::{Mode, RunSpec, Start};
use crate::control::frames::Attitude;
use crate::control::mixer::Mixer;
use crate::control::thrust::thrust_and_attitude;
use crate::control::{Cascade, CascadeOutput, CascadeState, Measurement, V3};
use serde::Serialize;
use plant::integrator::{rk4_step_from, OdeState};
use plant::kinematics::EulerTrig;
use plant::rotors::ActuatorModel;
use plant::{ActuatorInput, Plant, PlantState};
use std::time::Instant;

/// A run stopped because the state left any sensible range.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Divergence {
    /// Simulated time, s.
    pub time: f64,
    pub controller: String,
    /// Human-readable: which condition failed and the state at that time.
    pub message: String,
}

/// Everything a run produced.
#[derive(Clone, Debug)]
pub struct RunResult {
    pub label: String,
    pub series: TimeSeries,
    /// Fitness of eq (47) on the window (mean of the state).
    pub fitness: Fitness,
    /// NRMSE fit normalized with the mean of the desired signal.
    pub fitness_desired_mean: Fitness,
    /// Effort candidates on [0, T] and on the fitness window.
    pub effort_full: Effort,
    pub effort_window: Effort,
    pub divergence: Option<Divergence>,
    /// Integration steps taken (plant steps).
    pub steps: u64,
    /// Wall-clock duration of the run, s.
    pub wall_time: f64,
}

/// Plant + controller + effort accumulators, integrated together in continuous mode.
#[derive(Clone, Copy, Debug)]
struct Joint {
    plant: PlantState,
    control: CascadeState,
    /// ∫τ² dt and ∫|τ| dt, integrated as ODE states (control.md 8.1).
    energy: V3,
    impulse: V3,
}

impl OdeState for Joint {
    #[inline]
    fn axpy(&self, h: f64, d: &Self) -> Self {
        Joint {
            plant: self.plant.axpy(h, &d.plant),
            control: self.control.axpy(h, &d.control),
            energy: self.energy + d.energy * h,
            impulse: self.impulse + d.impulse * h,
        }
    }
}

#[inline]
fn measure(x: &PlantState) -> Measurement {
    Measurement { position: x.position, velocity: x.velocity, euler: x.euler, rates: x.rates }
}

/// How the controller's wrench reaches the plant.
struct Actuation {
    model: ActuatorModel,
    mixer: Mixer,
}

impl Actuation {
    #[inline]
    fn input(&self, out: &CascadeOutput) -> ActuatorInput {
        match self.model {
            ActuatorModel::Ideal => ActuatorInput::Wrench { thrust: out.thrust, torque: out.torque },
            ActuatorModel::Rotors => ActuatorInput::Motors(self.mixer.mix(out.thrust, &out.torque)),
        }
    }
}

/// The initial plant state of a run.
pub fn initial_state(spec: &RunSpec) -> PlantState {
    let r0 = spec.trajectory.at(0.0);
    let mut x = match spec.start {
        Start::Origin => PlantState::default(),
        Start::OnTrajectory => {
            // Trim attitude: the outer loop's η2d for zero tracking error.
            let ta = thrust_and_attitude(
                &spec.control.model,
                spec.control.thrust,
                &r0.acceleration,
                &r0.velocity,
                r0.yaw,
                &Attitude::new(&V3::zeros()),
                &Default::default(),
            );
            PlantState {
                position: r0.position,
                velocity: r0.velocity,
                euler: V3::new(ta.roll, ta.pitch, r0.yaw),
                ..Default::default()
            }
        }
    };
    x.rates = spec.initial_rates;
    let i = &spec.scenario.initial;
    if let Some(v) = i.position {
        x.position = V3::from(v);
    }
    if let Some(v) = i.velocity {
        x.velocity = V3::from(v);
    }
    if let Some(v) = i.attitude {
        x.euler = V3::from(v);
    }
    if let Some(v) = i.rates {
        x.rates = V3::from(v);
    }
    x
}

/// Per-step bookkeeping shared by both modes.
struct Recorder<'a> {
    spec: &'a RunSpec,
    cascade: &'a Cascade,
    series: TimeSeries,
    next_record: u64,
    record_every: u64,
    fitness: FitnessAccumulator,
    sums: EffortSums,
    sums_at_window_start: Option<EffortSums>,
    previous_tau: Option<V3>,
}

impl Recorder<'_> {
    /// Called once per controller period k with the state and output at t_k.
    #[inline]
    fn observe(&mut self, k: u64, t: f64, plant: &Plant, ctrl: &CascadeState, out: &CascadeOutput) {
        let x = plant.state();
        let (t0, t1) = self.spec.fitness_window;
        let eps = 1e-9;
        if t >= t0 - eps && self.sums_at_window_start.is_none() {
            self.sums_at_window_start = Some(self.sums);
        }
        if t >= t0 - eps && t <= t1 + eps {
            self.fitness.add(&x.rates, &out.rate_command);
        }
        self.sums.add_sample(&out.torque, self.previous_tau.as_ref());
        self.previous_tau = Some(out.torque);
        if k == self.next_record {
            self.next_record += self.record_every;
            let r = self.spec.trajectory.at(t);
            let est = self.cascade.estimates(ctrl, &x.rates, &out.rate_command);
            self.series.samples.push(Sample {
                t,
                position: x.position,
                position_d: r.position,
                euler: x.euler,
                euler_d: out.attitude_command,
                rates: x.rates,
                rates_d: out.rate_command,
                torque: out.torque,
                thrust: out.thrust,
                est_w1: est.w1,
                est_w2: est.w2,
                est_w3: est.w3,
                true_w1: plant.weights().w1,
                true_w2: plant.disturbance(t),
                true_inertia: plant.inertia(),
            });
        }
    }
}

/// Why a state is unacceptable, if it is.
fn check(x: &PlantState, c: &CascadeState) -> Option<String> {
    if !x.is_finite() || !c.rate.is_finite() {
        return Some("non-finite state".into());
    }
    if x.rates.amax() > 1e3 {
        return Some(format!("|nu| = {:.3e} > 1e3 rad/s", x.rates.amax()));
    }
    None
}

/// Runs one closed loop.
pub fn simulate(spec: &RunSpec) -> RunResult {
    let started = Instant::now();
    let cascade = Cascade::new(spec.control.clone());
    let x0 = initial_state(spec);
    let period = spec.mode.period();
    let plant_dt = match spec.mode {
        Mode::Continuous { dt } => dt,
        Mode::Sampled { ts, substeps } => ts / substeps.max(1) as f64,
    };
    let act = Actuation {
        model: spec.scenario.actuator.model,
        mixer: Mixer {
            arm_length: spec.scenario.actuator.rotors.arm_length,
            max_thrust: spec.scenario.actuator.rotors.max_thrust,
            yaw_moment_ratio: spec.scenario.actuator.rotors.yaw_moment_ratio,
        },
    };
    let mut ctrl = cascade.initial_state(&spec.trajectory.at(0.0), &measure(&x0));
    let mut x_start = x0;
    if act.model == ActuatorModel::Rotors {
        // Rotors already at the thrusts the first command asks for (no spin-up transient).
        let (out, _) = cascade.evaluate(&spec.trajectory.at(0.0), &measure(&x0), &ctrl);
        if let ActuatorInput::Motors(c) = act.input(&out) {
            x_start.rotor_thrust = spec.scenario.actuator.rotors.thrust_setpoint(&c);
        }
    }
    let mut plant = Plant::new(&spec.scenario, x_start, plant_dt);
    let n = (spec.duration / period).round() as u64;
    let mut rec = Recorder {
        spec,
        cascade: &cascade,
        series: TimeSeries { label: spec.label.clone(), samples: Vec::new() },
        next_record: 0,
        record_every: ((spec.record_interval / period).round() as u64).max(1),
        fitness: FitnessAccumulator::default(),
        sums: EffortSums::default(),
        sums_at_window_start: None,
        previous_tau: None,
    };
    let mut divergence = None;
    let controller = spec.control.rate_kind.name().to_string();
    let mut energy = V3::zeros();
    let mut impulse = V3::zeros();
    // The reference at the last stage time: RK4's two midpoint stages share t + dt/2.
    let last_reference = std::cell::Cell::new((f64::NAN, spec.trajectory.at(0.0)));
    let reference_at = |t: f64| {
        let (tc, r) = last_reference.get();
        if tc == t {
            return r;
        }
        let r = spec.trajectory.at(t);
        last_reference.set((t, r));
        r
    };
    // d/dt of the joint state, sharing the attitude trigonometry between plant and controller.
    let joint_rhs = |p: &Plant, t: f64, j: &Joint| -> (CascadeOutput, Joint) {
        let trig = EulerTrig::new(&j.plant.euler);
        let att = Attitude {
            s_phi: trig.s_phi,
            c_phi: trig.c_phi,
            s_theta: trig.s_theta,
            c_theta: trig.c_theta,
            s_psi: trig.s_psi,
            c_psi: trig.c_psi,
        };
        let (o, dc) = cascade.evaluate_with_attitude(&reference_at(t), &measure(&j.plant), &att, &j.control);
        let d = Joint {
            plant: p.rhs_with_trig(t, &j.plant, &trig, &act.input(&o)),
            control: dc,
            energy: o.torque.component_mul(&o.torque),
            impulse: o.torque.abs(),
        };
        (o, d)
    };
    for k in 0..=n {
        let t = k as f64 * period;
        let mut k1 = None;
        let out = match spec.mode {
            Mode::Continuous { .. } => {
                let j = Joint { plant: *plant.state(), control: ctrl, energy, impulse };
                let (out, d) = joint_rhs(&plant, t, &j);
                k1 = Some(d);
                out
            }
            Mode::Sampled { .. } => {
                let mut next = ctrl;
                let out = cascade.sample(&spec.trajectory.at(t), &measure(plant.state()), &mut next, period);
                if k < n {
                    ctrl = next;
                }
                out
            }
        };
        rec.sums.integral_sq = energy;
        rec.sums.integral_abs = impulse;
        rec.observe(k, t, &plant, &ctrl, &out);
        if k == n {
            break;
        }
        match spec.mode {
            Mode::Continuous { dt } => {
                let j0 = Joint { plant: *plant.state(), control: ctrl, energy, impulse };
                let k1 = k1.expect("continuous mode evaluates k1 above");
                let j1 = rk4_step_from(&j0, t, dt, &k1, |t, j| joint_rhs(&plant, t, j).1);
                ctrl = j1.control;
                energy = j1.energy;
                impulse = j1.impulse;
                plant.commit(j1.plant);
            }
            Mode::Sampled { substeps, .. } => {
                let input = act.input(&out);
                for _ in 0..substeps.max(1) {
                    plant.step(&input);
                }
                energy += out.torque.component_mul(&out.torque) * period;
                impulse += out.torque.abs() * period;
            }
        }
        if let Some(why) = check(plant.state(), &ctrl) {
            let x = plant.state();
            let t = plant.time();
            divergence = Some(Divergence {
                time: t,
                controller: controller.clone(),
                message: format!(
                    "{}: {} diverged at t = {t:.6} s ({why}); position {:?}, euler {:?}, rates {:?}",
                    spec.label,
                    controller,
                    x.position.as_slice(),
                    x.euler.as_slice(),
                    x.rates.as_slice()
                ),
            });
            break;
        }
    }
    let window_start = rec.sums_at_window_start.unwrap_or(rec.sums);
    RunResult {
        label: spec.label.clone(),
        fitness: rec.fitness.paper(),
        fitness_desired_mean: rec.fitness.desired_mean(),
        effort_full: rec.sums.since(&EffortSums::default()),
        effort_window: rec.sums.since(&window_start),
        divergence,
        steps: plant.step_index(),
        wall_time: started.elapsed().as_secs_f64(),
        series: rec.series,
    }
}
