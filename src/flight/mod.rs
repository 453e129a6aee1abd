//! The vehicle's brain: what to fly now, decided from simulated time, the measured state and
//! events. It hands the cascade a [`Command`]: a [`Reference`] for the position loop, an
//! attitude set point for the attitude loop, or nothing (motors off).
//!
//! Phases: disarmed, idle (armed on the ground), take-off, hold (loiter, or position mode
//! driven by sticks), move (a straight glide to a point: goto, reposition), follow (a
//! trajectory), return to launch (to home or the nearest rally point), land, offboard
//! (external set points, with a hold-then-land fallback when they stop) and mission
//! ([`mission`], flown by [`legs`]). Ground stations and timed plans both drive it through
//! [`Flight::apply`], one handler per [`Action`] ([`actions`]); refusals come back as text.
//! The geofence ([`geofence`]) is checked on every update while flying, the battery
//! ([`battery`]) on every new reading. What the ground
//! stations should hear of (mission progress, failsafes) is queued as [`Event`]s.
//!
//! Timeouts against a client's wall-clock cadence (offboard set points, sticks) are
//! multiplied by the simulation's speed factor ([`FlightLimits::speed_factor`]), as PX4's
//! SITL does, so that a sped-up simulation does not see a healthy stream as lost.

pub mod actions;
pub mod battery;
pub mod bounds;
pub mod failsafe;
pub mod geofence;
pub mod land_detector;
pub mod legs;
pub mod mission;
pub mod path;
pub mod plan;
pub mod step_rate;
pub mod sticks;

use crate::control::trajectory::{Reference, Trajectory};
use crate::control::{Measurement, V3};
pub use legs::{Leg, Yaw};
pub use mission::Event;
use mission::{Mission, Progress};
use path::Path;
use sticks::{StickLimits, Sticks};

/// Below this height (m) an armed vehicle that has not taken off counts as on the ground.
pub const GROUND_HEIGHT: f64 = 0.5;
/// A set point that arrived this long (s of the client's time) before a switch to offboard
/// is taken as the first one (MAVSDK sends its first set point with the mode change).
pub const SETPOINT_FRESH: f64 = 0.5;

/// An external set point (offboard / guided), paper frame (North-West-Up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Setpoint {
    /// Position and/or velocity (either may be absent), yaw or yaw rate.
    Position { position: Option<V3>, velocity: Option<V3>, yaw: Option<f64>, yaw_rate: Option<f64> },
    /// Attitude (φ, θ, ψ) and total thrust (N).
    Attitude { euler: V3, thrust: f64 },
}

/// Something the vehicle is told to do. Positions in the paper frame (North-West-Up), m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Action {
    Arm,
    Disarm,
    /// Climb vertically to this height above the current point, then hold.
    Takeoff {
        altitude: f64,
    },
    /// Hold this point now (a step in the set point, as a position-step test needs).
    Goto {
        position: V3,
        yaw: f64,
    },
    /// Glide to this point at the cruise speed, then hold (DO_REPOSITION).
    Reposition {
        position: V3,
        yaw: Option<f64>,
    },
    /// Hold the current position (loiter).
    Hold,
    /// Position mode (PX4 POSCTL, ArduCopter POSHOLD): a hold that the sticks move.
    PositionHold,
    /// Follow a trajectory; its time starts when the action is applied (or at t = 0).
    Follow {
        trajectory: Trajectory,
        start_now: bool,
    },
    /// Descend at the landing speed and disarm on touchdown.
    Land,
    /// Climb to the return altitude, fly home (or to the nearest rally point), land.
    ReturnToLaunch,
    /// Enter offboard: follow external set points (`guided`: ArduPilot's GUIDED, which holds
    /// instead of landing when they stop).
    Offboard {
        guided: bool,
    },
    /// A new external set point.
    Setpoint(Setpoint),
    /// Cruise speed for moves, m/s.
    ChangeSpeed(f64),
    /// The mission mode (PX4 AUTO.MISSION, ArduCopter AUTO): start or resume the mission
    /// (ArduCopter on the ground waits for [`Action::MissionStart`]).
    Mission,
    /// MAV_CMD_MISSION_START: start the mission now, from `first` if given.
    MissionStart {
        first: Option<usize>,
    },
    /// DO_PAUSE_CONTINUE: pause (`false`: hold) or continue the mission.
    PauseContinue(bool),
    /// Make a mission item the current one (in flight the vehicle flies to it).
    SetCurrent(usize),
    /// Stick positions (MANUAL_CONTROL, RC_CHANNELS_OVERRIDE).
    Sticks(Sticks),
}

/// Legs of a return to launch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RtlLeg {
    Climb,
    Return,
}

/// The flight phase.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Phase {
    Disarmed,
    /// Armed on the ground, waiting for a take-off.
    Idle,
    /// Climbing to a hover point at the take-off speed.
    Takeoff {
        target: V3,
        yaw: f64,
    },
    Hold {
        target: V3,
        yaw: f64,
    },
    /// A glide to a point; `guided`: ArduPilot's GUIDED goto (the mode stays GUIDED).
    Move {
        path: Path,
        yaw: f64,
        guided: bool,
    },
    Follow {
        trajectory: Trajectory,
        t0: f64,
    },
    ReturnToLaunch {
        leg: RtlLeg,
        path: Path,
        yaw: f64,
    },
    Land {
        x: f64,
        y: f64,
        yaw: f64,
    },
    Offboard {
        setpoint: Option<Setpoint>,
        last: f64,
        guided: bool,
        hold: Option<V3>,
        yaw: f64,
    },
    /// Flying the current mission item.
    Mission {
        leg: Leg,
    },
}

/// The mode a ground station sees (encoded per personality by the link).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    Hold,
    Takeoff,
    Land,
    ReturnToLaunch,
    Offboard,
    Guided,
    Position,
    Mission,
}

/// Limits of the automatic phases (PX4 names in the parameter registry).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlightLimits {
    /// MPC_TKO_SPEED, m/s.
    pub takeoff_speed: f64,
    /// MPC_LAND_SPEED, m/s.
    pub land_speed: f64,
    /// MPC_XY_CRUISE, m/s.
    pub cruise_speed: f64,
    /// MPC_ACC_HOR, m/s².
    pub accel: f64,
    /// RTL_RETURN_ALT above home, m.
    pub rtl_altitude: f64,
    /// Set points older than this (s of the client's time) count as lost (COM_OF_LOSS_T).
    pub setpoint_timeout: f64,
    /// After losing offboard set points: hold this long (s), then land (COM_OBL_LAND_T).
    pub hold_before_land: f64,
    /// Disarm this long (s) after touchdown (COM_DISARM_LAND).
    pub disarm_after_landing: f64,
    /// MIS_TAKEOFF_ALT, m: the take-off of a mission started on the ground climbs at least
    /// this high.
    pub takeoff_altitude: f64,
    /// NAV_ACC_RAD, m.
    pub acceptance_radius: f64,
    /// NAV_MC_ALT_RAD, m.
    pub altitude_radius: f64,
    /// MIS_YAW_TMT, s (negative: wait for the heading as long as it takes).
    pub yaw_timeout: f64,
    /// MIS_YAW_ERR, rad.
    pub yaw_error: f64,
    /// MPC_YAW_MODE.
    pub yaw_mode: i32,
    /// MIS_DIST_1WP, m (0: no limit).
    pub first_waypoint_distance: f64,
    /// Full-stick speeds of position mode.
    pub sticks: StickLimits,
    /// COM_RC_LOSS_T, s of the client's time.
    pub stick_timeout: f64,
    /// COM_FAIL_ACT_T, s: hold this long after losing the sticks, then take the action.
    pub stick_fail_delay: f64,
    /// NAV_RC_ACT: 0 keep holding, 1 hold, 2 return, 3 land.
    pub stick_loss_action: i32,
    /// Simulated seconds per wall-clock second (≥ 1): scales the client timeouts.
    pub speed_factor: f64,
    /// Velocity limits of external set points (MPC_XY_VEL_MAX, MPC_Z_VEL_MAX_UP / _DN).
    pub setpoint_velocity: bounds::VelocityLimits,
    /// MPC_TILTMAX_AIR, rad: the largest tilt of an attitude set point.
    pub max_tilt: f64,
    /// COM_DL_LOSS_T, s of the client's time.
    pub link_timeout: f64,
    /// NAV_DLL_ACT ([`failsafe::Reaction::of_link_loss`]).
    pub link_loss_action: i32,
    /// COM_OBL_RC_ACT ([`failsafe::Reaction::of_offboard_loss`]).
    pub offboard_loss_action: i32,
}

impl Default for FlightLimits {
    fn default() -> Self {
        Self {
            takeoff_speed: 1.0,
            land_speed: 0.7,
            cruise_speed: 5.0,
            accel: 1.5,
            rtl_altitude: 10.0,
            setpoint_timeout: 1.0,
            hold_before_land: 5.0,
            disarm_after_landing: 0.5,
            takeoff_altitude: 2.5,
            acceptance_radius: 10.0,
            altitude_radius: 0.8,
            yaw_timeout: -1.0,
            yaw_error: 12f64.to_radians(),
            yaw_mode: 0,
            first_waypoint_distance: 900.0,
            sticks: StickLimits::default(),
            stick_timeout: 0.5,
            stick_fail_delay: 5.0,
            stick_loss_action: 2,
            speed_factor: 1.0,
            setpoint_velocity: bounds::VelocityLimits::default(),
            max_tilt: 35f64.to_radians(),
            link_timeout: 10.0,
            link_loss_action: 0,
            offboard_loss_action: 0,
        }
    }
}

impl FlightLimits {
    /// A timeout against the client's wall clock, in simulated seconds.
    pub fn client_timeout(&self, seconds: f64) -> f64 {
        seconds * self.speed_factor.max(1.0)
    }
}

/// How the identity on the ground-station links flies (set by the link's personality).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Conventions {
    /// ArduCopter: AUTO on the ground waits for MISSION_START; PX4 takes off at once.
    pub mission_waits_for_start: bool,
    /// ArduCopter: LOITER takes sticks; PX4's AUTO.LOITER does not (POSCTL does).
    pub sticks_in_hold: bool,
}

/// What the flight layer asks of the controllers at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Command {
    /// Motors stopped.
    Off,
    /// Track this reference with the whole cascade.
    Track(Reference),
    /// Hold this attitude (φ, θ, ψ) with this total thrust (N): the position loop is bypassed.
    Attitude { euler: V3, thrust: f64 },
}

/// The state machine.
#[derive(Clone, Debug)]
pub struct Flight {
    pub phase: Phase,
    pub limits: FlightLimits,
    pub conventions: Conventions,
    /// Home in the paper frame (the local origin by default).
    pub home: V3,
    /// The mode shown while disarmed (what the next take-off enters).
    pub selected: Mode,
    /// The mission to fly, and where it stands.
    mission: Mission,
    progress: Progress,
    /// The geofence, and whether the vehicle is outside it now.
    pub fence: geofence::Fence,
    fence_breached: bool,
    /// Rally points: return to launch goes to the nearest.
    pub rally: Vec<V3>,
    /// The battery failsafe ([`battery`]).
    pub battery: battery::BatteryMonitor,
    /// How a hold shows: [`Mode::Hold`], or [`Mode::Position`] when position mode asked for it.
    hold_as: Mode,
    /// Time the current climb or descent started, and its start height.
    ramp: (f64, f64),
    /// When the landing vehicle was first seen on the ground (it disarms
    /// `disarm_after_landing` later).
    touchdown: Option<f64>,
    /// Landed or airborne, from contact and motion ([`land_detector`]).
    land: land_detector::LandDetector,
    now: f64,
    /// Time of the previous update (sticks integrate over it).
    last_update: f64,
    /// The last set point that arrived outside offboard (MAVSDK sends one with the mode switch).
    pending_setpoint: Option<(Setpoint, f64)>,
    /// The last sticks and when they came; when a live stream was declared lost.
    sticks: Option<(Sticks, f64)>,
    sticks_lost: Option<f64>,
    /// Where the return to launch under way lands.
    rtl_target: V3,
    /// The client-loss failsafes ([`failsafe`]).
    watch: failsafe::Watch,
    events: Vec<Event>,
}

impl Flight {
    pub fn new(limits: FlightLimits) -> Self {
        Self {
            phase: Phase::Disarmed,
            limits,
            conventions: Conventions::default(),
            home: V3::zeros(),
            selected: Mode::Hold,
            mission: Mission::default(),
            progress: Progress::default(),
            fence: geofence::Fence::default(),
            fence_breached: false,
            rally: Vec::new(),
            battery: battery::BatteryMonitor::default(),
            hold_as: Mode::Hold,
            ramp: (0.0, 0.0),
            touchdown: None,
            land: land_detector::LandDetector::default(),
            now: 0.0,
            last_update: 0.0,
            pending_setpoint: None,
            sticks: None,
            sticks_lost: None,
            rtl_target: V3::zeros(),
            watch: failsafe::Watch::default(),
            events: Vec::new(),
        }
    }

    pub fn armed(&self) -> bool {
        !matches!(self.phase, Phase::Disarmed)
    }

    /// The mode as a ground station sees it.
    pub fn mode(&self) -> Mode {
        match self.phase {
            Phase::Disarmed | Phase::Idle => self.selected,
            Phase::Takeoff { .. } if self.selected == Mode::Guided => Mode::Guided,
            Phase::Takeoff { .. } => Mode::Takeoff,
            Phase::Move { guided: true, .. } => Mode::Guided,
            Phase::Hold { .. } => self.hold_as,
            Phase::Move { .. } => Mode::Hold,
            Phase::Follow { .. } => Mode::Offboard,
            Phase::ReturnToLaunch { .. } => Mode::ReturnToLaunch,
            Phase::Land { .. } => Mode::Land,
            Phase::Offboard { guided: true, .. } => Mode::Guided,
            Phase::Offboard { .. } => Mode::Offboard,
            Phase::Mission { .. } => Mode::Mission,
        }
    }

    /// True in the air (any phase but disarmed and idle).
    pub fn flying(&self) -> bool {
        !matches!(self.phase, Phase::Disarmed | Phase::Idle)
    }

    /// On the ground, from contact and motion ([`land_detector`]).
    pub fn landed(&self) -> bool {
        self.land.landed()
    }

    /// The thrust just commanded over the modelled hover thrust (for the land detector).
    pub fn set_thrust_ratio(&mut self, ratio: f64) {
        self.land.set_thrust_ratio(ratio);
    }

    /// The last sticks and the time (s) they arrived at.
    pub fn sticks(&self) -> Option<(Sticks, f64)> {
        self.sticks
    }

    /// The mission and the progress through it.
    pub fn mission(&self) -> (&Mission, &Progress) {
        (&self.mission, &self.progress)
    }

    /// True while the fence is breached.
    pub fn fence_breached(&self) -> bool {
        self.fence_breached
    }

    /// What happened since the last call.
    pub fn take_events(&mut self) -> Vec<Event> {
        std::mem::take(&mut self.events)
    }

    /// True when [`Self::take_events`] has something.
    pub fn has_events(&self) -> bool {
        !self.events.is_empty()
    }

    /// Queues a STATUSTEXT for the ground stations (severity warning when `warning`); the
    /// pilot's rate-law guard announces through it too.
    pub fn notice(&mut self, text: String, warning: bool) {
        self.events.push(Event::Notice { text, warning });
    }

    fn path_to(&self, from: V3, to: V3, t: f64) -> Path {
        Path::new(from, to, t, self.limits.cruise_speed, self.limits.accel)
    }

    /// Where the reference currently is (the start of any new move).
    fn reference_point(&self, m: &Measurement) -> V3 {
        match self.phase {
            Phase::Hold { target, .. } => target,
            Phase::Offboard { hold: Some(h), .. } => h,
            Phase::Move { path, .. } | Phase::ReturnToLaunch { path, .. } => path.at(self.now, 0.0).position,
            Phase::Mission { leg } => leg.reference_point(self.now).unwrap_or(m.position),
            _ => m.position,
        }
    }

    /// The controllers' command at time `t`, advancing automatic phases.
    pub fn update(&mut self, t: f64, m: &Measurement) -> Command {
        self.now = t;
        let command = self.advance(t, m);
        let descent_lag = match &command {
            Command::Track(r) if r.velocity.z < 0.0 => m.position.z - r.position.z,
            _ => 0.0,
        };
        self.land.update(t, m, !matches!(command, Command::Off), descent_lag);
        self.check_fence(m);
        self.check_data_link(t, m);
        self.check_position(t, m);
        self.check_failsafe_landing(t, m);
        self.check_battery(m);
        self.last_update = t;
        command
    }

    fn advance(&mut self, t: f64, m: &Measurement) -> Command {
        match self.phase {
            Phase::Disarmed | Phase::Idle => Command::Off,
            Phase::Takeoff { target, yaw } => {
                let (r, done) = self.climb(target, yaw, t);
                if done {
                    // ArduPilot takes off in GUIDED and stays there; PX4 goes to AUTO.LOITER.
                    if self.selected == Mode::Guided {
                        self.phase = Phase::Offboard { setpoint: None, last: t, guided: true, hold: Some(target), yaw };
                    } else {
                        self.hold(target, yaw);
                    }
                }
                Command::Track(r)
            }
            Phase::Hold { target, yaw } => self.hold_update(target, yaw, t),
            Phase::Move { path, yaw, guided } => {
                if path.done(t) {
                    if guided {
                        self.phase =
                            Phase::Offboard { setpoint: None, last: t, guided: true, hold: Some(path.to), yaw };
                    } else {
                        self.hold(path.to, yaw);
                    }
                }
                Command::Track(path.at(t, yaw))
            }
            Phase::Follow { trajectory, t0 } => Command::Track(trajectory.at(t - t0)),
            Phase::ReturnToLaunch { leg, path, yaw } => {
                if path.done(t) {
                    match leg {
                        RtlLeg::Climb => {
                            let to = V3::new(self.rtl_target.x, self.rtl_target.y, path.to.z);
                            let path = self.path_to(path.to, to, t);
                            self.phase = Phase::ReturnToLaunch { leg: RtlLeg::Return, path, yaw };
                        }
                        RtlLeg::Return => {
                            self.ramp = (t, path.to.z);
                            self.phase = Phase::Land { x: path.to.x, y: path.to.y, yaw };
                        }
                    }
                }
                Command::Track(path.at(t, yaw))
            }
            Phase::Land { x, y, yaw } => match self.descend(x, y, yaw, t) {
                Some(r) => Command::Track(r),
                None => Command::Off,
            },
            Phase::Offboard { setpoint, last, guided, hold, yaw } => {
                self.offboard_update(setpoint, last, guided, hold, yaw, t, m)
            }
            Phase::Mission { leg } => self.mission_update(leg, t, m),
        }
    }

    /// The reference of a climb to `target` at the take-off speed (from [`Self::ramp`]), and
    /// whether it has arrived.
    fn climb(&self, target: V3, yaw: f64, t: f64) -> (Reference, bool) {
        let (t0, z0) = self.ramp;
        let z = z0 + self.limits.takeoff_speed * (t - t0);
        if z >= target.z {
            (Reference::hold(target, yaw), true)
        } else {
            let mut r = Reference::hold(V3::new(target.x, target.y, z), yaw);
            r.velocity.z = self.limits.takeoff_speed;
            (r, false)
        }
    }

    /// The reference of a descent over (x, y) at the landing speed; `None` once the vehicle
    /// has been on the ground for `disarm_after_landing` (it is disarmed then).
    fn descend(&mut self, x: f64, y: f64, yaw: f64, t: f64) -> Option<Reference> {
        if self.land.landed() {
            let since = *self.touchdown.get_or_insert(t);
            if t - since >= self.limits.disarm_after_landing {
                self.phase = Phase::Disarmed;
                self.touchdown = None;
                return None;
            }
        } else {
            self.touchdown = None;
        }
        let (t0, z0) = self.ramp;
        let mut r = Reference::hold(V3::new(x, y, z0 - self.limits.land_speed * (t - t0)), yaw);
        r.velocity.z = -self.limits.land_speed;
        Some(r)
    }

    /// True when the hold is position mode's: the sticks move it.
    fn sticks_move_hold(&self) -> bool {
        self.hold_as == Mode::Position || self.conventions.sticks_in_hold
    }

    /// A hold; in position mode the sticks fly it, and losing them holds, then takes the
    /// stick-loss action.
    fn hold_update(&mut self, target: V3, yaw: f64, t: f64) -> Command {
        if !self.sticks_move_hold() {
            return Command::Track(Reference::hold(target, yaw));
        }
        let Some((sticks, at)) = self.sticks else { return Command::Track(Reference::hold(target, yaw)) };
        if t - at <= self.limits.client_timeout(self.limits.stick_timeout) {
            self.sticks_lost = None;
            let dt = (t - self.last_update).clamp(0.0, 0.1);
            let (v, yaw_rate) = sticks.velocity(yaw, &self.limits.sticks);
            let (target, yaw) = (target + v * dt, yaw + yaw_rate * dt);
            self.phase = Phase::Hold { target, yaw };
            return Command::Track(Reference {
                position: target,
                velocity: v,
                acceleration: V3::zeros(),
                yaw,
                yaw_rate,
            });
        }
        match self.sticks_lost {
            None => {
                self.sticks_lost = Some(t);
                self.notice("Manual control lost: holding".into(), true);
            }
            Some(since) if t - since >= self.limits.stick_fail_delay => {
                self.sticks = None;
                self.sticks_lost = None;
                let hold = Measurement { position: target, ..Default::default() };
                match self.limits.stick_loss_action {
                    2 => {
                        self.notice("Manual control lost: returning".into(), true);
                        self.return_to_launch(t, &hold);
                    }
                    3 => {
                        self.notice("Manual control lost: landing".into(), true);
                        self.ramp = (t, target.z);
                        self.phase = Phase::Land { x: target.x, y: target.y, yaw };
                    }
                    _ => {}
                }
            }
            Some(_) => {}
        }
        Command::Track(Reference::hold(target, yaw))
    }

    #[allow(clippy::too_many_arguments)]
    fn offboard_update(
        &mut self,
        setpoint: Option<Setpoint>,
        last: f64,
        guided: bool,
        hold: Option<V3>,
        yaw: f64,
        t: f64,
        m: &Measurement,
    ) -> Command {
        // GUIDED keeps a position target until the next one (ArduCopter); streams of
        // velocity or attitude set points, and every offboard set point, time out.
        let persistent = guided && failsafe::persists_in_guided(setpoint);
        let timeout = self.limits.client_timeout(self.limits.setpoint_timeout);
        let lost = !persistent && t - last > timeout;
        let Some(sp) = setpoint.filter(|_| !lost) else {
            if !guided {
                // PX4 leaves offboard for COM_OBL_RC_ACT; the new phase flies from this step.
                self.offboard_lost(false, t, m);
                return self.advance(t, m);
            }
            let target = hold.unwrap_or(m.position);
            // The heading to hold: the vehicle's own when the hold begins (not the one of the
            // offboard entry, which a yaw-rate stream has long left).
            let yaw = if hold.is_none() { m.euler.z } else { yaw };
            if hold.is_none() {
                if setpoint.is_some() {
                    self.offboard_lost(true, t, m);
                }
                self.phase = Phase::Offboard { setpoint: None, last, guided, hold: Some(target), yaw };
            }
            return Command::Track(Reference::hold(target, yaw));
        };
        match sp {
            Setpoint::Attitude { euler, thrust } => Command::Attitude { euler, thrust },
            Setpoint::Position { position, velocity, yaw: sy, yaw_rate } => {
                // Velocity only: track the velocity from where the vehicle is.
                Command::Track(Reference {
                    position: position.unwrap_or(m.position),
                    velocity: velocity.unwrap_or_default(),
                    acceleration: V3::zeros(),
                    yaw: sy.unwrap_or(if yaw_rate.is_some() { m.euler.z } else { yaw }),
                    yaw_rate: yaw_rate.unwrap_or(0.0),
                })
            }
        }
    }

    /// The geofence: a breach takes GF_ACTION once, and the fence re-arms inside.
    fn check_fence(&mut self, m: &Measurement) {
        if !self.fence.enabled() || !self.flying() || matches!(self.phase, Phase::Land { .. }) {
            return;
        }
        let Some(why) = self.fence.breach(m.position, self.home) else {
            self.fence_breached = false;
            return;
        };
        if self.fence_breached {
            return;
        }
        self.fence_breached = true;
        let t = self.now;
        let what = match self.fence.action {
            geofence::Action::None => return,
            geofence::Action::Warning => "warning only",
            geofence::Action::Hold => {
                self.hold(m.position, m.euler.z);
                "holding"
            }
            geofence::Action::Return => {
                // Out of the mission phase first, so that the return does not fly it on.
                self.hold(m.position, m.euler.z);
                self.return_to_launch(t, m);
                "returning"
            }
            geofence::Action::Land => {
                self.ramp = (t, m.position.z);
                self.phase = Phase::Land { x: m.position.x, y: m.position.y, yaw: m.euler.z };
                "landing"
            }
        };
        self.pause_mission();
        self.notice(format!("Geofence breached ({why}): {what}"), true);
    }

    /// The simulator restarted: keep the targets, re-anchor ramps on the new clock.
    pub fn rebase(&mut self) {
        self.now = 0.0;
        self.last_update = 0.0;
        self.ramp.0 = 0.0;
        self.watch.last_heartbeat = self.watch.last_heartbeat.map(|_| 0.0);
        self.watch.land_at = self.watch.land_at.map(|_| self.limits.hold_before_land);
        match self.phase {
            Phase::Takeoff { target, yaw } => self.phase = Phase::Hold { target, yaw },
            Phase::Move { path, yaw, .. } => self.phase = Phase::Hold { target: path.to, yaw },
            Phase::Offboard { ref mut last, .. } => *last = 0.0,
            Phase::Mission { leg } => self.phase = Phase::Mission { leg: leg.rebased() },
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests;
