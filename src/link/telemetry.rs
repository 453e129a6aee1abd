//! The telemetry scheduler and message builders. Every stream has a default interval in
//! simulated time; SET_MESSAGE_INTERVAL changes it (0 = default, -1 = off) and REQUEST_MESSAGE
//! sends one now. `time_boot_ms` is simulated time.

use super::personality::Personality;
use crate::estimator::{ned_to_paper, paper_to_quaternion};
use crate::flight::Mode;
use crate::geo::Home;
use crate::pilot::Pilot;
use mavlink::dialects::common::*;
use std::collections::BTreeMap;

/// Message ids and default intervals (µs of simulated time).
pub const DEFAULT_STREAMS: [(u32, i64); 13] = [
    (0, 1_000_000),   // HEARTBEAT
    (1, 1_000_000),   // SYS_STATUS
    (30, 50_000),     // ATTITUDE
    (31, 50_000),     // ATTITUDE_QUATERNION
    (32, 100_000),    // LOCAL_POSITION_NED
    (33, 100_000),    // GLOBAL_POSITION_INT
    (24, 200_000),    // GPS_RAW_INT
    (74, 250_000),    // VFR_HUD
    (245, 1_000_000), // EXTENDED_SYS_STATE
    (242, 2_000_000), // HOME_POSITION
    (147, 1_000_000), // BATTERY_STATUS
    (250, 100_000),   // DEBUG_VECT: the controller's own view
    (251, 100_000),   // NAMED_VALUE_FLOAT: adaptive estimates
];

/// The messages this autopilot can send on request.
pub fn can_send(id: u32) -> bool {
    DEFAULT_STREAMS.iter().any(|(m, _)| *m == id) || id == 148
}

/// Stream intervals and when each is due next.
pub struct Telemetry {
    intervals: BTreeMap<u32, i64>,
    next: BTreeMap<u32, u64>,
}

impl Default for Telemetry {
    fn default() -> Self {
        Self { intervals: DEFAULT_STREAMS.iter().copied().collect(), next: BTreeMap::new() }
    }
}

impl Telemetry {
    /// SET_MESSAGE_INTERVAL: `interval_us` 0 = default, -1 = disable, > 0 = that interval.
    pub fn set_interval(&mut self, id: u32, interval_us: i64) -> bool {
        if !can_send(id) || id == 148 {
            return false;
        }
        let value = match interval_us {
            0 => DEFAULT_STREAMS.iter().find(|(m, _)| *m == id).map_or(1_000_000, |(_, i)| *i),
            i if i < 0 => -1,
            i => i.max(1_000),
        };
        self.intervals.insert(id, value);
        self.next.remove(&id);
        true
    }

    /// The interval in force, µs (-1 = off).
    pub fn interval(&self, id: u32) -> i64 {
        self.intervals.get(&id).copied().unwrap_or(-1)
    }

    /// Streams due at `t_us`, advancing their schedule.
    pub fn due(&mut self, t_us: u64) -> Vec<u32> {
        let mut out = Vec::new();
        for (&id, &iv) in &self.intervals {
            if iv <= 0 {
                continue;
            }
            let next = self.next.entry(id).or_insert(t_us);
            if t_us >= *next || t_us + (iv as u64) < *next {
                *next = t_us + iv as u64;
                out.push(id);
            }
        }
        out
    }

    /// The simulator restarted: reschedule everything from the new clock.
    pub fn rebase(&mut self) {
        self.next.clear();
    }
}

fn name10(s: &str) -> [u8; 10] {
    let mut b = [0u8; 10];
    for (d, c) in b.iter_mut().zip(s.bytes()) {
        *d = c;
    }
    b
}

/// Builds message `id` from the pilot's state, if it can.
pub fn build(id: u32, pilot: &Pilot, home: &Home, personality: Personality) -> Option<MavMessage> {
    let t = pilot.time();
    let ms = (t * 1e3) as u32;
    let m = pilot.last_measurement;
    let ned = |v: &nalgebra::Vector3<f64>| ned_to_paper(v);
    Some(match id {
        0 => heartbeat(pilot, personality),
        1 => {
            let sensors = MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_GYRO
                | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_ACCEL
                | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_MAG
                | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
                | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_GPS
                | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
                | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
                | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
                | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
                | MavSysStatusSensor::MAV_SYS_STATUS_PREARM_CHECK;
            let health = if m.is_some() { sensors } else { sensors - MavSysStatusSensor::MAV_SYS_STATUS_PREARM_CHECK };
            MavMessage::SYS_STATUS(SYS_STATUS_DATA {
                onboard_control_sensors_present: sensors,
                onboard_control_sensors_enabled: sensors,
                onboard_control_sensors_health: health,
                load: 100,
                voltage_battery: 16_200,
                current_battery: -1,
                battery_remaining: 100,
                ..Default::default()
            })
        }
        30 => {
            let m = m?;
            let r = ned(&m.rates);
            MavMessage::ATTITUDE(ATTITUDE_DATA {
                time_boot_ms: ms,
                roll: m.euler.x as f32,
                pitch: -m.euler.y as f32,
                yaw: -m.euler.z as f32,
                rollspeed: r.x as f32,
                pitchspeed: r.y as f32,
                yawspeed: r.z as f32,
            })
        }
        31 => {
            let m = m?;
            let q = paper_to_quaternion(&m.euler);
            let r = ned(&m.rates);
            MavMessage::ATTITUDE_QUATERNION(ATTITUDE_QUATERNION_DATA {
                time_boot_ms: ms,
                q1: q[0] as f32,
                q2: q[1] as f32,
                q3: q[2] as f32,
                q4: q[3] as f32,
                rollspeed: r.x as f32,
                pitchspeed: r.y as f32,
                yawspeed: r.z as f32,
                repr_offset_q: [0.0; 4],
            })
        }
        32 => {
            let m = m?;
            let (p, v) = (ned(&m.position), ned(&m.velocity));
            MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
                time_boot_ms: ms,
                x: p.x as f32,
                y: p.y as f32,
                z: p.z as f32,
                vx: v.x as f32,
                vy: v.y as f32,
                vz: v.z as f32,
            })
        }
        33 => {
            let m = m?;
            let (p, v) = (ned(&m.position), ned(&m.velocity));
            let (lat, lon, alt) = home.to_global([p.x, p.y, p.z]);
            let hdg = (-m.euler.z).to_degrees().rem_euclid(360.0);
            MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
                time_boot_ms: ms,
                lat: (lat * 1e7).round() as i32,
                lon: (lon * 1e7).round() as i32,
                alt: (alt * 1e3).round() as i32,
                relative_alt: (-p.z * 1e3).round() as i32,
                vx: (v.x * 100.0).round() as i16,
                vy: (v.y * 100.0).round() as i16,
                vz: (v.z * 100.0).round() as i16,
                hdg: (hdg * 100.0).round() as u16 % 36000,
            })
        }
        24 => {
            let m = m?;
            let (p, v) = (ned(&m.position), ned(&m.velocity));
            let (lat, lon, alt) = home.to_global([p.x, p.y, p.z]);
            let gs = (v.x * v.x + v.y * v.y).sqrt();
            MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
                time_usec: (t * 1e6) as u64,
                lat: (lat * 1e7).round() as i32,
                lon: (lon * 1e7).round() as i32,
                alt: (alt * 1e3).round() as i32,
                eph: 30,
                epv: 40,
                vel: (gs * 100.0) as u16,
                cog: (v.y.atan2(v.x).to_degrees().rem_euclid(360.0) * 100.0) as u16 % 36000,
                fix_type: GpsFixType::GPS_FIX_TYPE_3D_FIX,
                satellites_visible: 12,
                ..Default::default()
            })
        }
        74 => {
            let m = m?;
            let v = ned(&m.velocity);
            let thrust = pilot.last_output.map_or(0.0, |o| o.thrust) / (4.0 * pilot.params().get("MIX_THR_MAX"));
            MavMessage::VFR_HUD(VFR_HUD_DATA {
                airspeed: m.velocity.norm() as f32,
                groundspeed: (v.x * v.x + v.y * v.y).sqrt() as f32,
                alt: (home.alt + m.position.z) as f32,
                climb: m.velocity.z as f32,
                heading: (-m.euler.z).to_degrees().rem_euclid(360.0) as i16,
                throttle: (thrust.clamp(0.0, 1.0) * 100.0) as u16,
            })
        }
        245 => MavMessage::EXTENDED_SYS_STATE(EXTENDED_SYS_STATE_DATA {
            vtol_state: MavVtolState::MAV_VTOL_STATE_UNDEFINED,
            landed_state: landed_state(pilot),
        }),
        242 => MavMessage::HOME_POSITION(HOME_POSITION_DATA {
            latitude: (home.lat * 1e7).round() as i32,
            longitude: (home.lon * 1e7).round() as i32,
            altitude: (home.alt * 1e3).round() as i32,
            q: [1.0, 0.0, 0.0, 0.0],
            approach_x: f32::NAN,
            approach_y: f32::NAN,
            approach_z: f32::NAN,
            time_usec: (t * 1e6) as u64,
            ..Default::default()
        }),
        147 => MavMessage::BATTERY_STATUS(BATTERY_STATUS_DATA {
            id: 0,
            battery_function: MavBatteryFunction::MAV_BATTERY_FUNCTION_ALL,
            mavtype: MavBatteryType::MAV_BATTERY_TYPE_LIPO,
            temperature: i16::MAX,
            voltages: [4050, 4050, 4050, 4050, u16::MAX, u16::MAX, u16::MAX, u16::MAX, u16::MAX, u16::MAX],
            current_battery: -1,
            current_consumed: -1,
            energy_consumed: -1,
            battery_remaining: 100,
            ..Default::default()
        }),
        250 => {
            // ν2d in body FRD, rad/s: what the rate loop is asked to track.
            let o = pilot.last_output?;
            let r = ned(&o.rate_command);
            MavMessage::DEBUG_VECT(DEBUG_VECT_DATA {
                time_usec: (t * 1e6) as u64,
                x: r.x as f32,
                y: r.y as f32,
                z: r.z as f32,
                name: name10("RATE_SP").into(),
            })
        }
        251 => {
            // θ̂3 on q: the adaptive inertia estimate of the pitch axis (the most telling one).
            let e = pilot.estimates()?;
            MavMessage::NAMED_VALUE_FLOAT(NAMED_VALUE_FLOAT_DATA {
                time_boot_ms: ms,
                value: e.w3.y as f32,
                name: name10("EST_IYY").into(),
            })
        }
        _ => return None,
    })
}

/// EXTENDED_SYS_STATE.landed_state.
pub fn landed_state(pilot: &Pilot) -> MavLandedState {
    if !pilot.flying() {
        return MavLandedState::MAV_LANDED_STATE_ON_GROUND;
    }
    match pilot.mode() {
        Mode::Takeoff => MavLandedState::MAV_LANDED_STATE_TAKEOFF,
        Mode::Land => MavLandedState::MAV_LANDED_STATE_LANDING,
        _ => MavLandedState::MAV_LANDED_STATE_IN_AIR,
    }
}

/// HEARTBEAT in the personality's encoding.
pub fn heartbeat(pilot: &Pilot, personality: Personality) -> MavMessage {
    let armed = pilot.armed();
    let mut base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | MavModeFlag::MAV_MODE_FLAG_HIL_ENABLED;
    if armed {
        base |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
    }
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: personality.custom_mode(pilot.mode()),
        mavtype: MavType::MAV_TYPE_QUADROTOR,
        autopilot: personality.autopilot(),
        base_mode: base,
        system_status: if armed { MavState::MAV_STATE_ACTIVE } else { MavState::MAV_STATE_STANDBY },
        mavlink_version: 3,
    })
}

/// AUTOPILOT_VERSION with the capability bits of gcs-clients.md 8.3.
pub fn autopilot_version(personality: Personality) -> MavMessage {
    let mut caps = MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_INT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MAVLINK2;
    caps |= match personality {
        Personality::Px4 => MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE,
        Personality::ArduPilot => MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST,
    };
    MavMessage::AUTOPILOT_VERSION(AUTOPILOT_VERSION_DATA {
        capabilities: caps,
        flight_sw_version: (1 << 24) | (1 << 16) | 0xFF, // 1.1.0 release
        uid: 0x0A11_0C0D_E000_0001,
        ..Default::default()
    })
}
