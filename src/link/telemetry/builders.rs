//! One builder per telemetry message, from the pilot's state.
//!
//! The pilot works in the paper's frames (North-West-Up, Forward-Left-Up); every message here
//! is MAVLink's (NED, FRD), converted with `hil::frames`. A builder returns `None` while the
//! message has nothing to say (no state measured yet).

// PROTOCOL_VERSION is deprecated in the dialect, but clients still ask for it (MAVSDK,
// QGroundControl, MAVProxy): it must be answered.
#![allow(deprecated)]

use super::super::personality::Personality;
use crate::control::Measurement;
use crate::flight::battery::{BatteryMonitor, Level};
use crate::flight::Mode;
use crate::params::Param;
use crate::pilot::Pilot;
use hil::frames::{flip_yz, quaternion_ned_frd};
use hil::geo::{Home, LocalTangentPlane};
use mavlink::dialects::common::{
    GpsFixType, HighresImuUpdatedFlags, HilSensorUpdatedFlags, MavBatteryChargeState, MavBatteryFault,
    MavBatteryFunction, MavBatteryMode, MavBatteryType, MavLandedState, MavMessage, MavModeFlag, MavProtocolCapability,
    MavState, MavSysStatusSensor, MavSysStatusSensorExtended, MavType, MavVtolState, ALTITUDE_DATA, ATTITUDE_DATA,
    ATTITUDE_QUATERNION_DATA, AUTOPILOT_VERSION_DATA, BATTERY_STATUS_DATA, DEBUG_VECT_DATA, EXTENDED_SYS_STATE_DATA,
    GLOBAL_POSITION_INT_DATA, GPS_GLOBAL_ORIGIN_DATA, GPS_RAW_INT_DATA, HEARTBEAT_DATA, HIGHRES_IMU_DATA,
    HIL_SENSOR_DATA, HOME_POSITION_DATA, LOCAL_POSITION_NED_DATA, NAMED_VALUE_FLOAT_DATA, PROTOCOL_VERSION_DATA,
    SCALED_PRESSURE_DATA, SYSTEM_TIME_DATA, SYS_STATUS_DATA, VFR_HUD_DATA,
};
use mavlink::MessageData;

/// MAVLink's HEARTBEAT.mavlink_version (always 3).
const MAVLINK_VERSION: u8 = 3;

/// MAVLink 2, as PROTOCOL_VERSION counts versions (version × 100).
const MAVLINK_2: u16 = 200;
/// MAVLink 1: the oldest version understood (frames of both versions are read).
const MAVLINK_1: u16 = 100;

/// What the builders read: the pilot, home, the identity, the plant's last sensor sample
/// and the Unix time at which simulated time was 0.
#[derive(Clone, Copy)]
pub struct View<'a> {
    pub pilot: &'a Pilot,
    pub home: &'a Home,
    pub plane: &'a LocalTangentPlane,
    pub personality: Personality,
    /// The last HIL_SENSOR (IMU, magnetometer, barometer) of the plant, if any arrived.
    pub sensors: Option<&'a HIL_SENSOR_DATA>,
    /// Unix time at simulated time 0, µs: SYSTEM_TIME is this plus simulated time.
    pub unix_start_usec: u64,
    /// False while the plant's GPS is silent (GPS_RAW_INT: no fix).
    pub gps_fix: bool,
}

impl View<'_> {
    /// Simulated time of the last step, ms.
    pub fn time_boot_ms(&self) -> u32 {
        (self.time_usec() / 1000) as u32
    }

    /// Simulated time of the last step, µs.
    pub fn time_usec(&self) -> u64 {
        (self.pilot.time() * 1e6).round() as u64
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
        BATTERY_STATUS_DATA::ID => Some(battery_status(v.pilot.battery())),
        DEBUG_VECT_DATA::ID => rate_setpoint(v),
        NAMED_VALUE_FLOAT_DATA::ID => inertia_estimate(v),
        AUTOPILOT_VERSION_DATA::ID => Some(autopilot_version(v.personality)),
        PROTOCOL_VERSION_DATA::ID => Some(protocol_version()),
        SYSTEM_TIME_DATA::ID => Some(system_time(v)),
        GPS_GLOBAL_ORIGIN_DATA::ID => Some(gps_global_origin(v)),
        HIGHRES_IMU_DATA::ID => highres_imu(v),
        SCALED_PRESSURE_DATA::ID => scaled_pressure(v),
        ALTITUDE_DATA::ID => altitude(v),
        _ => None,
    }
}

/// HEARTBEAT.system_status: EMERGENCY / CRITICAL at those battery levels, else ACTIVE when
/// armed and STANDBY when not.
fn system_status(pilot: &Pilot) -> MavState {
    match pilot.battery().level() {
        Level::Emergency => MavState::MAV_STATE_EMERGENCY,
        Level::Critical => MavState::MAV_STATE_CRITICAL,
        // A client-loss failsafe flies the vehicle.
        Level::Ok | Level::Low if pilot.armed() && pilot.failsafe().is_some() => MavState::MAV_STATE_CRITICAL,
        Level::Ok | Level::Low if pilot.armed() => MavState::MAV_STATE_ACTIVE,
        Level::Ok | Level::Low => MavState::MAV_STATE_STANDBY,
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
        system_status: system_status(pilot),
        mavlink_version: MAVLINK_VERSION,
    })
}

/// SYS_STATUS: what this vehicle has. Sensors: gyro, accelerometer, magnetometer and barometer
/// (the plant's HIL_SENSOR), GPS (HIL_GPS), the simulated battery (healthy until its level is
/// critical; voltage, current and remaining charge from the plant's BATTERY_STATUS, unknown
/// until one arrives); controllers: the rate,
/// attitude and position loops, the motor outputs, the attitude and position estimate (AHRS);
/// and the pre-arm check. The extended bitmap (recovery system and the like) stays empty: no
/// such system exists. A sensor is healthy once its data arrives (the IMU, magnetometer and
/// barometer with the first HIL_SENSOR; GPS, AHRS and the pre-arm check with the first state).
fn sys_status(v: &View) -> MavMessage {
    use MavSysStatusSensor as S;
    let hil_sensor = S::MAV_SYS_STATUS_SENSOR_3D_GYRO
        | S::MAV_SYS_STATUS_SENSOR_3D_ACCEL
        | S::MAV_SYS_STATUS_SENSOR_3D_MAG
        | S::MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE;
    let with_state = S::MAV_SYS_STATUS_SENSOR_GPS | S::MAV_SYS_STATUS_AHRS | S::MAV_SYS_STATUS_PREARM_CHECK;
    let always = S::MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
        | S::MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
        | S::MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
        | S::MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
        | S::MAV_SYS_STATUS_SENSOR_BATTERY;
    let mut sensors = hil_sensor | with_state | always;
    let mut health = always;
    let battery = v.pilot.battery();
    if battery.level() >= Level::Critical {
        health -= S::MAV_SYS_STATUS_SENSOR_BATTERY;
    }
    if v.sensors.is_some() {
        health |= hil_sensor;
    }
    if v.measurement().is_some() {
        health |= with_state;
    }
    // The geofence: present and enabled when there is one, healthy unless breached.
    let (fence, breached) = v.pilot.fence();
    if fence.enabled() {
        sensors |= S::MAV_SYS_STATUS_GEOFENCE;
        if !breached {
            health |= S::MAV_SYS_STATUS_GEOFENCE;
        }
    }
    MavMessage::SYS_STATUS(SYS_STATUS_DATA {
        onboard_control_sensors_present: sensors,
        onboard_control_sensors_enabled: sensors,
        onboard_control_sensors_health: health,
        load: 100,
        voltage_battery: battery_mv(battery),
        current_battery: battery_ca(battery),
        battery_remaining: battery_percent(battery),
        // Explicitly empty: the dialect's default of this bitmap is RECOVERY_SYSTEM.
        onboard_control_sensors_present_extended: MavSysStatusSensorExtended::empty(),
        onboard_control_sensors_enabled_extended: MavSysStatusSensorExtended::empty(),
        onboard_control_sensors_health_extended: MavSysStatusSensorExtended::empty(),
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
        fix_type: if v.gps_fix { GpsFixType::GPS_FIX_TYPE_3D_FIX } else { GpsFixType::GPS_FIX_TYPE_NO_FIX },
        satellites_visible: if v.gps_fix { 12 } else { 0 },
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
        Mode::Land if pilot.landed() => MavLandedState::MAV_LANDED_STATE_ON_GROUND,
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

/// HOME_POSITION: the flight layer's home (the local origin unless DO_SET_HOME moved it),
/// with x / y / z its NED position in the local frame.
fn home_position(v: &View) -> MavMessage {
    let ned = flip_yz(&v.pilot.home());
    let h = v.plane.to_geodetic(ned.x, ned.y, ned.z);
    MavMessage::HOME_POSITION(HOME_POSITION_DATA {
        latitude: h.lat_e7(),
        longitude: h.lon_e7(),
        altitude: (h.alt * 1e3).round() as i32,
        x: ned.x as f32,
        y: ned.y as f32,
        z: ned.z as f32,
        q: [1.0, 0.0, 0.0, 0.0],
        approach_x: f32::NAN,
        approach_y: f32::NAN,
        approach_z: f32::NAN,
        time_usec: v.time_usec(),
    })
}

/// The battery voltage, mV (UINT16_MAX: unknown).
fn battery_mv(b: &BatteryMonitor) -> u16 {
    b.reading()
        .and_then(|r| r.voltage)
        .map_or(u16::MAX, |v| (v * 1e3).round().clamp(0.0, f64::from(u16::MAX - 1)) as u16)
}

/// The battery current, cA (−1: unknown).
fn battery_ca(b: &BatteryMonitor) -> i16 {
    b.reading().and_then(|r| r.current).map_or(-1, |a| (a * 100.0).round().clamp(0.0, f64::from(i16::MAX)) as i16)
}

/// The remaining charge, whole per cent (−1: unknown).
fn battery_percent(b: &BatteryMonitor) -> i8 {
    b.reading().and_then(|r| r.remaining).map_or(-1, |f| (f * 100.0).floor().clamp(0.0, 100.0) as i8)
}

/// BATTERY_STATUS.charge_state of the battery failsafe's level (UNDEFINED without a reading).
fn charge_state(b: &BatteryMonitor) -> MavBatteryChargeState {
    use MavBatteryChargeState as C;
    match (b.reading().and_then(|r| r.remaining), b.level()) {
        (None, _) => C::MAV_BATTERY_CHARGE_STATE_UNDEFINED,
        (Some(_), Level::Ok) => C::MAV_BATTERY_CHARGE_STATE_OK,
        (Some(_), Level::Low) => C::MAV_BATTERY_CHARGE_STATE_LOW,
        (Some(_), Level::Critical) => C::MAV_BATTERY_CHARGE_STATE_CRITICAL,
        (Some(_), Level::Emergency) => C::MAV_BATTERY_CHARGE_STATE_EMERGENCY,
    }
}

/// The plant's battery as the vehicle sees it: cell voltages (the pack voltage spread evenly
/// over its cells; a pack of unknown cell count in cell 0), current, consumed charge and
/// energy, remaining charge and time, and the failsafe's charge state. Unknown values are the
/// dialect's markers (UINT16_MAX cells, −1).
fn battery_status(b: &BatteryMonitor) -> MavMessage {
    const NO_CELL: u16 = u16::MAX;
    const MAIN_CELLS: usize = 10;
    let mut voltages = [NO_CELL; MAIN_CELLS];
    let mut voltages_ext = [0u16; 4];
    let reading = b.reading().copied().unwrap_or_default();
    if let Some(volts) = reading.voltage {
        let cells = usize::from(reading.cells.max(1)).min(MAIN_CELLS + voltages_ext.len());
        let cell_mv = (volts / cells as f64 * 1e3).round().clamp(0.0, f64::from(NO_CELL - 1)) as u16;
        for i in 0..cells {
            match voltages.get_mut(i) {
                Some(v) => *v = cell_mv,
                None => voltages_ext[i - MAIN_CELLS] = cell_mv,
            }
        }
    }
    let whole = |v: Option<f64>| v.map_or(-1, |x| x.round().clamp(0.0, f64::from(i32::MAX)) as i32);
    MavMessage::BATTERY_STATUS(BATTERY_STATUS_DATA {
        id: 0,
        battery_function: MavBatteryFunction::MAV_BATTERY_FUNCTION_ALL,
        mavtype: MavBatteryType::MAV_BATTERY_TYPE_LIPO,
        temperature: i16::MAX,
        voltages,
        current_battery: battery_ca(b),
        current_consumed: whole(reading.consumed_mah),
        energy_consumed: whole(reading.consumed_joules.map(|j| j / 100.0)),
        battery_remaining: battery_percent(b),
        time_remaining: reading.time_remaining.map_or(0, |s| s.round().clamp(0.0, f64::from(i32::MAX)) as i32),
        charge_state: charge_state(b),
        voltages_ext,
        mode: MavBatteryMode::MAV_BATTERY_MODE_UNKNOWN,
        fault_bitmask: MavBatteryFault::empty(),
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
/// of the personality, and the mission protocol with the *_INT messages (without MISSION_INT
/// MAVSDK disables its mission plugin for the whole session) for the mission, fence and rally
/// plans (QGroundControl downloads fence and rally only when their bits are set).
pub fn autopilot_version(personality: Personality) -> MavMessage {
    let caps = MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_INT
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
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

/// PROTOCOL_VERSION: MAVLink 2 in use, MAVLink 1 and 2 understood. The git hashes of the
/// definitions and of the library are unknown: all zeros.
pub fn protocol_version() -> MavMessage {
    MavMessage::PROTOCOL_VERSION(PROTOCOL_VERSION_DATA {
        version: MAVLINK_2,
        min_version: MAVLINK_1,
        max_version: MAVLINK_2,
        spec_version_hash: [0; 8],
        library_version_hash: [0; 8],
    })
}

/// SYSTEM_TIME: time since boot is simulated time; the Unix time is the Unix time at which
/// simulated time was 0 plus simulated time, so both advance together.
fn system_time(v: &View) -> MavMessage {
    MavMessage::SYSTEM_TIME(SYSTEM_TIME_DATA {
        time_unix_usec: v.unix_start_usec.saturating_add(v.time_usec()),
        time_boot_ms: v.time_boot_ms(),
    })
}

/// GPS_GLOBAL_ORIGIN: the origin of the local frame, which is home (degE7, mm AMSL).
fn gps_global_origin(v: &View) -> MavMessage {
    let h = v.home;
    MavMessage::GPS_GLOBAL_ORIGIN(GPS_GLOBAL_ORIGIN_DATA {
        latitude: (h.lat * 1e7).round() as i32,
        longitude: (h.lon * 1e7).round() as i32,
        altitude: (h.alt * 1e3).round() as i32,
        time_usec: v.time_usec(),
    })
}

/// HIGHRES_IMU: the plant's last HIL_SENSOR as it came (body FRD; m/s², rad/s, gauss, hPa, m,
/// °C), stamped with its own simulated time. The fields the sample updated are flagged.
fn highres_imu(v: &View) -> Option<MavMessage> {
    let s = v.sensors?;
    let updated = s.fields_updated.difference(HilSensorUpdatedFlags::HIL_SENSOR_UPDATED_RESET).bits();
    Some(MavMessage::HIGHRES_IMU(HIGHRES_IMU_DATA {
        time_usec: s.time_usec,
        xacc: s.xacc,
        yacc: s.yacc,
        zacc: s.zacc,
        xgyro: s.xgyro,
        ygyro: s.ygyro,
        zgyro: s.zgyro,
        xmag: s.xmag,
        ymag: s.ymag,
        zmag: s.zmag,
        abs_pressure: s.abs_pressure,
        diff_pressure: s.diff_pressure,
        pressure_alt: s.pressure_alt,
        temperature: s.temperature,
        fields_updated: HighresImuUpdatedFlags::from_bits_truncate(updated as u16),
        id: s.id,
    }))
}

/// SCALED_PRESSURE: the barometer of the last HIL_SENSOR (hPa, temperature in c°C); no
/// differential-pressure temperature (0).
fn scaled_pressure(v: &View) -> Option<MavMessage> {
    let s = v.sensors?;
    Some(MavMessage::SCALED_PRESSURE(SCALED_PRESSURE_DATA {
        time_boot_ms: (s.time_usec / 1000) as u32,
        press_abs: s.abs_pressure,
        press_diff: s.diff_pressure,
        temperature: (s.temperature * 100.0).round() as i16,
        temperature_press_diff: 0,
    }))
}

/// ALTITUDE, up-positive metres: monotonic is the barometric altitude (the measured AMSL
/// altitude until a HIL_SENSOR arrived), AMSL, local (the local origin is home) and relative
/// to home from the measured state. No terrain model and no range sensor: terrain altitude
/// and bottom clearance are NaN (unknown).
fn altitude(v: &View) -> Option<MavMessage> {
    let m = v.measurement()?;
    let up = m.position.z as f32;
    let amsl = (v.home.alt + m.position.z) as f32;
    Some(MavMessage::ALTITUDE(ALTITUDE_DATA {
        time_usec: v.time_usec(),
        altitude_monotonic: v.sensors.map_or(amsl, |s| s.pressure_alt),
        altitude_amsl: amsl,
        altitude_local: up,
        altitude_relative: up,
        altitude_terrain: f32::NAN,
        bottom_clearance: f32::NAN,
    }))
}
