//! The plant's own parameters (`SIM_*`), its failure injection and its truth report: the part
//! of the wire contract that lets ground stations change the simulated world while flying.
//!
//! * **Parameters.** The autopilot holds the `SIM_*` entries of [`SIM_PARAMS`] in its
//!   parameter table, so every ground station reads and sets them like any other parameter
//!   (as ArduPilot's SITL does with its `SIM_*`). Whenever one changes, and for all of them at
//!   every (re)connection, it sends `PARAM_SET` addressed to the plant's component
//!   ([`crate::ports::SIM_COMPONENT_ID`]) in the datagram of a step's answer. The plant applies
//!   it at that step boundary (before integrating the step) and answers `PARAM_VALUE` with the
//!   value now in force (the old one when it refuses) in its next step. The values are
//!   deltas over the scenario file: their defaults leave the scenario's world exactly as it is.
//! * **Failures.** `MAV_CMD_INJECT_FAILURE` travels the same way as a `COMMAND_LONG` to the
//!   plant's component; the plant answers `COMMAND_ACK` (ACCEPTED, or UNSUPPORTED for what it
//!   cannot do) in its next step. The units and types it supports are [`supported_failure`].
//! * **Truth.** Every step's datagram carries one `DEBUG_FLOAT_ARRAY` named [`TRUTH_NAME`]:
//!   the true inertia diagonal (kg·m²) and the disturbance w2(t) of eq (4) (rad/s², the
//!   angular acceleration the adaptive laws' ŵ2 estimates), both in the paper's body frame
//!   Forward-Left-Up, at t_k ([`truth_message`], [`parse_truth`]).
//!
//! A plant that never answers is not an error of the flight: the autopilot waits
//! [`REPLY_STEPS`] simulated steps for an answer and then tells the ground station so.

use mavlink::dialects::common::{FailureType, FailureUnit, DEBUG_FLOAT_ARRAY_DATA};

/// How many lockstep steps the autopilot waits for the plant's answer to a `PARAM_SET` or an
/// injected failure before it answers the ground station itself (UNSUPPORTED for a failure):
/// our plant answers in the very next step; 100 steps is 0.1 s at 1 kHz, well inside MAVSDK's
/// 0.5 s command timeout at any speed.
pub const REPLY_STEPS: u64 = 100;

/// `DEBUG_FLOAT_ARRAY.name` of the plant's truth report.
pub const TRUTH_NAME: &str = "SIM_TRUTH";
/// `DEBUG_FLOAT_ARRAY.array_id` of the plant's truth report.
pub const TRUTH_ARRAY_ID: u16 = 51;
/// Floats of the truth report: Ix, Iy, Iz, then w2 (p, q, r).
pub const TRUTH_LEN: usize = 6;

/// The degraded motor of `FAILURE_TYPE_WRONG`: this fraction of its commanded thrust.
pub const WRONG_MOTOR_EFFICIENCY: f64 = 0.5;

/// The number of rotors (motor instances 1..=4, PX4's quad-X order; 0 = all, as PX4).
pub const MOTORS: u8 = 4;

/// One plant parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimParamDef {
    /// The MAVLink `param_id` (at most 16 characters).
    pub name: &'static str,
    /// The neutral value: the scenario's world unchanged.
    pub default: f64,
    pub min: f64,
    pub max: f64,
    pub unit: &'static str,
}

impl SimParamDef {
    /// True when `v` is finite and within the range.
    pub fn accepts(&self, v: f64) -> bool {
        v.is_finite() && (self.min..=self.max).contains(&v)
    }
}

/// Which plant parameter (the index into [`SIM_PARAMS`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(usize)]
pub enum SimParam {
    InertiaScaleX,
    InertiaScaleY,
    InertiaScaleZ,
    W2Scale,
    W2Freq,
    WindSpeed,
    WindDirection,
    WindTurbulence,
    Motor1Efficiency,
    Motor2Efficiency,
    Motor3Efficiency,
    Motor4Efficiency,
    MassScale,
}

impl SimParam {
    /// Every plant parameter, in [`SIM_PARAMS`] order.
    pub const ALL: [SimParam; 13] = [
        SimParam::InertiaScaleX,
        SimParam::InertiaScaleY,
        SimParam::InertiaScaleZ,
        SimParam::W2Scale,
        SimParam::W2Freq,
        SimParam::WindSpeed,
        SimParam::WindDirection,
        SimParam::WindTurbulence,
        SimParam::Motor1Efficiency,
        SimParam::Motor2Efficiency,
        SimParam::Motor3Efficiency,
        SimParam::Motor4Efficiency,
        SimParam::MassScale,
    ];

    pub fn def(self) -> &'static SimParamDef {
        &SIM_PARAMS[self as usize]
    }

    pub fn name(self) -> &'static str {
        self.def().name
    }

    /// The parameter called `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|p| p.name() == name)
    }
}

/// The plant parameters; the autopilot's table repeats them (same names, defaults, ranges).
pub const SIM_PARAMS: [SimParamDef; 13] = [
    SimParamDef { name: "SIM_I_SCALE_X", default: 1.0, min: 0.25, max: 4.0, unit: "" },
    SimParamDef { name: "SIM_I_SCALE_Y", default: 1.0, min: 0.25, max: 4.0, unit: "" },
    SimParamDef { name: "SIM_I_SCALE_Z", default: 1.0, min: 0.25, max: 4.0, unit: "" },
    SimParamDef { name: "SIM_W2_SCALE", default: 0.0, min: 0.0, max: 10.0, unit: "" },
    SimParamDef { name: "SIM_W2_FREQ", default: 1.0, min: 0.0, max: 100.0, unit: "rad/s" },
    SimParamDef { name: "SIM_WIND_SPD", default: 0.0, min: 0.0, max: 30.0, unit: "m/s" },
    SimParamDef { name: "SIM_WIND_DIR", default: 0.0, min: 0.0, max: 360.0, unit: "deg" },
    SimParamDef { name: "SIM_WIND_TURB", default: 0.0, min: 0.0, max: 10.0, unit: "m/s" },
    SimParamDef { name: "SIM_MOT1_EFF", default: 1.0, min: 0.0, max: 1.0, unit: "" },
    SimParamDef { name: "SIM_MOT2_EFF", default: 1.0, min: 0.0, max: 1.0, unit: "" },
    SimParamDef { name: "SIM_MOT3_EFF", default: 1.0, min: 0.0, max: 1.0, unit: "" },
    SimParamDef { name: "SIM_MOT4_EFF", default: 1.0, min: 0.0, max: 1.0, unit: "" },
    SimParamDef { name: "SIM_MASS_SCALE", default: 1.0, min: 0.5, max: 2.0, unit: "" },
];

/// What a failure request names: (unit, type) of `MAV_CMD_INJECT_FAILURE` param1 and param2.
pub fn failure_of(param1: f32, param2: f32) -> Option<(FailureUnit, FailureType)> {
    use num_traits::FromPrimitive;
    let whole = |v: f32| (v.is_finite() && v >= 0.0 && v.fract() == 0.0).then_some(v as u32);
    Some((FailureUnit::from_u32(whole(param1)?)?, FailureType::from_u32(whole(param2)?)?))
}

/// The failures our plant can inject: one rotor (or all, instance 0) off, degraded
/// ([`WRONG_MOTOR_EFFICIENCY`]) or restored; the GPS off or restored; the gyro or the
/// accelerometer stuck, garbage (noisy) or restored (instance 0 or 1: there is one of each).
pub fn supported_failure(unit: FailureUnit, kind: FailureType, instance: u8) -> bool {
    use FailureType as T;
    use FailureUnit as U;
    match unit {
        U::FAILURE_UNIT_SYSTEM_MOTOR => {
            instance <= MOTORS && matches!(kind, T::FAILURE_TYPE_OK | T::FAILURE_TYPE_OFF | T::FAILURE_TYPE_WRONG)
        }
        U::FAILURE_UNIT_SENSOR_GPS => instance <= 1 && matches!(kind, T::FAILURE_TYPE_OK | T::FAILURE_TYPE_OFF),
        U::FAILURE_UNIT_SENSOR_GYRO | U::FAILURE_UNIT_SENSOR_ACCEL => {
            instance <= 1 && matches!(kind, T::FAILURE_TYPE_OK | T::FAILURE_TYPE_STUCK | T::FAILURE_TYPE_GARBAGE)
        }
        _ => false,
    }
}

/// A short text for a failure, for STATUSTEXT and logs ("motor 1 off", "gps ok").
pub fn describe_failure(unit: FailureUnit, kind: FailureType, instance: u8) -> String {
    let unit_name = match unit {
        FailureUnit::FAILURE_UNIT_SYSTEM_MOTOR if instance == 0 => "all motors".to_string(),
        FailureUnit::FAILURE_UNIT_SYSTEM_MOTOR => format!("motor {instance}"),
        FailureUnit::FAILURE_UNIT_SENSOR_GPS => "gps".to_string(),
        FailureUnit::FAILURE_UNIT_SENSOR_GYRO => "gyro".to_string(),
        FailureUnit::FAILURE_UNIT_SENSOR_ACCEL => "accel".to_string(),
        other => {
            let name = format!("{other:?}");
            let name = name.trim_start_matches("FAILURE_UNIT_");
            name.trim_start_matches("SENSOR_").trim_start_matches("SYSTEM_").to_lowercase()
        }
    };
    let kind_name = format!("{kind:?}").trim_start_matches("FAILURE_TYPE_").to_lowercase();
    format!("{unit_name} {kind_name}")
}

/// The truth report of step `time_usec`: inertia diagonal (kg·m²) and w2(t) (rad/s²), FLU.
pub fn truth_message(time_usec: u64, inertia: [f64; 3], disturbance: [f64; 3]) -> DEBUG_FLOAT_ARRAY_DATA {
    let mut data = [0.0f32; 58];
    for (d, v) in data.iter_mut().zip(inertia.iter().chain(disturbance.iter())) {
        *d = *v as f32;
    }
    DEBUG_FLOAT_ARRAY_DATA { time_usec, array_id: TRUTH_ARRAY_ID, name: TRUTH_NAME.into(), data }
}

/// (inertia, disturbance) of a truth report, or `None` for any other `DEBUG_FLOAT_ARRAY`.
pub fn parse_truth(m: &DEBUG_FLOAT_ARRAY_DATA) -> Option<([f64; 3], [f64; 3])> {
    if m.array_id != TRUTH_ARRAY_ID || m.name.to_str().ok()?.trim_end_matches('\0') != TRUTH_NAME {
        return None;
    }
    let d = |i: usize| f64::from(m.data[i]);
    Some(([d(0), d(1), d(2)], [d(3), d(4), d(5)]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::datagram::{encode, parse_datagram};
    use mavlink::dialects::common::MavMessage;
    use mavlink::MavHeader;

    #[test]
    fn names_fit_and_defaults_are_in_range() {
        for (i, p) in SimParam::ALL.iter().enumerate() {
            assert_eq!(*p as usize, i);
            assert_eq!(SimParam::from_name(p.name()), Some(*p));
            let d = p.def();
            assert!(d.name.len() <= 16 && d.name.starts_with("SIM_"), "{}", d.name);
            assert!(d.accepts(d.default), "{}", d.name);
            assert!(!d.accepts(f64::NAN) && !d.accepts(d.max + 1.0) && !d.accepts(d.min - 1.0));
        }
        assert_eq!(SimParam::from_name("SIM_NOPE"), None);
    }

    #[test]
    fn the_truth_report_round_trips_through_a_frame() {
        let m = truth_message(5000, [0.16, 0.24, 0.32], [0.1, -0.4, 0.0]);
        let d = parse_datagram(&encode(MavHeader::default(), &MavMessage::DEBUG_FLOAT_ARRAY(m.clone())));
        let [(_, MavMessage::DEBUG_FLOAT_ARRAY(back))] = &d.frames[..] else { panic!("{d:?}") };
        let (i, w) = parse_truth(back).unwrap();
        assert_eq!(back.time_usec, 5000);
        assert_eq!(i, [0.16f32 as f64, 0.24f32 as f64, 0.32f32 as f64]);
        assert_eq!(w, [0.1f32 as f64, -0.4f32 as f64, 0.0]);
        let other = DEBUG_FLOAT_ARRAY_DATA { name: "OTHER".into(), ..m };
        assert_eq!(parse_truth(&other), None);
    }

    #[test]
    fn supported_failures_are_the_plants() {
        use FailureType as T;
        use FailureUnit as U;
        assert!(supported_failure(U::FAILURE_UNIT_SYSTEM_MOTOR, T::FAILURE_TYPE_OFF, 1));
        assert!(supported_failure(U::FAILURE_UNIT_SYSTEM_MOTOR, T::FAILURE_TYPE_WRONG, 4));
        assert!(!supported_failure(U::FAILURE_UNIT_SYSTEM_MOTOR, T::FAILURE_TYPE_OFF, 5));
        assert!(!supported_failure(U::FAILURE_UNIT_SYSTEM_MOTOR, T::FAILURE_TYPE_STUCK, 1));
        assert!(supported_failure(U::FAILURE_UNIT_SENSOR_GPS, T::FAILURE_TYPE_OFF, 0));
        assert!(!supported_failure(U::FAILURE_UNIT_SENSOR_GPS, T::FAILURE_TYPE_DRIFT, 0));
        assert!(supported_failure(U::FAILURE_UNIT_SENSOR_GYRO, T::FAILURE_TYPE_GARBAGE, 1));
        assert!(!supported_failure(U::FAILURE_UNIT_SENSOR_BARO, T::FAILURE_TYPE_OFF, 0));
        assert_eq!(failure_of(101.0, 1.0), Some((U::FAILURE_UNIT_SYSTEM_MOTOR, T::FAILURE_TYPE_OFF)));
        assert_eq!(failure_of(101.5, 1.0), None);
        assert_eq!(failure_of(55.0, 1.0), None);
        assert_eq!(failure_of(f32::NAN, 1.0), None);
        assert_eq!(describe_failure(U::FAILURE_UNIT_SYSTEM_MOTOR, T::FAILURE_TYPE_OFF, 1), "motor 1 off");
        assert_eq!(describe_failure(U::FAILURE_UNIT_SENSOR_GPS, T::FAILURE_TYPE_OK, 0), "gps ok");
        assert_eq!(describe_failure(U::FAILURE_UNIT_SENSOR_BARO, T::FAILURE_TYPE_DRIFT, 0), "baro drift");
    }
}
