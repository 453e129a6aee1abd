//! Missions as the vehicle flies them: a list of [`Item`]s in the paper frame (North-West-Up),
//! converted from the ground station's mission items by the link, and the progress through
//! them ([`Progress`]). The legs that fly an item live in [`super::legs`].
//!
//! Rules, as PX4 flies them (ArduCopter where the personality says so):
//!
//! * a waypoint is reached when the reference has arrived, the vehicle is within the
//!   acceptance radius horizontally (item param2, else `NAV_ACC_RAD`) and within
//!   `NAV_MC_ALT_RAD` vertically, and (when the item fixes the heading) the heading is within
//!   `MIS_YAW_ERR` or `MIS_YAW_TMT` has passed; then it holds for its hold time;
//! * DO_JUMP jumps back `repeat` times to its target, then goes on (a negative count jumps
//!   forever); a chain of items without a flight leg longer than the mission itself is
//!   stopped, so a jump loop without a waypoint cannot hang the vehicle;
//! * at the end the vehicle holds where it is; a last NAV_RETURN_TO_LAUNCH returns, a
//!   NAV_LAND lands and disarms;
//! * items a multicopter does not fly (camera, gimbal, ...) are passed with a notice.

use crate::control::V3;

/// Where an item flies to. `None` parts are "where the vehicle is" (lat/lon 0, 0 or NaN
/// altitude in the ground station's item).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Target {
    /// North, West (m).
    pub horizontal: Option<[f64; 2]>,
    /// Height above the local origin (m).
    pub height: Option<f64>,
}

impl Target {
    pub fn at(p: V3) -> Self {
        Self { horizontal: Some([p.x, p.y]), height: Some(p.z) }
    }

    /// The point, with the missing parts taken from `here`.
    pub fn resolve(&self, here: V3) -> V3 {
        let [x, y] = self.horizontal.unwrap_or([here.x, here.y]);
        V3::new(x, y, self.height.unwrap_or(here.z))
    }
}

/// One mission item, as flown.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Item {
    /// NAV_WAYPOINT: fly there, hold `hold` s. `acceptance` (m) overrides NAV_ACC_RAD, `yaw`
    /// (paper frame, rad) fixes the heading.
    Waypoint { at: Target, hold: f64, acceptance: Option<f64>, yaw: Option<f64> },
    /// NAV_TAKEOFF: climb to the target height (from the ground at the take-off speed).
    Takeoff { at: Target },
    /// NAV_LAND: fly over the point, descend, disarm on touchdown.
    Land { at: Target },
    /// NAV_RETURN_TO_LAUNCH.
    ReturnToLaunch,
    /// NAV_LOITER_TIME: fly there, hold `time` s.
    LoiterTime { at: Target, time: f64 },
    /// NAV_LOITER_UNLIM: fly there and hold until told otherwise.
    LoiterUnlimited { at: Target },
    /// NAV_DELAY: hold where the vehicle is for `time` s.
    Delay { time: f64 },
    /// DO_CHANGE_SPEED: the cruise speed from here on (m/s).
    ChangeSpeed(f64),
    /// DO_JUMP to `target` (an index of the mission), `repeat` times (negative: forever).
    Jump { target: usize, repeat: i32 },
    /// DO_SET_HOME: here (`None`) or at a point.
    SetHome(Option<V3>),
    /// An item this vehicle does not act on (camera, gimbal, ...): passed with a notice.
    Skip { command: u16 },
}

impl Item {
    /// True for the items that fly somewhere or wait (the rest take no time).
    pub fn is_leg(&self) -> bool {
        !matches!(self, Item::ChangeSpeed(_) | Item::Jump { .. } | Item::SetHome(_) | Item::Skip { .. })
    }
}

/// A mission: its items, indexed by mission sequence number.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mission {
    pub items: Vec<Item>,
    /// The first item flown: 0 for PX4, 1 for ArduPilot (whose item 0 is home).
    pub first: usize,
}

impl Mission {
    /// True when there is nothing to fly.
    pub fn is_empty(&self) -> bool {
        self.items.len() <= self.first
    }

    /// The first flight leg's target, for the take-off and distance checks of a start.
    pub fn first_target(&self) -> Option<Target> {
        self.items.iter().skip(self.first).find_map(|i| match *i {
            Item::Waypoint { at, .. }
            | Item::Takeoff { at }
            | Item::Land { at }
            | Item::LoiterTime { at, .. }
            | Item::LoiterUnlimited { at } => Some(at),
            _ => None,
        })
    }
}

/// Where a mission stands (MISSION_CURRENT.mission_state).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum State {
    #[default]
    NotStarted,
    Active,
    Paused,
    Complete,
}

/// The progress through the mission; kept across mode changes so that a resume goes on
/// from the current item.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Progress {
    pub current: usize,
    pub state: State,
    /// Jumps taken per DO_JUMP item (indexed like the items).
    pub jumps: Vec<u32>,
}

impl Progress {
    /// At the start of `mission`.
    pub fn start_of(mission: &Mission) -> Self {
        Self { current: mission.first, state: State::NotStarted, jumps: vec![0; mission.items.len()] }
    }
}

/// What the flight layer reports to the ground stations (drained by the link each step).
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    /// The current mission item changed.
    Current(usize),
    /// A mission item was reached (MISSION_ITEM_REACHED).
    Reached(usize),
    /// The mission state changed.
    State(State),
    /// Something for the operator (STATUSTEXT): severity warning when `warning`.
    Notice { text: String, warning: bool },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn targets_fill_their_missing_parts_from_the_vehicle() {
        let here = V3::new(1.0, 2.0, 3.0);
        assert_eq!(Target::default().resolve(here), here);
        let t = Target { horizontal: Some([5.0, 6.0]), height: None };
        assert_eq!(t.resolve(here), V3::new(5.0, 6.0, 3.0));
        assert_eq!(Target::at(V3::new(7.0, 8.0, 9.0)).resolve(here), V3::new(7.0, 8.0, 9.0));
    }

    #[test]
    fn the_first_leg_skips_home_and_non_flying_items() {
        let wp =
            |x: f64| Item::Waypoint { at: Target::at(V3::new(x, 0.0, 5.0)), hold: 0.0, acceptance: None, yaw: None };
        let m = Mission { items: vec![wp(0.0), Item::ChangeSpeed(3.0), wp(9.0)], first: 1 };
        assert_eq!(m.first_target().unwrap().horizontal, Some([9.0, 0.0]));
        assert!(!m.is_empty());
        assert!(Mission { items: vec![wp(0.0)], first: 1 }.is_empty());
        assert!(!Item::Jump { target: 0, repeat: 1 }.is_leg() && wp(1.0).is_leg());
    }
}
