//! [`Flight::apply`]: one handler per [`Action`]. Each checks that the action fits the
//! phase and returns the reason when it does not (the link refuses the request with it).

use super::mission::{Progress, State};
use super::path::Path;
use super::{bounds, Action, Flight, Mode, Phase, RtlLeg, Setpoint, GROUND_HEIGHT, SETPOINT_FRESH};
use crate::control::trajectory::Trajectory;
use crate::control::{Measurement, V3};

type Outcome = Result<(), &'static str>;

impl Flight {
    /// Applies an action at time `t` with the vehicle at `m`. Returns the reason when the
    /// action does not fit the current phase (the caller refuses it with that text).
    pub fn apply(&mut self, action: &Action, t: f64, m: &Measurement) -> Outcome {
        self.now = t;
        if let Some(why) = self.needs_position(action) {
            return Err(why);
        }
        let was_mission = matches!(self.phase, Phase::Mission { .. });
        let mut adopt = true;
        let result = match *action {
            Action::Arm => self.on_arm(t, m),
            Action::Disarm => {
                self.phase = Phase::Disarmed;
                Ok(())
            }
            Action::Takeoff { altitude } => self.takeoff(altitude, t, m),
            Action::Goto { position, yaw } => self.on_goto(position, yaw, m),
            Action::Reposition { position, yaw } => self.on_reposition(position, yaw, t, m),
            Action::Hold => self.on_hold(Mode::Hold, m),
            Action::PositionHold => self.on_hold(Mode::Position, m),
            Action::Follow { trajectory, start_now } => self.on_follow(trajectory, start_now, t, m),
            Action::Land => self.on_land(t, m),
            Action::ReturnToLaunch => self.on_return(t, m),
            Action::Offboard { guided } => self.offboard(guided, t, m).map(|done| adopt = !done),
            Action::Setpoint(sp) => self.on_setpoint(sp, t),
            Action::ChangeSpeed(v) => self.on_change_speed(v),
            Action::Mission => self.start_mission(None, false, t, m),
            Action::MissionStart { first } => self.start_mission(first, true, t, m),
            Action::PauseContinue(resume) => self.on_pause_continue(resume, t, m),
            Action::SetCurrent(seq) => self.on_set_current(seq, t, m),
            Action::Sticks(s) => {
                self.sticks = Some((s, t));
                Ok(())
            }
        };
        if result.is_ok() && adopt {
            self.adopt_pending_setpoint(t);
        }
        if result.is_ok() && !matches!(action, Action::Setpoint(_) | Action::Sticks(_) | Action::ChangeSpeed(_)) {
            // A client's own command takes over from a failsafe.
            self.clear_failsafe();
        }
        if was_mission && !matches!(self.phase, Phase::Mission { .. }) {
            self.pause_mission();
        }
        result
    }

    /// Moves need a vehicle in the air.
    fn airborne(&self, m: &Measurement) -> Outcome {
        if !self.armed() {
            return Err("not armed");
        }
        if matches!(self.phase, Phase::Idle) && m.position.z < GROUND_HEIGHT {
            return Err("on the ground: take off first");
        }
        Ok(())
    }

    fn on_arm(&mut self, t: f64, m: &Measurement) -> Outcome {
        if matches!(self.phase, Phase::Disarmed) {
            self.phase = Phase::Idle;
            // PX4: arming in mission mode starts the mission (it takes off first).
            if self.selected == Mode::Mission && !self.conventions.mission_waits_for_start && !self.mission.is_empty() {
                return self.start_mission(None, false, t, m);
            }
        }
        Ok(())
    }

    fn on_goto(&mut self, position: V3, yaw: f64, m: &Measurement) -> Outcome {
        self.airborne(m)?;
        self.hold(position, yaw);
        Ok(())
    }

    fn on_reposition(&mut self, position: V3, yaw: Option<f64>, t: f64, m: &Measurement) -> Outcome {
        self.airborne(m)?;
        let from = self.reference_point(m);
        let guided = matches!(self.phase, Phase::Offboard { guided: true, .. } | Phase::Move { guided: true, .. });
        self.phase = Phase::Move { path: self.path_to(from, position, t), yaw: yaw.unwrap_or(m.euler.z), guided };
        Ok(())
    }

    /// Hold (loiter) or position mode: selects the mode when not flying, holds where the
    /// reference is when flying.
    fn on_hold(&mut self, mode: Mode, m: &Measurement) -> Outcome {
        self.selected = mode;
        if !self.flying() {
            return Ok(());
        }
        match self.phase {
            Phase::Hold { target, .. } => self.hold(target, m.euler.z),
            _ if mode == Mode::Hold => self.brake_to_hold(self.now, m),
            _ => self.hold(m.position, m.euler.z),
        }
        self.hold_as = mode;
        Ok(())
    }

    /// A hold entered while the reference moves: a braking glide to where it comes to rest
    /// (at MPC_ACC_HOR), then the hold, so that the position loop is never asked to stop dead.
    pub(super) fn brake_to_hold(&mut self, t: f64, m: &Measurement) {
        let (position, velocity) = self.reference_motion(m);
        let path = Path::braking(position, velocity, t, self.limits.accel);
        if path.done(t) {
            self.hold(position, m.euler.z);
        } else {
            self.phase = Phase::Move { path, yaw: m.euler.z, guided: false };
        }
    }

    /// Where the reference is and how fast it moves now.
    fn reference_motion(&self, m: &Measurement) -> (V3, V3) {
        let moving = match self.phase {
            Phase::Move { path, .. } | Phase::ReturnToLaunch { path, .. } => Some(path),
            Phase::Mission { leg: super::Leg::Fly { path, .. } } => Some(path),
            _ => None,
        };
        match moving {
            Some(path) => {
                let r = path.at(self.now, 0.0);
                (r.position, r.velocity)
            }
            None => (self.reference_point(m), V3::zeros()),
        }
    }

    fn on_follow(&mut self, trajectory: Trajectory, start_now: bool, t: f64, m: &Measurement) -> Outcome {
        self.airborne(m)?;
        self.phase = Phase::Follow { trajectory, t0: if start_now { t } else { 0.0 } };
        Ok(())
    }

    fn on_land(&mut self, t: f64, m: &Measurement) -> Outcome {
        if self.land.landed() || !self.flying() {
            return Err("already on the ground");
        }
        if !matches!(self.phase, Phase::Land { .. }) {
            self.ramp = (t, m.position.z);
            self.phase = Phase::Land { x: m.position.x, y: m.position.y, yaw: m.euler.z };
        }
        Ok(())
    }

    fn on_return(&mut self, t: f64, m: &Measurement) -> Outcome {
        self.airborne(m)?;
        self.return_to_launch(t, m);
        Ok(())
    }

    fn on_change_speed(&mut self, v: f64) -> Outcome {
        if bounds::check_speed(v).is_err() {
            return Err("speed out of range");
        }
        self.limits.cruise_speed = v;
        Ok(())
    }

    /// Holds `target`: a plain hold (loiter) unless position mode asks otherwise.
    pub(super) fn hold(&mut self, target: V3, yaw: f64) {
        self.phase = Phase::Hold { target, yaw };
        self.hold_as = Mode::Hold;
    }

    /// A take-off of `altitude` above the current point (a retry of the same one is fine).
    fn takeoff(&mut self, altitude: f64, t: f64, m: &Measurement) -> Outcome {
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

    /// Climb to the return altitude first (a return already under way goes on), then fly to
    /// the nearest rally point, or home when there is none.
    pub(super) fn return_to_launch(&mut self, t: f64, m: &Measurement) {
        if matches!(self.phase, Phase::ReturnToLaunch { .. }) {
            return;
        }
        let from = self.reference_point(m);
        let distance = |p: &V3| (p.x - from.x).hypot(p.y - from.y);
        self.rtl_target =
            self.rally.iter().copied().min_by(|a, b| distance(a).total_cmp(&distance(b))).unwrap_or(self.home);
        let z = from.z.max(self.home.z + self.limits.rtl_altitude);
        let path = self.path_to(from, V3::new(from.x, from.y, z), t);
        self.phase = Phase::ReturnToLaunch { leg: RtlLeg::Climb, path, yaw: m.euler.z };
    }

    /// Enters offboard (or GUIDED). `Ok(true)` when done with nothing more to check (only the
    /// mode to show was selected, or offboard was already on).
    fn offboard(&mut self, guided: bool, t: f64, m: &Measurement) -> Result<bool, &'static str> {
        if !self.armed() || (matches!(self.phase, Phase::Idle) && m.position.z < GROUND_HEIGHT) {
            self.selected = if guided { Mode::Guided } else { Mode::Offboard };
            return Ok(true);
        }
        let fresh = self.pending_setpoint.is_some_and(|(_, ts)| t - ts <= self.limits.client_timeout(SETPOINT_FRESH));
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
    /// An external set point, bounded first: targets far from home are refused, velocities
    /// clamped to the set-point limits, the attitude's tilt to the position loop's.
    fn on_setpoint(&mut self, sp: Setpoint, t: f64) -> Outcome {
        let sp = match sp {
            Setpoint::Position { position, velocity, yaw, yaw_rate } => {
                if position.is_some_and(|p| bounds::check_target(&p, &self.home).is_err()) {
                    return Err("set point out of range");
                }
                let velocity = velocity.map(|v| bounds::clamp_velocity(&v, &self.limits.setpoint_velocity));
                Setpoint::Position { position, velocity, yaw, yaw_rate }
            }
            Setpoint::Attitude { euler, thrust } => {
                let tilt = self.limits.max_tilt;
                let euler = V3::new(euler.x.clamp(-tilt, tilt), euler.y.clamp(-tilt, tilt), euler.z);
                Setpoint::Attitude { euler, thrust }
            }
        };
        self.setpoint(sp, t);
        Ok(())
    }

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
        let fresh = self.limits.client_timeout(SETPOINT_FRESH);
        if let (Phase::Offboard { setpoint, last, hold, .. }, Some((sp, ts))) = (&mut self.phase, self.pending_setpoint)
        {
            if setpoint.is_none() && t - ts <= fresh {
                *setpoint = Some(sp);
                *last = ts;
                *hold = None;
            }
        }
    }

    /// The mission mode, or MISSION_START (`explicit`). Not armed: the mode is selected for
    /// the next arming. On the ground: take off first (ArduCopter waits for MISSION_START).
    /// In the air: go on from the current item (from the start once complete).
    fn start_mission(&mut self, first: Option<usize>, explicit: bool, t: f64, m: &Measurement) -> Outcome {
        if self.mission.is_empty() {
            return Err("no mission");
        }
        if let Some(i) = first {
            if i >= self.mission.items.len() {
                return Err("no such mission item");
            }
            self.set_current(i.max(self.mission.first));
        }
        if !self.armed() {
            self.selected = Mode::Mission;
            return Ok(());
        }
        let on_ground = matches!(self.phase, Phase::Idle);
        if on_ground && self.conventions.mission_waits_for_start && !explicit {
            self.selected = Mode::Mission;
            return Ok(());
        }
        if matches!(self.phase, Phase::Mission { .. }) && first.is_none() {
            return Ok(()); // already flying it
        }
        if self.progress.state == State::Complete {
            self.progress = Progress::start_of(&self.mission);
            self.events.push(super::Event::Current(self.progress.current));
        }
        if on_ground {
            self.check_first_waypoint(m)?;
            self.selected = Mode::Mission;
        }
        self.set_state(State::Active);
        if on_ground
            && !matches!(self.mission.items.get(self.progress.current), Some(super::mission::Item::Takeoff { .. }))
        {
            self.begin_takeoff_leg(t, m);
        } else {
            self.begin_item(t, m);
        }
        Ok(())
    }

    /// MIS_DIST_1WP: the first waypoint must be within reach.
    fn check_first_waypoint(&self, m: &Measurement) -> Outcome {
        let limit = self.limits.first_waypoint_distance;
        let Some(first) = self.mission.first_target() else { return Ok(()) };
        let p = first.resolve(m.position);
        if limit > 0.0 && (p.x - m.position.x).hypot(p.y - m.position.y) > limit {
            return Err("first waypoint farther than MIS_DIST_1WP");
        }
        Ok(())
    }

    fn on_pause_continue(&mut self, resume: bool, t: f64, m: &Measurement) -> Outcome {
        if resume {
            if self.progress.state != State::Paused {
                return Err("no paused mission");
            }
            return self.start_mission(None, true, t, m);
        }
        if !matches!(self.phase, Phase::Mission { .. }) {
            return Err("no mission under way");
        }
        self.brake_to_hold(t, m);
        Ok(())
    }

    fn on_set_current(&mut self, seq: usize, t: f64, m: &Measurement) -> Outcome {
        if seq >= self.mission.items.len() {
            return Err("no such mission item");
        }
        let seq = seq.max(self.mission.first);
        self.set_current(seq);
        if self.progress.state == State::Complete {
            self.set_state(State::Paused);
        }
        if matches!(self.phase, Phase::Mission { .. }) {
            self.begin_item(t, m);
        }
        Ok(())
    }

    /// Leaving the mission phase (a mode change, a failsafe) pauses an active mission.
    pub(super) fn pause_mission(&mut self) {
        if self.progress.state == State::Active && !matches!(self.phase, Phase::Mission { .. }) {
            self.set_state(State::Paused);
        }
    }
}
