//! The ground-station protocols: parameters, commands, mode changes and offboard set points,
//! answered on the channel and to the peer that asked. Every refusal uses the protocol's own
//! error (PARAM_VALUE with the old value, COMMAND_ACK DENIED/FAILED/UNSUPPORTED) plus a
//! STATUSTEXT saying why.

// Clients still send superseded frames and commands (SET_MODE, PING, *_INT frames,
// REQUEST_AUTOPILOT_CAPABILITIES): they must be understood.
#![allow(deprecated)]

use super::gcs::{GcsLink, Incoming, Payload};
use super::personality::{ModeRequest, Personality};
use super::telemetry::{self, Telemetry};
use crate::control::V3;
use crate::estimator::ned_to_paper;
use crate::flight::{Action, Mode, Setpoint};
use crate::geo::Home;
use crate::params::{ParamStore, ParamType, DEFINITIONS};
use crate::pilot::Pilot;
use mavlink::dialects::common::*;
use mavlink::MavHeader;
use std::net::SocketAddr;
use std::path::PathBuf;

/// MAV_CMD_COMPONENT_ARM_DISARM param2 that forces arming/disarming.
const FORCE: f32 = 21196.0;

/// The GCS side of the vehicle.
pub struct GroundStation {
    pub personality: Personality,
    pub telemetry: Telemetry,
    pub home: Home,
    /// Where MAV_CMD_PREFLIGHT_STORAGE writes the parameters.
    pub params_file: PathBuf,
    system_id: u8,
    /// Heartbeat now (after arming or a mode change) instead of waiting for the stream.
    pub heartbeat_now: bool,
    /// Messages a command asked for, sent after its COMMAND_ACK.
    after_ack: Vec<MavMessage>,
}

/// Who to answer.
struct Reply {
    channel: usize,
    to: SocketAddr,
    header: MavHeader,
}

fn name16(s: &str) -> [u8; 16] {
    let mut b = [0u8; 16];
    for (d, c) in b.iter_mut().zip(s.bytes()) {
        *d = c;
    }
    b
}

fn id_of(c: &mavlink::types::CharArray<16>) -> String {
    c.to_str().unwrap_or("").trim_end_matches('\0').to_string()
}

fn nan_or(v: f32, default: f64) -> f64 {
    if v.is_finite() {
        v as f64
    } else {
        default
    }
}

impl GroundStation {
    pub fn new(personality: Personality, home: Home, params_file: PathBuf) -> Self {
        Self {
            personality,
            telemetry: Telemetry::default(),
            home,
            params_file,
            system_id: 1,
            heartbeat_now: false,
            after_ack: Vec::new(),
        }
    }

    fn for_us(&self, system: u8, component: u8) -> bool {
        (system == 0 || system == self.system_id) && (component == 0 || component == 1)
    }

    /// PARAM_VALUE for index `i`.
    pub fn param_value(&self, store: &ParamStore, i: usize) -> MavMessage {
        let d = &DEFINITIONS[i];
        let v = store.get_index(i).unwrap_or(d.default);
        let (value, kind) = match d.kind {
            ParamType::Real32 => (v as f32, MavParamType::MAV_PARAM_TYPE_REAL32),
            ParamType::Int32 => (self.personality.encode_int(v as i32), MavParamType::MAV_PARAM_TYPE_INT32),
        };
        MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value: value,
            param_count: DEFINITIONS.len() as u16,
            param_index: i as u16,
            param_id: name16(d.name).into(),
            param_type: kind,
        })
    }

    fn refuse(&self, gcs: &mut GcsLink, why: &str) {
        eprintln!("autopilot: refused: {why}");
        gcs.status_text(MavSeverity::MAV_SEVERITY_WARNING, why);
    }

    fn ack(&self, gcs: &mut GcsLink, r: &Reply, command: MavCmd, result: MavResult) {
        let msg = MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
            command,
            result,
            progress: 0,
            result_param2: 0,
            target_system: r.header.system_id as u8,
            target_component: r.header.component_id,
        });
        gcs.send_to(r.channel, r.to, &msg);
    }

    /// Handles one incoming frame.
    pub fn handle(&mut self, gcs: &mut GcsLink, pilot: &mut Pilot, inc: Incoming) {
        let r = Reply { channel: inc.channel, to: inc.from, header: inc.header };
        let message = match inc.payload {
            Payload::Message(m) => m,
            Payload::UnknownCommand(u) => {
                if self.for_us(u.target_system, u.target_component) {
                    let target = (u.header.system_id as u8, u.header.component_id);
                    gcs.send_raw_ack(r.channel, r.to, u.command, MavResult::MAV_RESULT_UNSUPPORTED as u8, target);
                    self.refuse(gcs, &format!("command {} is not supported", u.command));
                }
                return;
            }
        };
        match message {
            MavMessage::PARAM_REQUEST_LIST(p) if self.for_us(p.target_system, p.target_component) => {
                for i in 0..DEFINITIONS.len() {
                    let v = self.param_value(pilot.params(), i);
                    gcs.send_to(r.channel, r.to, &v);
                }
            }
            MavMessage::PARAM_REQUEST_READ(p) if self.for_us(p.target_system, p.target_component) => {
                let name = id_of(&p.param_id);
                let index = if p.param_index >= 0 { Some(p.param_index as usize) } else { ParamStore::index_of(&name) };
                match index.filter(|i| *i < DEFINITIONS.len()) {
                    Some(i) => {
                        let v = self.param_value(pilot.params(), i);
                        gcs.send_to(r.channel, r.to, &v);
                    }
                    None => self.refuse(gcs, &format!("no parameter {name}")),
                }
            }
            MavMessage::PARAM_SET(p) if self.for_us(p.target_system, p.target_component) => {
                self.param_set(gcs, pilot, &r, &p)
            }
            MavMessage::COMMAND_LONG(c) if self.for_us(c.target_system, c.target_component) => {
                let params = [c.param1, c.param2, c.param3, c.param4, c.param5, c.param6, c.param7];
                let result = self.command(gcs, pilot, c.command, params, None);
                self.ack(gcs, &r, c.command, result);
                for m in std::mem::take(&mut self.after_ack) {
                    gcs.broadcast(&m);
                }
            }
            MavMessage::COMMAND_INT(c) if self.for_us(c.target_system, c.target_component) => {
                let params = [c.param1, c.param2, c.param3, c.param4, c.x as f32, c.y as f32, c.z];
                let result = self.command(gcs, pilot, c.command, params, Some((c.x, c.y, c.z, c.frame)));
                self.ack(gcs, &r, c.command, result);
                for m in std::mem::take(&mut self.after_ack) {
                    gcs.broadcast(&m);
                }
            }
            MavMessage::SET_MODE(m) if m.target_system == 0 || m.target_system == self.system_id => {
                let request = self.personality.decode_mode((m.custom_mode >> 16) & 0xFF, m.custom_mode >> 24);
                let request = if self.personality == Personality::ArduPilot {
                    self.personality.decode_mode(m.custom_mode, 0)
                } else {
                    request
                };
                let result = self.set_mode(gcs, pilot, request);
                // ArduPilot acknowledges SET_MODE with COMMAND_ACK(command = 11).
                if self.personality == Personality::ArduPilot {
                    let target = (r.header.system_id as u8, r.header.component_id);
                    gcs.send_raw_ack(r.channel, r.to, 11, result as u8, target);
                }
            }
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(s) if self.for_us(s.target_system, s.target_component) => {
                match local_setpoint(&s, pilot) {
                    Ok(sp) => {
                        let _ = pilot.apply(&Action::Setpoint(sp));
                    }
                    Err(why) => self.refuse(gcs, why),
                }
            }
            MavMessage::SET_POSITION_TARGET_GLOBAL_INT(s) if self.for_us(s.target_system, s.target_component) => {
                match global_setpoint(&s, &self.home) {
                    Ok(sp) => {
                        let _ = pilot.apply(&Action::Setpoint(sp));
                        // ArduPilot-style scripts fly GUIDED with global targets.
                        if self.personality == Personality::ArduPilot && pilot.mode() == Mode::Hold && pilot.flying() {
                            let _ = pilot.apply(&Action::Offboard { guided: true });
                            let _ = pilot.apply(&Action::Setpoint(sp));
                        }
                    }
                    Err(why) => self.refuse(gcs, why),
                }
            }
            MavMessage::SET_ATTITUDE_TARGET(s) if s.target_system == 0 || s.target_system == self.system_id => {
                match attitude_setpoint(&s, pilot) {
                    Ok(sp) => {
                        let _ = pilot.apply(&Action::Setpoint(sp));
                    }
                    Err(why) => self.refuse(gcs, why),
                }
            }
            MavMessage::PING(p) if p.target_system == 0 => {
                let reply = PING_DATA {
                    time_usec: p.time_usec,
                    seq: p.seq,
                    target_system: r.header.system_id as u8,
                    target_component: r.header.component_id,
                };
                gcs.send_to(r.channel, r.to, &MavMessage::PING(reply));
            }
            _ => {}
        }
    }

    fn param_set(&mut self, gcs: &mut GcsLink, pilot: &mut Pilot, r: &Reply, p: &PARAM_SET_DATA) {
        let name = id_of(&p.param_id);
        let Some(index) = ParamStore::index_of(&name) else {
            // Unknown name: there is no old value to echo; say so.
            self.refuse(gcs, &format!("PARAM_SET: unknown parameter {name}"));
            return;
        };
        let def = &DEFINITIONS[index];
        let value = match (p.param_type, def.kind) {
            (MavParamType::MAV_PARAM_TYPE_REAL32, ParamType::Real32) => Ok(p.param_value as f64),
            // pymavlink sends REAL32 for everything: C-cast into integer parameters.
            (MavParamType::MAV_PARAM_TYPE_REAL32, ParamType::Int32) => Ok(p.param_value as f64),
            (
                MavParamType::MAV_PARAM_TYPE_INT32
                | MavParamType::MAV_PARAM_TYPE_INT16
                | MavParamType::MAV_PARAM_TYPE_INT8
                | MavParamType::MAV_PARAM_TYPE_UINT8
                | MavParamType::MAV_PARAM_TYPE_UINT16
                | MavParamType::MAV_PARAM_TYPE_UINT32,
                ParamType::Int32,
            ) => Ok(self.personality.decode_int(p.param_value)),
            (t, _) => Err(format!("{name}: wrong type {t:?}, the parameter is {:?}", def.kind)),
        };
        let outcome = value.and_then(|v| pilot.set_param(&name, v));
        if let Err(why) = outcome {
            self.refuse(gcs, &format!("PARAM_SET {why}"));
        }
        // Echo the stored value (new, or old when refused), to the sender and to everyone.
        let v = self.param_value(pilot.params(), index);
        gcs.send_to(r.channel, r.to, &v);
    }

    fn set_mode(&mut self, gcs: &mut GcsLink, pilot: &mut Pilot, request: ModeRequest) -> MavResult {
        let action = match request {
            ModeRequest::Unsupported => {
                self.refuse(gcs, "mode not supported");
                return MavResult::MAV_RESULT_UNSUPPORTED;
            }
            ModeRequest::Set(Mode::Hold | Mode::Position) => Action::Hold,
            ModeRequest::Set(Mode::Takeoff) => Action::Takeoff { altitude: pilot.params().get("MIS_TAKEOFF_ALT") },
            ModeRequest::Set(Mode::Land) => Action::Land,
            ModeRequest::Set(Mode::ReturnToLaunch) => Action::ReturnToLaunch,
            ModeRequest::Set(Mode::Offboard) => Action::Offboard { guided: false },
            ModeRequest::Set(Mode::Guided) => Action::Offboard { guided: true },
        };
        self.run(gcs, pilot, &action)
    }

    /// Applies an action; DENIED with a STATUSTEXT when it does not fit.
    fn run(&mut self, gcs: &mut GcsLink, pilot: &mut Pilot, action: &Action) -> MavResult {
        let before = (pilot.armed(), pilot.mode());
        match pilot.apply(action) {
            Ok(()) => {
                if (pilot.armed(), pilot.mode()) != before {
                    self.heartbeat_now = true;
                }
                MavResult::MAV_RESULT_ACCEPTED
            }
            Err(why) => {
                self.refuse(gcs, &format!("{action:?}: {why}").chars().take(50).collect::<String>());
                MavResult::MAV_RESULT_DENIED
            }
        }
    }

    /// The position of a global target in the paper frame.
    fn global_to_paper(&self, lat: f64, lon: f64, alt: f64, relative: bool) -> V3 {
        let alt = if relative { self.home.alt + alt } else { alt };
        ned_to_paper(&V3::from(self.home.to_ned(lat, lon, alt)))
    }

    /// COMMAND_LONG / COMMAND_INT. `int` carries (x, y, z, frame) of COMMAND_INT.
    fn command(
        &mut self,
        gcs: &mut GcsLink,
        pilot: &mut Pilot,
        cmd: MavCmd,
        p: [f32; 7],
        int: Option<(i32, i32, f32, MavFrame)>,
    ) -> MavResult {
        use MavCmd::*;
        let here = pilot.last_measurement.map(|m| m.position).unwrap_or_default();
        match cmd {
            MAV_CMD_COMPONENT_ARM_DISARM => {
                let force = p[1] == FORCE;
                if p[0] >= 0.5 {
                    if !force && !pilot.has_state() {
                        self.refuse(gcs, "Arming denied: no state estimate");
                        return MavResult::MAV_RESULT_DENIED;
                    }
                    self.run(gcs, pilot, &Action::Arm)
                } else {
                    if pilot.flying() && !force && here.z > 0.2 {
                        self.refuse(gcs, "Disarming denied: in the air");
                        return MavResult::MAV_RESULT_DENIED;
                    }
                    self.run(gcs, pilot, &Action::Disarm)
                }
            }
            MAV_CMD_NAV_TAKEOFF => {
                let alt = if p[6].is_finite() {
                    let z = p[6] as f64;
                    // PX4 sends AMSL, pymavlink and ArduPilot scripts a relative altitude.
                    if z > self.home.alt {
                        z - self.home.alt
                    } else {
                        z
                    }
                } else {
                    pilot.params().get("MIS_TAKEOFF_ALT")
                };
                if !pilot.armed() {
                    self.refuse(gcs, "Takeoff denied: not armed");
                    return MavResult::MAV_RESULT_DENIED;
                }
                self.run(gcs, pilot, &Action::Takeoff { altitude: (alt - here.z).max(0.1) })
            }
            MAV_CMD_NAV_LAND => self.run(gcs, pilot, &Action::Land),
            MAV_CMD_NAV_RETURN_TO_LAUNCH => self.run(gcs, pilot, &Action::ReturnToLaunch),
            MAV_CMD_NAV_LOITER_UNLIM => self.run(gcs, pilot, &Action::Hold),
            MAV_CMD_DO_SET_MODE => {
                if !p[1].is_finite() {
                    return MavResult::MAV_RESULT_DENIED;
                }
                let request = self.personality.decode_mode(p[1] as u32, nan_or(p[2], 0.0) as u32);
                self.set_mode(gcs, pilot, request)
            }
            MAV_CMD_DO_REPOSITION => {
                let (lat, lon, alt, frame) = match int {
                    Some((x, y, z, f)) => (x as f64 * 1e-7, y as f64 * 1e-7, z as f64, f),
                    None => (p[4] as f64, p[5] as f64, p[6] as f64, MavFrame::MAV_FRAME_GLOBAL),
                };
                let relative = matches!(
                    frame,
                    MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT | MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
                );
                let current = pilot.last_measurement.unwrap_or_default();
                let target = if lat.is_finite() && lon.is_finite() && (lat != 0.0 || lon != 0.0) {
                    let alt_amsl = if alt.is_finite() {
                        alt
                    } else if relative {
                        current.position.z
                    } else {
                        self.home.alt + current.position.z
                    };
                    self.global_to_paper(lat, lon, alt_amsl, relative)
                } else {
                    current.position
                };
                if p[0].is_finite() && p[0] > 0.0 {
                    let _ = pilot.apply(&Action::ChangeSpeed(p[0] as f64));
                }
                let yaw = p[3].is_finite().then(|| -(p[3] as f64));
                self.run(gcs, pilot, &Action::Reposition { position: target, yaw })
            }
            MAV_CMD_DO_CHANGE_SPEED => {
                if !(p[1].is_finite() && p[1] > 0.0) {
                    return MavResult::MAV_RESULT_ACCEPTED; // -1 / NaN: no change
                }
                self.run(gcs, pilot, &Action::ChangeSpeed(p[1] as f64))
            }
            MAV_CMD_SET_MESSAGE_INTERVAL => {
                let id = p[0] as u32;
                if !p[0].is_finite() || !self.telemetry.set_interval(id, if p[1].is_finite() { p[1] as i64 } else { 0 })
                {
                    self.refuse(gcs, &format!("SET_MESSAGE_INTERVAL: cannot stream message {}", p[0]));
                    return MavResult::MAV_RESULT_DENIED;
                }
                MavResult::MAV_RESULT_ACCEPTED
            }
            MAV_CMD_REQUEST_MESSAGE | MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES => {
                let id = if cmd == MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES { 148 } else { p[0] as u32 };
                let msg = if id == 148 {
                    Some(telemetry::autopilot_version(self.personality))
                } else if id == 22 && p[1].is_finite() && (p[1] as usize) < DEFINITIONS.len() {
                    Some(self.param_value(pilot.params(), p[1] as usize))
                } else {
                    telemetry::build(id, pilot, &self.home, self.personality)
                };
                match msg {
                    Some(m) => {
                        self.after_ack.push(m);
                        MavResult::MAV_RESULT_ACCEPTED
                    }
                    None => {
                        self.refuse(gcs, &format!("REQUEST_MESSAGE: message {id} unavailable"));
                        MavResult::MAV_RESULT_DENIED
                    }
                }
            }
            MAV_CMD_PREFLIGHT_STORAGE => {
                // param1: 0 = read from storage, 1 = write to storage.
                match p[0] as i32 {
                    1 => match crate::params::file::save(
                        pilot.params(),
                        &self.params_file,
                        &["Saved by MAV_CMD_PREFLIGHT_STORAGE"],
                    ) {
                        Ok(()) => MavResult::MAV_RESULT_ACCEPTED,
                        Err(e) => {
                            self.refuse(gcs, &format!("saving parameters: {e}"));
                            MavResult::MAV_RESULT_FAILED
                        }
                    },
                    0 => {
                        let mut store = pilot.params().clone();
                        match crate::params::file::load(&mut store, &self.params_file) {
                            Ok(_) => {
                                for (d, v) in store.iter() {
                                    if let Err(why) = pilot.set_param(d.name, v) {
                                        self.refuse(gcs, &why);
                                    }
                                }
                                MavResult::MAV_RESULT_ACCEPTED
                            }
                            Err(e) => {
                                self.refuse(gcs, &format!("loading parameters: {e}"));
                                MavResult::MAV_RESULT_FAILED
                            }
                        }
                    }
                    _ => MavResult::MAV_RESULT_UNSUPPORTED,
                }
            }
            other => {
                self.refuse(gcs, &format!("{other:?} not supported").chars().take(50).collect::<String>());
                MavResult::MAV_RESULT_UNSUPPORTED
            }
        }
    }
}

/// Type-mask bits of SET_POSITION_TARGET_*: ignore position (0-2), velocity (3-5),
/// acceleration (6-8), force (9), yaw (10), yaw rate (11).
fn mask(bits: u16, range: std::ops::Range<u16>) -> bool {
    range.clone().all(|b| bits & (1 << b) != 0)
}

fn position_setpoint(bits: u16, pos: V3, vel: V3, yaw: f32, yaw_rate: f32) -> Result<Setpoint, &'static str> {
    let position = (!mask(bits, 0..3)).then_some(pos);
    let velocity = (!mask(bits, 3..6)).then_some(vel);
    if position.is_none() && velocity.is_none() {
        return Err("set point has neither position nor velocity");
    }
    let finite = |v: &Option<V3>| v.is_none_or(|v| v.iter().all(|x| x.is_finite()));
    if !finite(&position) || !finite(&velocity) {
        return Err("set point is not finite");
    }
    let yaw = (bits & (1 << 10) == 0 && yaw.is_finite()).then(|| -(yaw as f64));
    let yaw_rate = (bits & (1 << 11) == 0 && yaw_rate.is_finite()).then(|| -(yaw_rate as f64));
    Ok(Setpoint::Position { position, velocity, yaw, yaw_rate })
}

fn local_setpoint(s: &SET_POSITION_TARGET_LOCAL_NED_DATA, pilot: &Pilot) -> Result<Setpoint, &'static str> {
    let bits = s.type_mask.bits();
    let (mut pos, mut vel) =
        (V3::new(s.x as f64, s.y as f64, s.z as f64), V3::new(s.vx as f64, s.vy as f64, s.vz as f64));
    match s.coordinate_frame {
        MavFrame::MAV_FRAME_LOCAL_NED => {}
        MavFrame::MAV_FRAME_BODY_NED | MavFrame::MAV_FRAME_BODY_FRD | MavFrame::MAV_FRAME_LOCAL_OFFSET_NED => {
            // Body frames: rotate by the heading; offsets are relative to the vehicle.
            let m = pilot.last_measurement.unwrap_or_default();
            let yaw = -m.euler.z;
            let (sy, cy) = yaw.sin_cos();
            let rot = |v: V3| V3::new(cy * v.x - sy * v.y, sy * v.x + cy * v.y, v.z);
            if s.coordinate_frame != MavFrame::MAV_FRAME_LOCAL_OFFSET_NED {
                vel = rot(vel);
                pos = rot(pos);
            }
            pos += ned_to_paper(&m.position);
        }
        _ => return Err("SET_POSITION_TARGET_LOCAL_NED: unsupported frame"),
    }
    position_setpoint(bits, ned_to_paper(&pos), ned_to_paper(&vel), s.yaw, s.yaw_rate)
}

fn global_setpoint(s: &SET_POSITION_TARGET_GLOBAL_INT_DATA, home: &Home) -> Result<Setpoint, &'static str> {
    let relative = match s.coordinate_frame {
        MavFrame::MAV_FRAME_GLOBAL | MavFrame::MAV_FRAME_GLOBAL_INT => false,
        MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT
        | MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
        | MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT
        | MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT_INT => true,
        _ => return Err("SET_POSITION_TARGET_GLOBAL_INT: unsupported frame"),
    };
    let alt = if relative { home.alt + s.alt as f64 } else { s.alt as f64 };
    let ned = home.to_ned(s.lat_int as f64 * 1e-7, s.lon_int as f64 * 1e-7, alt);
    let vel = V3::new(s.vx as f64, s.vy as f64, s.vz as f64);
    position_setpoint(s.type_mask.bits(), ned_to_paper(&V3::from(ned)), ned_to_paper(&vel), s.yaw, s.yaw_rate)
}

fn attitude_setpoint(s: &SET_ATTITUDE_TARGET_DATA, pilot: &Pilot) -> Result<Setpoint, &'static str> {
    if s.type_mask.bits() & (1 << 7) != 0 {
        return Err("SET_ATTITUDE_TARGET without an attitude is not supported");
    }
    let q = s.q;
    let n = (q.iter().map(|x| (*x as f64).powi(2)).sum::<f64>()).sqrt();
    if !(n.is_finite() && n > 0.5 && s.thrust.is_finite() && (0.0..=1.0).contains(&s.thrust)) {
        return Err("SET_ATTITUDE_TARGET: bad quaternion or thrust");
    }
    let (euler, _) = crate::estimator::paper_attitude(&[q[0] as f64, q[1] as f64, q[2] as f64, q[3] as f64]);
    let thrust = s.thrust as f64 * 4.0 * pilot.params().get("MIX_THR_MAX");
    Ok(Setpoint::Attitude { euler, thrust })
}
