//! The plant: rigid body + actuators + scenario, advanced by fixed-step RK4.
//!
//! Events (inertia switches, ground contact) happen only on step boundaries: the step counter
//! k gives t_k = k·dt exactly, and the inertia regime is frozen within a step, so the switch at
//! t = 4 s lands on a step boundary instead of inside an RK4 stage.

use crate::disturbance::CompiledDisturbance;
use crate::dynamics::RigidBody;
use crate::integrator::rk4_step;
use crate::kinematics::EulerTrig;
use crate::rotors::{Actuator, ActuatorModel};
use crate::scenario::Scenario;
use crate::state::PlantState;
use crate::vehicle::AttitudeWeights;
use nalgebra::{Vector3, Vector4};

/// What the controller applies to the plant over one step (zero-order hold).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ActuatorInput {
    /// Total thrust u (N) and body torque τ (N·m), the inputs of eqs (2)-(3).
    Wrench { thrust: f64, torque: Vector3<f64> },
    /// Normalized rotor commands in [0, 1], PX4 quad-X order (rotor model only).
    Motors(Vector4<f64>),
}

/// A plant that owns its state and clock.
#[derive(Clone, Debug)]
pub struct Plant {
    body: RigidBody,
    /// (first step index, weights) for each inertia regime, in order.
    regimes: Vec<(u64, Vector3<f64>, AttitudeWeights)>,
    regime: usize,
    /// Factor per axis on the scheduled inertia (the plant's `SIM_I_SCALE_*`); 1 = as scheduled.
    inertia_scale: Vector3<f64>,
    /// The inertia and weights in force: the regime's inertia times `inertia_scale`.
    current: (Vector3<f64>, AttitudeWeights),
    disturbance: CompiledDisturbance,
    /// A disturbance added to the scenario's (the plant's `SIM_W2_*`), if any.
    extra_disturbance: Option<CompiledDisturbance>,
    /// The scenario's mass and drag, before any mass change.
    base_mass: f64,
    base_drag: f64,
    actuator: Actuator,
    /// Thrust multiplier per rotor (motor faults); 1 = healthy.
    motor_efficiency: Vector4<f64>,
    ground: bool,
    dt: f64,
    step: u64,
    state: PlantState,
}

impl Plant {
    /// A plant for `scenario` starting at `initial`, integrated with step `dt`.
    pub fn new(scenario: &Scenario, initial: PlantState, dt: f64) -> Self {
        let v = &scenario.vehicle;
        let regimes = scenario
            .inertia_regimes()
            .into_iter()
            .map(|(time, inertia)| {
                // First step boundary at or after `time` (tolerant of t = k·dt rounding).
                let k = (time / dt - 1e-9).ceil().max(0.0) as u64;
                (k, inertia, AttitudeWeights::from_inertia(&inertia))
            })
            .collect::<Vec<_>>();
        let mut plant = Self {
            body: RigidBody {
                mass: v.mass,
                gravity: v.gravity,
                drag_per_mass: v.drag / v.mass,
                wind: Vector3::from(scenario.wind),
            },
            current: (regimes[0].1, regimes[0].2),
            regimes,
            regime: 0,
            inertia_scale: Vector3::repeat(1.0),
            disturbance: scenario.disturbance.compile(),
            extra_disturbance: None,
            base_mass: v.mass,
            base_drag: v.drag,
            actuator: scenario.actuator,
            motor_efficiency: Vector4::repeat(1.0),
            ground: scenario.ground,
            dt,
            step: 0,
            state: initial,
        };
        plant.update_regime();
        plant
    }

    pub fn state(&self) -> &PlantState {
        &self.state
    }

    pub fn set_state(&mut self, state: PlantState) {
        self.state = state;
    }

    /// t_k = k·dt.
    pub fn time(&self) -> f64 {
        self.step as f64 * self.dt
    }

    pub fn step_index(&self) -> u64 {
        self.step
    }

    pub fn dt(&self) -> f64 {
        self.dt
    }

    pub fn rigid_body(&self) -> &RigidBody {
        &self.body
    }

    pub fn actuator(&self) -> &Actuator {
        &self.actuator
    }

    /// Sets the thrust multiplier of each rotor (PX4 quad-X order), e.g. 0.5 for a motor that
    /// delivers half its commanded thrust. Applies to motor commands only, not to wrench inputs.
    pub fn set_motor_efficiency(&mut self, efficiency: Vector4<f64>) {
        self.motor_efficiency = efficiency;
    }

    pub fn motor_efficiency(&self) -> &Vector4<f64> {
        &self.motor_efficiency
    }

    /// Rotor thrust set points of normalized commands, with the motor efficiencies applied.
    #[inline]
    fn thrust_setpoint(&self, command: &Vector4<f64>) -> Vector4<f64> {
        self.actuator.rotors.thrust_setpoint(command).component_mul(&self.motor_efficiency)
    }

    /// The thrust of each rotor (N, PX4 quad-X order) at the current state under `input`: the
    /// lagged rotor thrusts of the rotor model, the saturated set points of motor commands on
    /// the ideal plant, a quarter of the total thrust each for a wrench (at least 0). The
    /// battery draws its power from these.
    pub fn rotor_thrusts(&self, input: &ActuatorInput) -> Vector4<f64> {
        match (self.actuator.model, input) {
            (ActuatorModel::Rotors, _) => self.state.rotor_thrust,
            (ActuatorModel::Ideal, ActuatorInput::Motors(cmd)) => self.thrust_setpoint(cmd),
            (ActuatorModel::Ideal, ActuatorInput::Wrench { thrust, .. }) => {
                Vector4::repeat(if thrust.is_finite() { thrust.max(0.0) / 4.0 } else { 0.0 })
            }
        }
    }

    /// The attitude weights w1, w3 in force during the current step.
    pub fn weights(&self) -> &AttitudeWeights {
        &self.current.1
    }

    /// The true inertia (Ix, Iy, Iz) in force during the current step: the scheduled one times
    /// the inertia scale.
    pub fn inertia(&self) -> Vector3<f64> {
        self.current.0
    }

    /// Scales the scheduled inertia per axis from the next step on (the schedule keeps
    /// switching underneath: a switch to 1.5 I under a scale of 2 gives 3 I).
    pub fn set_inertia_scale(&mut self, scale: Vector3<f64>) {
        self.inertia_scale = scale;
        self.refresh_inertia();
    }

    pub fn inertia_scale(&self) -> &Vector3<f64> {
        &self.inertia_scale
    }

    fn refresh_inertia(&mut self) {
        let (_, scheduled, weights) = self.regimes[self.regime];
        self.current = if self.inertia_scale == Vector3::repeat(1.0) {
            (scheduled, weights)
        } else {
            let i = scheduled.component_mul(&self.inertia_scale);
            (i, AttitudeWeights::from_inertia(&i))
        };
    }

    /// The disturbance w2(t), rad/s²: the scenario's plus the extra one, if any.
    #[inline]
    pub fn disturbance(&self, t: f64) -> Vector3<f64> {
        match &self.extra_disturbance {
            Some(extra) => self.disturbance.at(t) + extra.at(t),
            None => self.disturbance.at(t),
        }
    }

    /// A disturbance added to the scenario's (`None`: only the scenario's).
    pub fn set_extra_disturbance(&mut self, extra: Option<CompiledDisturbance>) {
        self.extra_disturbance = extra;
    }

    pub fn extra_disturbance(&self) -> Option<&CompiledDisturbance> {
        self.extra_disturbance.as_ref()
    }

    /// The air's velocity (inertial frame, m/s) from the next step on.
    pub fn set_wind(&mut self, wind: Vector3<f64>) {
        self.body.wind = wind;
    }

    /// The mass as a factor of the scenario's (a payload picked up or dropped), from the next
    /// step on; the drag coefficient k_t stays.
    pub fn set_mass_scale(&mut self, scale: f64) {
        self.body.mass = self.base_mass * scale;
        self.body.drag_per_mass = self.base_drag / self.body.mass;
    }

    /// The right-hand side dx/dt at time `t` with the current step's regime.
    #[inline]
    pub fn rhs(&self, t: f64, x: &PlantState, input: &ActuatorInput) -> PlantState {
        self.rhs_with_trig(x, &EulerTrig::new(&x.euler), &self.disturbance(t), input)
    }

    /// [`Self::rhs`] for a caller that already has the trigonometry of `x.euler` and the
    /// disturbance `w2` = [`Self::disturbance`] at the stage time (the in-process harness shares
    /// the trigonometry with the controller, one `sin_cos` per angle per stage, and evaluates w2
    /// once for RK4's two midpoint stages).
    #[inline]
    pub fn rhs_with_trig(
        &self,
        x: &PlantState,
        trig: &EulerTrig,
        w2: &Vector3<f64>,
        input: &ActuatorInput,
    ) -> PlantState {
        match (self.actuator.model, input) {
            (ActuatorModel::Ideal, ActuatorInput::Wrench { thrust, torque }) => {
                self.body.derivative(x, trig, self.weights(), w2, *thrust, torque)
            }
            (ActuatorModel::Rotors, ActuatorInput::Motors(cmd)) => {
                let rotors = &self.actuator.rotors;
                let (u, tau) = rotors.wrench(&x.rotor_thrust);
                let mut d = self.body.derivative(x, trig, self.weights(), w2, u, &tau);
                d.rotor_thrust = rotors.thrust_rate(&self.thrust_setpoint(cmd), &x.rotor_thrust);
                d
            }
            // A wrench request on a rotor plant: no motors respond (a configuration error that
            // the callers reject up front); the rotors spin down.
            (ActuatorModel::Rotors, ActuatorInput::Wrench { .. }) => {
                self.rhs_with_trig(x, trig, w2, &ActuatorInput::Motors(Vector4::zeros()))
            }
            // Motor commands on an ideal plant: apply the wrench the rotor geometry would give.
            (ActuatorModel::Ideal, ActuatorInput::Motors(cmd)) => {
                let rotors = &self.actuator.rotors;
                let (u, tau) = rotors.wrench(&self.thrust_setpoint(cmd));
                self.body.derivative(x, trig, self.weights(), w2, u, &tau)
            }
        }
    }

    /// Advances one step with `input` held constant.
    pub fn step(&mut self, input: &ActuatorInput) {
        let t = self.time();
        let next = rk4_step(&self.state, t, self.dt, |t, x| self.rhs(t, x, input));
        self.commit(next);
    }

    /// Accepts `next` as the state at t_{k+1} (for callers that integrate a joint
    /// plant + controller state themselves), then applies step-boundary events.
    pub fn commit(&mut self, next: PlantState) {
        self.state = next;
        self.step += 1;
        self.update_regime();
        if self.ground {
            self.apply_ground_contact();
        }
    }

    fn update_regime(&mut self) {
        let before = self.regime;
        while self.regime + 1 < self.regimes.len() && self.regimes[self.regime + 1].0 <= self.step {
            self.regime += 1;
        }
        if self.regime != before {
            self.refresh_inertia();
        }
    }

    /// A flat ground at z = 0: the vehicle cannot sink below it and rests level on it.
    fn apply_ground_contact(&mut self) {
        let s = &mut self.state;
        if s.position.z <= 0.0 && s.velocity.z <= 0.0 {
            s.position.z = 0.0;
            s.velocity = Vector3::zeros();
            s.rates = Vector3::zeros();
            s.euler.x = 0.0;
            s.euler.y = 0.0;
        }
    }

    /// True while resting on the ground.
    pub fn on_ground(&self) -> bool {
        self.ground && self.state.position.z <= 0.0 && self.state.velocity.z <= 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn inertia_switch_lands_on_the_step_boundary_at_four_seconds() {
        let s = Scenario::default();
        let mut p = Plant::new(&s, PlantState::default(), 1e-5);
        let hover = ActuatorInput::Wrench { thrust: 0.0, torque: Vector3::zeros() };
        let mut switched_at = None;
        for _ in 0..400_100 {
            let before = p.inertia();
            p.step(&hover);
            if p.inertia() != before {
                switched_at = Some(p.step_index());
            }
        }
        assert_eq!(switched_at, Some(400_000));
        assert_relative_eq!(p.weights().w3, Vector3::new(6.25, 6.25, 3.125) / 1.5, epsilon = 1e-12);
    }

    #[test]
    fn torque_step_produces_w3_times_tau_jump_in_rate_acceleration_at_the_switch() {
        // The w3 jump: the same torque gives 2/3 of the angular acceleration after the switch.
        let s = Scenario {
            disturbance: crate::disturbance::Disturbance { scale: 0.0, ..Default::default() },
            ..Default::default()
        };
        let mut p = Plant::new(&s, PlantState::default(), 1e-3);
        let tau = ActuatorInput::Wrench { thrust: 0.0, torque: Vector3::new(0.0, 0.0, 0.01) };
        let before = p.rhs(0.0, p.state(), &tau).rates.z;
        for _ in 0..4000 {
            p.step(&ActuatorInput::Wrench { thrust: 0.0, torque: Vector3::zeros() });
        }
        let after = p.rhs(4.0, &PlantState::default(), &tau).rates.z;
        assert_relative_eq!(before, 0.01 / 0.32, epsilon = 1e-12);
        assert_relative_eq!(after / before, 2.0 / 3.0, epsilon = 1e-12);
    }

    #[test]
    fn rotor_plant_hovers_at_half_throttle_after_the_motor_lag() {
        let mut s = Scenario {
            disturbance: crate::disturbance::Disturbance { scale: 0.0, ..Default::default() },
            ..Default::default()
        };
        s.actuator.model = ActuatorModel::Rotors;
        let hover = 2.4 * 9.8 / (4.0 * s.actuator.rotors.max_thrust);
        let x0 = PlantState {
            position: Vector3::new(0.0, 0.0, 10.0),
            rotor_thrust: Vector4::repeat(2.4 * 9.8 / 4.0),
            ..Default::default()
        };
        let mut p = Plant::new(&s, x0, 1e-3);
        for _ in 0..2000 {
            p.step(&ActuatorInput::Motors(Vector4::repeat(hover)));
        }
        assert_relative_eq!(p.state().position, Vector3::new(0.0, 0.0, 10.0), epsilon = 1e-9);
    }

    #[test]
    fn a_weak_motor_scales_its_rotor_thrust() {
        let mut s = Scenario {
            disturbance: crate::disturbance::Disturbance { scale: 0.0, ..Default::default() },
            ..Default::default()
        };
        s.actuator.model = ActuatorModel::Rotors;
        let mut p = Plant::new(&s, PlantState::default(), 1e-3);
        p.set_motor_efficiency(Vector4::new(1.0, 0.5, 1.0, 1.0));
        for _ in 0..1000 {
            p.step(&ActuatorInput::Motors(Vector4::repeat(0.5)));
        }
        let t = p.state().rotor_thrust / s.actuator.rotors.max_thrust;
        assert_relative_eq!(t, Vector4::new(0.5, 0.25, 0.5, 0.5), epsilon = 1e-9);
    }

    #[test]
    fn the_inertia_scale_multiplies_the_schedule_and_one_changes_nothing() {
        let s = Scenario::default();
        let mut p = Plant::new(&s, PlantState::default(), 1e-3);
        let w = *p.weights();
        p.set_inertia_scale(Vector3::repeat(1.0));
        assert_eq!(*p.weights(), w);
        p.set_inertia_scale(Vector3::new(1.5, 1.0, 2.0));
        assert_relative_eq!(p.inertia(), Vector3::new(0.24, 0.16, 0.64), epsilon = 1e-15);
        assert_relative_eq!(p.weights().w3, Vector3::new(1.0 / 0.24, 6.25, 1.0 / 0.64), epsilon = 1e-12);
        let zero = ActuatorInput::Wrench { thrust: 0.0, torque: Vector3::zeros() };
        for _ in 0..4000 {
            p.step(&zero);
        }
        // The schedule's 1.5x switch at 4 s lands under the scale.
        assert_relative_eq!(p.inertia(), Vector3::new(0.36, 0.24, 0.96), epsilon = 1e-15);
    }

    #[test]
    fn mass_wind_and_extra_disturbance_reach_the_right_hand_side() {
        let mut s = Scenario { ground: false, ..Default::default() };
        s.disturbance.scale = 0.0;
        let mut p = Plant::new(&s, PlantState::default(), 1e-3);
        let u = ActuatorInput::Wrench { thrust: 2.4 * 9.8, torque: Vector3::zeros() };
        assert_relative_eq!(p.rhs(0.0, p.state(), &u).velocity, Vector3::zeros(), epsilon = 1e-12);
        p.set_mass_scale(2.0);
        assert_relative_eq!(p.rhs(0.0, p.state(), &u).velocity.z, -4.9, epsilon = 1e-12);
        p.set_mass_scale(1.0);
        p.set_wind(Vector3::new(2.0, 0.0, 0.0));
        assert_relative_eq!(p.rhs(0.0, p.state(), &u).velocity.x, 2.0 * 0.95 / 2.4, epsilon = 1e-12);
        let extra = crate::disturbance::Disturbance { scale: 1.5, ..Default::default() }.compile();
        p.set_extra_disturbance(Some(extra));
        assert_relative_eq!(p.disturbance(0.0), Vector3::new(0.0, 0.6, 0.0), epsilon = 1e-15);
        assert_relative_eq!(p.rhs(0.0, p.state(), &u).rates, Vector3::new(0.0, 0.6, 0.0), epsilon = 1e-15);
    }

    #[test]
    fn ground_holds_a_vehicle_without_thrust() {
        let s = Scenario { ground: true, ..Default::default() };
        let mut p = Plant::new(&s, PlantState::default(), 1e-3);
        for _ in 0..100 {
            p.step(&ActuatorInput::Wrench { thrust: 0.0, torque: Vector3::zeros() });
        }
        assert_eq!(p.state().position.z, 0.0);
        assert!(p.on_ground());
    }
}
