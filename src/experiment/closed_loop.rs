//! One closed-loop run: plant (sitl library) + cascade, continuous or sampled.

use super::metrics::{Effort, EffortSums, Fitness, FitnessAccumulator};
use super::series::{Sample, TimeSeries};
use super::setup::{Mode, RunSpec, Start};
use crate::control::frames::Attitude;
use crate::control::mixer::Mixer;
use crate::control::thrust::{thrust_and_attitude, Heading};
use crate::control::{Cascade, CascadeOutput, CascadeState, Measurement, Reference, V3};
use plant::integrator::{rk4_step_from_into, OdeState};
use plant::kinematics::EulerTrig;
use plant::rotors::ActuatorModel;
use plant::{ActuatorInput, Plant, PlantState};
use serde::Serialize;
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
#[derive(Clone, Copy, Debug, Default)]
struct Joint {
    plant: PlantState,
    control: CascadeState,
    /// ∫τ² dt and ∫|τ| dt, integrated as ODE states by the same RK4 step as the plant, so the
    /// effort does not depend on how often τ is sampled.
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
                &Heading::new(r0.yaw),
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

/// What an RK4 stage needs that depends only on its time t.
#[derive(Clone, Copy, Debug)]
struct StageInputs {
    t: f64,
    reference: Reference,
    /// The trigonometry of ψd (`reference.yaw`).
    heading: Heading,
    /// The disturbance w2(t) of eq (4).
    w2: V3,
}

/// The fixed parts of one run: what it flies and how the wrench reaches the plant.
struct ClosedLoop<'a> {
    spec: &'a RunSpec,
    cascade: &'a Cascade,
    act: Actuation,
}

/// What changes from one controller period to the next.
struct LoopState {
    plant: Plant,
    ctrl: CascadeState,
    /// ∫τ² dt and ∫|τ| dt so far.
    energy: V3,
    impulse: V3,
    /// The inputs at the last stage time: RK4's two midpoint stages share t + dt/2 (and a step's
    /// last stage often the next step's first), so each is evaluated once for both; the heading
    /// is kept while ψd does not change.
    stage: StageInputs,
    /// Continuous mode: the joint derivative at t_k, RK4's first stage, evaluated with the
    /// output there.
    k1: Joint,
}

impl<'a> ClosedLoop<'a> {
    fn new(spec: &'a RunSpec, cascade: &'a Cascade) -> Self {
        let act = Actuation {
            model: spec.scenario.actuator.model,
            mixer: Mixer {
                arm_length: spec.scenario.actuator.rotors.arm_length,
                max_thrust: spec.scenario.actuator.rotors.max_thrust,
                yaw_moment_ratio: spec.scenario.actuator.rotors.yaw_moment_ratio,
                thrust_model_factor: spec.scenario.actuator.rotors.thrust_model_factor,
            },
        };
        Self { spec, cascade, act }
    }

    /// Plant and controller at t = 0.
    fn start(&self) -> LoopState {
        let spec = self.spec;
        let x0 = initial_state(spec);
        let plant_dt = match spec.mode {
            Mode::Continuous { dt } => dt,
            Mode::Sampled { ts, substeps } => ts / substeps.max(1) as f64,
        };
        let ctrl = self.cascade.initial_state(&spec.trajectory.at(0.0), &measure(&x0));
        let mut x_start = x0;
        if self.act.model == ActuatorModel::Rotors {
            // Rotors already at the thrusts the first command asks for (no spin-up transient).
            let (out, _) = self.cascade.evaluate(&spec.trajectory.at(0.0), &measure(&x0), &ctrl);
            if let ActuatorInput::Motors(c) = self.act.input(&out) {
                x_start.rotor_thrust = spec.scenario.actuator.rotors.thrust_setpoint(&c);
            }
        }
        let reference = spec.trajectory.at(0.0);
        LoopState {
            plant: Plant::new(&spec.scenario, x_start, plant_dt),
            ctrl,
            energy: V3::zeros(),
            impulse: V3::zeros(),
            stage: StageInputs { t: f64::NAN, reference, heading: Heading::new(reference.yaw), w2: V3::zeros() },
            k1: Joint::default(),
        }
    }

    /// `stage` brought to stage time `t` (kept when `t` repeats).
    #[inline]
    fn update_stage(&self, stage: &mut StageInputs, p: &Plant, t: f64) {
        if stage.t == t {
            return;
        }
        stage.t = t;
        stage.reference = self.spec.trajectory.at(t);
        stage.heading = stage.heading.reuse_or_new(stage.reference.yaw);
        stage.w2 = p.disturbance(t);
    }

    /// d/dt of the joint state at stage time `t` into `d`, sharing the attitude trigonometry
    /// between plant and controller; returns the controller output there.
    #[inline]
    fn joint_rhs(&self, p: &Plant, stage: &mut StageInputs, t: f64, j: &Joint, d: &mut Joint) -> CascadeOutput {
        let trig = EulerTrig::new(&j.plant.euler);
        let att = Attitude {
            s_phi: trig.s_phi,
            c_phi: trig.c_phi,
            s_theta: trig.s_theta,
            c_theta: trig.c_theta,
            s_psi: trig.s_psi,
            c_psi: trig.c_psi,
        };
        self.update_stage(stage, p, t);
        let m = measure(&j.plant);
        let o = self.cascade.evaluate_into(&stage.reference, &stage.heading, &m, &att, &j.control, &mut d.control);
        d.plant = p.rhs_with_trig(&j.plant, &trig, &stage.w2, &self.act.input(&o));
        d.energy = o.torque.component_mul(&o.torque);
        d.impulse = o.torque.abs();
        o
    }

    /// The controller output at t_k. Continuous mode also evaluates the joint derivative there
    /// into `s.k1` (the first RK4 stage of the coming step); sampled mode advances the controller
    /// state unless this is the last sample (`more` false).
    #[inline]
    fn output(&self, s: &mut LoopState, t: f64, more: bool) -> CascadeOutput {
        match self.spec.mode {
            Mode::Continuous { .. } => {
                let j = Joint { plant: *s.plant.state(), control: s.ctrl, energy: s.energy, impulse: s.impulse };
                self.joint_rhs(&s.plant, &mut s.stage, t, &j, &mut s.k1)
            }
            Mode::Sampled { .. } => {
                let mut next = s.ctrl;
                let out = self.cascade.sample(
                    &self.spec.trajectory.at(t),
                    &measure(s.plant.state()),
                    &mut next,
                    self.spec.mode.period(),
                );
                if more {
                    s.ctrl = next;
                }
                out
            }
        }
    }

    /// Advances plant, controller and effort integrals from t_k to t_{k+1}.
    #[inline]
    fn advance(&self, s: &mut LoopState, t: f64, out: &CascadeOutput) {
        match self.spec.mode {
            Mode::Continuous { dt } => {
                let j0 = Joint { plant: *s.plant.state(), control: s.ctrl, energy: s.energy, impulse: s.impulse };
                let j1 = rk4_step_from_into(&j0, t, dt, &s.k1, |t, j, d| {
                    self.joint_rhs(&s.plant, &mut s.stage, t, j, d);
                });
                s.ctrl = j1.control;
                s.energy = j1.energy;
                s.impulse = j1.impulse;
                s.plant.commit(j1.plant);
            }
            Mode::Sampled { substeps, ts } => {
                let input = self.act.input(out);
                for _ in 0..substeps.max(1) {
                    s.plant.step(&input);
                }
                s.energy += out.torque.component_mul(&out.torque) * ts;
                s.impulse += out.torque.abs() * ts;
            }
        }
    }
}

impl<'a> Recorder<'a> {
    fn new(spec: &'a RunSpec, cascade: &'a Cascade) -> Self {
        Recorder {
            spec,
            cascade,
            series: TimeSeries { label: spec.label.clone(), samples: Vec::new() },
            next_record: 0,
            record_every: ((spec.record_interval / spec.mode.period()).round() as u64).max(1),
            fitness: FitnessAccumulator::default(),
            sums: EffortSums::default(),
            sums_at_window_start: None,
            previous_tau: None,
        }
    }
}

/// The divergence report for a state that failed [`check`] with reason `why`.
fn divergence(spec: &RunSpec, plant: &Plant, why: &str) -> Divergence {
    let controller = spec.control.rate_kind.name().to_string();
    let x = plant.state();
    let t = plant.time();
    Divergence {
        time: t,
        message: format!(
            "{}: {} diverged at t = {t:.6} s ({why}); position {:?}, euler {:?}, rates {:?}",
            spec.label,
            controller,
            x.position.as_slice(),
            x.euler.as_slice(),
            x.rates.as_slice()
        ),
        controller,
    }
}

/// Runs one closed loop.
pub fn simulate(spec: &RunSpec) -> RunResult {
    let started = Instant::now();
    let cascade = Cascade::new(spec.control.clone());
    let closed = ClosedLoop::new(spec, &cascade);
    let mut s = closed.start();
    let period = spec.mode.period();
    let n = (spec.duration / period).round() as u64;
    let mut rec = Recorder::new(spec, &cascade);
    let mut diverged = None;
    for k in 0..=n {
        let t = k as f64 * period;
        let out = closed.output(&mut s, t, k < n);
        rec.sums.integral_sq = s.energy;
        rec.sums.integral_abs = s.impulse;
        rec.observe(k, t, &s.plant, &s.ctrl, &out);
        if k == n {
            break;
        }
        closed.advance(&mut s, t, &out);
        if let Some(why) = check(s.plant.state(), &s.ctrl) {
            diverged = Some(divergence(spec, &s.plant, &why));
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
        divergence: diverged,
        steps: s.plant.step_index(),
        wall_time: started.elapsed().as_secs_f64(),
        series: rec.series,
    }
}
