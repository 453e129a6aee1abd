//! The logged topics: PX4's names and field names (NED/FRD frames as PX4), plus our
//! `adaptive_rate_control`. Each is one line of `topics!`: an id, the name, the rate group
//! and the fields in ULog's syntax (`type name;`, arrays `type[N] name;`, `timestamp` first).
//! [`Layout`] turns the fields into the `F` format with its `_padding` fields and the size of
//! a sample, by the same alignment rule as [`super::encoder::Record`] writes.
//!
//! Adding a topic: a line here, and a `FlightLog::write` of its fields in that order
//! (`super::sample` for the pilot's topics).

/// Which rate parameter a topic follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Group {
    /// The rate loop's topics (SDLOG_RATE_INNER).
    Inner,
    /// The position loop's (SDLOG_RATE_OUTER).
    Outer,
    /// Status and battery (SDLOG_RATE_STAT).
    Status,
    /// Written when something happens (new sticks), not on a schedule.
    Event,
}

/// A topic's static description.
#[derive(Clone, Copy, Debug)]
pub struct TopicDef {
    pub name: &'static str,
    pub group: Group,
    /// `type name;` for each field, in order, without padding.
    pub fields: &'static str,
}

macro_rules! topics {
    ($( $(#[$attr:meta])* $id:ident = $name:literal, $group:ident, $fields:literal; )*) => {
        /// A topic; its discriminant is its ULog msg_id.
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        #[repr(u16)]
        pub enum TopicId {
            $( $(#[$attr])* $id, )*
        }

        /// Every topic, indexed by [`TopicId`].
        pub static TOPICS: &[TopicDef] = &[
            $( TopicDef { name: $name, group: Group::$group, fields: $fields }, )*
        ];
    };
}

topics! {
    /// q: FRD body to NED, Hamilton [w, x, y, z].
    VehicleAttitude = "vehicle_attitude", Inner,
        "uint64_t timestamp;uint64_t timestamp_sample;float[4] q;";
    /// The attitude loop's command η2d; thrust_body in N (FRD, z negative up).
    VehicleAttitudeSetpoint = "vehicle_attitude_setpoint", Outer,
        "uint64_t timestamp;float roll_body;float pitch_body;float yaw_body;float[4] q_d;float[3] thrust_body;";
    /// ν2 in FRD, rad/s.
    VehicleAngularVelocity = "vehicle_angular_velocity", Inner,
        "uint64_t timestamp;uint64_t timestamp_sample;float[3] xyz;";
    /// ν2d in FRD, rad/s; thrust_body in N.
    VehicleRatesSetpoint = "vehicle_rates_setpoint", Inner,
        "uint64_t timestamp;float roll;float pitch;float yaw;float[3] thrust_body;";
    /// NED position (m), velocity (m/s), heading (rad), the local origin (deg, deg, m AMSL).
    VehicleLocalPosition = "vehicle_local_position", Outer,
        "uint64_t timestamp;float x;float y;float z;float vx;float vy;float vz;float heading;\
         double ref_lat;double ref_lon;float ref_alt;";
    /// The reference η1d, ψd, η̇1d in NED.
    VehicleLocalPositionSetpoint = "vehicle_local_position_setpoint", Outer,
        "uint64_t timestamp;float x;float y;float z;float yaw;float vx;float vy;float vz;";
    /// τ in FRD, N·m (not PX4's normalised units).
    VehicleTorqueSetpoint = "vehicle_torque_setpoint", Inner, "uint64_t timestamp;float[3] xyz;";
    /// Thrust in FRD, N (z negative up).
    VehicleThrustSetpoint = "vehicle_thrust_setpoint", Inner, "uint64_t timestamp;float[3] xyz;";
    /// Rotor commands 0..1 in PX4's quad-X order (not in wrench mode).
    ActuatorMotors = "actuator_motors", Inner, "uint64_t timestamp;float[4] control;";
    /// The plant's battery; warning 0 none, 1 low, 2 critical, 3 emergency; NaN unknown.
    BatteryStatus = "battery_status", Status,
        "uint64_t timestamp;float voltage_v;float current_a;float discharged_mah;float remaining;uint8_t warning;";
    /// PX4's nav_state numbers; arming_state 1 standby, 2 armed.
    VehicleStatus = "vehicle_status", Status,
        "uint64_t timestamp;uint8_t nav_state;uint8_t arming_state;bool failsafe;";
    /// Sticks in [-1, 1] as they arrived (MANUAL_CONTROL, RC_CHANNELS_OVERRIDE).
    ManualControlSetpoint = "manual_control_setpoint", Event,
        "uint64_t timestamp;float roll;float pitch;float yaw;float throttle;";
    /// The rate law (paper frame FLU): ν̃2 = ν2 − ν2d, the effective estimates θ̂1..3, ASMC K̂.
    AdaptiveRateControl = "adaptive_rate_control", Inner,
        "uint64_t timestamp;uint8_t rate_law;uint8_t guard_tripped;float[3] nu2_error;\
         float[3] theta1;float[3] theta2;float[3] theta3;float[3] k_hat;";
    /// The plant's truth report (when it sends one): the true inertia diagonal (kg·m²) and
    /// the disturbance w2(t) of eq (4) (rad/s², FLU: what θ̂2 estimates), in the paper's frame.
    SimTruth = "sim_truth", Inner, "uint64_t timestamp;float[3] inertia;float[3] disturbance;";
    /// The replay journal (`crate::replay::recording`): one input from outside the plant in
    /// chunks, after `steps` lockstep steps.
    ReplayInput = "replay_input", Event,
        "uint64_t timestamp;uint64_t steps;uint16_t len;uint8_t more;uint8_t[200] data;";
    /// The flown estimate minus the simulator's truth (paper frame: NWU, FLU, paper Euler angles,
    /// rad, rad/s, m, m/s), the source flown (EST_SOURCE) and whether the horizontal position
    /// is valid; at the position loop's rate, when the plant sends its truth.
    EstimatorError = "estimator_error", Outer,
        "uint64_t timestamp;float[3] euler;float[3] rates;float[3] position;float[3] velocity;\
         uint8_t source;uint8_t position_valid;";
}

impl TopicId {
    /// The ULog msg_id (the subscription's, one instance per topic).
    pub fn msg_id(self) -> u16 {
        self as u16
    }

    pub fn def(self) -> &'static TopicDef {
        &TOPICS[self as usize]
    }
}

/// Bytes of a ULog base type, if it is one.
pub fn type_size(ty: &str) -> Option<usize> {
    Some(match ty {
        "int8_t" | "uint8_t" | "bool" | "char" => 1,
        "int16_t" | "uint16_t" => 2,
        "int32_t" | "uint32_t" | "float" => 4,
        "int64_t" | "uint64_t" | "double" => 8,
        _ => return None,
    })
}

/// A topic's format with padding, and its sample size.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Layout {
    /// The `F` message's fields: `type name;` each, `uint8_t[N] _paddingK;` where a field
    /// needs alignment.
    pub format: String,
    /// Bytes of the fields of one sample (the `D` payload less its msg_id).
    pub size: usize,
}

impl Layout {
    /// Lays `fields` out: each field aligned to its base type's size (at most 8); no
    /// trailing padding (as PX4's logger writes). Err: a malformed field or unknown type, or
    /// a first field that is not `uint64_t timestamp`.
    pub fn of(fields: &str) -> Result<Layout, String> {
        let mut format = String::new();
        let (mut offset, mut pads) = (0usize, 0);
        for (i, field) in fields.split(';').map(str::trim).filter(|f| !f.is_empty()).enumerate() {
            let (ty, name) = field.split_once(' ').ok_or_else(|| format!("field `{field}`: no name"))?;
            let (base, count) = match ty.split_once('[') {
                Some((base, n)) => {
                    let n = n.strip_suffix(']').and_then(|n| n.parse::<usize>().ok());
                    (base, n.filter(|&n| n > 0).ok_or_else(|| format!("field `{field}`: bad array length"))?)
                }
                None => (ty, 1),
            };
            let size = type_size(base).ok_or_else(|| format!("field `{field}`: unknown type {base}"))?;
            if i == 0 && field != "uint64_t timestamp" {
                return Err(format!("the first field must be `uint64_t timestamp`, not `{field}`"));
            }
            let misalign = offset % size;
            if misalign != 0 {
                format.push_str(&format!("uint8_t[{}] _padding{pads};", size - misalign));
                offset += size - misalign;
                pads += 1;
            }
            format.push_str(&format!("{ty} {name};"));
            offset += size * count;
        }
        if offset == 0 {
            return Err("no fields".into());
        }
        if offset + 5 > super::encoder::MAX_DATA_MESSAGE {
            return Err(format!("{offset} bytes: more than a data message holds"));
        }
        Ok(Layout { format, size: offset })
    }
}

/// The layouts of every topic, indexed by [`TopicId`].
pub fn layouts() -> Vec<Layout> {
    TOPICS.iter().map(|t| Layout::of(t.fields).unwrap_or_else(|e| panic!("topic {}: {e}", t.name))).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_topic_lays_out_with_its_timestamp_first() {
        let l = layouts();
        assert_eq!(l.len(), TOPICS.len());
        let size = |id: TopicId| l[id as usize].size;
        assert_eq!(size(TopicId::VehicleAttitude), 32);
        assert_eq!(size(TopicId::VehicleStatus), 11);
        assert_eq!(size(TopicId::BatteryStatus), 25);
        // 7 floats end at 36: 4 bytes of padding align ref_lat to 40.
        assert_eq!(size(TopicId::VehicleLocalPosition), 60);
        assert!(l[TopicId::VehicleLocalPosition as usize]
            .format
            .contains("float heading;uint8_t[4] _padding0;double ref_lat;"));
        // Two uint8 at 8 and 9: 2 bytes align the floats to 12.
        assert_eq!(size(TopicId::AdaptiveRateControl), 72);
        assert!(l[TopicId::AdaptiveRateControl as usize]
            .format
            .contains("uint8_t guard_tripped;uint8_t[2] _padding0;float[3] nu2_error;"));
        let mut names: Vec<_> = TOPICS.iter().map(|t| t.name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), TOPICS.len());
    }

    #[test]
    fn bad_field_lists_are_refused() {
        assert!(Layout::of("float x;").unwrap_err().contains("first field"));
        assert!(Layout::of("uint64_t timestamp;quad x;").unwrap_err().contains("unknown type"));
        assert!(Layout::of("uint64_t timestamp;float[0] x;").unwrap_err().contains("array"));
        assert!(Layout::of("uint64_t timestamp;floatx;").unwrap_err().contains("no name"));
        assert!(Layout::of("").is_err());
        assert_eq!(Layout::of("uint64_t timestamp;").unwrap().size, 8);
        assert!(Layout::of("uint64_t timestamp;float[63] x;").unwrap_err().contains("more than"));
        assert!(Layout::of("uint64_t timestamp;float[60] x;").is_ok());
    }
}
