//! COMMAND_LONG and COMMAND_INT: one function per MAV_CMD, each returning its MAV_RESULT.
//!
//! Conventions the clients rely on:
//!
//! * every command is acknowledged at once, to the sender, from component 1; an id this
//!   autopilot does not implement (even one the dialect does not know) is UNSUPPORTED;
//! * a NaN parameter means "the default or the current value" (MAVSDK sends NaN for the
//!   parameters it does not use; ArduPilot-style clients send 0 and are read the same way
//!   where 0 is not meaningful, e.g. lat/lon of DO_REPOSITION);
//! * retries are idempotent: the same command may arrive up to four times;
//! * messages a command asks for (REQUEST_MESSAGE) are sent right after its ack.
//!
//! MAV_CMD_PREFLIGHT_STORAGE touches a file, so the core hands the work to the shell
//! ([`Effect`]) and the shell's result is acknowledged later
//! ([`GroundStation::params_saved`], [`GroundStation::params_loaded`]).

// Clients still send superseded messages, commands and frames (SET_MODE, PING, the *_INT
// frames, REQUEST_AUTOPILOT_CAPABILITIES): they must be understood.
#![allow(deprecated)]

use super::outbox::{Dest, Effect, Frame, Outbox, Outgoing, PendingAck, Route};
use super::{modes, params, refuse, GroundStation, Sender};
use crate::control::V3;
use crate::flight::{bounds, Action};
use crate::link::telemetry::builders;
use crate::params::{Param, DEFINITIONS};
use crate::pilot::Pilot;
use hil::frames::flip_yz;
use hil::geo::Geodetic;
use mavlink::dialects::common::{
    MavCmd, MavFrame, MavMessage, MavResult, AUTOPILOT_VERSION_DATA, COMMAND_ACK_DATA, COMMAND_INT_DATA,
    COMMAND_LONG_DATA, MISSION_CURRENT_DATA, PARAM_VALUE_DATA,
};
use mavlink::MessageData;

/// MAV_CMD_COMPONENT_ARM_DISARM param2 that forces arming or disarming.
pub const FORCE_ARM_DISARM: f32 = 21196.0;
/// Below this height a disarm in flight is allowed without the force code (on the ground).
const DISARM_HEIGHT: f64 = 0.2;
/// ARM_DISARM param1 at or above this arms (1), below disarms (0).
const ARM_THRESHOLD: f32 = 0.5;
/// The smallest take-off climb (m): a take-off to the current height still climbs a little.
const MIN_TAKEOFF_CLIMB: f64 = 0.1;

/// The x / y / z / frame of a COMMAND_INT (positions in degE7 for global frames).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IntPosition {
    pub x: i32,
    pub y: i32,
    pub z: f32,
    pub frame: MavFrame,
}

/// A command from either message.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    pub id: MavCmd,
    /// param1..param7 (COMMAND_INT: x and y as floats in 5 and 6, z in 7).
    pub p: [f32; 7],
    /// COMMAND_INT's exact position.
    pub int: Option<IntPosition>,
}

impl Command {
    pub fn from_long(c: &COMMAND_LONG_DATA) -> Self {
        Self { id: c.command, p: [c.param1, c.param2, c.param3, c.param4, c.param5, c.param6, c.param7], int: None }
    }

    pub fn from_int(c: &COMMAND_INT_DATA) -> Self {
        Self {
            id: c.command,
            p: [c.param1, c.param2, c.param3, c.param4, c.x as f32, c.y as f32, c.z],
            int: Some(IntPosition { x: c.x, y: c.y, z: c.z, frame: c.frame }),
        }
    }
}

/// How a command is acknowledged.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Ack {
    Now(MavResult),
    /// The shell finishes the work and the core acknowledges then.
    Later,
}

/// What a command handler works with.
pub struct Ctx<'a> {
    pub gs: &'a mut GroundStation,
    pub pilot: &'a mut Pilot,
    pub out: &'a mut Outbox,
    pub from: Sender,
    pub command: MavCmd,
    /// Messages to send after the ack.
    pub after: Vec<MavMessage>,
}

impl Ctx<'_> {
    fn refuse(&mut self, why: &str) {
        refuse(self.out, why);
    }

    fn run(&mut self, action: &Action) -> MavResult {
        self.gs.run(self.pilot, action, self.out)
    }

    fn pending(&self) -> PendingAck {
        PendingAck { route: self.from.route, command: self.command, target: self.from.target() }
    }
}

/// `v`, or `default` when it is NaN or infinite.
fn or_default(v: f32, default: f64) -> f64 {
    if v.is_finite() {
        f64::from(v)
    } else {
        default
    }
}

/// COMMAND_ACK of a known command.
pub fn ack(out: &mut Outbox, route: Route, command: MavCmd, result: MavResult, target: (u8, u8)) {
    let msg = MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
        command,
        result,
        progress: 0,
        result_param2: 0,
        target_system: target.0,
        target_component: target.1,
    });
    out.reply(route, msg);
}

/// COMMAND_ACK for a raw command id (one the dialect has no enum value for).
pub fn raw_ack(out: &mut Outbox, from: Sender, command: u16, result: MavResult) {
    let frame = Frame::UnknownCommandAck { command, result, target: from.target() };
    out.frames.push(Outgoing { dest: Dest::Reply(from.route), frame });
}

/// A command id the dialect does not know: UNSUPPORTED, and why.
pub fn unknown(out: &mut Outbox, from: Sender, command: u16) {
    raw_ack(out, from, command, MavResult::MAV_RESULT_UNSUPPORTED);
    refuse(out, &format!("command {command} is not supported"));
}

/// Runs `cmd` and acknowledges it.
pub fn handle(gs: &mut GroundStation, pilot: &mut Pilot, from: Sender, cmd: Command, out: &mut Outbox) {
    let mut ctx = Ctx { gs, pilot, out, from, command: cmd.id, after: Vec::new() };
    if let Ack::Now(result) = dispatch(&mut ctx, &cmd) {
        ack(ctx.out, from.route, cmd.id, result, from.target());
    }
    for m in std::mem::take(&mut ctx.after) {
        ctx.out.broadcast(m);
    }
}

fn dispatch(ctx: &mut Ctx, cmd: &Command) -> Ack {
    use MavCmd as C;
    let p = &cmd.p;
    Ack::Now(match cmd.id {
        C::MAV_CMD_COMPONENT_ARM_DISARM => arm_disarm(ctx, p),
        C::MAV_CMD_NAV_TAKEOFF => takeoff(ctx, cmd),
        C::MAV_CMD_NAV_LAND => ctx.run(&Action::Land),
        C::MAV_CMD_NAV_RETURN_TO_LAUNCH => ctx.run(&Action::ReturnToLaunch),
        C::MAV_CMD_NAV_LOITER_UNLIM => ctx.run(&Action::Hold),
        C::MAV_CMD_DO_SET_MODE => do_set_mode(ctx, p),
        C::MAV_CMD_DO_REPOSITION => reposition(ctx, cmd),
        C::MAV_CMD_DO_CHANGE_SPEED => change_speed(ctx, p),
        C::MAV_CMD_SET_MESSAGE_INTERVAL => set_message_interval(ctx, p),
        C::MAV_CMD_REQUEST_MESSAGE => request_message(ctx, p),
        // MAVSDK still alternates it with REQUEST_MESSAGE.
        C::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES => {
            request_message(ctx, &[AUTOPILOT_VERSION_DATA::ID as f32, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        }
        C::MAV_CMD_REQUEST_PROTOCOL_VERSION => request_protocol_version(ctx),
        C::MAV_CMD_PREFLIGHT_STORAGE => return preflight_storage(ctx, p),
        C::MAV_CMD_MISSION_START => mission_start(ctx, p),
        C::MAV_CMD_DO_SET_MISSION_CURRENT => set_mission_current(ctx, p),
        C::MAV_CMD_DO_PAUSE_CONTINUE => pause_continue(ctx, p),
        C::MAV_CMD_INJECT_FAILURE => return inject_failure(ctx, p),
        other => unsupported(ctx, other),
    })
}

/// The current position in the paper frame (the origin before any state arrived).
fn here(pilot: &Pilot) -> V3 {
    pilot.last_measurement.map(|m| m.position).unwrap_or_default()
}

/// MAV_CMD_COMPONENT_ARM_DISARM: param1 1 arms, 0 disarms; param2 21196 forces. Arming needs
/// a state estimate, disarming in the air the force code.
pub fn arm_disarm(ctx: &mut Ctx, p: &[f32; 7]) -> MavResult {
    if !p[0].is_finite() {
        ctx.refuse("ARM_DISARM: param1 must be 1 (arm) or 0 (disarm)");
        return MavResult::MAV_RESULT_DENIED;
    }
    let force = p[1] == FORCE_ARM_DISARM;
    if p[0] >= ARM_THRESHOLD {
        if !force && !ctx.pilot.has_state() {
            ctx.refuse("Arming denied: no state estimate");
            return MavResult::MAV_RESULT_DENIED;
        }
        ctx.run(&Action::Arm)
    } else {
        if ctx.pilot.flying() && !force && here(ctx.pilot).z > DISARM_HEIGHT {
            ctx.refuse("Disarming denied: in the air");
            return MavResult::MAV_RESULT_DENIED;
        }
        ctx.run(&Action::Disarm)
    }
}

/// How a global altitude is to be read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum AltitudeRef {
    /// Above mean sea level (MAV_FRAME_GLOBAL, GLOBAL_INT).
    Amsl,
    /// Above home (MAV_FRAME_GLOBAL_RELATIVE_ALT(_INT); terrain frames are taken as such too).
    Home,
    /// Not said (COMMAND_LONG, other frames).
    Unknown,
}

fn altitude_ref(frame: MavFrame) -> AltitudeRef {
    use MavFrame as F;
    match frame {
        F::MAV_FRAME_GLOBAL | F::MAV_FRAME_GLOBAL_INT => AltitudeRef::Amsl,
        F::MAV_FRAME_GLOBAL_RELATIVE_ALT
        | F::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
        | F::MAV_FRAME_GLOBAL_TERRAIN_ALT
        | F::MAV_FRAME_GLOBAL_TERRAIN_ALT_INT => AltitudeRef::Home,
        _ => AltitudeRef::Unknown,
    }
}

/// MAV_CMD_NAV_TAKEOFF: param7 is the altitude, NaN for MIS_TAKEOFF_ALT. COMMAND_INT's frame
/// says how to read it. Without a frame (COMMAND_LONG) PX4 clients send it AMSL and
/// pymavlink and ArduPilot scripts relative to home: above home's altitude it is read as AMSL,
/// otherwise as relative.
pub fn takeoff(ctx: &mut Ctx, cmd: &Command) -> MavResult {
    let p = &cmd.p;
    let home_alt = ctx.gs.home.alt;
    let reference = cmd.int.map_or(AltitudeRef::Unknown, |i| altitude_ref(i.frame));
    let altitude = if p[6].is_finite() {
        let z = f64::from(p[6]);
        match reference {
            AltitudeRef::Amsl => z - home_alt,
            AltitudeRef::Home => z,
            AltitudeRef::Unknown if z > home_alt => z - home_alt,
            AltitudeRef::Unknown => z,
        }
    } else {
        ctx.pilot.params().get(Param::MIS_TAKEOFF_ALT)
    };
    if !(altitude.is_finite() && altitude <= bounds::MAX_TARGET_HEIGHT) {
        ctx.refuse(&format!("Takeoff denied: altitude {altitude:.0} m out of range"));
        return MavResult::MAV_RESULT_DENIED;
    }
    if !ctx.pilot.armed() {
        ctx.refuse("Takeoff denied: not armed");
        return MavResult::MAV_RESULT_DENIED;
    }
    let climb = (altitude - here(ctx.pilot).z).max(MIN_TAKEOFF_CLIMB);
    ctx.run(&Action::Takeoff { altitude: climb })
}

/// MAV_CMD_DO_SET_MODE: param2 and param3 decoded by the personality.
pub fn do_set_mode(ctx: &mut Ctx, p: &[f32; 7]) -> MavResult {
    if !p[1].is_finite() {
        ctx.refuse("DO_SET_MODE: no mode given");
        return MavResult::MAV_RESULT_DENIED;
    }
    let request = ctx.gs.personality.decode_mode(p[1] as u32, or_default(p[2], 0.0) as u32);
    modes::set_mode(ctx.gs, ctx.pilot, request, ctx.out)
}

/// MAVLink's "no value" for an integer coordinate of COMMAND_INT.
const UNSET_INT: i32 = i32::MAX;

/// MAV_CMD_DO_REPOSITION: fly to lat/lon/alt (COMMAND_INT: degE7 in x/y; COMMAND_LONG:
/// degrees in param5/6). Frames GLOBAL/GLOBAL_INT are AMSL, the RELATIVE_ALT ones above home.
/// Unset lat/lon (NaN, INT32_MAX, or 0, 0 as ArduPilot-style clients send) keep the position,
/// a NaN alt the altitude; param1 is the speed (≤ 0 or NaN: unchanged), param4 the yaw in
/// radians (NaN: keep). A latitude or longitude out of range is DENIED.
pub fn reposition(ctx: &mut Ctx, cmd: &Command) -> MavResult {
    let p = &cmd.p;
    let degrees = |v: i32| if v == UNSET_INT { f64::NAN } else { f64::from(v) * 1e-7 };
    let (lat, lon, alt, frame) = match cmd.int {
        Some(i) => (degrees(i.x), degrees(i.y), f64::from(i.z), i.frame),
        None => (f64::from(p[4]), f64::from(p[5]), f64::from(p[6]), MavFrame::MAV_FRAME_GLOBAL),
    };
    let has_position = lat.is_finite() && lon.is_finite() && (lat != 0.0 || lon != 0.0);
    if let (true, Err(why)) = (has_position, bounds::check_lat_lon(lat, lon)) {
        ctx.refuse(&format!("DO_REPOSITION: {why}"));
        return MavResult::MAV_RESULT_DENIED;
    }
    let speed = (p[0].is_finite() && p[0] > 0.0).then_some(f64::from(p[0]));
    if let Some(Err(why)) = speed.map(bounds::check_speed) {
        ctx.refuse(&format!("DO_REPOSITION: {why}"));
        return MavResult::MAV_RESULT_DENIED;
    }
    let current = ctx.pilot.last_measurement.unwrap_or_default();
    let home_alt = ctx.gs.home.alt;
    let height = match (alt.is_finite(), altitude_ref(frame)) {
        (false, _) => current.position.z,
        (true, AltitudeRef::Home) => alt,
        (true, _) => alt - home_alt,
    };
    let target = if has_position {
        let ned = ctx.gs.plane().to_ned(&Geodetic { lat, lon, alt: home_alt + height });
        flip_yz(&V3::from(ned))
    } else {
        V3::new(current.position.x, current.position.y, height)
    };
    if let Err(why) = bounds::check_target(&target, &ctx.pilot.home()) {
        ctx.refuse(&format!("DO_REPOSITION: {why}"));
        return MavResult::MAV_RESULT_DENIED;
    }
    if speed.is_some_and(|v| ctx.pilot.apply(&Action::ChangeSpeed(v)).is_err()) {
        ctx.refuse("DO_REPOSITION: speed refused");
    }
    let yaw = p[3].is_finite().then(|| -f64::from(p[3]));
    ctx.run(&Action::Reposition { position: target, yaw })
}

/// MAV_CMD_DO_CHANGE_SPEED: param2 the speed in m/s; −1 or NaN leaves it unchanged. A speed
/// above MPC_XY_CRUISE's range is DENIED.
pub fn change_speed(ctx: &mut Ctx, p: &[f32; 7]) -> MavResult {
    if !(p[1].is_finite() && p[1] > 0.0) {
        return MavResult::MAV_RESULT_ACCEPTED;
    }
    let speed = f64::from(p[1]);
    if let Err(why) = bounds::check_speed(speed) {
        ctx.refuse(&format!("DO_CHANGE_SPEED: {why}"));
        return MavResult::MAV_RESULT_DENIED;
    }
    ctx.run(&Action::ChangeSpeed(speed))
}

/// MAV_CMD_SET_MESSAGE_INTERVAL: param1 the message id, param2 the interval in µs (0 or NaN:
/// default, −1: off).
pub fn set_message_interval(ctx: &mut Ctx, p: &[f32; 7]) -> MavResult {
    let interval = if p[1].is_finite() { p[1] as i64 } else { 0 };
    if !p[0].is_finite() || !ctx.gs.telemetry.set_interval(p[0] as u32, interval) {
        ctx.refuse(&format!("SET_MESSAGE_INTERVAL: cannot stream message {}", p[0]));
        return MavResult::MAV_RESULT_DENIED;
    }
    MavResult::MAV_RESULT_ACCEPTED
}

/// MAV_CMD_REQUEST_MESSAGE: param1 the message id (PARAM_VALUE: param2 the index). The message
/// follows the ack.
pub fn request_message(ctx: &mut Ctx, p: &[f32; 7]) -> MavResult {
    let id = p[0] as u32;
    let msg = if !p[0].is_finite() {
        None
    } else if id == PARAM_VALUE_DATA::ID {
        let index = (p[1].is_finite() && p[1] >= 0.0).then_some(p[1] as usize).filter(|i| *i < DEFINITIONS.len());
        index.and_then(Param::from_index).map(|param| params::value(ctx.gs.personality, ctx.pilot.params(), param))
    } else if id == MISSION_CURRENT_DATA::ID {
        Some(super::mission::current(ctx.gs, ctx.pilot))
    } else {
        builders::build(id, &ctx.gs.view(ctx.pilot))
    };
    match msg {
        Some(m) => {
            ctx.after.push(m);
            MavResult::MAV_RESULT_ACCEPTED
        }
        None => {
            ctx.refuse(&format!("REQUEST_MESSAGE: message {} unavailable", p[0]));
            MavResult::MAV_RESULT_DENIED
        }
    }
}

/// MAV_CMD_REQUEST_PROTOCOL_VERSION: PROTOCOL_VERSION follows the ack (in MAVLink 2, as
/// every frame of this vehicle).
pub fn request_protocol_version(ctx: &mut Ctx) -> MavResult {
    ctx.after.push(builders::protocol_version());
    MavResult::MAV_RESULT_ACCEPTED
}

/// MAV_CMD_PREFLIGHT_STORAGE: param1 1 writes the parameters to the parameter file
/// (atomically), 0 reads them back; both are the shell's work, acknowledged when done. NaN is
/// "no action" (ACCEPTED). Armed, the file is not touched: TEMPORARILY_REJECTED, as PX4 does.
pub fn preflight_storage(ctx: &mut Ctx, p: &[f32; 7]) -> Ack {
    if p[0].is_nan() {
        return Ack::Now(MavResult::MAV_RESULT_ACCEPTED);
    }
    if ctx.pilot.armed() {
        ctx.refuse("PREFLIGHT_STORAGE: not while armed");
        return Ack::Now(MavResult::MAV_RESULT_TEMPORARILY_REJECTED);
    }
    let params = Box::new(ctx.pilot.params().clone());
    let path = ctx.gs.params_file.clone();
    let ack = ctx.pending();
    let effect = match p[0] {
        1.0 => Effect::SaveParams { params, path, ack },
        0.0 => Effect::LoadParams { params, path, ack },
        _ => {
            ctx.refuse("PREFLIGHT_STORAGE: param1 must be 0 (read) or 1 (write)");
            return Ack::Now(MavResult::MAV_RESULT_UNSUPPORTED);
        }
    };
    ctx.out.effects.push(effect);
    Ack::Later
}

/// MAV_CMD_MISSION_START: param1 the first item (0 or NaN: the current one). Starts on the
/// ground too (a take-off first), in both personalities.
pub fn mission_start(ctx: &mut Ctx, p: &[f32; 7]) -> MavResult {
    let first = (p[0].is_finite() && p[0] >= 1.0).then_some(p[0] as usize);
    let result = ctx.run(&Action::MissionStart { first });
    ctx.after.push(super::mission::current(ctx.gs, ctx.pilot));
    result
}

/// MAV_CMD_DO_SET_MISSION_CURRENT: param1 the item; MISSION_CURRENT follows the ack.
pub fn set_mission_current(ctx: &mut Ctx, p: &[f32; 7]) -> MavResult {
    if !(p[0].is_finite() && p[0] >= 0.0) {
        ctx.refuse("DO_SET_MISSION_CURRENT: param1 must be an item number");
        return MavResult::MAV_RESULT_DENIED;
    }
    let result = ctx.run(&Action::SetCurrent(p[0] as usize));
    ctx.after.push(super::mission::current(ctx.gs, ctx.pilot));
    result
}

/// MAV_CMD_DO_PAUSE_CONTINUE: param1 0 pauses the mission (hold), 1 continues it.
pub fn pause_continue(ctx: &mut Ctx, p: &[f32; 7]) -> MavResult {
    let resume = match p[0] {
        0.0 => false,
        1.0 => true,
        _ => {
            ctx.refuse("DO_PAUSE_CONTINUE: param1 must be 0 (pause) or 1 (continue)");
            return MavResult::MAV_RESULT_DENIED;
        }
    };
    ctx.run(&Action::PauseContinue(resume))
}

/// MAV_CMD_INJECT_FAILURE: param1 the FAILURE_UNIT, param2 the FAILURE_TYPE, param3 the
/// instance (0 or NaN: all; motors 1..4 in PX4's quad-X order). Refused (DENIED) unless
/// `SYS_FAILURE_EN` is 1, as PX4 does; a unit or type the dialect does not know is
/// UNSUPPORTED. Everything else goes to the simulator, whose answer is the ack
/// ([`super::plant`]).
pub fn inject_failure(ctx: &mut Ctx, p: &[f32; 7]) -> Ack {
    if ctx.pilot.params().get(Param::SYS_FAILURE_EN) != 1.0 {
        ctx.refuse("Failure injection disabled (SYS_FAILURE_EN 0)");
        return Ack::Now(MavResult::MAV_RESULT_DENIED);
    }
    let Some((unit, kind)) = hil::sim_params::failure_of(p[0], p[1]) else {
        ctx.refuse(&format!("INJECT_FAILURE: unknown unit {} or type {}", p[0], p[1]));
        return Ack::Now(MavResult::MAV_RESULT_UNSUPPORTED);
    };
    let instance = if p[2].is_nan() { 0.0 } else { p[2] };
    if !(instance.fract() == 0.0 && (0.0..=f32::from(u8::MAX)).contains(&instance)) {
        ctx.refuse(&format!("INJECT_FAILURE: instance {} is not a whole number 0..255", p[2]));
        return Ack::Now(MavResult::MAV_RESULT_DENIED);
    }
    let request = super::plant::FailureRequest {
        ack: ctx.pending(),
        unit,
        kind,
        instance: instance as u8,
        asked_at: ctx.gs.clock,
    };
    ctx.gs.plant.request_failure(request);
    Ack::Later
}

/// Any other command: UNSUPPORTED.
pub fn unsupported(ctx: &mut Ctx, command: MavCmd) -> MavResult {
    ctx.refuse(&format!("{command:?} not supported"));
    MavResult::MAV_RESULT_UNSUPPORTED
}
