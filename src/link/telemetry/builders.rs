//! One builder per telemetry message, from the pilot's state.
//!
//! The pilot works in the paper's frames (North-West-Up, Forward-Left-Up); every message here
//! is MAVLink's (NED, FRD), converted with `hil::frames`. A builder returns `None` while the
//! message has nothing to say (no state measured yet).

use super::super::personality::Personality;
use crate::control::Measurement;
use crate::flight::Mode;
use crate::params::Param;
use crate::pilot::Pilot;
use hil::frames::{flip_yz, quaternion_ned_frd};
use hil::geo::{Home, LocalTangentPlane};
use mavlink::dialects::common::{
    GpsFixType, MavBatteryFunction, MavBatteryType, MavLandedState, MavMessage, MavModeFlag, MavProtocolCapability,
    MavState, MavSysStatusSensor, MavType, MavVtolState, ATTITUDE_DATA, ATTITUDE_QUATERNION_DATA,
    AUTOPILOT_VERSION_DATA, BATTERY_STATUS_DATA, DEBUG_VECT_DATA, EXTENDED_SYS_STATE_DATA, GLOBAL_POSITION_INT_DATA,
    GPS_RAW_INT_DATA, HEARTBEAT_DATA, HOME_POSITION_DATA, LOCAL_POSITION_NED_DATA, NAMED_VALUE_FLOAT_DATA,
    SYS_STATUS_DATA, VFR_HUD_DATA,
};
use mavlink::MessageData;

/// MAVLink's HEARTBEAT.mavlink_version (always 3).
const MAVLINK_VERSION: u8 = 3;

/// What the builders read: the pilot, home and the identity.
#[derive(Clone, Copy)]
pub struct View<'a> {
    pub pilot: &'a Pilot,
    pub home: &'a Home,
    pub plane: &'a LocalTangentPlane,
    pub personality: Personality,
}

impl View<'_> {
    fn time_boot_ms(&self) -> u32 {
        (self.pilot.time() * 1e3) as u32
    }

    fn time_usec(&self) -> u64 {
        (self.pilot.time() * 1e6) as u64
    }

    fn measurement(&self) -> Option<Measurement> {
        self.pilot.last_measurement
    }

    /// Heading in degrees [0, 360) of a measurement (NED yaw).
    fn heading_deg(m: &Measurement) -> f64 {
        (-m.euler.z).to_degrees().rem_euclid(360.0)
    }
}

/// Builds message `id`, if it is one of ours and has something to say.
pub fn build(id: u32, v: &View) -> Option<MavMessage> {
    match id {
        HEARTBEAT_DATA::ID => Some(heartbeat(v.pilot, v.personality)),
        SYS_STATUS_DATA::ID => Some(sys_status(v)),
        ATTITUDE_DATA::ID => attitude(v),
        ATTITUDE_QUATERNION_DATA::ID => attitude_quaternion(v),
        LOCAL_POSITION_NED_DATA::ID => local_position_ned(v),
        GLOBAL_POSITION_INT_DATA::ID => global_position_int(v),
        GPS_RAW_INT_DATA::ID => gps_raw_int(v),
        VFR_HUD_DATA::ID => vfr_hud(v),
        EXTENDED_SYS_STATE_DATA::ID => Some(extended_sys_state(v.pilot)),
        HOME_POSITION_DATA::ID => Some(home_position(v)),
        BATTERY_STATUS_DATA::ID => Some(battery_status()),
        DEBUG_VECT_DATA::ID => rate_setpoint(v),
        NAMED_VALUE_FLOAT_DATA::ID => inertia_estimate(v),
        AUTOPILOT_VERSION_DATA::ID => Some(autopilot_version(v.personality)),
        _ => None,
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
        mavlink_version: MAVLINK_VERSION,
    })
}

/// SYS_STATUS: every sensor present and healthy; PREARM_CHECK once a state has arrived.
fn sys_status(v: &View) -> MavMessage {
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
    let health =
        if v.measurement().is_some() { sensors } else { sensors - MavSysStatusSensor::MAV_SYS_STATUS_PREARM_CHECK };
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

fn attitude(v: &View) -> Option<MavMessage> {
    let m = v.measurement()?;
    let (e, r) = (flip_yz(&m.euler), flip_yz(&m.rates));
    Some(MavMessage::ATTITUDE(ATTITUDE_DATA {
        time_boot_ms: v.time_boot_ms(),
        roll: e.x as f32,
        pitch: e.y as f32,
        yaw: e.z as f32,
        rollspeed: r.x as f32,
        pitchspeed: r.y as f32,
        yawspeed: r.z as f32,
    }))
}

fn attitude_quaternion(v: &View) -> Option<MavMessage> {
    let m = v.measurement()?;
    let q = quaternion_ned_frd(&m.euler);
    let r = flip_yz(&m.rates);
    Some(MavMessage::ATTITUDE_QUATERNION(ATTITUDE_QUATERNION_DATA {
        time_boot_ms: v.time_boot_ms(),
        q1: q[0] as f32,
        q2: q[1] as f32,
        q3: q[2] as f32,
        q4: q[3] as f32,
        rollspeed: r.x as f32,
        pitchspeed: r.y as f32,
        yawspeed: r.z as f32,
        repr_offset_q: [0.0; 4],
    }))
}

fn local_position_ned(v: &View) -> Option<MavMessage> {
    let m = v.measurement()?;
    let (p, vel) = (flip_yz(&m.position), flip_yz(&m.velocity));
    Some(MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
        time_boot_ms: v.time_boot_ms(),
        x: p.x as f32,
        y: p.y as f32,
        z: p.z as f32,
        vx: vel.x as f32,
        vy: vel.y as f32,
        vz: vel.z as f32,
    }))
}

fn global_position_int(v: &View) -> Option<MavMessage> {
    let m = v.measurement()?;
    let (p, vel) = (flip_yz(&m.position), flip_yz(&m.velocity));
    let g = v.plane.to_geodetic(p.x, p.y, p.z);
    Some(MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
        time_boot_ms: v.time_boot_ms(),
        lat: g.lat_e7(),
        lon: g.lon_e7(),
        alt: g.alt_mm(),
        relative_alt: (-p.z * 1e3).round() as i32,
        vx: (vel.x * 100.0).round() as i16,
        vy: (vel.y * 100.0).round() as i16,
        vz: (vel.z * 100.0).round() as i16,
        hdg: (View::heading_deg(&m) * 100.0).round() as u16 % 36000,
    }))
}

fn gps_raw_int(v: &View) -> Option<MavMessage> {
    let m = v.measurement()?;
    let (p, vel) = (flip_yz(&m.position), flip_yz(&m.velocity));
    let g = v.plane.to_geodetic(p.x, p.y, p.z);
    let ground_speed = vel.x.hypot(vel.y);
    Some(MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
        time_usec: v.time_usec(),
        lat: g.lat_e7(),
        lon: g.lon_e7(),
        alt: g.alt_mm(),
        eph: 30,
        epv: 40,
        vel: (ground_speed * 100.0) as u16,
        cog: (vel.y.atan2(vel.x).to_degrees().rem_euclid(360.0) * 100.0) as u16 % 36000,
        fix_type: GpsFixType::GPS_FIX_TYPE_3D_FIX,
        satellites_visible: 12,
        ..Default::default()
    }))
}

fn vfr_hud(v: &View) -> Option<MavMessage> {
    let m = v.measurement()?;
    let vel = flip_yz(&m.velocity);
    let full = 4.0 * v.pilot.params().get(Param::MIX_THR_MAX);
    let throttle = v.pilot.last_output.map_or(0.0, |o| o.thrust) / full;
    Some(MavMessage::VFR_HUD(VFR_HUD_DATA {
        airspeed: m.velocity.norm() as f32,
        groundspeed: vel.x.hypot(vel.y) as f32,
        alt: (v.home.alt + m.position.z) as f32,
        climb: m.velocity.z as f32,
        heading: View::heading_deg(&m) as i16,
        throttle: (throttle.clamp(0.0, 1.0) * 100.0) as u16,
    }))
}

/// EXTENDED_SYS_STATE.landed_state of the pilot.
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

fn extended_sys_state(pilot: &Pilot) -> MavMessage {
    MavMessage::EXTENDED_SYS_STATE(EXTENDED_SYS_STATE_DATA {
        vtol_state: MavVtolState::MAV_VTOL_STATE_UNDEFINED,
        landed_state: landed_state(pilot),
    })
}

fn home_position(v: &View) -> MavMessage {
    let h = v.home;
    MavMessage::HOME_POSITION(HOME_POSITION_DATA {
        latitude: (h.lat * 1e7).round() as i32,
        longitude: (h.lon * 1e7).round() as i32,
        altitude: (h.alt * 1e3).round() as i32,
        q: [1.0, 0.0, 0.0, 0.0],
        approach_x: f32::NAN,
        approach_y: f32::NAN,
        approach_z: f32::NAN,
        time_usec: v.time_usec(),
        ..Default::default()
    })
}

/// A full 4S battery (the plant has no battery model).
fn battery_status() -> MavMessage {
    /// Cell voltage, mV, and the "no such cell" marker.
    const CELL_MV: u16 = 4050;
    const NO_CELL: u16 = u16::MAX;
    let mut voltages = [NO_CELL; 10];
    voltages[..4].fill(CELL_MV);
    MavMessage::BATTERY_STATUS(BATTERY_STATUS_DATA {
        id: 0,
        battery_function: MavBatteryFunction::MAV_BATTERY_FUNCTION_ALL,
        mavtype: MavBatteryType::MAV_BATTERY_TYPE_LIPO,
        temperature: i16::MAX,
        voltages,
        current_battery: -1,
        current_consumed: -1,
        energy_consumed: -1,
        battery_remaining: 100,
        ..Default::default()
    })
}

/// A MAVLink `name` field of 10 bytes.
fn name10(s: &str) -> [u8; 10] {
    let mut b = [0u8; 10];
    for (d, c) in b.iter_mut().zip(s.bytes()) {
        *d = c;
    }
    b
}

/// DEBUG_VECT "RATE_SP": ν2d in body FRD, rad/s, what the rate loop is asked to track.
fn rate_setpoint(v: &View) -> Option<MavMessage> {
    let o = v.pilot.last_output?;
    let r = flip_yz(&o.rate_command);
    Some(MavMessage::DEBUG_VECT(DEBUG_VECT_DATA {
        time_usec: v.time_usec(),
        x: r.x as f32,
        y: r.y as f32,
        z: r.z as f32,
        name: name10("RATE_SP").into(),
    }))
}

/// NAMED_VALUE_FLOAT "EST_IYY": θ̂3 on q, the adaptive inertia estimate of the pitch axis.
fn inertia_estimate(v: &View) -> Option<MavMessage> {
    let e = v.pilot.estimates()?;
    Some(MavMessage::NAMED_VALUE_FLOAT(NAMED_VALUE_FLOAT_DATA {
        time_boot_ms: v.time_boot_ms(),
        value: e.w3.y as f32,
        name: name10("EST_IYY").into(),
    }))
}

/// AUTOPILOT_VERSION: COMMAND_INT, the set-point messages, MAVLink 2, the parameter encoding
/// of the personality, and MISSION_INT (without it MAVSDK disables its mission plugin for the
/// whole session; the mission protocol itself is not implemented yet).
pub fn autopilot_version(personality: Personality) -> MavMessage {
    let caps = MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_INT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MAVLINK2
        | personality.param_encoding();
    MavMessage::AUTOPILOT_VERSION(AUTOPILOT_VERSION_DATA {
        capabilities: caps,
        // 1.1.0, release (FIRMWARE_VERSION_TYPE_OFFICIAL = 255 in the low byte).
        flight_sw_version: (1 << 24) | (1 << 16) | 0xFF,
        uid: 0x0A11_0C0D_E000_0001,
        ..Default::default()
    })
}
