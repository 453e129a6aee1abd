//! Flying a mission: each item becomes a [`Leg`] (climb, fly to a point, wait, descend), and
//! items that take no time (speed changes, jumps, home, items not flown) are done on the spot.
//! The rules are in [`super::mission`].

use super::mission::{Event, Item, State, Target};
use super::path::Path;
use super::{Command, Flight, Phase};
use crate::control::trajectory::Reference;
use crate::control::{Measurement, V3};
use std::f64::consts::PI;

/// The heading changes at most this fast on mission legs (PX4's MPC_YAWRAUTO_MAX), rad/s.
pub const YAW_SLEW_RATE: f64 = 45.0 * PI / 180.0;
/// Below this horizontal distance (m) a leg keeps its heading instead of facing the target.
const FACE_MIN_DISTANCE: f64 = 1.0;

/// `a` wrapped to (−π, π].
fn wrap(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w <= -PI {
        w + 2.0 * PI
    } else {
        w
    }
}

/// A heading slewing from `from` to `to` from time `t0` at [`YAW_SLEW_RATE`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Yaw {
    pub from: f64,
    pub to: f64,
    pub t0: f64,
    /// The item fixes the heading: the waypoint waits for it (MIS_YAW_ERR, MIS_YAW_TMT).
    pub fixed: bool,
}

impl Yaw {
    pub fn at(&self, t: f64) -> f64 {
        let step = YAW_SLEW_RATE * (t - self.t0).max(0.0);
        wrap(self.from + wrap(self.to - self.from).clamp(-step, step))
    }
}

/// What follows the arrival of a fly leg.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Then {
    /// Hold this long (s), then the next item.
    Hold(f64),
    /// Hold until told otherwise.
    Loiter,
    /// Descend and disarm (NAV_LAND).
    Land,
}

/// The current leg of a mission.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Leg {
    /// A vertical climb at the take-off speed; `item`: a NAV_TAKEOFF (reached when done), else
    /// the take-off a mission started on the ground makes before its current item.
    Climb { target: V3, yaw: f64, item: bool },
    /// A glide to the item's point; `arrived`: when the reference got there.
    Fly { path: Path, yaw: Yaw, then: Then, arrived: Option<f64> },
    /// Holding `target` until `until` (`None`: until told otherwise).
    Wait { target: V3, yaw: f64, until: Option<f64> },
    /// A landing descent over (x, y).
    Descend { x: f64, y: f64, yaw: f64 },
}

impl Leg {
    /// Where the leg's reference is at `t` (`None` when the climb or descent ramp decides).
    pub fn reference_point(&self, t: f64) -> Option<V3> {
        match *self {
            Leg::Fly { path, .. } => Some(path.at(t, 0.0).position),
            Leg::Wait { target, .. } => Some(target),
            Leg::Climb { .. } | Leg::Descend { .. } => None,
        }
    }

    /// The same leg after a simulator restart (clock back at 0): moves hold where they were
    /// going.
    pub fn rebased(&self) -> Self {
        match *self {
            Leg::Fly { path, yaw, then, .. } => Leg::Fly {
                path: Path { from: path.to, t0: 0.0, ..path },
                yaw: Yaw { t0: 0.0, ..yaw },
                then,
                arrived: None,
            },
            Leg::Wait { target, yaw, until } => Leg::Wait { target, yaw, until: until.map(|_| 0.0) },
            other => other,
        }
    }
}

impl Flight {
    /// Makes `seq` the current item (reporting a change).
    pub(super) fn set_current(&mut self, seq: usize) {
        if self.progress.current != seq {
            self.progress.current = seq;
            self.events.push(Event::Current(seq));
        }
    }

    pub(super) fn set_state(&mut self, state: State) {
        if self.progress.state != state {
            self.progress.state = state;
            self.events.push(Event::State(state));
        }
    }

    /// Replaces the mission (an upload: switched atomically, flown from its start if the
    /// vehicle was flying the old one).
    pub fn set_mission(&mut self, mission: super::mission::Mission, t: f64, m: &Measurement) {
        let flying_it = matches!(self.phase, Phase::Mission { .. });
        self.mission = mission;
        self.progress = super::mission::Progress::start_of(&self.mission);
        self.events.push(Event::Current(self.progress.current));
        self.events.push(Event::State(State::NotStarted));
        if flying_it {
            self.now = t;
            if self.mission.is_empty() {
                let target = self.reference_point(m);
                self.hold(target, m.euler.z);
            } else {
                self.set_state(State::Active);
                self.begin_item(t, m);
            }
        }
    }

    /// The take-off of a mission started on the ground: straight up to the higher of
    /// MIS_TAKEOFF_ALT and the first leg's height.
    pub(super) fn begin_takeoff_leg(&mut self, t: f64, m: &Measurement) {
        let first = self.mission.first_target().and_then(|f| f.height).unwrap_or(0.0);
        let height = (self.home.z + self.limits.takeoff_altitude).max(first);
        let here = m.position;
        self.ramp = (t, here.z);
        let target = V3::new(here.x, here.y, height.max(here.z));
        self.phase = Phase::Mission { leg: Leg::Climb { target, yaw: m.euler.z, item: false } };
    }

    /// The heading of a leg from `from` to `to`: the item's, else by MPC_YAW_MODE.
    fn leg_yaw(&self, from: V3, to: V3, fixed: Option<f64>, current: f64, t: f64) -> Yaw {
        let facing = |d: V3| (d.x.hypot(d.y) > FACE_MIN_DISTANCE).then(|| d.y.atan2(d.x));
        let to_yaw = match fixed {
            Some(y) => Some(y),
            None => match self.limits.yaw_mode {
                0 | 3 => facing(to - from),
                1 => facing(self.home - to),
                2 => facing(to - self.home),
                _ => None,
            },
        };
        Yaw { from: current, to: to_yaw.unwrap_or(current), t0: t, fixed: fixed.is_some() }
    }

    /// A fly leg to `target` from where the reference is now.
    fn fly_to(&mut self, target: Target, yaw: Option<f64>, then: Then, t: f64, m: &Measurement) {
        let from = self.reference_point(m);
        let to = target.resolve(from);
        let yaw = self.leg_yaw(from, to, yaw, m.euler.z, t);
        self.phase = Phase::Mission { leg: Leg::Fly { path: self.path_to(from, to, t), yaw, then, arrived: None } };
    }

    /// Starts the current item. Items that take no time are done here and the next one
    /// started, at most once per mission item per call (a DO_JUMP loop without a leg stops
    /// the mission).
    pub(super) fn begin_item(&mut self, t: f64, m: &Measurement) {
        for _ in 0..=self.mission.items.len() {
            let seq = self.progress.current;
            let Some(item) = self.mission.items.get(seq).copied() else {
                return self.finish_mission(m);
            };
            match item {
                Item::Waypoint { at, hold, yaw, .. } => return self.fly_to(at, yaw, Then::Hold(hold), t, m),
                Item::LoiterTime { at, time } => return self.fly_to(at, None, Then::Hold(time), t, m),
                Item::LoiterUnlimited { at } => return self.fly_to(at, None, Then::Loiter, t, m),
                Item::Land { at } => {
                    let over = Target { horizontal: at.horizontal, height: None };
                    return self.fly_to(over, None, Then::Land, t, m);
                }
                Item::Takeoff { at } => {
                    let height = at.height.unwrap_or(self.home.z + self.limits.takeoff_altitude);
                    if self.land.landed() || m.position.z < super::GROUND_HEIGHT {
                        self.ramp = (t, m.position.z);
                        let target = V3::new(m.position.x, m.position.y, height.max(m.position.z));
                        self.phase = Phase::Mission { leg: Leg::Climb { target, yaw: m.euler.z, item: true } };
                        return;
                    }
                    let over_here = Target { horizontal: None, height: Some(height) };
                    return self.fly_to(over_here, None, Then::Hold(0.0), t, m);
                }
                Item::Delay { time } => {
                    let target = self.reference_point(m);
                    let until = Some(t + time.max(0.0));
                    self.phase = Phase::Mission { leg: Leg::Wait { target, yaw: m.euler.z, until } };
                    return;
                }
                Item::ReturnToLaunch => {
                    self.events.push(Event::Reached(seq));
                    self.set_state(State::Complete);
                    // Leave the mission phase first so that the return is not taken for a pause.
                    let target = self.reference_point(m);
                    self.hold(target, m.euler.z);
                    return self.return_to_launch(t, m);
                }
                Item::ChangeSpeed(v) => {
                    if v.is_finite() && v > 0.0 {
                        self.limits.cruise_speed = v;
                    }
                }
                Item::Jump { target, repeat } => {
                    let done = self.progress.jumps.get(seq).copied().unwrap_or(0);
                    if repeat < 0 || done < repeat as u32 {
                        if let Some(j) = self.progress.jumps.get_mut(seq) {
                            *j += 1;
                        }
                        self.set_current(target);
                        continue;
                    }
                }
                Item::SetHome(at) => self.home = at.unwrap_or(m.position),
                Item::Skip { command } => {
                    self.notice(format!("Mission item {seq}: command {command} not flown, skipped"), false);
                }
            }
            self.events.push(Event::Reached(seq));
            self.set_current(seq + 1);
        }
        self.notice("Mission stopped: a jump loop without a flight leg".into(), true);
        self.set_state(State::Paused);
        let target = self.reference_point(m);
        self.hold(target, m.euler.z);
    }

    /// The end of the mission: hold where the vehicle is.
    fn finish_mission(&mut self, m: &Measurement) {
        self.set_state(State::Complete);
        let target = self.reference_point(m);
        self.hold(target, m.euler.z);
    }

    /// The item after the current one.
    fn next_item(&mut self, t: f64, m: &Measurement) {
        let seq = self.progress.current;
        self.set_current(seq + 1);
        self.begin_item(t, m);
    }

    /// True when the vehicle is within the item's acceptance of `to` (and heading `yaw`).
    fn accepted(&self, to: V3, yaw: &Yaw, arrived: f64, t: f64, m: &Measurement) -> bool {
        let acceptance = match self.mission.items.get(self.progress.current) {
            Some(Item::Waypoint { acceptance: Some(a), .. }) if a.is_finite() && *a > 0.0 => *a,
            _ => self.limits.acceptance_radius,
        };
        let d = m.position - to;
        let inside = d.x.hypot(d.y) <= acceptance && d.z.abs() <= self.limits.altitude_radius;
        let heading_ok = !yaw.fixed
            || wrap(m.euler.z - yaw.to).abs() <= self.limits.yaw_error
            || (self.limits.yaw_timeout >= 0.0 && t - arrived >= self.limits.yaw_timeout);
        inside && heading_ok
    }

    /// One update of the mission phase.
    pub(super) fn mission_update(&mut self, leg: Leg, t: f64, m: &Measurement) -> Command {
        let seq = self.progress.current;
        match leg {
            Leg::Climb { target, yaw, item } => {
                let (r, done) = self.climb(target, yaw, t);
                if done {
                    if item {
                        self.events.push(Event::Reached(seq));
                        self.next_item(t, m);
                    } else {
                        self.begin_item(t, m);
                    }
                }
                Command::Track(r)
            }
            Leg::Fly { path, yaw, then, arrived } => {
                let r = path.at(t, yaw.at(t));
                if !path.done(t) {
                    return Command::Track(r);
                }
                let arrived = arrived.unwrap_or(t);
                if !self.accepted(path.to, &yaw, arrived, t, m) {
                    self.phase = Phase::Mission { leg: Leg::Fly { path, yaw, then, arrived: Some(arrived) } };
                    return Command::Track(r);
                }
                let heading = yaw.at(t);
                match then {
                    Then::Hold(hold) => {
                        self.events.push(Event::Reached(seq));
                        let until = Some(t + hold.max(0.0));
                        self.phase = Phase::Mission { leg: Leg::Wait { target: path.to, yaw: heading, until } };
                    }
                    Then::Loiter => {
                        self.events.push(Event::Reached(seq));
                        self.phase = Phase::Mission { leg: Leg::Wait { target: path.to, yaw: heading, until: None } };
                    }
                    Then::Land => {
                        self.ramp = (t, path.to.z);
                        self.phase = Phase::Mission { leg: Leg::Descend { x: path.to.x, y: path.to.y, yaw: heading } };
                    }
                }
                Command::Track(r)
            }
            Leg::Wait { target, yaw, until } => {
                if until.is_some_and(|u| t >= u) {
                    // A NAV_DELAY is reached when its time is up; waypoints were on arrival.
                    if matches!(self.mission.items.get(seq), Some(Item::Delay { .. })) {
                        self.events.push(Event::Reached(seq));
                    }
                    self.next_item(t, m);
                }
                Command::Track(Reference::hold(target, yaw))
            }
            Leg::Descend { x, y, yaw } => match self.descend(x, y, yaw, t) {
                Some(r) => Command::Track(r),
                None => {
                    self.events.push(Event::Reached(seq));
                    self.set_current(seq + 1);
                    self.set_state(State::Complete);
                    Command::Off
                }
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn headings_wrap_and_slew_the_short_way() {
        assert!((wrap(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap(-PI) - PI).abs() < 1e-12);
        let y = Yaw { from: 3.0, to: -3.0, t0: 0.0, fixed: false };
        // The short way from 3 to −3 rad crosses π (+0.28 rad), reached after 0.36 s.
        assert!(y.at(0.1) > 3.0);
        assert!((y.at(1.0) + 3.0).abs() < 1e-12, "and stays wrapped");
    }
}
