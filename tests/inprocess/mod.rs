//! The pilot flown against the plant crate in one process, step for step as `autopilot sim`
//! flies it (the SITL's default scenario: rotors, ground, 1 kHz lockstep, one plant step per
//! lockstep step), with the measurement taken from the plant's ground truth. A test may replace
//! the measurement of any step (a wild gyro) or drive the pilot's actions directly.

#![allow(dead_code)]

use autopilot::control::{CascadeOutput, Measurement, V3};
use autopilot::flight::{Action, Event, Setpoint};
use autopilot::params::{Param, ParamStore};
use autopilot::pilot::Pilot;
use plant::{ActuatorInput, Plant, Scenario, Vector4};

/// The lockstep period, s (RATE_LOOP_HZ = 1000).
pub const TS: f64 = 1e-3;

/// One sample of the flight.
#[derive(Clone, Copy, Debug)]
pub struct Sample {
    pub t: f64,
    /// What the pilot was given.
    pub measurement: Measurement,
    /// The plant's true rates after the step, rad/s.
    pub rates: V3,
    pub output: Option<CascadeOutput>,
}

pub struct Flight {
    pub plant: Plant,
    pub pilot: Pilot,
    step: u64,
    /// STATUSTEXTs the flight layer queued, in order.
    pub notices: Vec<String>,
}

impl Flight {
    /// The pilot with the default parameters and `changes`, on the ground at the origin.
    pub fn new(changes: &[(Param, f64)]) -> Self {
        Self::on(&Scenario::sitl_default(), changes)
    }

    /// [`Self::new`] over the plant `scenario` (a variant of the SITL's default one).
    pub fn on(scenario: &Scenario, changes: &[(Param, f64)]) -> Self {
        let mut params = ParamStore::default();
        for &(p, v) in changes {
            params.set(p, v).unwrap_or_else(|e| panic!("{e}"));
        }
        let plant = Plant::new(scenario, scenario.initial_state_or_zero(), scenario.dt);
        assert_eq!(scenario.dt, TS, "one plant step per lockstep step");
        let mut f = Self { plant, pilot: Pilot::new(params, Default::default()), step: 0, notices: Vec::new() };
        f.step();
        f
    }

    pub fn time(&self) -> f64 {
        self.step as f64 * TS
    }

    /// The plant's ground truth as the pilot's measurement.
    pub fn truth(&self) -> Measurement {
        truth_of(&self.plant)
    }

    /// One lockstep step with the true state.
    pub fn step(&mut self) -> Sample {
        let m = self.truth();
        self.step_with(m)
    }

    /// One lockstep step with the measurement `m`.
    pub fn step_with(&mut self, m: Measurement) -> Sample {
        let t = self.time();
        let act = self.pilot.step(self.step * 1000, &m);
        for e in self.pilot.take_events() {
            if let Event::Notice { text, .. } = e {
                self.notices.push(text);
            }
        }
        self.plant.step(&sitl::link::plant_input(act));
        self.step += 1;
        Sample { t, measurement: m, rates: self.plant.state().rates, output: self.pilot.last_output }
    }

    /// `seconds` of flight, calling `each` before every step (set points, injections).
    pub fn run(&mut self, seconds: f64, mut each: impl FnMut(&mut Self)) -> Vec<Sample> {
        let n = (seconds / TS).round() as usize;
        (0..n)
            .map(|_| {
                each(self);
                self.step()
            })
            .collect()
    }

    pub fn apply(&mut self, a: Action) {
        self.pilot.apply(&a).unwrap_or_else(|e| panic!("{a:?}: {e}"));
    }

    /// Arms, climbs to `altitude` and hovers there until 12 s of flight.
    pub fn take_off(&mut self, altitude: f64) {
        self.apply(Action::Arm);
        self.apply(Action::Takeoff { altitude });
        self.run(12.0, |_| {});
        let z = self.plant.state().position.z;
        assert!((z - altitude).abs() < 0.2, "hover at {z} m");
    }

    /// Enters offboard with a position set point here and yaw rate `yaw_rate`, streamed at
    /// 20 Hz for `seconds`; then the same set point with yaw rate 0 for `after` seconds.
    /// Returns the samples after the wild part.
    pub fn offboard_yaw_rate(&mut self, yaw_rate: f64, seconds: f64, after: f64) -> Vec<Sample> {
        let here = self.plant.state().position;
        let sp = |r: f64| {
            Action::Setpoint(Setpoint::Position { position: Some(here), velocity: None, yaw: None, yaw_rate: Some(r) })
        };
        self.apply(sp(yaw_rate));
        self.apply(Action::Offboard { guided: false });
        let stream = |r: f64| {
            move |f: &mut Self| {
                if f.step.is_multiple_of(50) {
                    f.apply(sp(r));
                }
            }
        };
        self.run(seconds, stream(yaw_rate));
        self.run(after, stream(0.0))
    }
}

/// The largest |x| over samples from `from` s after the start of `samples`.
pub fn worst(samples: &[Sample], from: f64, x: impl Fn(&Sample) -> f64) -> f64 {
    let t0 = samples[0].t;
    samples.iter().filter(|s| s.t - t0 >= from).map(|s| x(s).abs()).fold(0.0, f64::max)
}

/// The cascade alone, as the pilot runs it (outer loop, rate law with the mixer's saturation,
/// the guard, the mixer), holding a hover at 5 m over a plant without ground: a test can hand
/// the rate law any input for a sample, past the cascade's rate clamp.
pub struct CascadeLoop {
    pub plant: Plant,
    pub cascade: autopilot::control::Cascade,
    pub state: autopilot::control::CascadeState,
    pub guard: autopilot::control::guard::Guard,
    mixer: autopilot::control::mixer::Mixer,
    saturation: autopilot::control::rate::Saturation,
    reference: autopilot::control::Reference,
    step: u64,
    /// Notices of the guard's hand-overs.
    pub notices: Vec<String>,
}

impl CascadeLoop {
    /// Hovering at rest at 5 m with the rotors at hover thrust, law `kind`.
    pub fn hover(kind: autopilot::control::rate::RateKind) -> Self {
        let mut params = ParamStore::default();
        params.set(Param::RATE_CTRL, kind.index() as f64).unwrap();
        let cascade = autopilot::control::Cascade::new(autopilot::tuning::control_config(&params));
        let mut scenario = Scenario::sitl_default();
        scenario.ground = false;
        let here = V3::new(0.0, 0.0, 5.0);
        let x0 =
            plant::PlantState { position: here, rotor_thrust: Vector4::repeat(2.4 * 9.8 / 4.0), ..Default::default() };
        let plant = Plant::new(&scenario, x0, TS);
        let reference = autopilot::control::Reference::hold(here, 0.0);
        let m = truth_of(&plant);
        Self {
            state: cascade.initial_state(&reference, &m),
            plant,
            cascade,
            guard: Default::default(),
            mixer: autopilot::tuning::mixer(&params),
            saturation: Default::default(),
            reference,
            step: 0,
            notices: Vec::new(),
        }
    }

    /// One step; `inject` replaces the rate law's input for this sample when given.
    pub fn step(&mut self, inject: Option<autopilot::control::rate::RateInput>) -> Sample {
        use autopilot::control::guard::Observation;
        use autopilot::control::rate::{RateInput, RateLaw};
        let m = truth_of(&self.plant);
        let o = self.cascade.outer_sample(&self.reference, &m);
        let before = self.state.rate;
        let mut c = self.cascade.inner_sample_limited(&o, &m, &mut self.state, TS, &self.saturation);
        let input = match inject {
            Some(wild) => {
                // The sample is taken again from the state before it, with the wild input.
                self.state.rate = before;
                c.torque = self.cascade.rate.sample_limited(&mut self.state.rate, &wild, TS, &self.saturation);
                wild
            }
            None => RateInput { rates: m.rates, command: c.rate_command },
        };
        let obs = Observation { state: self.state.rate, input, torque: c.torque, saturation: self.saturation };
        let config = self.cascade.config.guard.expect("the flying configuration has the guard");
        let pid = self.cascade.config.pid;
        if let Some(h) = self.guard.supervise(&config, &mut self.cascade.rate, &pid, &mut self.state.rate, &obs, TS) {
            c.torque = h.torque;
            self.notices.push(h.trip.notice(h.from));
        }
        let motors = self.mixer.mix(c.thrust, &c.torque);
        self.saturation = self.mixer.saturation(&c.torque, &motors);
        self.plant.step(&ActuatorInput::Motors(motors));
        self.step += 1;
        Sample { t: self.step as f64 * TS, measurement: m, rates: self.plant.state().rates, output: Some(c) }
    }

    pub fn run(&mut self, seconds: f64) -> Vec<Sample> {
        (0..(seconds / TS).round() as usize).map(|_| self.step(None)).collect()
    }
}

fn truth_of(plant: &Plant) -> Measurement {
    let s = plant.state();
    Measurement { position: s.position, velocity: s.velocity, euler: s.euler, rates: s.rates }
}
