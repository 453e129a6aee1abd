//! Sticks from the ground station: MANUAL_CONTROL (QGroundControl's virtual joystick,
//! MAVSDK's manual_control plugin) and, for the ArduPilot personality, RC_CHANNELS_OVERRIDE.
//! They drive position mode (PX4 POSCTL, ArduCopter LOITER): see [`crate::flight::sticks`].
//!
//! * MANUAL_CONTROL: x forward, y right, r yaw right, each −1000..1000; z throttle 0..1000
//!   with 500 in the middle (hold the altitude). Absent axes (`i16::MAX`) are centred.
//! * RC_CHANNELS_OVERRIDE: channel 1 roll, 2 pitch (low is forward, as ArduPilot reads it),
//!   3 throttle, 4 yaw, in µs around 1500 (1000..2000); 0 and `u16::MAX` release a channel,
//!   which then reads centred.

use super::outbox::Outbox;
use super::{GroundStation, Sender};
use crate::flight::sticks::Sticks;
use crate::flight::Action;
use crate::pilot::Pilot;
use mavlink::dialects::common::{MavMessage, MANUAL_CONTROL_DATA, RC_CHANNELS_OVERRIDE_DATA};

/// MANUAL_CONTROL's full deflection and the throttle's centre.
const MANUAL_FULL: f64 = 1000.0;
const MANUAL_THROTTLE_CENTRE: f64 = 500.0;
/// RC pulse widths, µs.
const RC_CENTRE: f64 = 1500.0;
const RC_HALF_RANGE: f64 = 500.0;

/// The sticks of a MANUAL_CONTROL.
pub fn from_manual_control(m: &MANUAL_CONTROL_DATA) -> Sticks {
    let axis = |v: i16, centre: f64| if v == i16::MAX { 0.0 } else { (f64::from(v) - centre) / MANUAL_FULL };
    Sticks {
        forward: axis(m.x, 0.0),
        right: axis(m.y, 0.0),
        // 0..1000 around 500: ±0.5 of travel, doubled to reach ±1.
        up: 2.0 * axis(m.z, MANUAL_THROTTLE_CENTRE),
        yaw: axis(m.r, 0.0),
    }
}

/// The sticks of an RC_CHANNELS_OVERRIDE.
pub fn from_rc_override(m: &RC_CHANNELS_OVERRIDE_DATA) -> Sticks {
    let axis = |v: u16| if v == 0 || v == u16::MAX { 0.0 } else { (f64::from(v) - RC_CENTRE) / RC_HALF_RANGE };
    Sticks { right: axis(m.chan1_raw), forward: -axis(m.chan2_raw), up: axis(m.chan3_raw), yaw: axis(m.chan4_raw) }
}

/// The stick messages addressed to this vehicle; false for any other message.
pub fn handle(
    gs: &mut GroundStation,
    pilot: &mut Pilot,
    _from: Sender,
    message: &MavMessage,
    _out: &mut Outbox,
) -> bool {
    let sticks = match message {
        MavMessage::MANUAL_CONTROL(m) if m.target == 0 || m.target == gs.system_id => from_manual_control(m),
        MavMessage::RC_CHANNELS_OVERRIDE(m) if gs.for_us(m.target_system, m.target_component) => from_rc_override(m),
        _ => return false,
    };
    // Sticks are never refused: outside position mode they are kept for the next switch.
    let taken = pilot.apply(&Action::Sticks(sticks));
    debug_assert!(taken.is_ok());
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn manual_control_and_rc_override_read_the_same_sticks() {
        let m = MANUAL_CONTROL_DATA { x: 500, y: -1000, z: 1000, r: i16::MAX, ..Default::default() };
        let s = from_manual_control(&m);
        assert_eq!((s.forward, s.right, s.up, s.yaw), (0.5, -1.0, 1.0, 0.0));
        assert_eq!(from_manual_control(&MANUAL_CONTROL_DATA { z: 500, ..Default::default() }), Sticks::default());
        let rc = RC_CHANNELS_OVERRIDE_DATA {
            chan1_raw: 1000,
            chan2_raw: 1250,
            chan3_raw: 2000,
            chan4_raw: 0,
            ..Default::default()
        };
        let s = from_rc_override(&rc);
        assert_eq!((s.forward, s.right, s.up, s.yaw), (0.5, -1.0, 1.0, 0.0));
    }
}
