//! The simulated vehicle on the lockstep clock: plant + sensors + faults + battery.
//!
//! Lockstep step k spans [t_k, t_{k+1}) with t_k = k·dt_lockstep and `time_usec` = k·dt_us
//! exactly (integer microseconds). The plant integrates each lockstep step in n equal RK4
//! substeps, n = ⌈dt_lockstep / scenario.dt⌉, with the actuator input held. Faults are
//! evaluated at t_k and held for the step. The battery ([`plant::battery`]) draws the power of
//! the rotor thrusts at t_k for the whole step; once it is empty the rotors get nothing.

use crate::battery::{battery_status, BATTERY_RATE_HZ};
use crate::faults::{effects_at, Fault, FaultEffects};
use crate::ned_truth::NedTruth;
use crate::scenario::Scenario;
use crate::sensors::SensorSuite;
use mavlink::dialects::common::{
    BATTERY_STATUS_DATA, HIL_GPS_DATA, HIL_SENSOR_DATA, HIL_STATE_QUATERNION_DATA, ODOMETRY_DATA,
};
use nalgebra::{Vector3, Vector4};
use plant::battery::Battery;
use plant::{ActuatorInput, Plant, PlantState};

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

/// The messages of one lockstep step, in send order, HIL_GPS and BATTERY_STATUS when due.
#[derive(Clone, Debug)]
pub struct StepMessages {
    pub gps: Option<HIL_GPS_DATA>,
    pub state: HIL_STATE_QUATERNION_DATA,
    pub odometry: ODOMETRY_DATA,
    pub battery: Option<BATTERY_STATUS_DATA>,
    pub sensor: HIL_SENSOR_DATA,
}

/// Plant, sensors and faults advanced in lockstep.
#[derive(Clone, Debug)]
pub struct Simulation {
    plant: Plant,
    sensors: SensorSuite,
    faults: Vec<Fault>,
    effects: FaultEffects,
    wind: Vector3<f64>,
    dt_us: u64,
    substeps: u32,
    step: u64,
    /// Input held over the last step (zero motors before the first answer).
    last_input: ActuatorInput,
    gps_period_slots: f64,
    last_gps_slot: Option<u64>,
    battery: Battery,
    last_battery_slot: Option<u64>,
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
            wind: Vector3::from(p.wind),
            dt_us,
            substeps,
            step: 0,
            last_input: ActuatorInput::Motors(Vector4::zeros()),
            gps_period_slots: scenario.sensors.gps_rate_hz * 1e-6,
            last_gps_slot: None,
            battery: Battery::new(scenario.battery),
            last_battery_slot: None,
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

    /// The fault effects in force during the current step.
    pub fn fault_effects(&self) -> &FaultEffects {
        &self.effects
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
        StepMessages {
            gps: if self.gps_due() { Some(self.sensors.hil_gps(t_us, &truth)) } else { None },
            state: self.sensors.hil_state_quaternion(t_us, &truth),
            odometry: self.sensors.odometry(t_us, &truth),
            battery: if self.battery_due() { Some(battery_status(&self.battery)) } else { None },
            sensor: self.sensors.hil_sensor(t_us, &truth),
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
        due && !self.effects.gps_lost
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

    fn apply_faults(&mut self) {
        if self.faults.is_empty() {
            return;
        }
        self.effects = effects_at(&self.faults, self.time());
        self.plant.set_motor_efficiency(Vector4::from(self.effects.motor_efficiency));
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
