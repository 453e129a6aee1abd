//! The pilot's topics, one function per topic group, converted from the paper's frames
//! (North-West-Up, Forward-Left-Up) to PX4's (NED, FRD) with `hil::frames`; only
//! `adaptive_rate_control` stays in the paper's frame, as the rate law sees it.

use super::topics::TopicId;
use super::Sink;
use crate::control::rate::RateKind;
use crate::control::V3;
use crate::flight::battery::{Level, LowBatteryAction};
use crate::flight::Mode;
use crate::pilot::Pilot;
use hil::frames::{euler_ned, flip_yz, quaternion_ned_frd};
use hil::geo::Home;
use hil::Actuation;

/// PX4's `vehicle_status.nav_state` values.
mod nav_state {
    pub const POSCTL: u8 = 2;
    pub const AUTO_MISSION: u8 = 3;
    pub const AUTO_LOITER: u8 = 4;
    pub const AUTO_RTL: u8 = 5;
    pub const OFFBOARD: u8 = 14;
    pub const AUTO_TAKEOFF: u8 = 17;
    pub const AUTO_LAND: u8 = 18;
}

/// PX4's `vehicle_status.arming_state`: disarmed (standby).
pub const ARMING_STATE_STANDBY: u8 = 1;
/// PX4's `vehicle_status.arming_state`: armed.
pub const ARMING_STATE_ARMED: u8 = 2;

/// PX4's nav_state of a mode (as the PX4 personality's HEARTBEAT shows it).
pub fn nav_state(mode: Mode) -> u8 {
    match mode {
        Mode::Hold => nav_state::AUTO_LOITER,
        Mode::Takeoff => nav_state::AUTO_TAKEOFF,
        Mode::Land => nav_state::AUTO_LAND,
        Mode::ReturnToLaunch => nav_state::AUTO_RTL,
        Mode::Offboard | Mode::Guided => nav_state::OFFBOARD,
        Mode::Position => nav_state::POSCTL,
        Mode::Mission => nav_state::AUTO_MISSION,
    }
}

/// PX4's `battery_status.warning` of a level (0 none .. 3 emergency).
fn battery_warning(level: Level) -> u8 {
    match level {
        Level::Ok => 0,
        Level::Low => 1,
        Level::Critical => 2,
        Level::Emergency => 3,
    }
}

/// (vehicle_status fields) nav_state, arming_state, failsafe: a client-loss failsafe flies
/// the vehicle, or the battery failsafe acts (critical or worse with an action set).
pub fn status_of(pilot: &Pilot) -> (u8, u8, bool) {
    let battery = pilot.battery();
    let battery_acts = battery.level() >= Level::Critical && battery.action != LowBatteryAction::Warning;
    let arming = if pilot.armed() { ARMING_STATE_ARMED } else { ARMING_STATE_STANDBY };
    (nav_state(pilot.mode()), arming, pilot.failsafe().is_some() || battery_acts)
}

/// An angle wrapped to [−π, π).
fn wrap_pi(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

/// The thrust vector of a total thrust u, FRD (N): (0, 0, −u).
fn thrust_frd(u: f64) -> [f64; 3] {
    [0.0, 0.0, -u]
}

fn arr(v: &V3) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// The rate loop's topics at `t`.
pub fn inner(sink: &mut Sink, t: u64, pilot: &Pilot, cmd: &Actuation) {
    let Some(m) = pilot.last_measurement else { return };
    sink.write(TopicId::VehicleAttitude, t, |r| {
        r.u64(t).u64(t).f32s(quaternion_ned_frd(&m.euler));
    });
    sink.write(TopicId::VehicleAngularVelocity, t, |r| {
        r.u64(t).u64(t).f32s(arr(&flip_yz(&m.rates)));
    });
    let Some(o) = pilot.last_output else { return };
    let rate_sp = flip_yz(&o.rate_command);
    sink.write(TopicId::VehicleRatesSetpoint, t, |r| {
        r.u64(t).f32(rate_sp.x).f32(rate_sp.y).f32(rate_sp.z).f32s(thrust_frd(o.thrust));
    });
    sink.write(TopicId::VehicleTorqueSetpoint, t, |r| {
        r.u64(t).f32s(arr(&flip_yz(&o.torque)));
    });
    sink.write(TopicId::VehicleThrustSetpoint, t, |r| {
        r.u64(t).f32s(thrust_frd(o.thrust));
    });
    if let Actuation::Motors(motors) = *cmd {
        sink.write(TopicId::ActuatorMotors, t, |r| {
            r.u64(t).f32s(motors);
        });
    }
    let law = pilot.rate_law();
    let estimates = pilot.estimates().unwrap_or_default();
    let k_hat = match (law, pilot.rate_state()) {
        (RateKind::Asmc, Some(s)) => s.gain,
        _ => V3::zeros(),
    };
    let error = m.rates - o.rate_command;
    sink.write(TopicId::AdaptiveRateControl, t, |r| {
        r.u64(t)
            .u8(law.index() as u8)
            .bool(pilot.rate_guard_trip().is_some())
            .f32s(arr(&error))
            .f32s(arr(&estimates.w1))
            .f32s(arr(&estimates.w2))
            .f32s(arr(&estimates.w3))
            .f32s(arr(&k_hat));
    });
}

/// The position loop's topics at `t`.
pub fn outer(sink: &mut Sink, t: u64, pilot: &Pilot, home: &Home) {
    let Some(m) = pilot.last_measurement else { return };
    let (p, v) = (flip_yz(&m.position), flip_yz(&m.velocity));
    sink.write(TopicId::VehicleLocalPosition, t, |r| {
        r.u64(t).f32(p.x).f32(p.y).f32(p.z).f32(v.x).f32(v.y).f32(v.z).f32(wrap_pi(-m.euler.z));
        r.f64(home.lat).f64(home.lon).f32(home.alt);
    });
    if let Some(reference) = pilot.reference() {
        let (p, v) = (flip_yz(&reference.position), flip_yz(&reference.velocity));
        sink.write(TopicId::VehicleLocalPositionSetpoint, t, |r| {
            r.u64(t).f32(p.x).f32(p.y).f32(p.z).f32(wrap_pi(-reference.yaw)).f32(v.x).f32(v.y).f32(v.z);
        });
    }
    if let Some(o) = pilot.last_output {
        let e = euler_ned(&o.attitude_command);
        sink.write(TopicId::VehicleAttitudeSetpoint, t, |r| {
            r.u64(t).f32(e.x).f32(e.y).f32(e.z);
            r.f32s(quaternion_ned_frd(&o.attitude_command)).f32s(thrust_frd(o.thrust));
        });
    }
}

/// battery_status and vehicle_status at `t`.
pub fn status(sink: &mut Sink, t: u64, pilot: &Pilot) {
    let b = pilot.battery();
    let reading = b.reading().copied().unwrap_or_default();
    let known = |v: Option<f64>| v.unwrap_or(f64::NAN);
    sink.write(TopicId::BatteryStatus, t, |r| {
        r.u64(t)
            .f32(known(reading.voltage))
            .f32(known(reading.current))
            .f32(known(reading.consumed_mah))
            .f32(known(reading.remaining))
            .u8(battery_warning(b.level()));
    });
    vehicle_status(sink, t, status_of(pilot));
}

/// vehicle_status with these fields.
pub fn vehicle_status(sink: &mut Sink, t: u64, (nav, arming, failsafe): (u8, u8, bool)) {
    sink.write(TopicId::VehicleStatus, t, |r| {
        r.u64(t).u8(nav).u8(arming).bool(failsafe);
    });
}

/// manual_control_setpoint of the last sticks (roll = right, pitch = forward, yaw = yaw to
/// the right, throttle = up from the centre).
pub fn sticks(sink: &mut Sink, t: u64, pilot: &Pilot) {
    let Some((s, _)) = pilot.sticks() else { return };
    sink.write(TopicId::ManualControlSetpoint, t, |r| {
        r.u64(t).f32(s.right).f32(s.forward).f32(s.yaw).f32(s.up);
    });
}
