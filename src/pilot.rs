//! The autopilot's core, independent of any socket: each lockstep step it takes the simulated
//! time and the measured state and returns the actuator command. Flight phase → command →
//! cascade (outer loop every `POS_LOOP_HZ`, rate loop every step) → mixer.

use crate::control::cascade::Outer;
use crate::control::guard::{Guard, Observation};
use crate::control::hover::{HoverConfig, HoverIntegrator};
use crate::control::mixer::Mixer;
use crate::control::rate::{RateInput, RateKind, RateLaw, RateState, Saturation};
use crate::control::{Cascade, CascadeOutput, CascadeState, Measurement, Reference, V3};
use crate::flight::battery::{BatteryMonitor, BatteryReading, LowBatteryAction};
use crate::flight::bounds::VelocityLimits;
use crate::flight::geofence::{Action as FenceAction, Fence, Zone};
use crate::flight::mission::{Mission, Progress};
use crate::flight::plan::Plan;
use crate::flight::step_rate::StepRate;
use crate::flight::sticks::{StickLimits, Sticks};
use crate::flight::{Action, Command, Conventions, Event, Flight, FlightLimits, Mode, Phase};
use crate::params::{Param, ParamStore};
use crate::tuning::control_config;
use hil::Actuation;

/// Parameters that the running loop cannot take while armed (the plant's rate and the
/// actuator encoding are fixed for a flight).
const FIXED_WHILE_ARMED: [Param; 4] = [Param::RATE_LOOP_HZ, Param::HIL_ACT_MODE, Param::POS_LOOP_HZ, Param::EST_SOURCE];

/// The vehicle: parameters, flight state machine, controllers.
pub struct Pilot {
    params: ParamStore,
    cascade: Cascade,
    mixer: Mixer,
    flight: Flight,
    plan: Plan,
    control: Option<CascadeState>,
    held_outer: Option<Outer>,
    /// `time_usec` of the last position-loop sample.
    last_outer_usec: Option<u64>,
    last_time_usec: Option<u64>,
    /// The plant's step rate against RATE_LOOP_HZ (a warning on a mismatch).
    step_rate: StepRate,
    /// Loop settings read from the parameters once (not by name on every step).
    loops: Loops,
    /// The last measurement and controller output (telemetry reads these).
    pub last_measurement: Option<Measurement>,
    pub last_output: Option<CascadeOutput>,
    /// What happened that the operator should hear of (plan steps refused), for the shell to
    /// log; drained with [`Pilot::take_notices`].
    notices: Vec<String>,
    /// The guard on the adaptive rate laws (`control::guard`); once tripped, the PID law flies
    /// until the next arming or a write of RATE_CTRL.
    guard: Guard,
    /// The axes the mixer cut at the last step (the adaptive laws hold their estimates there).
    saturation: Saturation,
    /// The reference the outer loop tracked at the last step (None while disarmed).
    last_reference: Option<Reference>,
    /// Counts the parameter writes (the flight log diffs the table when it changes).
    params_generation: u64,
    /// The vertical integral action's estimate (MPC_USE_HTE; `control::hover`).
    hover: HoverIntegrator,
}

/// The per-step settings of the loop.
#[derive(Clone, Copy, Debug)]
struct Loops {
    rate_hz: f64,
    /// The position loop's period (1 / POS_LOOP_HZ), µs: it samples when this much of the
    /// plant's time has passed, whatever the plant's step.
    outer_period_us: u64,
    wrench: bool,
}

fn loops_of(p: &ParamStore) -> Loops {
    let rate_hz = p.get(Param::RATE_LOOP_HZ);
    Loops {
        rate_hz,
        outer_period_us: (1e6 / p.get(Param::POS_LOOP_HZ)).round().max(1.0) as u64,
        wrench: p.get(Param::HIL_ACT_MODE) as i32 == 1,
    }
}

fn limits_of(p: &ParamStore) -> FlightLimits {
    FlightLimits {
        takeoff_speed: p.get(Param::MPC_TKO_SPEED),
        land_speed: p.get(Param::MPC_LAND_SPEED),
        cruise_speed: p.get(Param::MPC_XY_CRUISE),
        accel: p.get(Param::MPC_ACC_HOR),
        rtl_altitude: p.get(Param::RTL_RETURN_ALT),
        setpoint_timeout: p.get(Param::COM_OF_LOSS_T),
        hold_before_land: p.get(Param::COM_OBL_LAND_T),
        disarm_after_landing: p.get(Param::COM_DISARM_LAND),
        takeoff_altitude: p.get(Param::MIS_TAKEOFF_ALT),
        acceptance_radius: p.get(Param::NAV_ACC_RAD),
        altitude_radius: p.get(Param::NAV_MC_ALT_RAD),
        yaw_timeout: p.get(Param::MIS_YAW_TMT),
        yaw_error: p.get(Param::MIS_YAW_ERR).to_radians(),
        yaw_mode: p.get(Param::MPC_YAW_MODE) as i32,
        first_waypoint_distance: p.get(Param::MIS_DIST_1WP),
        sticks: StickLimits {
            horizontal: p.get(Param::MPC_VEL_MANUAL),
            up: p.get(Param::MPC_Z_VEL_MAX_UP),
            down: p.get(Param::MPC_Z_VEL_MAX_DN),
            yaw_rate: p.get(Param::MPC_MAN_Y_MAX).to_radians(),
        },
        stick_timeout: p.get(Param::COM_RC_LOSS_T),
        stick_fail_delay: p.get(Param::COM_FAIL_ACT_T),
        stick_loss_action: p.get(Param::NAV_RC_ACT) as i32,
        speed_factor: 1.0,
        setpoint_velocity: VelocityLimits {
            horizontal: p.get(Param::MPC_XY_VEL_MAX),
            up: p.get(Param::MPC_Z_VEL_MAX_UP),
            down: p.get(Param::MPC_Z_VEL_MAX_DN),
        },
        max_tilt: p.get(Param::MPC_TILTMAX_AIR).to_radians(),
        link_timeout: p.get(Param::COM_DL_LOSS_T),
        link_loss_action: p.get(Param::NAV_DLL_ACT) as i32,
        offboard_loss_action: p.get(Param::COM_OBL_RC_ACT) as i32,
    }
}

/// The geofence's limits and action from the parameters (its zones come from the fence plan).
fn fence_limits(p: &ParamStore, fence: &mut Fence) {
    fence.max_horizontal = p.get(Param::GF_MAX_HOR_DIST);
    fence.max_vertical = p.get(Param::GF_MAX_VER_DIST);
    fence.action = FenceAction::from_param(p.get(Param::GF_ACTION) as i32);
}

/// The battery failsafe's thresholds and action from the parameters.
fn battery_limits(p: &ParamStore, battery: &mut BatteryMonitor) {
    battery.action = LowBatteryAction::from_param(p.get(Param::COM_LOW_BAT_ACT) as i32);
    (battery.low, battery.critical, battery.emergency) =
        (p.get(Param::BAT_LOW_THR), p.get(Param::BAT_CRIT_THR), p.get(Param::BAT_EMERGEN_THR));
}

/// `reference` with the vertical integral action's estimate b̂ added to its acceleration
/// feed-forward (so U_z of eq (7) gains b̂), after one integrator sample of `ts` seconds on the
/// altitude error; frozen while not `flying` or landed with nothing to climb to; `reference` itself (and the estimate
/// reset) when MPC_USE_HTE is off (`config` None).
fn with_hover_bias(
    hover: &mut HoverIntegrator,
    config: Option<HoverConfig>,
    (flying, landed): (bool, bool),
    reference: &Reference,
    m: &Measurement,
    ts: f64,
) -> Reference {
    let Some(config) = config else {
        hover.reset();
        return *reference;
    };
    // On the ground with nothing above to climb to, the altitude error says nothing about
    // the hover thrust; a take-off (the reference above) integrates, so a vehicle too heavy
    // for its model still lifts off.
    let frozen = !flying || (landed && reference.position.z <= m.position.z);
    hover.sample(&config, m.position.z - reference.position.z, ts, frozen);
    let mut biased = *reference;
    biased.acceleration.z += hover.bias();
    biased
}

fn mixer_of(p: &ParamStore) -> Mixer {
    crate::tuning::mixer(p)
}

impl Pilot {
    pub fn new(params: ParamStore, plan: Plan) -> Self {
        let mut flight = Flight::new(limits_of(&params));
        fence_limits(&params, &mut flight.fence);
        battery_limits(&params, &mut flight.battery);
        Self {
            cascade: Cascade::new(control_config(&params)),
            mixer: mixer_of(&params),
            flight,
            loops: loops_of(&params),
            params,
            plan,
            control: None,
            held_outer: None,
            last_outer_usec: None,
            last_time_usec: None,
            step_rate: StepRate::default(),
            last_measurement: None,
            last_output: None,
            notices: Vec::new(),
            guard: Guard::default(),
            saturation: Saturation::NONE,
            last_reference: None,
            params_generation: 0,
            hover: HoverIntegrator::default(),
        }
    }

    /// What the operator should hear of since the last call.
    pub fn take_notices(&mut self) -> Vec<String> {
        std::mem::take(&mut self.notices)
    }

    /// True when [`Self::take_notices`] has something.
    pub fn has_notices(&self) -> bool {
        !self.notices.is_empty()
    }

    pub fn params(&self) -> &ParamStore {
        &self.params
    }

    pub fn phase(&self) -> Phase {
        self.flight.phase
    }

    pub fn mode(&self) -> Mode {
        self.flight.mode()
    }

    pub fn armed(&self) -> bool {
        self.flight.armed()
    }

    pub fn flying(&self) -> bool {
        self.flight.flying()
    }

    /// Simulated time of the last step, s.
    pub fn time(&self) -> f64 {
        self.last_time_usec.unwrap_or(0) as f64 * 1e-6
    }

    /// True once a state measurement has arrived (a pre-arm check).
    pub fn has_state(&self) -> bool {
        self.last_measurement.is_some()
    }

    /// The rate law's effective estimates at the last step (telemetry).
    pub fn estimates(&self) -> Option<crate::control::rate::Estimates> {
        let (s, m, o) = (self.control?, self.last_measurement?, self.last_output?);
        Some(self.cascade.estimates(&s, &m.rates, &o.rate_command))
    }

    /// Applies an action now (from a plan or a ground station).
    pub fn apply(&mut self, action: &Action) -> Result<(), &'static str> {
        let m = self.last_measurement.unwrap_or_default();
        self.flight.apply(action, self.time(), &m)
    }

    /// The rate law's state at the last step (ASMC's K̂ is in `gain`); None while disarmed.
    pub fn rate_state(&self) -> Option<RateState> {
        self.control.map(|c| c.rate)
    }

    /// The reference (η1d, η̇1d, ψd) the outer loop tracked at the last step.
    pub fn reference(&self) -> Option<Reference> {
        self.last_reference
    }

    /// The last sticks and the simulated time (s) they arrived at.
    pub fn sticks(&self) -> Option<(Sticks, f64)> {
        self.flight.sticks()
    }

    /// Changes whenever a parameter is written ([`Self::set_param`]).
    pub fn params_generation(&self) -> u64 {
        self.params_generation
    }

    /// Checks and sets a parameter, applying it to the running controllers. A change of the rate
    /// controller in flight hands over bumplessly (the new law starts from the last torque).
    pub fn set_param(&mut self, param: Param, value: f64) -> Result<f64, String> {
        let q = ParamStore::check(param, value, None).map_err(|e| e.to_string())?;
        if self.armed() && FIXED_WHILE_ARMED.contains(&param) && q != self.params.get(param) {
            return Err(format!("{} cannot change while armed", param.name()));
        }
        let flying_kind = self.cascade.rate.kind();
        let mut next = self.params.clone();
        next.set(param, q).map_err(|e| e.to_string())?;
        let config = control_config(&next);
        self.params = next;
        self.params_generation += 1;
        self.mixer = mixer_of(&self.params);
        // A speed set by DO_CHANGE_SPEED stays until MPC_XY_CRUISE itself is set.
        let FlightLimits { cruise_speed, speed_factor, .. } = self.flight.limits;
        self.flight.limits = FlightLimits { speed_factor, ..limits_of(&self.params) };
        if param != Param::MPC_XY_CRUISE {
            self.flight.limits.cruise_speed = cruise_speed;
        }
        fence_limits(&self.params, &mut self.flight.fence);
        battery_limits(&self.params, &mut self.flight.battery);
        self.loops = loops_of(&self.params);
        let mut new_cascade = Cascade::new(config);
        // The guard's PID stays until the operator chooses a law (any write of RATE_CTRL).
        if param == Param::RATE_CTRL {
            self.guard.reset();
        } else if self.guard.tripped().is_some() {
            new_cascade.rate = new_cascade.config.rate_controller_of(RateKind::Pid);
        }
        if let (Some(state), Some(m), Some(o)) = (self.control.as_mut(), self.last_measurement, self.last_output) {
            if new_cascade.rate.kind() != flying_kind {
                let input = RateInput { rates: m.rates, command: o.rate_command };
                state.rate = new_cascade.rate.bumpless_state(&input, &o.torque);
            }
        }
        self.cascade = new_cascade;
        Ok(q)
    }

    /// The plant's battery reading (checked by the battery failsafe at the next step).
    pub fn set_battery(&mut self, reading: BatteryReading) {
        self.flight.battery.set_reading(reading);
    }

    /// Whether the estimator's horizontal position can be flown on (checked by the
    /// position-loss failsafe at the next step).
    pub fn set_position_valid(&mut self, valid: bool) {
        self.flight.set_position_valid(valid);
    }

    /// The battery failsafe: reading, thresholds and level (telemetry).
    pub fn battery(&self) -> &BatteryMonitor {
        &self.flight.battery
    }

    /// The simulator restarted (a new session back at time zero): controllers start afresh, the flight
    /// phase and its targets are kept so the flight resumes.
    pub fn simulator_reset(&mut self) {
        self.release_guard();
        self.control = None;
        self.held_outer = None;
        self.hover.reset();
        self.last_time_usec = None;
        self.last_outer_usec = None;
        self.step_rate.reset();
        self.flight.rebase();
    }

    /// One lockstep step at `time_usec` with the state `m`.
    pub fn step(&mut self, time_usec: u64, m: &Measurement) -> Actuation {
        let ts = match self.last_time_usec {
            Some(prev) if time_usec > prev => {
                if let Some(warning) = self.step_rate.observe(time_usec - prev, self.loops.rate_hz) {
                    self.flight.notice(warning, true);
                }
                (time_usec - prev) as f64 * 1e-6
            }
            _ => 1.0 / self.loops.rate_hz,
        };
        self.last_time_usec = Some(time_usec);
        self.last_measurement = Some(*m);
        let t = time_usec as f64 * 1e-6;
        for a in self.plan.due(t) {
            if let Err(why) = self.flight.apply(&a, t, m) {
                self.notices.push(format!("plan step {a:?} at t = {t:.3} s refused: {why}"));
            }
        }
        for (p, v) in self.plan.due_params(t) {
            if let Err(why) = self.set_param(p, v) {
                self.notices.push(format!("plan step {} = {v} at t = {t:.3} s refused: {why}", p.name()));
            }
        }
        let (reference, attitude) = match self.flight.update(t, m) {
            Command::Off => {
                self.release_guard();
                self.saturation = Saturation::NONE;
                self.control = None;
                self.held_outer = None;
                self.last_output = None;
                self.last_reference = None;
                self.hover.reset();
                return Actuation::Off;
            }
            Command::Track(r) => (r, None),
            Command::Attitude { euler, thrust } => {
                (crate::control::Reference::hold(m.position, euler.z), Some((euler, thrust)))
            }
        };
        self.last_reference = Some(reference);
        let outer_ts = self.outer_due(time_usec, ts);
        let state = self.control.get_or_insert_with(|| self.cascade.initial_state(&reference, m));
        if let Some((euler, thrust)) = attitude {
            self.held_outer =
                Some(Outer { virtual_control: V3::zeros(), thrust, attitude_command: euler, yaw_rate: 0.0 });
        } else if let Some(outer_ts) = outer_ts {
            let (flying, landed) = (self.flight.flying(), self.flight.landed());
            let hover = self.cascade.config.hover;
            let reference = with_hover_bias(&mut self.hover, hover, (flying, landed), &reference, m, outer_ts);
            self.held_outer = Some(self.cascade.outer_sample(&reference, m));
            self.last_outer_usec = Some(time_usec);
        }
        let o = self.held_outer.expect("set above");
        let c = self.cascade.inner_sample_limited(&o, m, state, ts, &self.saturation);
        let c = self.guard_rate_law(c, m, ts);
        self.last_output = Some(c);
        let model = &self.cascade.config.model;
        self.flight.set_thrust_ratio(c.thrust / (model.mass * model.gravity));
        if self.loops.wrench {
            self.saturation = Saturation::NONE;
            Actuation::Wrench { thrust: c.thrust, torque: c.torque }
        } else {
            let motors = self.mixer.mix(c.thrust, &c.torque);
            self.saturation = self.mixer.saturation(&c.torque, &motors);
            Actuation::Motors([motors[0], motors[1], motors[2], motors[3]])
        }
    }

    /// The position loop's sample time when it is due at `time_usec` (step `ts` s): once
    /// [`Loops::outer_period_us`] of the plant's time has passed since its last sample (half a
    /// step early counts, so a period that is a whole number of steps samples on the step).
    fn outer_due(&self, time_usec: u64, ts: f64) -> Option<f64> {
        let period = self.loops.outer_period_us;
        let (Some(last), Some(_)) = (self.last_outer_usec, self.held_outer) else { return Some(period as f64 * 1e-6) };
        let since = time_usec.saturating_sub(last);
        let half_step = (ts * 0.5e6) as u64;
        (since + half_step >= period).then_some(since as f64 * 1e-6)
    }

    /// On the ground, by the land detector (`flight::land_detector`).
    pub fn landed(&self) -> bool {
        self.flight.landed()
    }

    /// The vertical integral action's estimate b̂, m/s² (the hover thrust is m (g + b̂));
    /// `None` while MPC_USE_HTE is off.
    pub fn hover_bias(&self) -> Option<f64> {
        self.cascade.config.hover.map(|_| self.hover.bias())
    }

    /// The rate-law guard after one sample with output `c` (`control::guard`): on a trip the
    /// PID law flies from this sample on, bumplessly, and a STATUSTEXT names the trigger.
    fn guard_rate_law(&mut self, mut c: CascadeOutput, m: &Measurement, ts: f64) -> CascadeOutput {
        let (Some(config), Some(state)) = (self.cascade.config.guard, self.control.as_mut()) else { return c };
        if !self.flight.flying() {
            self.guard.pause();
            return c;
        }
        let obs = Observation {
            state: state.rate,
            input: RateInput { rates: m.rates, command: c.rate_command },
            torque: c.torque,
            saturation: self.saturation,
        };
        let pid = &self.cascade.config.pid;
        if let Some(h) = self.guard.supervise(&config, &mut self.cascade.rate, pid, &mut state.rate, &obs, ts) {
            c.torque = h.torque;
            self.flight.notice(h.trip.notice(h.from), true);
        }
        c
    }

    /// Releases a tripped guard: the configured rate law flies again (a new flight).
    fn release_guard(&mut self) {
        if self.guard.tripped().is_some() {
            self.cascade.rate = self.cascade.config.rate_controller();
        }
        self.guard.reset();
    }

    /// The guard's trip, while the PID law flies because of it.
    pub fn rate_guard_trip(&self) -> Option<crate::control::guard::Trip> {
        self.guard.tripped()
    }

    /// The rate law flying now (RATE_CTRL's, or PID after a guard trip).
    pub fn rate_law(&self) -> RateKind {
        self.cascade.rate.kind()
    }

    /// Sets where home is (paper frame).
    pub fn set_home(&mut self, home: V3) {
        self.flight.home = home;
    }

    /// Home in the paper frame (DO_SET_HOME moves it).
    pub fn home(&self) -> V3 {
        self.flight.home
    }

    /// How the ground-station identity flies (the link's personality decides).
    pub fn set_conventions(&mut self, conventions: Conventions) {
        self.flight.conventions = conventions;
    }

    /// Simulated seconds per wall-clock second, measured by the shell: client timeouts
    /// scale with it.
    /// A ground station's HEARTBEAT arrived: the data link is alive.
    pub fn ground_station_heartbeat(&mut self) {
        self.flight.ground_station_heartbeat();
    }

    /// The failsafe flying the vehicle, if any.
    pub fn failsafe(&self) -> Option<crate::flight::failsafe::Failsafe> {
        self.flight.failsafe()
    }

    pub fn set_speed_factor(&mut self, factor: f64) {
        if factor.is_finite() {
            self.flight.limits.speed_factor = factor.clamp(1.0, 1e6);
        }
    }

    /// Replaces the mission (switched atomically, also in flight).
    pub fn set_mission(&mut self, mission: Mission) {
        let m = self.last_measurement.unwrap_or_default();
        self.flight.set_mission(mission, self.time(), &m);
    }

    /// The mission and the progress through it.
    pub fn mission(&self) -> (&Mission, &Progress) {
        self.flight.mission()
    }

    /// Replaces the geofence's zones.
    pub fn set_fence_zones(&mut self, zones: Vec<Zone>) {
        self.flight.fence.zones = zones;
    }

    /// The geofence, and whether it is breached now.
    pub fn fence(&self) -> (&Fence, bool) {
        (&self.flight.fence, self.flight.fence_breached())
    }

    /// Replaces the rally points (paper frame).
    pub fn set_rally(&mut self, points: Vec<V3>) {
        self.flight.rally = points;
    }

    /// What the flight layer reported since the last call (mission progress, failsafes).
    pub fn take_events(&mut self) -> Vec<Event> {
        self.flight.take_events()
    }

    /// True when [`Self::take_events`] has something.
    pub fn has_events(&self) -> bool {
        self.flight.has_events()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::rate::RateKind;

    #[test]
    fn switching_the_rate_controller_in_flight_keeps_the_torque() {
        let mut p = Pilot::new(ParamStore::default(), Plan::default());
        let m = Measurement { position: V3::new(0.0, 0.0, 5.0), rates: V3::new(0.1, -0.2, 0.05), ..Default::default() };
        p.step(0, &m);
        p.apply(&Action::Arm).unwrap();
        p.flight.phase = Phase::Hold { target: V3::new(1.0, 0.0, 5.0), yaw: 0.0 };
        for k in 1..50 {
            p.step(k * 1000, &m);
        }
        let before = p.last_output.unwrap().torque;
        for kind in [RateKind::Pid, RateKind::NewScheme, RateKind::Ecaa] {
            p.set_param(Param::RATE_CTRL, kind.index() as f64).unwrap();
            // Same input, new law: the first torque equals the last one.
            let state = p.control.unwrap();
            let o = p.last_output.unwrap();
            let input = RateInput { rates: m.rates, command: o.rate_command };
            let (tau, _) = p.cascade.rate.evaluate(&state.rate, &input);
            assert!((tau - before).norm() < 1e-9 * (1.0 + before.norm()), "{kind:?}: {tau} vs {before}");
        }
    }

    /// The times (µs) at which the position loop sampled over `steps` steps `dt_us` apart,
    /// holding at 5 m, and the warnings said.
    fn outer_samples(dt_us: u64, steps: u64) -> (Vec<u64>, Vec<String>) {
        let mut params = ParamStore::default();
        params.set(Param::POS_LOOP_HZ, 250.0).unwrap();
        let mut p = Pilot::new(params, Plan::default());
        let m = Measurement { position: V3::new(0.0, 0.0, 5.0), ..Default::default() };
        p.step(0, &m);
        p.apply(&Action::Arm).unwrap();
        p.flight.phase = Phase::Hold { target: V3::new(1.0, 0.0, 5.0), yaw: 0.0 };
        let mut samples = Vec::new();
        for k in 1..=steps {
            p.step(k * dt_us, &m);
            if p.last_outer_usec == Some(k * dt_us) {
                samples.push(k * dt_us);
            }
        }
        let warnings = p
            .flight
            .take_events()
            .into_iter()
            .filter_map(|e| match e {
                Event::Notice { text, warning: true } => Some(text),
                _ => None,
            })
            .collect();
        (samples, warnings)
    }

    #[test]
    fn the_position_loop_samples_in_plant_seconds_and_another_step_rate_is_announced() {
        // RATE_LOOP_HZ 1000, POS_LOOP_HZ 250, a 1 kHz plant: every 4th step, silently.
        let (at_1khz, said) = outer_samples(1000, 400);
        assert_eq!(at_1khz.len(), 100);
        assert!(at_1khz.windows(2).all(|w| w[1] - w[0] == 4000), "{:?}", &at_1khz[..5]);
        assert!(said.is_empty(), "{said:?}");
        // A 250 Hz plant under the same parameters: every step is 4 ms, so every step samples
        // (a step counter would sample every 16 ms), and one warning names the rates.
        let (at_250hz, said) = outer_samples(4000, 100);
        assert_eq!(at_250hz.len(), 100);
        assert_eq!(said.len(), 1, "{said:?}");
        assert!(said[0].contains("250 Hz"), "{said:?}");
        // A 100 Hz plant: every step (10 ms > 4 ms).
        assert_eq!(outer_samples(10_000, 50).0.len(), 50);
    }

    #[test]
    fn the_loop_rate_cannot_change_while_armed() {
        let mut p = Pilot::new(ParamStore::default(), Plan::default());
        p.step(0, &Measurement::default());
        p.apply(&Action::Arm).unwrap();
        assert!(p.set_param(Param::RATE_LOOP_HZ, 2000.0).is_err());
        assert_eq!(p.params().get(Param::RATE_LOOP_HZ), 1000.0);
        assert!(p.set_param(Param::AC_K1_P, 30.0).is_ok());
    }
}
