//! The autopilot's core, independent of any socket: each lockstep step it takes the simulated
//! time and the measured state and returns the actuator command. Flight phase → reference →
//! cascade (outer loop every `POS_LOOP_HZ`, rate loop every step) → mixer.

use crate::control::mixer::Mixer;
use crate::control::{cascade::Outer, Cascade, CascadeOutput, CascadeState, Measurement, V3};
use crate::flight::plan::Plan;
use crate::flight::{Action, Flight, FlightLimits, Phase};
use crate::params::ParamStore;
use crate::tuning::control_config;

/// What goes to the actuators for one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ActuatorCommand {
    /// Disarmed or idle: nothing spins.
    Off,
    /// Normalized rotor commands, PX4 quad-X order.
    Motors([f64; 4]),
    /// Total thrust (N) and body torque in the paper's FLU frame (N·m), for the ideal-wrench plant.
    Wrench { thrust: f64, torque: V3 },
}

impl ActuatorCommand {
    pub fn armed(&self) -> bool {
        !matches!(self, ActuatorCommand::Off)
    }
}

/// The vehicle: parameters, flight state machine, controllers.
pub struct Pilot {
    params: ParamStore,
    cascade: Cascade,
    mixer: Mixer,
    flight: Flight,
    plan: Plan,
    control: Option<CascadeState>,
    held_outer: Option<Outer>,
    steps_since_outer: u64,
    last_time_usec: Option<u64>,
    /// The last measurement and controller output (telemetry reads these).
    pub last_measurement: Option<Measurement>,
    pub last_output: Option<CascadeOutput>,
}

/// Landed: near the ground and nearly still.
fn landed(m: &Measurement) -> bool {
    m.position.z < 0.05 && m.velocity.norm() < 0.3
}

impl Pilot {
    pub fn new(params: ParamStore, plan: Plan) -> Self {
        let cascade = Cascade::new(control_config(&params));
        let mixer = mixer_of(&params);
        let limits =
            FlightLimits { takeoff_speed: params.get("MPC_TKO_SPEED"), land_speed: params.get("MPC_LAND_SPEED") };
        Self {
            params,
            cascade,
            mixer,
            flight: Flight::new(limits),
            plan,
            control: None,
            held_outer: None,
            steps_since_outer: 0,
            last_time_usec: None,
            last_measurement: None,
            last_output: None,
        }
    }

    pub fn params(&self) -> &ParamStore {
        &self.params
    }

    pub fn phase(&self) -> Phase {
        self.flight.phase
    }

    /// Applies an action now (from a plan or a ground station).
    pub fn apply(&mut self, action: &Action) -> Result<(), &'static str> {
        let m = self.last_measurement.unwrap_or_default();
        let t = self.last_time_usec.unwrap_or(0) as f64 * 1e-6;
        self.flight.apply(action, t, &m)
    }

    /// The simulator restarted (its time went backwards): controllers start afresh, the flight
    /// phase and its targets are kept so the flight resumes.
    pub fn simulator_reset(&mut self) {
        self.control = None;
        self.held_outer = None;
        self.last_time_usec = None;
        if let Phase::Takeoff { target, yaw } | Phase::Hold { target, yaw } = self.flight.phase {
            self.flight.phase = Phase::Hold { target, yaw };
        }
    }

    /// One lockstep step at `time_usec` with the state `m`.
    pub fn step(&mut self, time_usec: u64, m: &Measurement) -> ActuatorCommand {
        let ts = match self.last_time_usec {
            Some(prev) if time_usec > prev => (time_usec - prev) as f64 * 1e-6,
            _ => 1.0 / self.params.get("RATE_LOOP_HZ"),
        };
        self.last_time_usec = Some(time_usec);
        self.last_measurement = Some(*m);
        let t = time_usec as f64 * 1e-6;
        for a in self.plan.due(t) {
            if let Err(why) = self.flight.apply(&a, t, m) {
                eprintln!("autopilot: plan step {a:?} at t = {t:.3} s refused: {why}");
            }
        }
        let out = self.flight.update(t, m, landed(m));
        let Some(reference) = out.reference else {
            self.control = None;
            self.held_outer = None;
            self.last_output = None;
            return ActuatorCommand::Off;
        };
        let state = self.control.get_or_insert_with(|| self.cascade.initial_state(&reference, m));
        let divider = (self.params.get("RATE_LOOP_HZ") / self.params.get("POS_LOOP_HZ")).round().max(1.0) as u64;
        if self.held_outer.is_none() || self.steps_since_outer + 1 >= divider {
            self.held_outer = Some(self.cascade.outer_sample(&reference, m));
            self.steps_since_outer = 0;
        } else {
            self.steps_since_outer += 1;
        }
        let o = self.held_outer.expect("set above");
        let c = self.cascade.inner_sample(&o, m, state, ts);
        self.last_output = Some(c);
        if self.params.get("HIL_ACT_MODE") as i32 == 1 {
            ActuatorCommand::Wrench { thrust: c.thrust, torque: c.torque }
        } else {
            let motors = self.mixer.mix(c.thrust, &c.torque);
            ActuatorCommand::Motors([motors[0], motors[1], motors[2], motors[3]])
        }
    }
}

fn mixer_of(p: &ParamStore) -> Mixer {
    Mixer { arm_length: p.get("MIX_ARM_LEN"), max_thrust: p.get("MIX_THR_MAX"), yaw_moment_ratio: p.get("MIX_YAW_KM") }
}
