//! Who the vehicle says it is: PX4 (default) or ArduPilot copter, over the same internal modes.
//! Every difference between the two lives here; the rest of the ground-station core asks.
//!
//! * identity: `HEARTBEAT.autopilot` (MAVSDK and pymavlink key every quirk on it);
//! * modes: PX4's `custom_mode = main << 16 | sub << 24` (AUTO.LOITER = 4/3, AUTO.TAKEOFF =
//!   4/2, AUTO.RTL = 4/5, AUTO.LAND = 4/6, OFFBOARD = 6, POSCTL = 3) against ArduCopter's mode
//!   numbers (GUIDED 4, LOITER 5, RTL 6, LAND 9, POSHOLD 16, BRAKE 17, ...), for HEARTBEAT,
//!   DO_SET_MODE (PX4: param2 main, param3 sub; ArduPilot: param2 the number) and SET_MODE;
//! * integer parameters: PX4 copies the int32 bits into PARAM_VALUE's float (bytewise, and
//!   advertises MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE), ArduPilot casts (C_CAST);
//! * ArduPilot acknowledges SET_MODE with a COMMAND_ACK whose command is SET_MODE's message
//!   id, and flies global set points in GUIDED.
//!
//! The PX4 identity is the default: MAVSDK's reference path, and the one for which pymavlink's
//! identity-agnostic helpers work; the ArduPilot one serves ArduPilot-flavoured scripts
//! (`set_mode('GUIDED')`, MAVProxy).

// Clients still send superseded messages, commands and frames (SET_MODE, PING, the *_INT
// frames, REQUEST_AUTOPILOT_CAPABILITIES): they must be understood.
#![allow(deprecated)]

use crate::flight::{Conventions, Mode};
use mavlink::dialects::common::{MavAutopilot, MavProtocolCapability, SET_MODE_DATA};
use mavlink::MessageData;

/// The identity on the GCS links.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Personality {
    #[default]
    Px4,
    ArduPilot,
}

/// What a mode request asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModeRequest {
    Set(Mode),
    /// A mode we do not fly (manual, acro, mission, ...).
    Unsupported,
}

impl Personality {
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "px4" => Some(Personality::Px4),
            "ardupilot" | "apm" | "arducopter" => Some(Personality::ArduPilot),
            _ => None,
        }
    }

    pub fn autopilot(self) -> MavAutopilot {
        match self {
            Personality::Px4 => MavAutopilot::MAV_AUTOPILOT_PX4,
            Personality::ArduPilot => MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        }
    }

    /// HEARTBEAT.custom_mode of a mode.
    pub fn custom_mode(self, mode: Mode) -> u32 {
        match self {
            Personality::Px4 => {
                let (main, sub) = match mode {
                    Mode::Hold => (4, 3),    // AUTO.LOITER
                    Mode::Takeoff => (4, 2), // AUTO.TAKEOFF
                    Mode::Land => (4, 6),    // AUTO.LAND
                    Mode::ReturnToLaunch => (4, 5),
                    Mode::Offboard | Mode::Guided => (6, 0),
                    Mode::Position => (3, 0), // POSCTL
                    Mode::Mission => (4, 4),  // AUTO.MISSION
                };
                (main << 16) | (sub << 24)
            }
            Personality::ArduPilot => match mode {
                Mode::Hold => 5,                                    // LOITER
                Mode::Takeoff | Mode::Guided | Mode::Offboard => 4, // GUIDED
                Mode::Land => 9,
                Mode::ReturnToLaunch => 6,
                Mode::Position => 16, // POSHOLD
                Mode::Mission => 3,   // AUTO
            },
        }
    }

    /// Decodes DO_SET_MODE (param2 = main or copter number, param3 = sub) or SET_MODE.custom_mode.
    pub fn decode_mode(self, main_or_number: u32, sub: u32) -> ModeRequest {
        use ModeRequest::*;
        match self {
            Personality::Px4 => match (main_or_number, sub) {
                (4, 3) => Set(Mode::Hold),
                (4, 2) => Set(Mode::Takeoff),
                (4, 6) => Set(Mode::Land),
                (4, 5) => Set(Mode::ReturnToLaunch),
                (4, 4) => Set(Mode::Mission),
                (6, _) => Set(Mode::Offboard),
                // POSCTL without sticks holds the position. ALTCTL (2) would hold only the
                // altitude: not flown.
                (3, _) => Set(Mode::Position),
                _ => Unsupported,
            },
            Personality::ArduPilot => match main_or_number {
                3 => Set(Mode::Mission),
                4 => Set(Mode::Guided),
                // BRAKE is flown and shown as LOITER: MAVSDK 4.1 sends BRAKE for hold() but
                // decodes only LOITER as Hold. ALT_HOLD (2) would hold only the altitude.
                5 | 17 => Set(Mode::Hold),
                16 => Set(Mode::Position), // POSHOLD

                6 | 21 | 27 => Set(Mode::ReturnToLaunch),
                9 => Set(Mode::Land),
                _ => Unsupported,
            },
        }
    }

    /// Decodes SET_MODE.custom_mode (the legacy mode message).
    pub fn decode_set_mode(self, custom_mode: u32) -> ModeRequest {
        match self {
            Personality::Px4 => self.decode_mode((custom_mode >> 16) & 0xFF, custom_mode >> 24),
            Personality::ArduPilot => self.decode_mode(custom_mode, 0),
        }
    }

    /// The COMMAND_ACK.command that answers SET_MODE, if this autopilot sends one (ArduPilot
    /// acknowledges SET_MODE as if it were a command with SET_MODE's message id).
    pub fn set_mode_ack(self) -> Option<u16> {
        match self {
            Personality::Px4 => None,
            Personality::ArduPilot => Some(SET_MODE_DATA::ID as u16),
        }
    }

    /// How this identity flies missions and sticks.
    pub fn conventions(self) -> Conventions {
        match self {
            Personality::Px4 => Conventions::default(),
            Personality::ArduPilot => Conventions { mission_waits_for_start: true, sticks_in_hold: true },
        }
    }

    /// The first mission item flown: ArduCopter's item 0 is home.
    pub fn first_mission_item(self) -> usize {
        match self {
            Personality::Px4 => 0,
            Personality::ArduPilot => 1,
        }
    }

    /// True when a global position set point while holding switches to GUIDED (ArduCopter:
    /// scripts fly GUIDED with SET_POSITION_TARGET_GLOBAL_INT).
    pub fn global_setpoint_enters_guided(self) -> bool {
        self == Personality::ArduPilot
    }

    /// The AUTOPILOT_VERSION capability bit of the parameter encoding.
    pub fn param_encoding(self) -> MavProtocolCapability {
        match self {
            Personality::Px4 => MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE,
            Personality::ArduPilot => MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST,
        }
    }

    /// PARAM_VALUE.param_value of an integer parameter: PX4 copies the int32 bits into the
    /// float (bytewise), ArduPilot casts.
    pub fn encode_int(self, v: i32) -> f32 {
        match self {
            Personality::Px4 => f32::from_bits(v as u32),
            Personality::ArduPilot => v as f32,
        }
    }

    /// The value of an INT-typed PARAM_SET.
    pub fn decode_int(self, wire: f32) -> f64 {
        match self {
            Personality::Px4 => wire.to_bits() as i32 as f64,
            Personality::ArduPilot => wire as f64,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn px4_custom_modes_match_mavsdk_and_pymavlink() {
        let p = Personality::Px4;
        assert_eq!(p.custom_mode(Mode::Hold), 50593792);
        assert_eq!(p.custom_mode(Mode::Takeoff), 33816576);
        assert_eq!(p.custom_mode(Mode::ReturnToLaunch), 84148224);
        assert_eq!(p.custom_mode(Mode::Land), 100925440);
        assert_eq!(p.custom_mode(Mode::Offboard), 393216);
        assert_eq!(p.decode_mode(6, 0), ModeRequest::Set(Mode::Offboard));
        assert_eq!(p.decode_mode(4, 4), ModeRequest::Set(Mode::Mission));
        assert_eq!(p.decode_mode(4, 8), ModeRequest::Unsupported);
        let a = Personality::ArduPilot;
        assert_eq!(a.decode_mode(17, 0), ModeRequest::Set(Mode::Hold));
        assert_eq!(a.custom_mode(Mode::Guided), 4);
    }

    #[test]
    fn set_mode_decodes_per_personality_and_only_ardupilot_acks_it() {
        assert_eq!(Personality::Px4.decode_set_mode(50593792), ModeRequest::Set(Mode::Hold));
        assert_eq!(Personality::Px4.decode_set_mode(393216), ModeRequest::Set(Mode::Offboard));
        assert_eq!(Personality::ArduPilot.decode_set_mode(4), ModeRequest::Set(Mode::Guided));
        assert_eq!(Personality::ArduPilot.decode_set_mode(0), ModeRequest::Unsupported);
        assert_eq!(Personality::Px4.set_mode_ack(), None);
        assert_eq!(Personality::ArduPilot.set_mode_ack(), Some(11));
        assert!(Personality::ArduPilot.global_setpoint_enters_guided());
        assert!(!Personality::Px4.global_setpoint_enters_guided());
    }

    #[test]
    fn int_parameters_encode_bytewise_for_px4_and_by_cast_for_ardupilot() {
        assert_eq!(Personality::Px4.encode_int(42).to_bits(), 42);
        assert_eq!(Personality::Px4.decode_int(f32::from_bits(42)), 42.0);
        assert_eq!(Personality::ArduPilot.encode_int(42), 42.0);
        assert_eq!(Personality::ArduPilot.decode_int(42.0), 42.0);
    }
}
