//! The vehicle's brain: what to fly now, decided from simulated time, the measured state and
//! events. It hands the cascade a [`Command`]: a [`Reference`] for the position loop, an
//! attitude set point for the attitude loop, or nothing (motors off).
//!
//! Phases: disarmed, idle (armed on the ground), take-off, hold (loiter / position), move (a
//! straight glide to a point: goto, reposition), follow (a trajectory), return to launch, land,
//! offboard (external set points, with a hold-then-land fallback when they stop). Ground stations
//! and timed plans both drive it through [`Flight::apply`]; refusals come back as text.

pub mod path;
pub mod plan;

use crate::control::trajectory::{Reference, Trajectory};
use crate::control::{Measurement, V3};
use path::Path;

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
    /// Hold the current position in position mode (PX4 POSCTL, ArduCopter POSHOLD): flown as
    /// a hold, shown as position mode.
    PositionHold,
    /// Follow a trajectory; its time starts when the action is applied (or at t = 0).
    Follow {
        trajectory: Trajectory,
        start_now: bool,
    },
    /// Descend at the landing speed and disarm on touchdown.
    Land,
    /// Climb to the return altitude, fly home, land.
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
    /// Set points older than this (s) count as lost (COM_OF_LOSS_T).
    pub setpoint_timeout: f64,
    /// After losing offboard set points: hold this long (s), then land (COM_OBL_LAND_T).
    pub hold_before_land: f64,
    /// Disarm this long (s) after touchdown (COM_DISARM_LAND).
    pub disarm_after_landing: f64,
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
        }
    }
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
    /// Home in the paper frame (the local origin by default).
    pub home: V3,
    /// The mode shown while disarmed (what the next take-off enters).
    pub selected: Mode,
    /// How a hold shows: [`Mode::Hold`], or [`Mode::Position`] when position mode asked for it.
    hold_as: Mode,
    /// Time the current climb or descent started, and its start height.
    ramp: (f64, f64),
    /// When the landing vehicle was first seen on the ground (it disarms
    /// `disarm_after_landing` later).
    touchdown: Option<f64>,
    now: f64,
    /// The last set point that arrived outside offboard (MAVSDK sends one with the mode switch).
    pending_setpoint: Option<(Setpoint, f64)>,
}

/// Landed: near the ground and nearly still.
pub fn landed(m: &Measurement) -> bool {
    m.position.z < 0.05 && m.velocity.norm() < 0.3
}

impl Flight {
    pub fn new(limits: FlightLimits) -> Self {
        Self {
            phase: Phase::Disarmed,
            limits,
            home: V3::zeros(),
            selected: Mode::Hold,
            hold_as: Mode::Hold,
            ramp: (0.0, 0.0),
            touchdown: None,
            now: 0.0,
            pending_setpoint: None,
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
        }
    }

    /// True in the air (any phase but disarmed and idle).
    pub fn flying(&self) -> bool {
        !matches!(self.phase, Phase::Disarmed | Phase::Idle)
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
            _ => m.position,
        }
    }

    /// Applies an action at time `t` with the vehicle at `m`. Returns the reason when the
    /// action does not fit the current phase (the caller refuses it with that text).
    pub fn apply(&mut self, action: &Action, t: f64, m: &Measurement) -> Result<(), &'static str> {
        self.now = t;
        let here = m.position;
        let yaw = m.euler.z;
        let on_ground = landed(m);
        match *action {
            Action::Arm => {
                if matches!(self.phase, Phase::Disarmed) {
                    self.phase = Phase::Idle;
                }
            }
            Action::Disarm => self.phase = Phase::Disarmed,
            Action::Takeoff { altitude } => self.takeoff(altitude, t, m)?,
            Action::Goto { .. }
            | Action::Reposition { .. }
            | Action::Follow { .. }
            | Action::Hold
            | Action::PositionHold
            | Action::ReturnToLaunch
                if !self.armed() =>
            {
                return match action {
                    Action::Hold => self.select(Mode::Hold),
                    Action::PositionHold => self.select(Mode::Position),
                    _ => Err("not armed"),
                };
            }
            Action::Goto { .. } | Action::Reposition { .. } | Action::Follow { .. } | Action::ReturnToLaunch
                if matches!(self.phase, Phase::Idle) && here.z < 0.5 =>
            {
                return Err("on the ground: take off first");
            }
            Action::Hold if matches!(self.phase, Phase::Idle) => self.selected = Mode::Hold,
            Action::PositionHold if matches!(self.phase, Phase::Idle) => self.selected = Mode::Position,
            Action::Goto { position, yaw } => self.hold(position, yaw),
            Action::Reposition { position, yaw: y } => {
                let from = self.reference_point(m);
                let guided =
                    matches!(self.phase, Phase::Offboard { guided: true, .. } | Phase::Move { guided: true, .. });
                self.phase = Phase::Move { path: self.path_to(from, position, t), yaw: y.unwrap_or(yaw), guided };
            }
            Action::Hold | Action::PositionHold => {
                let mode = if matches!(action, Action::Hold) { Mode::Hold } else { Mode::Position };
                self.selected = mode;
                let target = if let Phase::Hold { target, .. } = self.phase { target } else { here };
                self.hold(target, yaw);
                self.hold_as = mode;
            }
            Action::Follow { trajectory, start_now } => {
                self.phase = Phase::Follow { trajectory, t0: if start_now { t } else { 0.0 } }
            }
            Action::Land => {
                if on_ground || matches!(self.phase, Phase::Idle) {
                    return Err("already on the ground");
                }
                if !matches!(self.phase, Phase::Land { .. }) {
                    self.ramp = (t, here.z);
                    self.phase = Phase::Land { x: here.x, y: here.y, yaw };
                }
            }
            Action::ReturnToLaunch => self.return_to_launch(t, m),
            Action::Offboard { guided } => {
                if self.offboard(guided, t, m)? {
                    return Ok(());
                }
            }
            Action::Setpoint(sp) => self.setpoint(sp, t),
            Action::ChangeSpeed(v) => {
                if !(v.is_finite() && v > 0.0) {
                    return Err("speed must be positive");
                }
                self.limits.cruise_speed = v;
            }
        }
        self.adopt_pending_setpoint(t);
        Ok(())
    }

    /// Selects the mode to show (and to enter on the next take-off) while not flying.
    fn select(&mut self, mode: Mode) -> Result<(), &'static str> {
        self.selected = mode;
        Ok(())
    }

    /// Holds `target`: a plain hold (loiter) unless position mode asks otherwise.
    fn hold(&mut self, target: V3, yaw: f64) {
        self.phase = Phase::Hold { target, yaw };
        self.hold_as = Mode::Hold;
    }

    /// A take-off of `altitude` above the current point (a retry of the same one is fine).
    fn takeoff(&mut self, altitude: f64, t: f64, m: &Measurement) -> Result<(), &'static str> {
        if !self.armed() {
            return Err("not armed");
        }
        if !(altitude.is_finite() && altitude > 0.0) {
            return Err("take-off altitude must be positive");
        }
        if let Phase::Takeoff { target, .. } = self.phase {
            if (target.z - (self.ramp.1 + altitude)).abs() < 1e-6 {
                return Ok(()); // a retry of the same take-off
            }
        }
        if self.flying() && !matches!(self.phase, Phase::Takeoff { .. }) {
            return Err("already flying");
        }
        let here = m.position;
        self.ramp = (t, here.z);
        self.phase = Phase::Takeoff { target: V3::new(here.x, here.y, here.z + altitude), yaw: m.euler.z };
        Ok(())
    }

    /// Climb to the return altitude first (a return already under way goes on).
    fn return_to_launch(&mut self, t: f64, m: &Measurement) {
        if !matches!(self.phase, Phase::ReturnToLaunch { .. }) {
            let from = self.reference_point(m);
            let z = from.z.max(self.home.z + self.limits.rtl_altitude);
            let path = self.path_to(from, V3::new(from.x, from.y, z), t);
            self.phase = Phase::ReturnToLaunch { leg: RtlLeg::Climb, path, yaw: m.euler.z };
        }
    }

    /// Enters offboard (or GUIDED). `Ok(true)` when done with nothing more to check (only the
    /// mode to show was selected, or offboard was already on).
    fn offboard(&mut self, guided: bool, t: f64, m: &Measurement) -> Result<bool, &'static str> {
        if !self.armed() || (matches!(self.phase, Phase::Idle) && m.position.z < 0.5) {
            self.selected = if guided { Mode::Guided } else { Mode::Offboard };
            return Ok(true);
        }
        let fresh = self.pending_setpoint.is_some_and(|(_, ts)| t - ts <= 0.5);
        if let Phase::Offboard { guided: g, .. } = &mut self.phase {
            *g = guided;
            return Ok(true);
        }
        if !guided && !fresh {
            return Err("no offboard set point received");
        }
        let hold = Some(self.reference_point(m));
        self.phase = Phase::Offboard { setpoint: None, last: t, guided, hold, yaw: m.euler.z };
        Ok(false)
    }

    /// A new external set point: flown in offboard, otherwise kept for the next switch.
    fn setpoint(&mut self, sp: Setpoint, t: f64) {
        match &mut self.phase {
            Phase::Offboard { setpoint, last, hold, .. } => {
                *setpoint = Some(sp);
                *last = t;
                *hold = None;
            }
            // Set points may stream before the switch (MAVSDK sends the first one with the
            // mode change): remember it in a dormant offboard state when flying.
            _ => self.pending_setpoint = Some((sp, t)),
        }
    }

    /// An offboard phase without a set point takes one that arrived just before the switch.
    fn adopt_pending_setpoint(&mut self, t: f64) {
        if let (Phase::Offboard { setpoint, last, hold, .. }, Some((sp, ts))) = (&mut self.phase, self.pending_setpoint)
        {
            if setpoint.is_none() && t - ts <= 0.5 {
                *setpoint = Some(sp);
                *last = ts;
                *hold = None;
            }
        }
    }

    /// The controllers' command at time `t`, advancing automatic phases.
    pub fn update(&mut self, t: f64, m: &Measurement) -> Command {
        self.now = t;
        let on_ground = landed(m);
        match self.phase {
            Phase::Disarmed | Phase::Idle => Command::Off,
            Phase::Takeoff { target, yaw } => {
                let (t0, z0) = self.ramp;
                let z = z0 + self.limits.takeoff_speed * (t - t0);
                if z >= target.z {
                    // ArduPilot takes off in GUIDED and stays there; PX4 goes to AUTO.LOITER.
                    if self.selected == Mode::Guided {
                        self.phase = Phase::Offboard { setpoint: None, last: t, guided: true, hold: Some(target), yaw };
                    } else {
                        self.hold(target, yaw);
                    }
                    Command::Track(Reference::hold(target, yaw))
                } else {
                    let mut r = Reference::hold(V3::new(target.x, target.y, z), yaw);
                    r.velocity.z = self.limits.takeoff_speed;
                    Command::Track(r)
                }
            }
            Phase::Hold { target, yaw } => Command::Track(Reference::hold(target, yaw)),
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
                            let home = V3::new(self.home.x, self.home.y, path.to.z);
                            self.phase = Phase::ReturnToLaunch {
                                leg: RtlLeg::Return,
                                path: self.path_to(path.to, home, t),
                                yaw,
                            };
                        }
                        RtlLeg::Return => {
                            self.ramp = (t, path.to.z);
                            self.phase = Phase::Land { x: path.to.x, y: path.to.y, yaw };
                        }
                    }
                }
                Command::Track(path.at(t, yaw))
            }
            Phase::Land { x, y, yaw } => {
                if on_ground {
                    let since = *self.touchdown.get_or_insert(t);
                    if t - since >= self.limits.disarm_after_landing {
                        self.phase = Phase::Disarmed;
                        self.touchdown = None;
                        return Command::Off;
                    }
                } else {
                    self.touchdown = None;
                }
                let (t0, z0) = self.ramp;
                let mut r = Reference::hold(V3::new(x, y, z0 - self.limits.land_speed * (t - t0)), yaw);
                r.velocity.z = -self.limits.land_speed;
                Command::Track(r)
            }
            Phase::Offboard { setpoint, last, guided, hold, yaw } => {
                // GUIDED keeps a position target until the next one (ArduCopter); streams of
                // velocity or attitude set points, and every offboard set point, time out.
                let persistent = guided && matches!(setpoint, Some(Setpoint::Position { position: Some(_), .. }));
                let lost = !persistent && t - last > self.limits.setpoint_timeout;
                if lost || setpoint.is_none() {
                    let target = hold.unwrap_or(m.position);
                    if hold.is_none() {
                        self.phase =
                            Phase::Offboard { setpoint: None, last, guided, hold: Some(target), yaw: m.euler.z };
                    }
                    if !guided && t - last > self.limits.setpoint_timeout + self.limits.hold_before_land {
                        self.ramp = (t, m.position.z);
                        self.phase = Phase::Land { x: target.x, y: target.y, yaw };
                    }
                    return Command::Track(Reference::hold(target, yaw));
                }
                match setpoint.expect("checked above") {
                    Setpoint::Attitude { euler, thrust } => Command::Attitude { euler, thrust },
                    Setpoint::Position { position, velocity, yaw: sy, yaw_rate } => {
                        // Velocity only: track the velocity from where the vehicle is.
                        let p = position.unwrap_or(m.position);
                        let v = velocity.unwrap_or_default();
                        Command::Track(Reference {
                            position: p,
                            velocity: v,
                            acceleration: V3::zeros(),
                            yaw: sy.unwrap_or(if yaw_rate.is_some() { m.euler.z } else { yaw }),
                            yaw_rate: yaw_rate.unwrap_or(0.0),
                        })
                    }
                }
            }
        }
    }

    /// The simulator restarted: keep the targets, re-anchor ramps on the new clock.
    pub fn rebase(&mut self) {
        self.now = 0.0;
        self.ramp.0 = 0.0;
        match self.phase {
            Phase::Takeoff { target, yaw } => self.phase = Phase::Hold { target, yaw },
            Phase::Move { path, yaw, .. } => self.phase = Phase::Hold { target: path.to, yaw },
            Phase::Offboard { ref mut last, .. } => *last = 0.0,
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(z: f64) -> Measurement {
        Measurement { position: V3::new(0.0, 0.0, z), ..Default::default() }
    }

    fn track(c: Command) -> Reference {
        match c {
            Command::Track(r) => r,
            other => panic!("expected a reference, got {other:?}"),
        }
    }

    #[test]
    fn takeoff_climbs_at_the_takeoff_speed_then_holds_and_retries_are_idempotent() {
        let mut f = Flight::new(FlightLimits::default());
        let m = at(0.0);
        assert!(f.apply(&Action::Takeoff { altitude: 5.0 }, 0.0, &m).is_err());
        f.apply(&Action::Arm, 0.0, &m).unwrap();
        f.apply(&Action::Takeoff { altitude: 5.0 }, 1.0, &m).unwrap();
        f.apply(&Action::Takeoff { altitude: 5.0 }, 1.4, &at(0.3)).unwrap();
        let r = track(f.update(3.0, &m));
        assert!((r.position.z - 2.0).abs() < 1e-12 && r.velocity.z == 1.0);
        assert_eq!(track(f.update(7.0, &at(5.0))).position.z, 5.0);
        assert!(matches!(f.phase, Phase::Hold { .. }));
        assert_eq!(f.mode(), Mode::Hold);
    }

    #[test]
    fn landing_disarms_after_touchdown_and_refusals_fit_the_state() {
        let mut f = Flight::new(FlightLimits::default());
        assert!(f.apply(&Action::Land, 0.0, &at(0.0)).is_err());
        f.apply(&Action::Arm, 0.0, &at(0.0)).unwrap();
        assert!(f.apply(&Action::Reposition { position: V3::new(1.0, 0.0, 2.0), yaw: None }, 0.0, &at(0.0)).is_err());
        f.apply(&Action::Takeoff { altitude: 2.0 }, 0.0, &at(0.0)).unwrap();
        f.apply(&Action::Land, 5.0, &at(2.0)).unwrap();
        assert!(matches!(f.update(5.2, &at(2.0)), Command::Track(_)));
        // Touchdown at 9 s: still armed until COM_DISARM_LAND (0.5 s) has passed on the ground.
        assert!(matches!(f.update(9.0, &at(0.0)), Command::Track(_)));
        assert!(matches!(f.update(9.4, &at(0.0)), Command::Track(_)));
        assert!(f.armed());
        assert!(matches!(f.update(9.5, &at(0.0)), Command::Off));
        assert!(!f.armed());
    }

    #[test]
    fn return_to_launch_climbs_returns_and_lands() {
        let mut f = Flight::new(FlightLimits { rtl_altitude: 10.0, ..Default::default() });
        let m = Measurement { position: V3::new(20.0, 0.0, 5.0), ..Default::default() };
        f.apply(&Action::Arm, 0.0, &m).unwrap();
        f.phase = Phase::Hold { target: m.position, yaw: 0.0 };
        f.apply(&Action::ReturnToLaunch, 0.0, &m).unwrap();
        let mut t = 0.0;
        while t < 60.0 && !matches!(f.phase, Phase::Land { .. }) {
            f.update(t, &m);
            t += 0.1;
        }
        assert!(matches!(f.phase, Phase::Land { x, y, .. } if x.abs() < 1e-9 && y.abs() < 1e-9), "{:?}", f.phase);
        assert_eq!(f.mode(), Mode::Land);
    }

    #[test]
    fn offboard_needs_a_set_point_and_falls_back_to_hold_then_land() {
        let mut f = Flight::new(FlightLimits::default());
        let m = at(5.0);
        f.apply(&Action::Arm, 0.0, &m).unwrap();
        f.phase = Phase::Hold { target: m.position, yaw: 0.0 };
        assert!(f.apply(&Action::Offboard { guided: false }, 1.0, &m).is_err());
        let sp = Setpoint::Position {
            position: None,
            velocity: Some(V3::new(2.0, 0.0, 0.0)),
            yaw: Some(0.0),
            yaw_rate: None,
        };
        f.apply(&Action::Setpoint(sp), 1.0, &m).unwrap();
        f.apply(&Action::Offboard { guided: false }, 1.0, &m).unwrap();
        assert_eq!(track(f.update(1.1, &m)).velocity, V3::new(2.0, 0.0, 0.0));
        // The stream stops: hold after the timeout, land after the hold time.
        assert_eq!(track(f.update(2.5, &m)).velocity, V3::zeros());
        assert_eq!(f.mode(), Mode::Offboard);
        f.update(8.5, &m);
        assert_eq!(f.mode(), Mode::Land);
    }
}
