//! The simulated vehicle on the lockstep clock: plant + sensors + faults + battery.
//!
//! Lockstep step k spans [t_k, t_{k+1}) with t_k = k·dt_lockstep and `time_usec` = k·dt_us
//! exactly (integer microseconds). The plant integrates each lockstep step in n equal RK4
//! substeps, n = ⌈dt_lockstep / scenario.dt⌉, with the actuator input held. Faults are
//! evaluated at t_k and held for the step. The battery ([`plant::battery`]) draws the power of
//! the rotor thrusts at t_k for the whole step; once it is empty the rotors get nothing.
//!
//! Between steps the link may change the world ([`Simulation::set_param`], the `SIM_*`
//! parameters of [`crate::world`]) and inject failures ([`Simulation::inject`],
//! [`crate::faults::Injected`]); both take effect for the step about to be integrated. Every
//! step's messages carry the truth report (true inertia and w2(t), [`hil::sim_params`]).

use crate::battery::{battery_status, BATTERY_RATE_HZ};
use crate::faults::{
    effects_at, Fault, FaultEffects, Injected, SensorFailure, GARBAGE_ACCEL_SIGMA, GARBAGE_GYRO_SIGMA,
};
use crate::ned_truth::NedTruth;
use crate::scenario::{Lockstep, Scenario};
use crate::sensors::SensorSuite;
use crate::world::World;
use hil::sim_params::{truth_message, SimParam};
use mavlink::dialects::common::{
    FailureType, FailureUnit, BATTERY_STATUS_DATA, DEBUG_FLOAT_ARRAY_DATA, HIL_GPS_DATA, HIL_SENSOR_DATA,
    HIL_STATE_QUATERNION_DATA, ODOMETRY_DATA,
};
use nalgebra::{Vector3, Vector4};
use plant::battery::Battery;
use plant::{ActuatorInput, Plant, PlantState};
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;

/// A lockstep rate that does not give an integer number of microseconds per step.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error("--rate {0} Hz: the lockstep period must be a whole number of microseconds (1e6 / rate), e.g. 250, 400, 500, 1000, 2000")]
pub struct RateError(pub u32);

/// Microseconds per lockstep step at `rate_hz`, which must divide 1e6 exactly.
pub fn step_micros(rate_hz: u32) -> Result<u64, RateError> {
    if rate_hz == 0 || 1_000_000 % rate_hz != 0 {
        Err(RateError(rate_hz))
    } else {
        Ok(u64::from(1_000_000 / rate_hz))
    }
}

/// The messages of one lockstep step, in send order, HIL_GPS and BATTERY_STATUS when due,
/// the truth (HIL_STATE_QUATERNION, ODOMETRY) when the scenario's `[lockstep]` sends it.
#[derive(Clone, Debug)]
pub struct StepMessages {
    pub gps: Option<HIL_GPS_DATA>,
    pub state: Option<HIL_STATE_QUATERNION_DATA>,
    pub odometry: Option<ODOMETRY_DATA>,
    pub battery: Option<BATTERY_STATUS_DATA>,
    /// The truth report: inertia and w2(t) at t_k.
    pub truth: DEBUG_FLOAT_ARRAY_DATA,
    pub sensor: HIL_SENSOR_DATA,
}

/// Noise stream of garbage sensors (beside the sensors' own, [`crate::sensors::STREAM_BARO`]).
pub const STREAM_GARBAGE: u64 = 5;

/// Plant, sensors and faults advanced in lockstep.
#[derive(Clone, Debug)]
pub struct Simulation {
    plant: Plant,
    sensors: SensorSuite,
    faults: Vec<Fault>,
    effects: FaultEffects,
    /// Failures injected in flight.
    injected: Injected,
    /// The `SIM_*` parameters.
    world: World,
    /// The scenario's wind, and the air's velocity in force (scenario's plus the world's).
    base_wind: Vector3<f64>,
    wind: Vector3<f64>,
    /// Noise of garbage sensors; the gyro and accelerometer values a stuck sensor repeats.
    garbage: SmallRng,
    stuck_gyro: Option<[f32; 3]>,
    stuck_accel: Option<[f32; 3]>,
    dt_us: u64,
    substeps: u32,
    step: u64,
    /// Input held over the last step (zero motors before the first answer).
    last_input: ActuatorInput,
    gps_period_slots: f64,
    last_gps_slot: Option<u64>,
    battery: Battery,
    last_battery_slot: Option<u64>,
    /// Which truth messages go out, and in which frame HIL_STATE_QUATERNION's rates are.
    lockstep: Lockstep,
}

impl Simulation {
    /// A simulation of `scenario` from `initial`, stepped at `rate_hz`.
    pub fn new(scenario: &Scenario, initial: PlantState, rate_hz: u32) -> Result<Self, RateError> {
        let dt_us = step_micros(rate_hz)?;
        let dt_lockstep = dt_us as f64 * 1e-6;
        let p = &scenario.plant;
        let substeps = ((dt_lockstep / p.dt) - 1e-9).ceil().max(1.0) as u32;
        let plant = Plant::new(p, initial, dt_lockstep / f64::from(substeps));
        let sensors = SensorSuite::new(&scenario.sensors, scenario.home, p.seed, p.vehicle.gravity);
        let mut sim = Self {
            plant,
            sensors,
            faults: scenario.faults.clone(),
            effects: FaultEffects::default(),
            injected: Injected::default(),
            world: World::default(),
            base_wind: Vector3::from(p.wind),
            wind: Vector3::from(p.wind),
            garbage: SmallRng::seed_from_u64(p.seed.wrapping_add(STREAM_GARBAGE.wrapping_mul(0x9E37_79B9_7F4A_7C15))),
            stuck_gyro: None,
            stuck_accel: None,
            dt_us,
            substeps,
            step: 0,
            last_input: ActuatorInput::Motors(Vector4::zeros()),
            gps_period_slots: scenario.sensors.gps_rate_hz * 1e-6,
            last_gps_slot: None,
            battery: Battery::new(scenario.battery),
            last_battery_slot: None,
            lockstep: scenario.lockstep,
        };
        sim.apply_faults();
        Ok(sim)
    }

    /// The lockstep step index k.
    pub fn step_index(&self) -> u64 {
        self.step
    }

    /// `time_usec` of step k: k·dt_us.
    pub fn time_usec(&self) -> u64 {
        self.step * self.dt_us
    }

    /// t_k, s.
    pub fn time(&self) -> f64 {
        self.time_usec() as f64 / 1e6
    }

    pub fn dt_us(&self) -> u64 {
        self.dt_us
    }

    /// Plant substeps per lockstep step.
    pub fn substeps(&self) -> u32 {
        self.substeps
    }

    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    pub fn state(&self) -> &PlantState {
        self.plant.state()
    }

    /// The flight battery.
    pub fn battery(&self) -> &Battery {
        &self.battery
    }

    /// The scenario's fault effects in force during the current step.
    pub fn fault_effects(&self) -> &FaultEffects {
        &self.effects
    }

    /// The failures injected in flight.
    pub fn injected(&self) -> &Injected {
        &self.injected
    }

    /// The `SIM_*` parameters in force.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Sets a `SIM_*` parameter for the step about to be integrated: `Ok(new)`, or `Err(old)`
    /// for a value out of its range.
    pub fn set_param(&mut self, p: SimParam, v: f64) -> Result<f64, f64> {
        let before = self.world;
        let result = self.world.set(p, v);
        if self.world != before {
            self.apply_world(&before);
        }
        result
    }

    /// Hands the world's values to the plant (only what changed since `before`).
    fn apply_world(&mut self, before: &World) {
        let world = self.world;
        if world.inertia_scale() != before.inertia_scale() {
            self.plant.set_inertia_scale(world.inertia_scale());
        }
        if world.extra_disturbance(0.0) != before.extra_disturbance(0.0) {
            // A new ω keeps w2 continuous at t_k.
            let t = self.time();
            let offset = self
                .plant
                .extra_disturbance()
                .map_or(0.0, |d| d.offset() + (d.omega() - world.get(SimParam::W2Freq)) * t);
            self.plant.set_extra_disturbance(world.extra_disturbance(offset));
        }
        if world.mass_scale() != before.mass_scale() {
            self.plant.set_mass_scale(world.mass_scale());
        }
        self.update_wind();
        self.apply_faults();
    }

    fn update_wind(&mut self) {
        self.wind = self.base_wind + self.world.wind_at(self.time());
        self.plant.set_wind(self.wind);
    }

    /// Injects a failure from the step about to be integrated on; false (nothing changed)
    /// for one the plant cannot do.
    pub fn inject(&mut self, unit: FailureUnit, kind: FailureType, instance: u8) -> bool {
        let done = self.injected.apply(unit, kind, instance);
        if done {
            if self.injected.gyro != SensorFailure::Stuck {
                self.stuck_gyro = None;
            }
            if self.injected.accel != SensorFailure::Stuck {
                self.stuck_accel = None;
            }
            self.apply_faults();
        }
        done
    }

    /// The injected sensor failures applied to a HIL_SENSOR sample.
    fn corrupt(&mut self, m: &mut HIL_SENSOR_DATA) {
        let mut noise = |sigma: f64| -> f32 { (sigma * self.garbage.sample::<f64, _>(StandardNormal)) as f32 };
        match self.injected.gyro {
            SensorFailure::Ok => {}
            SensorFailure::Stuck => {
                [m.xgyro, m.ygyro, m.zgyro] = *self.stuck_gyro.get_or_insert([m.xgyro, m.ygyro, m.zgyro]);
            }
            SensorFailure::Garbage => {
                [m.xgyro, m.ygyro, m.zgyro] =
                    [noise(GARBAGE_GYRO_SIGMA), noise(GARBAGE_GYRO_SIGMA), noise(GARBAGE_GYRO_SIGMA)];
            }
        }
        match self.injected.accel {
            SensorFailure::Ok => {}
            SensorFailure::Stuck => {
                [m.xacc, m.yacc, m.zacc] = *self.stuck_accel.get_or_insert([m.xacc, m.yacc, m.zacc]);
            }
            SensorFailure::Garbage => {
                [m.xacc, m.yacc, m.zacc] =
                    [noise(GARBAGE_ACCEL_SIGMA), noise(GARBAGE_ACCEL_SIGMA), noise(GARBAGE_ACCEL_SIGMA)];
            }
        }
    }

    /// The truth at t_k in NED/FRD. The acceleration is the plant's dη̇1/dt at t_k with the
    /// last held input; while resting on the ground the ground's reaction cancels it.
    pub fn truth(&self) -> NedTruth {
        let state = self.plant.state();
        let mut accel = self.plant.rhs(self.plant.time(), state, &self.last_input).velocity;
        if self.plant.on_ground() && accel.z <= 0.0 {
            accel = Vector3::zeros();
        }
        NedTruth::new(state, &accel, &self.wind)
    }

    /// The messages of step k. Call once per step: it draws the step's sensor noise and
    /// advances the GPS schedule.
    pub fn messages(&mut self) -> StepMessages {
        let t_us = self.time_usec();
        let truth = self.truth();
        let mut sensor = self.sensors.hil_sensor(t_us, &truth);
        self.corrupt(&mut sensor);
        let (inertia, w2) = (self.plant.inertia(), self.plant.disturbance(self.time()));
        let (state, odometry) = if self.lockstep.state_messages {
            let mut state = self.sensors.hil_state_quaternion(t_us, &truth);
            if self.lockstep.state_rates_flu {
                // FRD → FLU: (p, −q, −r).
                (state.pitchspeed, state.yawspeed) = (-state.pitchspeed, -state.yawspeed);
            }
            (Some(state), Some(self.sensors.odometry(t_us, &truth)))
        } else {
            (None, None)
        };
        StepMessages {
            gps: if self.gps_due() { Some(self.sensors.hil_gps(t_us, &truth)) } else { None },
            state,
            odometry,
            battery: if self.battery_due() { Some(battery_status(&self.battery)) } else { None },
            truth: truth_message(t_us, inertia.into(), w2.into()),
            sensor,
        }
    }

    /// True when step k starts a new BATTERY_STATUS period.
    fn battery_due(&mut self) -> bool {
        let slot = self.time_usec() * BATTERY_RATE_HZ / 1_000_000;
        let due = self.last_battery_slot != Some(slot);
        self.last_battery_slot = Some(slot);
        due
    }

    /// True when step k starts a new GPS period (and no GPS loss is in force).
    fn gps_due(&mut self) -> bool {
        let slot = (self.time_usec() as f64 * self.gps_period_slots + 1e-9).floor() as u64;
        let due = self.last_gps_slot != Some(slot);
        self.last_gps_slot = Some(slot);
        due && !self.effects.gps_lost && !self.injected.gps_off
    }

    /// Integrates from t_k to t_{k+1} with `input` held, then moves to step k+1. The battery
    /// draws the power of the rotor thrusts at t_k; an empty one gives the rotors nothing.
    pub fn advance(&mut self, input: ActuatorInput) {
        let thrusts = self.plant.rotor_thrusts(&input);
        self.battery.draw(&thrusts.into(), self.dt_us as f64 * 1e-6);
        let input = if self.battery.is_empty() {
            match input {
                ActuatorInput::Motors(_) => ActuatorInput::Motors(Vector4::zeros()),
                ActuatorInput::Wrench { .. } => ActuatorInput::Wrench { thrust: 0.0, torque: Vector3::zeros() },
            }
        } else {
            input
        };
        for _ in 0..self.substeps {
            self.plant.step(&input);
        }
        self.last_input = input;
        self.step += 1;
        self.apply_faults();
    }

    /// The step boundary's faults: the scenario's, times the world's motor efficiencies and
    /// the injected failures; and the gusts of a turbulent world.
    fn apply_faults(&mut self) {
        if !self.faults.is_empty() {
            self.effects = effects_at(&self.faults, self.time());
        }
        let (world, injected) = (self.world.motor_efficiency(), self.injected.motor_efficiency());
        let mut e = self.effects.motor_efficiency;
        for i in 0..4 {
            e[i] *= world[i] * injected[i];
        }
        self.plant.set_motor_efficiency(Vector4::from(e));
        if self.world.gusty() {
            self.update_wind();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use plant::rotors::ActuatorModel;

    fn scenario() -> Scenario {
        let mut p = plant::Scenario { ground: true, inertia_schedule: vec![], dt: 1e-3, ..Default::default() };
        p.disturbance.scale = 0.0;
        p.actuator.model = ActuatorModel::Rotors;
        let mut s = Scenario { plant: p, ..Default::default() };
        s.sensors.noise = false;
        s
    }

    #[test]
    fn rates_must_divide_a_second_in_microseconds() {
        assert_eq!(step_micros(1000), Ok(1000));
        assert_eq!(step_micros(250), Ok(4000));
        assert_eq!(step_micros(3), Err(RateError(3)));
        assert_eq!(step_micros(0), Err(RateError(0)));
        assert!(RateError(3).to_string().contains("--rate 3"));
    }

    #[test]
    fn substeps_cover_the_lockstep_period() {
        let mut s = scenario();
        s.plant.dt = 1e-5;
        let sim = Simulation::new(&s, PlantState::default(), 1000).unwrap();
        assert_eq!(sim.substeps(), 100);
        s.plant.dt = 3e-4;
        let sim = Simulation::new(&s, PlantState::default(), 250).unwrap();
        assert_eq!(sim.substeps(), 14);
        assert!((sim.plant().dt() * 14.0 - 0.004).abs() < 1e-15);
    }

    #[test]
    fn gps_at_ten_hertz_of_sim_time_and_not_during_a_loss() {
        let mut s = scenario();
        s.faults = vec![Fault::GpsLoss { time: 0.2, duration: 0.1 }];
        let mut sim = Simulation::new(&s, PlantState::default(), 1000).unwrap();
        let mut gps_steps = vec![];
        for _ in 0..500 {
            if sim.messages().gps.is_some() {
                gps_steps.push(sim.step_index());
            }
            sim.advance(ActuatorInput::Motors(Vector4::zeros()));
        }
        assert_eq!(gps_steps, vec![0, 100, 300, 400]);
    }

    #[test]
    fn resting_on_the_ground_reads_one_g_up() {
        let mut sim = Simulation::new(&scenario(), PlantState::default(), 1000).unwrap();
        for _ in 0..10 {
            sim.messages();
            sim.advance(ActuatorInput::Motors(Vector4::repeat(0.1)));
        }
        let m = sim.messages().sensor;
        assert_eq!((m.xacc, m.yacc, m.zacc), (0.0, 0.0, -9.8));
    }

    #[test]
    fn motor_fault_reaches_the_plant_on_its_boundary() {
        let mut s = scenario();
        s.faults = vec![Fault::Motor { time: 0.002, motor: 4, efficiency: 0.0 }];
        let mut sim = Simulation::new(&s, PlantState::default(), 1000).unwrap();
        sim.advance(ActuatorInput::Motors(Vector4::zeros()));
        assert_eq!(sim.plant().motor_efficiency(), &Vector4::repeat(1.0));
        sim.advance(ActuatorInput::Motors(Vector4::zeros()));
        assert_eq!(sim.plant().motor_efficiency(), &Vector4::new(1.0, 1.0, 1.0, 0.0));
    }

    #[test]
    fn sim_parameters_reach_the_plant_and_the_truth_report() {
        let mut sim = Simulation::new(&scenario(), PlantState::default(), 1000).unwrap();
        let (i, w) = hil::sim_params::parse_truth(&sim.messages().truth).unwrap();
        assert_eq!((i, w), ([0.16f32 as f64, 0.16f32 as f64, 0.32f32 as f64], [0.0; 3]));
        assert_eq!(sim.set_param(SimParam::InertiaScaleY, 1.5), Ok(1.5));
        assert_eq!(sim.set_param(SimParam::InertiaScaleY, 7.0), Err(1.5));
        assert_eq!(sim.set_param(SimParam::W2Scale, 1.0), Ok(1.0));
        sim.advance(ActuatorInput::Motors(Vector4::zeros()));
        let (i, w) = hil::sim_params::parse_truth(&sim.messages().truth).unwrap();
        assert_eq!(i[1], 0.24f32 as f64);
        assert_eq!(w[1], (0.4 * 0.001f64.cos()) as f32 as f64);
        assert_eq!(sim.set_param(SimParam::Motor3Efficiency, 0.25), Ok(0.25));
        assert_eq!(sim.plant().motor_efficiency(), &Vector4::new(1.0, 1.0, 0.25, 1.0));
    }

    #[test]
    fn injected_failures_act_on_the_next_step() {
        use FailureType as T;
        use FailureUnit as U;
        let mut s = scenario();
        s.sensors.noise = true;
        let mut sim = Simulation::new(&s, PlantState::default(), 1000).unwrap();
        assert!(sim.messages().gps.is_some());
        assert!(sim.inject(U::FAILURE_UNIT_SYSTEM_MOTOR, T::FAILURE_TYPE_OFF, 1));
        assert!(sim.inject(U::FAILURE_UNIT_SENSOR_GPS, T::FAILURE_TYPE_OFF, 0));
        assert!(sim.inject(U::FAILURE_UNIT_SENSOR_GYRO, T::FAILURE_TYPE_STUCK, 0));
        assert!(sim.inject(U::FAILURE_UNIT_SENSOR_ACCEL, T::FAILURE_TYPE_GARBAGE, 0));
        assert!(!sim.inject(U::FAILURE_UNIT_SENSOR_BARO, T::FAILURE_TYPE_OFF, 0));
        assert_eq!(sim.plant().motor_efficiency(), &Vector4::new(0.0, 1.0, 1.0, 1.0));
        let mut gyros = vec![];
        let mut gps = 0;
        for _ in 0..300 {
            let m = sim.messages();
            gps += usize::from(m.gps.is_some());
            gyros.push([m.sensor.xgyro, m.sensor.ygyro, m.sensor.zgyro]);
            assert!(m.sensor.zacc.abs() < 100.0);
            sim.advance(ActuatorInput::Motors(Vector4::zeros()));
        }
        assert_eq!(gps, 0, "no HIL_GPS while the GPS is off");
        assert!(gyros.windows(2).all(|w| w[0] == w[1]), "a stuck gyro repeats itself");
        let m = sim.messages();
        assert!(m.sensor.zacc.abs() > 0.0 && (m.sensor.zacc + 9.8).abs() > 1e-3, "garbage, not gravity");
        assert!(sim.inject(U::FAILURE_UNIT_SYSTEM_MOTOR, T::FAILURE_TYPE_OK, 1));
        assert!(sim.inject(U::FAILURE_UNIT_SENSOR_GPS, T::FAILURE_TYPE_OK, 0));
        assert_eq!(sim.plant().motor_efficiency(), &Vector4::repeat(1.0));
        sim.advance(ActuatorInput::Motors(Vector4::zeros()));
        let gps_back = (0..100).any(|_| {
            let due = sim.messages().gps.is_some();
            sim.advance(ActuatorInput::Motors(Vector4::zeros()));
            due
        });
        assert!(gps_back);
    }

    /// The messages after `steps` steps of a spin about all three axes (rates FLU (0.3, 0.2, 0.1)).
    fn spinning(lockstep: Lockstep) -> StepMessages {
        let mut s = scenario();
        s.plant.ground = false;
        s.lockstep = lockstep;
        let x0 = PlantState { rates: Vector3::new(0.3, 0.2, 0.1), ..PlantState::default() };
        let mut sim = Simulation::new(&s, x0, 1000).unwrap();
        sim.messages();
        sim.advance(ActuatorInput::Motors(Vector4::zeros()));
        sim.messages()
    }

    #[test]
    fn the_truth_messages_follow_the_lockstep_section_and_flu_rates_negate_q_and_r() {
        let on = Lockstep::default();
        let m = spinning(on);
        let (state, odometry) = (m.state.expect("state on"), m.odometry.expect("odometry on"));
        let gyro = [m.sensor.xgyro, m.sensor.ygyro, m.sensor.zgyro];
        assert!(gyro[1] < -0.1 && gyro[2] < -0.05, "FRD gyro {gyro:?}");
        assert_eq!([state.rollspeed, state.pitchspeed, state.yawspeed], gyro, "FRD, as the gyro");
        assert_eq!([odometry.rollspeed, odometry.pitchspeed, odometry.yawspeed], gyro);
        let flu = spinning(Lockstep { state_rates_flu: true, ..on });
        let state = flu.state.expect("state on");
        let gyro = [flu.sensor.xgyro, flu.sensor.ygyro, flu.sensor.zgyro];
        assert_eq!([state.rollspeed, state.pitchspeed, state.yawspeed], [gyro[0], -gyro[1], -gyro[2]]);
        let odometry = flu.odometry.expect("odometry on");
        assert_eq!([odometry.rollspeed, odometry.pitchspeed, odometry.yawspeed], gyro, "ODOMETRY stays FRD");
        let off = spinning(Lockstep { state_messages: false, ..on });
        assert!(off.state.is_none() && off.odometry.is_none());
        assert!(off.gps.is_none() && off.battery.is_none(), "step 1: neither is due");
    }

    #[test]
    fn battery_status_goes_out_at_ten_hertz_and_an_empty_pack_stops_the_rotors() {
        let mut s = scenario();
        // 1 mAh at 50 % is 0.5 mAh: a few seconds of full throttle (~130 A at 1 kHz steps).
        s.battery.capacity_mah = 1.0;
        s.battery.start_charge = 0.5;
        let mut sim = Simulation::new(&s, PlantState::default(), 1000).unwrap();
        let mut battery_steps = vec![];
        let mut empty_at = None;
        for k in 0..2000u64 {
            let m = sim.messages();
            if let Some(b) = m.battery {
                battery_steps.push(k);
                assert!(b.battery_remaining <= 50);
            }
            sim.advance(ActuatorInput::Motors(Vector4::repeat(1.0)));
            if sim.battery().is_empty() && empty_at.is_none() {
                empty_at = Some(k);
            }
        }
        assert_eq!(&battery_steps[..3], &[0, 100, 200]);
        let k = empty_at.expect("the pack ran empty");
        assert!(k > 10, "empty at step {k}");
        // Empty: the set points are zero, the rotors spin down through their lag.
        assert!(sim.state().rotor_thrust.iter().all(|&t| t < 0.1), "{:?}", sim.state().rotor_thrust);
        assert_eq!(sim.battery().current(), 0.0);
    }
}
