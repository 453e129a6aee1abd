//! Who the vehicle says it is: PX4 (default) or ArduPilot copter, over the same internal modes.
//! Only the encoders differ: HEARTBEAT autopilot and custom_mode, DO_SET_MODE/SET_MODE decoding,
//! and the float encoding of integer parameters (gcs-clients.md 8.1).

use crate::flight::Mode;
use mavlink::dialects::common::MavAutopilot;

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
                };
                (main << 16) | (sub << 24)
            }
            Personality::ArduPilot => match mode {
                Mode::Hold => 5,                                    // LOITER
                Mode::Takeoff | Mode::Guided | Mode::Offboard => 4, // GUIDED
                Mode::Land => 9,
                Mode::ReturnToLaunch => 6,
                Mode::Position => 16, // POSHOLD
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
                (6, _) => Set(Mode::Offboard),
                (3, _) | (2, _) => Set(Mode::Position),
                _ => Unsupported,
            },
            Personality::ArduPilot => match main_or_number {
                4 => Set(Mode::Guided),
                5 | 17 | 16 | 2 => Set(Mode::Hold), // LOITER, BRAKE, POSHOLD, ALT_HOLD
                6 | 21 | 27 => Set(Mode::ReturnToLaunch),
                9 => Set(Mode::Land),
                _ => Unsupported,
            },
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
        assert_eq!(p.decode_mode(4, 4), ModeRequest::Unsupported);
        let a = Personality::ArduPilot;
        assert_eq!(a.decode_mode(17, 0), ModeRequest::Set(Mode::Hold));
        assert_eq!(a.custom_mode(Mode::Guided), 4);
    }

    #[test]
    fn int_parameters_encode_bytewise_for_px4_and_by_cast_for_ardupilot() {
        assert_eq!(Personality::Px4.encode_int(42).to_bits(), 42);
        assert_eq!(Personality::Px4.decode_int(f32::from_bits(42)), 42.0);
        assert_eq!(Personality::ArduPilot.encode_int(42), 42.0);
        assert_eq!(Personality::ArduPilot.decode_int(42.0), 42.0);
    }
}
