//! Event markers: logged messages (every STATUSTEXT) and `vehicle_status` changes.

use crate::plotting::Marker;
use plotters::prelude::RGBColor;

/// Marker colours by kind.
pub const FAULT: RGBColor = RGBColor(200, 30, 30);
pub const FAILSAFE: RGBColor = RGBColor(230, 120, 0);
pub const MODE: RGBColor = RGBColor(30, 90, 200);
pub const ARMING: RGBColor = RGBColor(20, 140, 60);
pub const OTHER: RGBColor = RGBColor(110, 110, 110);

/// Syslog levels up to this one (error and worse) colour a message as a fault.
const SEVERE_LEVEL: u8 = 3;

/// PX4's `vehicle_status.nav_state` numbers and names.
const NAV_STATES: [(u8, &str); 17] = [
    (0, "MANUAL"),
    (1, "ALTCTL"),
    (2, "POSCTL"),
    (3, "AUTO_MISSION"),
    (4, "AUTO_LOITER"),
    (5, "AUTO_RTL"),
    (10, "ACRO"),
    (12, "DESCEND"),
    (13, "TERMINATION"),
    (14, "OFFBOARD"),
    (15, "STAB"),
    (17, "AUTO_TAKEOFF"),
    (18, "AUTO_LAND"),
    (19, "AUTO_FOLLOW_TARGET"),
    (20, "AUTO_PRECLAND"),
    (21, "ORBIT"),
    (22, "AUTO_VTOL_TAKEOFF"),
];
/// `vehicle_status.arming_state` when armed.
const ARMING_STATE_ARMED: u8 = 2;

/// The name of a nav_state number.
pub fn nav_state_name(n: u8) -> String {
    NAV_STATES.iter().find(|(k, _)| *k == n).map_or_else(|| format!("nav_state {n}"), |(_, s)| (*s).to_string())
}

/// The colour of a logged message: by its words, else by its level.
pub fn message_color(level: u8, text: &str) -> RGBColor {
    let lower = text.to_lowercase();
    let has = |words: &[&str]| words.iter().any(|w| lower.contains(w));
    if has(&["fault", "inject", "failure", "failed"]) {
        FAULT
    } else if has(&["failsafe"]) {
        FAILSAFE
    } else if has(&["mode", "takeoff", "landing", "land ", "return", "mission", "hold", "loiter"]) {
        MODE
    } else if has(&["arm"]) {
        ARMING
    } else if level <= SEVERE_LEVEL {
        FAULT
    } else {
        OTHER
    }
}

/// Markers where `states` (time, value) change, labelled by `label(value)`.
pub fn changes(states: &[(f64, f64)], color: RGBColor, label: impl Fn(f64) -> String) -> Vec<Marker> {
    states
        .windows(2)
        .filter(|w| w[1].1 != w[0].1 && w[1].1.is_finite())
        .map(|w| Marker { t: w[1].0, label: label(w[1].1), color })
        .collect()
}

/// Markers for the changes of `vehicle_status`: nav_state, arming_state, failsafe.
pub fn status_markers(nav: &[(f64, f64)], arming: &[(f64, f64)], failsafe: &[(f64, f64)]) -> Vec<Marker> {
    let mut m = changes(nav, MODE, |v| format!("mode {}", nav_state_name(v as u8)));
    m.extend(changes(arming, ARMING, |v| if v as u8 == ARMING_STATE_ARMED { "armed" } else { "disarmed" }.to_string()));
    m.extend(changes(failsafe, FAILSAFE, |v| if v != 0.0 { "failsafe on" } else { "failsafe off" }.to_string()));
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_changes_become_markers() {
        let nav = [(0.0, 4.0), (1.0, 4.0), (2.0, 2.0)];
        let arming = [(0.0, 1.0), (0.5, 2.0)];
        let failsafe = [(0.0, 0.0), (3.0, 1.0)];
        let m = status_markers(&nav, &arming, &failsafe);
        let labels: Vec<_> = m.iter().map(|m| (m.t, m.label.as_str())).collect();
        assert_eq!(labels, [(2.0, "mode POSCTL"), (0.5, "armed"), (3.0, "failsafe on")]);
        assert_eq!(nav_state_name(99), "nav_state 99");
    }

    #[test]
    fn messages_are_coloured_by_kind() {
        assert_eq!(message_color(6, "Fault injected: motor 2 off"), FAULT);
        assert_eq!(message_color(4, "Failsafe: RC lost"), FAILSAFE);
        assert_eq!(message_color(6, "Mode: POSCTL"), MODE);
        assert_eq!(message_color(6, "Armed by GCS"), ARMING);
        assert_eq!(message_color(2, "something"), FAULT);
        assert_eq!(message_color(6, "something"), OTHER);
    }
}
