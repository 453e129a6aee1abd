//! The battery failsafe, with PX4's parameters and meanings:
//!
//! * levels by the remaining charge: low below `BAT_LOW_THR` (0.15), critical below
//!   `BAT_CRIT_THR` (0.07), emergency below `BAT_EMERGEN_THR` (0.05);
//! * `COM_LOW_BAT_ACT` (PX4 default 0): 0 warning only; 2 land at the critical level;
//!   3 return at the critical level and land at the emergency level. 1 is the older PX4
//!   meaning, return at the critical level (and keep returning);
//! * each level is announced once, the worst one reached (a STATUSTEXT through
//!   [`super::Event::Notice`]); the level latches, so a voltage that recovers when the load
//!   drops does not re-arm it. A charge back above the low threshold by
//!   [`RECHARGED_MARGIN`] is a new battery (a restarted simulator) and clears it.
//!
//! The action is taken only in the air, and never makes things worse: a critical return does
//! not interrupt a landing, an emergency landing does not wait for a return to finish. The
//! level shows in SYS_STATUS, BATTERY_STATUS (`charge_state`) and HEARTBEAT
//! (`system_status` CRITICAL / EMERGENCY), built from [`BatteryMonitor::level`].

use super::{Flight, Phase};
use crate::control::Measurement;

/// A charge this far above the low threshold is a fresh battery: the latched level clears.
pub const RECHARGED_MARGIN: f64 = 0.1;
/// "Below a threshold" means below it by more than this: the thresholds are REAL32
/// parameters (0.07 is 0.07000000030 as a float), the charge often whole per cent.
pub const THRESHOLD_EPS: f64 = 1e-6;

/// What the battery reports (the plant's BATTERY_STATUS, range-checked by the link).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BatteryReading {
    /// Terminal voltage, V.
    pub voltage: Option<f64>,
    /// Cells in series the voltage is spread over (0: unknown).
    pub cells: u8,
    /// Current drawn, A.
    pub current: Option<f64>,
    /// Consumed charge, mAh.
    pub consumed_mah: Option<f64>,
    /// Consumed energy, J.
    pub consumed_joules: Option<f64>,
    /// Remaining charge, fraction of the capacity (0..1).
    pub remaining: Option<f64>,
    /// Time left at the present current, s.
    pub time_remaining: Option<f64>,
}

/// How bad the charge is.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    #[default]
    Ok,
    Low,
    Critical,
    Emergency,
}

/// `COM_LOW_BAT_ACT`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LowBatteryAction {
    /// 0: warnings only.
    #[default]
    Warning,
    /// 1: return at the critical level (older PX4).
    Return,
    /// 2: land at the critical level.
    Land,
    /// 3: return at the critical level, land at the emergency level.
    ReturnThenLand,
}

impl LowBatteryAction {
    /// The parameter's value; anything unknown is a warning.
    pub fn from_param(v: i32) -> Self {
        match v {
            1 => Self::Return,
            2 => Self::Land,
            3 => Self::ReturnThenLand,
            _ => Self::Warning,
        }
    }
}

/// The thresholds, the last reading and the latched level.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BatteryMonitor {
    pub action: LowBatteryAction,
    /// BAT_LOW_THR, fraction.
    pub low: f64,
    /// BAT_CRIT_THR, fraction.
    pub critical: f64,
    /// BAT_EMERGEN_THR, fraction.
    pub emergency: f64,
    reading: Option<BatteryReading>,
    level: Level,
    /// A reading arrived since the last check.
    fresh: bool,
}

impl Default for BatteryMonitor {
    fn default() -> Self {
        Self {
            action: LowBatteryAction::Warning,
            low: 0.15,
            critical: 0.07,
            emergency: 0.05,
            reading: None,
            level: Level::Ok,
            fresh: false,
        }
    }
}

impl BatteryMonitor {
    /// Takes a new reading (checked at the next flight update).
    pub fn set_reading(&mut self, reading: BatteryReading) {
        self.reading = Some(reading);
        self.fresh = true;
    }

    /// The last reading, if the plant sends one.
    pub fn reading(&self) -> Option<&BatteryReading> {
        self.reading.as_ref()
    }

    /// The latched level.
    pub fn level(&self) -> Level {
        self.level
    }

    /// The level of a remaining charge (fraction) by the thresholds.
    pub fn level_of(&self, remaining: f64) -> Level {
        let below = |threshold: f64| remaining < threshold - THRESHOLD_EPS;
        if below(self.emergency) {
            Level::Emergency
        } else if below(self.critical) {
            Level::Critical
        } else if below(self.low) {
            Level::Low
        } else {
            Level::Ok
        }
    }

    /// Checks a new reading: the level it worsens to (to be announced and acted on), if any.
    fn update(&mut self) -> Option<(Level, f64)> {
        if !std::mem::take(&mut self.fresh) {
            return None;
        }
        let remaining = self.reading?.remaining?;
        let level = self.level_of(remaining);
        if level == Level::Ok && remaining >= self.low + RECHARGED_MARGIN {
            self.level = Level::Ok;
        }
        if level > self.level {
            self.level = level;
            return Some((level, remaining));
        }
        None
    }
}

impl Flight {
    /// The battery failsafe (module docs): once per new reading.
    pub(super) fn check_battery(&mut self, m: &Measurement) {
        let Some((level, remaining)) = self.battery.update() else { return };
        let percent = (remaining * 100.0).floor();
        let name = match level {
            Level::Ok => return,
            Level::Low => "Low",
            Level::Critical => "Critical",
            Level::Emergency => "Emergency",
        };
        let what = if self.flying() { self.battery_action(level, m) } else { "on the ground" };
        self.notice(format!("{name} battery level ({percent:.0} %): {what}"), true);
    }

    /// Takes `COM_LOW_BAT_ACT` for `level` in the air; what it did.
    fn battery_action(&mut self, level: Level, m: &Measurement) -> &'static str {
        use LowBatteryAction as A;
        let landing = matches!(self.phase, Phase::Land { .. });
        let returning = matches!(self.phase, Phase::ReturnToLaunch { .. });
        match (level, self.battery.action) {
            (Level::Ok, _) => "",
            (Level::Low, _) => "return advised",
            (Level::Critical, A::Warning) => "land now",
            (Level::Emergency, A::Warning) => "land immediately",
            (Level::Critical | Level::Emergency, A::Return) | (Level::Critical, A::ReturnThenLand) => {
                if landing {
                    "landing"
                } else if returning {
                    "returning"
                } else {
                    self.hold(m.position, m.euler.z);
                    self.return_to_launch(self.now, m);
                    self.pause_mission();
                    "returning"
                }
            }
            (Level::Critical | Level::Emergency, A::Land) | (Level::Emergency, A::ReturnThenLand) => {
                if !landing {
                    self.ramp = (self.now, m.position.z);
                    self.phase = Phase::Land { x: m.position.x, y: m.position.y, yaw: m.euler.z };
                    self.pause_mission();
                }
                "landing"
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::V3;
    use crate::flight::{Action, Event, FlightLimits, Mode};

    fn reading(remaining: f64) -> BatteryReading {
        BatteryReading { voltage: Some(15.0), cells: 4, remaining: Some(remaining), ..Default::default() }
    }

    fn at(z: f64) -> Measurement {
        Measurement { position: V3::new(3.0, 4.0, z), ..Default::default() }
    }

    /// A vehicle holding at 10 m, 5 m from home, with `action`.
    fn flying(action: LowBatteryAction) -> Flight {
        let mut f = Flight::new(FlightLimits::default());
        f.battery.action = action;
        f.apply(&Action::Arm, 0.0, &at(0.0)).unwrap();
        f.apply(&Action::Takeoff { altitude: 10.0 }, 0.0, &at(0.0)).unwrap();
        f.hold(V3::new(3.0, 4.0, 10.0), 0.0);
        f.update(0.0, &at(10.0));
        f
    }

    fn notices(f: &mut Flight) -> Vec<String> {
        f.take_events()
            .into_iter()
            .filter_map(|e| match e {
                Event::Notice { text, warning: true } => Some(text),
                _ => None,
            })
            .collect()
    }

    /// Feeds `remaining` and runs one update at `t`.
    fn feed(f: &mut Flight, remaining: f64, t: f64) {
        f.battery.set_reading(reading(remaining));
        f.update(t, &at(10.0));
    }

    #[test]
    fn each_level_is_announced_once_and_latches() {
        let mut f = flying(LowBatteryAction::Warning);
        feed(&mut f, 0.5, 1.0);
        assert!(notices(&mut f).is_empty());
        feed(&mut f, 0.149, 2.0);
        assert_eq!(notices(&mut f), ["Low battery level (14 %): return advised"]);
        // The voltage recovers a little under less load: no new announcement, still low.
        feed(&mut f, 0.151, 3.0);
        feed(&mut f, 0.148, 4.0);
        assert!(notices(&mut f).is_empty());
        assert_eq!(f.battery.level(), Level::Low);
        feed(&mut f, 0.069, 5.0);
        assert_eq!(notices(&mut f), ["Critical battery level (6 %): land now"]);
        feed(&mut f, 0.049, 6.0);
        assert_eq!(notices(&mut f), ["Emergency battery level (4 %): land immediately"]);
        // Warning only: the vehicle holds on.
        assert!(matches!(f.phase, Phase::Hold { .. }));
        // A fresh battery clears the level.
        feed(&mut f, 0.9, 7.0);
        assert_eq!(f.battery.level(), Level::Ok);
        feed(&mut f, 0.1, 8.0);
        assert_eq!(notices(&mut f), ["Low battery level (10 %): return advised"]);
    }

    #[test]
    fn return_then_land_returns_at_critical_and_lands_at_emergency() {
        let mut f = flying(LowBatteryAction::ReturnThenLand);
        feed(&mut f, 0.06, 1.0);
        assert_eq!(notices(&mut f), ["Critical battery level (6 %): returning"]);
        assert_eq!(f.mode(), Mode::ReturnToLaunch);
        feed(&mut f, 0.04, 2.0);
        assert_eq!(notices(&mut f), ["Emergency battery level (4 %): landing"]);
        assert!(matches!(f.phase, Phase::Land { x, y, .. } if (x, y) == (3.0, 4.0)), "lands where it is");
    }

    #[test]
    fn land_lands_at_critical_and_a_return_never_interrupts_a_landing() {
        let mut f = flying(LowBatteryAction::Land);
        feed(&mut f, 0.06, 1.0);
        assert_eq!(notices(&mut f), ["Critical battery level (6 %): landing"]);
        assert_eq!(f.mode(), Mode::Land);
        let mut f = flying(LowBatteryAction::Return);
        f.apply(&Action::Land, 0.5, &at(10.0)).unwrap();
        feed(&mut f, 0.06, 1.0);
        assert_eq!(notices(&mut f), ["Critical battery level (6 %): landing"]);
        assert_eq!(f.mode(), Mode::Land);
    }

    #[test]
    fn a_jump_to_emergency_is_one_announcement_and_the_ground_only_hears_of_it() {
        let mut f = Flight::new(FlightLimits::default());
        f.battery.action = LowBatteryAction::ReturnThenLand;
        f.battery.set_reading(reading(0.03));
        f.update(0.0, &at(0.0));
        assert_eq!(notices(&mut f), ["Emergency battery level (3 %): on the ground"]);
        assert!(!f.armed());
        // No new reading, no new check.
        f.update(0.1, &at(0.0));
        assert!(notices(&mut f).is_empty());
    }

    #[test]
    fn without_a_remaining_charge_nothing_is_judged() {
        let mut f = flying(LowBatteryAction::Land);
        f.battery.set_reading(BatteryReading { voltage: Some(10.0), ..Default::default() });
        f.update(1.0, &at(10.0));
        assert!(notices(&mut f).is_empty());
        assert_eq!(f.battery.level(), Level::Ok);
    }

    #[test]
    fn a_charge_at_a_float_threshold_is_not_below_it() {
        let m = BatteryMonitor { low: f64::from(0.15f32), critical: f64::from(0.07f32), ..Default::default() };
        assert_eq!(m.level_of(0.15), Level::Ok);
        assert_eq!(m.level_of(0.14), Level::Low);
        assert_eq!(m.level_of(0.07), Level::Low);
        assert_eq!(m.level_of(0.069), Level::Critical);
    }

    #[test]
    fn the_action_parameter_reads_as_px4_does() {
        assert_eq!(LowBatteryAction::from_param(0), LowBatteryAction::Warning);
        assert_eq!(LowBatteryAction::from_param(1), LowBatteryAction::Return);
        assert_eq!(LowBatteryAction::from_param(2), LowBatteryAction::Land);
        assert_eq!(LowBatteryAction::from_param(3), LowBatteryAction::ReturnThenLand);
        assert_eq!(LowBatteryAction::from_param(7), LowBatteryAction::Warning);
    }
}
