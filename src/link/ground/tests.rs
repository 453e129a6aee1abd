//! The ground-station core, one frame in and the exact protocol answer out, for both
//! personalities. No socket: frames are built here, the [`Outbox`] is read back.
//!
//! The ground station is "255/190" (QGroundControl's and MAVSDK's ids) on one UDP route; the
//! vehicle is 1/1.

// SET_MODE, PING and REQUEST_AUTOPILOT_CAPABILITIES are superseded but still sent by clients.
#![allow(deprecated)]

use super::*;
use crate::control::{Measurement, V3};
use crate::flight::plan::Plan;
use crate::flight::{Mode, Phase};
use crate::params::{Param, ParamType, DEFINITIONS};
use hil::datagram::UnknownCommand;
use mavlink::dialects::common::{
    AttitudeTargetTypemask, MavAutopilot, MavCmd, MavFrame, MavModeFlag, MavParamType, MavProtocolCapability,
    MavSeverity, MavState, PositionTargetTypemask, AUTOPILOT_VERSION_DATA, COMMAND_ACK_DATA, COMMAND_INT_DATA,
    COMMAND_LONG_DATA, HEARTBEAT_DATA, PARAM_REQUEST_LIST_DATA, PARAM_REQUEST_READ_DATA, PARAM_SET_DATA,
    PARAM_VALUE_DATA, SET_ATTITUDE_TARGET_DATA, SET_MODE_DATA, SET_POSITION_TARGET_GLOBAL_INT_DATA,
    SET_POSITION_TARGET_LOCAL_NED_DATA,
};
use mavlink::{Message, MessageData};
use std::net::SocketAddr;

// ---------------------------------------------------------------------------------------------
// Fixtures
// ---------------------------------------------------------------------------------------------

const BOTH: [Personality; 2] = [Personality::Px4, Personality::ArduPilot];
/// The ground station's (system, component).
const GCS: (u8, u8) = (255, 190);
/// What MAVSDK sends for the parameters a command does not use.
const NAN7: [f32; 7] = [f32::NAN; 7];

// PX4 custom modes (main << 16 | sub << 24), as MAVSDK and pymavlink decode them.
const PX4_LOITER: u32 = 50_593_792;
const PX4_TAKEOFF: u32 = 33_816_576;
const PX4_LAND: u32 = 100_925_440;
const PX4_RTL: u32 = 84_148_224;
const PX4_OFFBOARD: u32 = 393_216;
const PX4_POSCTL: u32 = 3 << 16;
// ArduCopter mode numbers.
const AP_GUIDED: u32 = 4;
const AP_LOITER: u32 = 5;
const AP_RTL: u32 = 6;
const AP_LAND: u32 = 9;
const AP_POSHOLD: u32 = 16;

/// MAVSDK's position + yaw type mask (velocities, accelerations and yaw rate ignored).
const POSITION_YAW: u16 = 0x9F8;
/// Every field ignored: neither position nor velocity.
const IGNORE_ALL: u16 = 0x0FFF;

fn route() -> Route {
    Route { link: LinkId::Udp(0), peer: SocketAddr::from(([127, 0, 0, 1], 14550)) }
}

fn other_route() -> Route {
    Route { link: LinkId::Tcp, peer: SocketAddr::from(([10, 0, 0, 2], 40_000)) }
}

fn header() -> MavHeader {
    MavHeader { system_id: 255, component_id: 190, sequence: 7 }
}

/// Standing still at height `z` (paper frame, z up) above the origin.
fn at(z: f64) -> Measurement {
    Measurement { position: V3::new(0.0, 0.0, z), ..Default::default() }
}

/// The PX4 value or the ArduPilot one.
fn pick<T>(personality: Personality, px4: T, ardupilot: T) -> T {
    match personality {
        Personality::Px4 => px4,
        Personality::ArduPilot => ardupilot,
    }
}

/// COMMAND_LONG parameters with param1 and param2 set, the rest 0.
fn p12(p1: f32, p2: f32) -> [f32; 7] {
    [p1, p2, 0.0, 0.0, 0.0, 0.0, 0.0]
}

/// DO_SET_MODE parameters: custom mode flag, then main (PX4) or the mode number (ArduPilot)
/// and sub.
fn mode_params(main: f32, sub: f32) -> [f32; 7] {
    [1.0, main, sub, 0.0, 0.0, 0.0, 0.0]
}

fn long_msg(command: MavCmd, p: [f32; 7], target: (u8, u8)) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: p[0],
        param2: p[1],
        param3: p[2],
        param4: p[3],
        param5: p[4],
        param6: p[5],
        param7: p[6],
        command,
        target_system: target.0,
        target_component: target.1,
        confirmation: 0,
    })
}

fn int_msg(command: MavCmd, frame: MavFrame, p: [f32; 4], x: i32, y: i32, z: f32, target: (u8, u8)) -> MavMessage {
    MavMessage::COMMAND_INT(COMMAND_INT_DATA {
        param1: p[0],
        param2: p[1],
        param3: p[2],
        param4: p[3],
        x,
        y,
        z,
        command,
        target_system: target.0,
        target_component: target.1,
        frame,
        current: 0,
        autocontinue: 0,
    })
}

fn param_set_msg(name: &str, value: f32, param_type: MavParamType) -> MavMessage {
    MavMessage::PARAM_SET(PARAM_SET_DATA {
        param_value: value,
        target_system: 1,
        target_component: 1,
        param_id: name.into(),
        param_type,
    })
}

fn param_read_msg(name: &str, index: i16) -> MavMessage {
    MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
        param_index: index,
        target_system: 1,
        target_component: 1,
        param_id: name.into(),
    })
}

fn list_msg(target: (u8, u8)) -> MavMessage {
    MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA { target_system: target.0, target_component: target.1 })
}

fn set_mode_msg(custom_mode: u32, target_system: u8) -> MavMessage {
    MavMessage::SET_MODE(SET_MODE_DATA {
        custom_mode,
        target_system,
        base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    })
}

fn local_msg(frame: MavFrame, mask: u16, pos: [f32; 3], target: (u8, u8)) -> MavMessage {
    MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
        x: pos[0],
        y: pos[1],
        z: pos[2],
        coordinate_frame: frame,
        type_mask: PositionTargetTypemask::from_bits_retain(mask),
        target_system: target.0,
        target_component: target.1,
        ..Default::default()
    })
}

/// A global position target `north`/`east` metres from home, `alt` above home.
fn global_msg(gs: &GroundStation, frame: MavFrame, north: f64, east: f64, alt: f32, target: (u8, u8)) -> MavMessage {
    let g = gs.plane().to_geodetic(north, east, 0.0);
    MavMessage::SET_POSITION_TARGET_GLOBAL_INT(SET_POSITION_TARGET_GLOBAL_INT_DATA {
        lat_int: g.lat_e7(),
        lon_int: g.lon_e7(),
        alt,
        coordinate_frame: frame,
        type_mask: PositionTargetTypemask::from_bits_retain(POSITION_YAW),
        target_system: target.0,
        target_component: target.1,
        ..Default::default()
    })
}

fn attitude_msg(q: [f32; 4], thrust: f32, mask: AttitudeTargetTypemask, target: (u8, u8)) -> MavMessage {
    MavMessage::SET_ATTITUDE_TARGET(SET_ATTITUDE_TARGET_DATA {
        q,
        thrust,
        type_mask: mask,
        target_system: target.0,
        target_component: target.1,
        ..Default::default()
    })
}

/// A ground station and a pilot.
struct Rig {
    gs: GroundStation,
    pilot: Pilot,
}

impl Rig {
    /// Just started: no state estimate yet.
    fn new(personality: Personality) -> Self {
        Self::at_home(personality, Home::default())
    }

    fn at_home(personality: Personality, home: Home) -> Self {
        let gs = GroundStation::new(personality, home, PathBuf::from("ground-tests.params"));
        Self { gs, pilot: Pilot::new(ParamStore::default(), Plan::default()) }
    }

    /// Disarmed on the ground with a state estimate (t = 0).
    fn on_ground(personality: Personality) -> Self {
        let mut rig = Self::new(personality);
        rig.pilot.step(0, &at(0.0));
        rig
    }

    /// Armed on the ground.
    fn armed(personality: Personality) -> Self {
        let mut rig = Self::on_ground(personality);
        let out = rig.long(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, p12(1.0, 0.0));
        assert_eq!(ack(&out, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM), MavResult::MAV_RESULT_ACCEPTED);
        assert_eq!(rig.pilot.phase(), Phase::Idle);
        rig
    }

    /// Holding at 2.5 m (MIS_TAKEOFF_ALT) after a take-off, at t = 3 s.
    fn flying(personality: Personality) -> Self {
        let mut rig = Self::armed(personality);
        let out = rig.long(MavCmd::MAV_CMD_NAV_TAKEOFF, NAN7);
        assert_eq!(ack(&out, MavCmd::MAV_CMD_NAV_TAKEOFF), MavResult::MAV_RESULT_ACCEPTED);
        rig.climb(2.5);
        assert_eq!(rig.pilot.phase(), Phase::Hold { target: V3::new(0.0, 0.0, 2.5), yaw: 0.0 });
        assert_eq!(rig.pilot.mode(), Mode::Hold);
        rig
    }

    /// Steps the pilot at RATE_LOOP_HZ (1 kHz) from its current time to 3 s later, standing at `z`.
    fn climb(&mut self, z: f64) {
        let t0 = (self.pilot.time() * 1e6).round() as u64;
        for k in 1..=3000u64 {
            self.pilot.step(t0 + k * 1000, &at(z));
        }
    }

    fn send(&mut self, msg: MavMessage) -> Outbox {
        self.send_from(route(), msg)
    }

    fn send_from(&mut self, from: Route, msg: MavMessage) -> Outbox {
        self.next_request();
        self.gs.handle(&mut self.pilot, Incoming::message(from, header(), msg))
    }

    /// Requests come a quarter second apart on the client's clock, within the rate of
    /// refusal texts ([`super::refusals::TEXTS_PER_SECOND`]).
    fn next_request(&mut self) {
        self.gs.clock += std::time::Duration::from_millis(250);
    }

    fn long(&mut self, command: MavCmd, p: [f32; 7]) -> Outbox {
        self.send(long_msg(command, p, (1, 1)))
    }

    fn int(&mut self, command: MavCmd, frame: MavFrame, p: [f32; 4], x: i32, y: i32, z: f32) -> Outbox {
        self.send(int_msg(command, frame, p, x, y, z, (1, 1)))
    }

    fn unknown_command(&mut self, command: u16, target: (u8, u8)) -> Outbox {
        let u = UnknownCommand {
            header: header(),
            command,
            target_system: target.0,
            target_component: target.1,
            item: None,
        };
        let incoming = Incoming { route: route(), header: header(), payload: Payload::UnknownCommand(u) };
        self.next_request();
        self.gs.handle(&mut self.pilot, incoming)
    }

    fn set(&mut self, param: Param, value: f32, param_type: MavParamType) -> Outbox {
        self.send(param_set_msg(param.name(), value, param_type))
    }

    fn value(&self, param: Param) -> f64 {
        self.pilot.params().get(param)
    }

    /// The message ids of the telemetry due at `t_us`.
    fn due(&mut self, t_us: u64) -> Vec<u32> {
        let mut out = Outbox::default();
        self.gs.telemetry_due(&self.pilot, t_us, &mut out);
        assert!(out.frames.iter().all(|o| o.dest == Dest::All), "telemetry is broadcast");
        ids(&out)
    }

    /// (armed, mode, phase): what a retry must leave as the first try left it.
    fn state(&self) -> (bool, Mode, Phase) {
        (self.pilot.armed(), self.pilot.mode(), self.pilot.phase())
    }
}

// ---------------------------------------------------------------------------------------------
// Reading an Outbox
// ---------------------------------------------------------------------------------------------

/// Every message frame with its destination.
fn messages(out: &Outbox) -> Vec<(Dest, &MavMessage)> {
    out.messages().collect()
}

/// The message ids of every message frame, in order.
fn ids(out: &Outbox) -> Vec<u32> {
    messages(out).iter().map(|(_, m)| m.message_id()).collect()
}

/// The COMMAND_ACKs, each checked to go back to the sender.
fn acks(out: &Outbox) -> Vec<COMMAND_ACK_DATA> {
    let mut acks = Vec::new();
    for (dest, m) in messages(out) {
        if let MavMessage::COMMAND_ACK(a) = m {
            assert_eq!(dest, Dest::Reply(route()), "a COMMAND_ACK goes back to the sender");
            acks.push(a.clone());
        }
    }
    acks
}

/// The acks of raw command ids: (command, result, target), each checked to go to the sender.
fn raw_acks(out: &Outbox) -> Vec<(u16, MavResult, (u8, u8))> {
    let mut acks = Vec::new();
    for o in &out.frames {
        if let Frame::UnknownCommandAck { command, result, target } = o.frame {
            assert_eq!(o.dest, Dest::Reply(route()), "a COMMAND_ACK goes back to the sender");
            acks.push((command, result, target));
        }
    }
    acks
}

/// The result of the one COMMAND_ACK in `out`, checked to answer `command`, to the sender,
/// addressed to it.
fn ack(out: &Outbox, command: MavCmd) -> MavResult {
    let acks = acks(out);
    assert_eq!(acks.len(), 1, "expected exactly one COMMAND_ACK: {:?}", out.frames);
    assert!(raw_acks(out).is_empty(), "and no raw ack: {:?}", out.frames);
    let a = &acks[0];
    assert_eq!(a.command, command);
    assert_eq!((a.target_system, a.target_component), GCS, "the ack is addressed to the sender");
    assert_eq!((a.progress, a.result_param2), (0, 0));
    a.result
}

/// The STATUSTEXTs (events broadcast, refusals to the client that asked), as text.
fn texts(out: &Outbox) -> Vec<String> {
    let mut texts = Vec::new();
    for (dest, m) in messages(out) {
        if let MavMessage::STATUSTEXT(s) = m {
            let text = s.text.to_str().expect("UTF-8").to_string();
            if s.severity == MavSeverity::MAV_SEVERITY_WARNING && dest != Dest::All {
                assert_eq!(dest, Dest::Reply(route()), "a refusal goes to the client that asked: {text}");
            }
            texts.push(text);
        }
    }
    texts
}

/// The one STATUSTEXT of `out` (a refusal: severity WARNING); returns the full line of the
/// log, of which the STATUSTEXT is the first 50 bytes.
fn refusal(out: &Outbox) -> String {
    let t = texts(out);
    assert_eq!(t.len(), 1, "expected exactly one STATUSTEXT: {:?}", out.frames);
    assert!(!t[0].is_empty());
    for (_, m) in messages(out) {
        if let MavMessage::STATUSTEXT(s) = m {
            assert_eq!(s.severity, MavSeverity::MAV_SEVERITY_WARNING);
        }
    }
    assert_eq!(out.log.len(), 1, "the refusal is logged: {:?}", out.log);
    assert!(out.log[0].starts_with(&t[0]), "{:?} vs {:?}", out.log[0], t[0]);
    out.log[0].clone()
}

/// The HEARTBEATs (each checked to be broadcast).
fn heartbeats(out: &Outbox) -> Vec<HEARTBEAT_DATA> {
    let mut hb = Vec::new();
    for (dest, m) in messages(out) {
        if let MavMessage::HEARTBEAT(h) = m {
            assert_eq!(dest, Dest::All, "HEARTBEAT is broadcast");
            hb.push(h.clone());
        }
    }
    hb
}

/// The custom_mode of the one HEARTBEAT of `out`.
fn heartbeat_mode(out: &Outbox) -> u32 {
    let hb = heartbeats(out);
    assert_eq!(hb.len(), 1, "expected exactly one HEARTBEAT: {:?}", out.frames);
    hb[0].custom_mode
}

fn param_values(out: &Outbox) -> Vec<(Dest, PARAM_VALUE_DATA)> {
    let mut values = Vec::new();
    for (dest, m) in messages(out) {
        if let MavMessage::PARAM_VALUE(v) = m {
            values.push((dest, v.clone()));
        }
    }
    values
}

/// The one PARAM_VALUE of `out`, checked to go back to the sender.
fn echo(out: &Outbox) -> PARAM_VALUE_DATA {
    let values = param_values(out);
    assert_eq!(values.len(), 1, "expected exactly one PARAM_VALUE: {:?}", out.frames);
    assert_eq!(values[0].0, Dest::Reply(route()));
    values[0].1.clone()
}

/// PARAM_VALUE.param_value of an integer in the personality's encoding: PX4 copies the bits,
/// ArduPilot casts.
fn int_wire(personality: Personality, v: i32) -> f32 {
    pick(personality, f32::from_bits(v as u32), v as f32)
}

/// Checks a PARAM_VALUE: `param` holding `value`, in `personality`'s encoding.
fn assert_value(v: &PARAM_VALUE_DATA, personality: Personality, param: Param, value: f64) {
    let name = v.param_id.to_str().expect("UTF-8");
    assert_eq!(name, param.name());
    assert_eq!(usize::from(v.param_index), param.index(), "{name}");
    assert_eq!(usize::from(v.param_count), DEFINITIONS.len(), "{name}: param_count is constant");
    let (ty, wire) = match param.def().kind {
        ParamType::Real32 => (MavParamType::MAV_PARAM_TYPE_REAL32, value as f32),
        ParamType::Int32 => (MavParamType::MAV_PARAM_TYPE_INT32, int_wire(personality, value as i32)),
    };
    assert_eq!(v.param_type, ty, "{name}");
    assert_eq!(v.param_value.to_bits(), wire.to_bits(), "{name}: {} on the wire, expected {wire}", v.param_value);
}

/// The phase's glide target and speed (DO_REPOSITION).
fn move_of(phase: Phase) -> (V3, f64, f64) {
    match phase {
        Phase::Move { path, yaw, .. } => (path.to, path.speed, yaw),
        other => panic!("expected a move, got {other:?}"),
    }
}

fn near(a: V3, b: V3, tol: f64) -> bool {
    (a - b).norm() < tol
}

// ---------------------------------------------------------------------------------------------
// Parameters
// ---------------------------------------------------------------------------------------------

#[test]
fn param_request_list_sends_every_parameter_once_in_index_order_to_the_sender() {
    for personality in BOTH {
        let mut rig = Rig::new(personality);
        for from in [route(), other_route(), route()] {
            let out = rig.send_from(from, list_msg((1, 1)));
            assert!(out.effects.is_empty() && out.log.is_empty());
            let values = param_values(&out);
            assert_eq!(values.len(), out.frames.len(), "nothing but PARAM_VALUEs");
            assert_eq!(values.len(), DEFINITIONS.len(), "every parameter exactly once");
            for (i, (dest, v)) in values.iter().enumerate() {
                assert_eq!(*dest, Dest::Reply(from), "to the asker only");
                assert_eq!(usize::from(v.param_index), i, "index order");
                let p = Param::ALL[i];
                assert_value(v, personality, p, p.def().default);
            }
            // Spot checks of both encodings, independent of the helper.
            let rate = &values[Param::RATE_LOOP_HZ.index()].1;
            assert_eq!(rate.param_type, MavParamType::MAV_PARAM_TYPE_INT32);
            match personality {
                Personality::Px4 => assert_eq!(rate.param_value.to_bits(), 1000),
                Personality::ArduPilot => assert_eq!(rate.param_value, 1000.0),
            }
            let k1 = &values[Param::AC_K1_P.index()].1;
            assert_eq!((k1.param_type, k1.param_value), (MavParamType::MAV_PARAM_TYPE_REAL32, 25.0));
        }
        // Addressed to every component of every system: answered too.
        assert_eq!(param_values(&rig.send(list_msg((0, 0)))).len(), DEFINITIONS.len());
    }
}

#[test]
fn param_request_read_answers_by_name_and_by_index() {
    for personality in BOTH {
        let mut rig = Rig::new(personality);
        let out = rig.send(param_read_msg("MIS_TAKEOFF_ALT", -1));
        assert_eq!(out.frames.len(), 1);
        assert_value(&echo(&out), personality, Param::MIS_TAKEOFF_ALT, 2.5);

        let out = rig.send(param_read_msg("", Param::RATE_CTRL.index() as i16));
        assert_value(&echo(&out), personality, Param::RATE_CTRL, 1.0);
        // An index ≥ 0 wins over the name.
        let out = rig.send(param_read_msg("AC_K1_P", Param::RATE_LOOP_HZ.index() as i16));
        assert_value(&echo(&out), personality, Param::RATE_LOOP_HZ, 1000.0);
        let last = Param::ALL[DEFINITIONS.len() - 1];
        let out = rig.send(param_read_msg("", (DEFINITIONS.len() - 1) as i16));
        assert_value(&echo(&out), personality, last, last.def().default);
        // The reply follows the route the request came in on.
        let out = rig.send_from(other_route(), param_read_msg("AC_K1_P", -1));
        assert_eq!(param_values(&out)[0].0, Dest::Reply(other_route()));
    }
}

#[test]
fn param_request_read_of_an_unknown_name_or_index_is_refused_with_a_status_text() {
    for personality in BOTH {
        let mut rig = Rig::new(personality);
        let out = rig.send(param_read_msg("NO_SUCH_PARAM", -1));
        assert!(param_values(&out).is_empty());
        assert_eq!(out.frames.len(), 1);
        assert!(refusal(&out).contains("NO_SUCH_PARAM"));

        let n = DEFINITIONS.len();
        for index in [n, n + 7, i16::MAX as usize] {
            let out = rig.send(param_read_msg("AC_K1_P", index as i16));
            assert!(param_values(&out).is_empty(), "index {index}");
            assert_eq!(out.frames.len(), 1);
            assert!(refusal(&out).contains(&index.to_string()));
        }
    }
}

#[test]
fn an_accepted_param_set_echoes_the_new_value_and_changes_the_pilot() {
    for personality in BOTH {
        let mut rig = Rig::new(personality);
        let out = rig.set(Param::AC_K1_P, 30.0, MavParamType::MAV_PARAM_TYPE_REAL32);
        assert!(texts(&out).is_empty() && out.log.is_empty() && out.effects.is_empty());
        assert_eq!(out.frames.len(), 1);
        assert_value(&echo(&out), personality, Param::AC_K1_P, 30.0);
        assert_eq!(rig.value(Param::AC_K1_P), 30.0);
        // Held as the wire holds it (f32), so the read-back equals what was sent.
        let out = rig.set(Param::MIS_TAKEOFF_ALT, 0.1, MavParamType::MAV_PARAM_TYPE_REAL32);
        assert_eq!(echo(&out).param_value, 0.1f32);
        assert_eq!(rig.value(Param::MIS_TAKEOFF_ALT), f64::from(0.1f32));
        let read = rig.send(param_read_msg("MIS_TAKEOFF_ALT", -1));
        assert_eq!(echo(&read).param_value, 0.1f32);
        // The new value is the one the vehicle flies: a take-off with NaN altitude uses it.
        let mut rig = Rig::armed(personality);
        echo(&rig.set(Param::MIS_TAKEOFF_ALT, 4.0, MavParamType::MAV_PARAM_TYPE_REAL32));
        assert_eq!(
            ack(&rig.long(MavCmd::MAV_CMD_NAV_TAKEOFF, NAN7), MavCmd::MAV_CMD_NAV_TAKEOFF),
            MavResult::MAV_RESULT_ACCEPTED
        );
        assert!(matches!(rig.pilot.phase(), Phase::Takeoff { target, .. } if target == V3::new(0.0, 0.0, 4.0)));
    }
}

#[test]
fn refused_param_sets_echo_the_old_value_with_a_status_text() {
    use MavParamType as T;
    for personality in BOTH {
        let int = |v: i32| int_wire(personality, v);
        let mut cases = vec![
            (Param::AC_K1_P, f32::NAN, T::MAV_PARAM_TYPE_REAL32, "not a finite number"),
            (Param::AC_K1_P, f32::INFINITY, T::MAV_PARAM_TYPE_REAL32, "not a finite number"),
            (Param::AC_K1_P, -1.0, T::MAV_PARAM_TYPE_REAL32, "outside"),
            (Param::AC_K1_P, 2.0e5, T::MAV_PARAM_TYPE_REAL32, "outside"),
            (Param::RATE_CTRL, int(7), T::MAV_PARAM_TYPE_INT32, "outside"),
            (Param::RATE_CTRL, 1.5, T::MAV_PARAM_TYPE_REAL32, "not an integer"),
            (Param::AC_K1_P, int(30), T::MAV_PARAM_TYPE_INT32, "wrong type"),
            (Param::AC_K1_P, 30.0, T::MAV_PARAM_TYPE_REAL64, "wrong type"),
            (Param::RATE_CTRL, 2.0, T::MAV_PARAM_TYPE_REAL64, "wrong type"),
        ];
        if personality == Personality::ArduPilot {
            // Cast encoding: a fractional value can arrive INT32-typed.
            cases.push((Param::RATE_CTRL, 1.5, T::MAV_PARAM_TYPE_INT32, "not an integer"));
        }
        for (param, value, ty, why) in cases {
            let mut rig = Rig::new(personality);
            let old = rig.value(param);
            let out = rig.set(param, value, ty);
            let line = refusal(&out);
            assert!(line.contains(why) && line.contains(param.name()), "{param:?} {value} {ty:?}: {line}");
            assert_eq!(out.frames.len(), 2, "STATUSTEXT and PARAM_VALUE: {:?}", out.frames);
            assert_value(&echo(&out), personality, param, old);
            assert_eq!(rig.value(param), old, "{param:?} {value} {ty:?}");
        }
    }
}

#[test]
fn a_param_set_of_an_unknown_name_gets_only_a_status_text() {
    for personality in BOTH {
        let mut rig = Rig::new(personality);
        let before = rig.pilot.params().clone();
        let out = rig.send(param_set_msg("NO_SUCH_PARAM", 1.0, MavParamType::MAV_PARAM_TYPE_REAL32));
        assert!(param_values(&out).is_empty());
        assert_eq!(out.frames.len(), 1);
        assert!(refusal(&out).contains("NO_SUCH_PARAM"));
        assert_eq!(*rig.pilot.params(), before);
    }
}

#[test]
fn the_loop_rate_cannot_change_while_armed_but_can_on_the_ground() {
    let int = MavParamType::MAV_PARAM_TYPE_INT32;
    for personality in BOTH {
        let mut rig = Rig::armed(personality);
        let out = rig.set(Param::RATE_LOOP_HZ, int_wire(personality, 2000), int);
        assert!(refusal(&out).contains("cannot change while armed"));
        assert_value(&echo(&out), personality, Param::RATE_LOOP_HZ, 1000.0);
        assert_eq!(rig.value(Param::RATE_LOOP_HZ), 1000.0);
        // The same value is no change: accepted.
        let out = rig.set(Param::RATE_LOOP_HZ, int_wire(personality, 1000), int);
        assert!(texts(&out).is_empty());
        assert_value(&echo(&out), personality, Param::RATE_LOOP_HZ, 1000.0);
        // Other parameters still change in flight.
        let out = rig.set(Param::AC_K1_P, 30.0, MavParamType::MAV_PARAM_TYPE_REAL32);
        assert!(texts(&out).is_empty());
        assert_eq!(rig.value(Param::AC_K1_P), 30.0);

        let mut rig = Rig::on_ground(personality);
        let out = rig.set(Param::RATE_LOOP_HZ, int_wire(personality, 2000), int);
        assert!(texts(&out).is_empty());
        assert_value(&echo(&out), personality, Param::RATE_LOOP_HZ, 2000.0);
        assert_eq!(rig.value(Param::RATE_LOOP_HZ), 2000.0);
    }
}

#[test]
fn integer_parameters_are_bytewise_for_px4_and_cast_for_ardupilot() {
    let int = MavParamType::MAV_PARAM_TYPE_INT32;
    // PX4: the int32's bits in the float, both ways.
    let mut rig = Rig::new(Personality::Px4);
    let out = rig.set(Param::RATE_CTRL, f32::from_bits(2), int);
    assert!(texts(&out).is_empty());
    let v = echo(&out);
    assert_eq!((v.param_type, v.param_value.to_bits()), (int, 2));
    assert_eq!(rig.value(Param::RATE_CTRL), 2.0);
    // A cast 2.0 read bytewise is 0x4000_0000: out of range, refused, old value echoed.
    let out = rig.set(Param::RATE_CTRL, 2.0, int);
    assert!(refusal(&out).contains("outside"));
    assert_eq!(echo(&out).param_value.to_bits(), 2);
    assert_eq!(rig.value(Param::RATE_CTRL), 2.0);
    // Other integer types decode the same way.
    let out = rig.set(Param::RATE_CTRL, f32::from_bits(3), MavParamType::MAV_PARAM_TYPE_UINT8);
    assert!(texts(&out).is_empty());
    assert_eq!(echo(&out).param_value.to_bits(), 3);

    // ArduPilot: a plain cast, both ways.
    let mut rig = Rig::new(Personality::ArduPilot);
    let out = rig.set(Param::RATE_CTRL, 2.0, int);
    assert!(texts(&out).is_empty());
    let v = echo(&out);
    assert_eq!((v.param_type, v.param_value), (int, 2.0));
    assert_eq!(rig.value(Param::RATE_CTRL), 2.0);
    // Bytewise 2 read as a cast is 2.8e-45: not an integer, refused.
    let out = rig.set(Param::RATE_CTRL, f32::from_bits(2), int);
    assert!(refusal(&out).contains("not an integer"));
    assert_eq!(echo(&out).param_value, 2.0);
    let out = rig.set(Param::RATE_CTRL, 3.0, MavParamType::MAV_PARAM_TYPE_INT16);
    assert!(texts(&out).is_empty());
    assert_eq!(echo(&out).param_value, 3.0);
}

#[test]
fn a_real32_set_into_an_int32_parameter_is_a_cast_in_both_personalities() {
    for personality in BOTH {
        let mut rig = Rig::new(personality);
        let out = rig.set(Param::RATE_CTRL, 3.0, MavParamType::MAV_PARAM_TYPE_REAL32);
        assert!(texts(&out).is_empty(), "{personality:?}: {:?}", out.log);
        // Echoed as the integer it is, in the personality's encoding.
        assert_value(&echo(&out), personality, Param::RATE_CTRL, 3.0);
        assert_eq!(rig.value(Param::RATE_CTRL), 3.0);
        let out = rig.set(Param::POS_LOOP_HZ, 500.0, MavParamType::MAV_PARAM_TYPE_REAL32);
        assert_value(&echo(&out), personality, Param::POS_LOOP_HZ, 500.0);
        assert_eq!(rig.value(Param::POS_LOOP_HZ), 500.0);
    }
}

// ---------------------------------------------------------------------------------------------
// Commands: arming, take-off, landing
// ---------------------------------------------------------------------------------------------

const ARM: MavCmd = MavCmd::MAV_CMD_COMPONENT_ARM_DISARM;
const TAKEOFF: MavCmd = MavCmd::MAV_CMD_NAV_TAKEOFF;

#[test]
fn arming_without_a_state_estimate_is_denied() {
    for personality in BOTH {
        let mut rig = Rig::new(personality);
        for _retry in 0..2 {
            let out = rig.long(ARM, p12(1.0, 0.0));
            assert_eq!(ack(&out, ARM), MavResult::MAV_RESULT_DENIED);
            assert!(refusal(&out).contains("no state estimate"));
            assert!(heartbeats(&out).is_empty());
            assert_eq!(out.frames.len(), 2);
            assert!(!rig.pilot.armed());
        }
        // The force code skips the pre-arm check.
        let out = rig.long(ARM, p12(1.0, commands::FORCE_ARM_DISARM));
        assert_eq!(ack(&out, ARM), MavResult::MAV_RESULT_ACCEPTED);
        assert!(rig.pilot.armed());
    }
}

#[test]
fn arming_with_a_state_is_accepted_and_a_heartbeat_shows_it() {
    for personality in BOTH {
        let mut rig = Rig::on_ground(personality);
        let out = rig.long(ARM, p12(1.0, 0.0));
        assert_eq!(ack(&out, ARM), MavResult::MAV_RESULT_ACCEPTED);
        assert!(texts(&out).is_empty());
        assert_eq!(out.frames.len(), 2, "the ack and a HEARTBEAT: {:?}", out.frames);
        let hb = &heartbeats(&out)[0];
        assert!(hb.base_mode.contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED));
        assert!(hb.base_mode.contains(MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED));
        assert_eq!(hb.system_status, MavState::MAV_STATE_ACTIVE);
        assert_eq!(
            hb.autopilot,
            pick(personality, MavAutopilot::MAV_AUTOPILOT_PX4, MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA)
        );
        assert_eq!(hb.custom_mode, pick(personality, PX4_LOITER, AP_LOITER));
        assert!(rig.pilot.armed());
        assert_eq!(rig.pilot.phase(), Phase::Idle);
        // A retry: the same answer, and no heartbeat since nothing changed.
        let out = rig.long(ARM, p12(1.0, 0.0));
        assert_eq!(ack(&out, ARM), MavResult::MAV_RESULT_ACCEPTED);
        assert_eq!(out.frames.len(), 1);
        assert_eq!(rig.pilot.phase(), Phase::Idle);
    }
}

#[test]
fn disarming_in_the_air_needs_the_force_code() {
    for personality in BOTH {
        let mut rig = Rig::flying(personality);
        let out = rig.long(ARM, p12(0.0, 0.0));
        assert_eq!(ack(&out, ARM), MavResult::MAV_RESULT_DENIED);
        assert!(refusal(&out).contains("in the air"));
        assert!(heartbeats(&out).is_empty());
        assert!(rig.pilot.armed() && rig.pilot.flying());

        let out = rig.long(ARM, p12(0.0, 21196.0));
        assert_eq!(ack(&out, ARM), MavResult::MAV_RESULT_ACCEPTED);
        let hb = &heartbeats(&out)[0];
        assert!(!hb.base_mode.contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED));
        assert_eq!(hb.system_status, MavState::MAV_STATE_STANDBY);
        assert_eq!(rig.pilot.phase(), Phase::Disarmed);

        // On the ground a plain disarm is accepted.
        let mut rig = Rig::armed(personality);
        let out = rig.long(ARM, p12(0.0, 0.0));
        assert_eq!(ack(&out, ARM), MavResult::MAV_RESULT_ACCEPTED);
        assert_eq!(heartbeats(&out).len(), 1);
        assert!(!rig.pilot.armed());
    }
}

#[test]
fn takeoff_is_denied_when_not_armed() {
    for personality in BOTH {
        let mut rig = Rig::on_ground(personality);
        let out = rig.long(TAKEOFF, NAN7);
        assert_eq!(ack(&out, TAKEOFF), MavResult::MAV_RESULT_DENIED);
        assert!(refusal(&out).contains("not armed"));
        assert!(heartbeats(&out).is_empty());
        assert_eq!(rig.pilot.phase(), Phase::Disarmed);
    }
}

#[test]
fn takeoff_with_a_nan_altitude_climbs_to_mis_takeoff_alt_and_retries_are_idempotent() {
    for personality in BOTH {
        let mut rig = Rig::armed(personality);
        let out = rig.long(TAKEOFF, NAN7);
        assert_eq!(ack(&out, TAKEOFF), MavResult::MAV_RESULT_ACCEPTED);
        assert_eq!(heartbeat_mode(&out), pick(personality, PX4_TAKEOFF, AP_GUIDED));
        let climbing = Phase::Takeoff { target: V3::new(0.0, 0.0, 2.5), yaw: 0.0 };
        assert_eq!(rig.pilot.phase(), climbing);
        let out = rig.long(TAKEOFF, NAN7);
        assert_eq!(ack(&out, TAKEOFF), MavResult::MAV_RESULT_ACCEPTED);
        assert!(heartbeats(&out).is_empty());
        assert_eq!(rig.pilot.phase(), climbing);
        // A retry half-way up keeps the target.
        rig.pilot.step(1_000_000, &at(1.0));
        assert_eq!(ack(&rig.long(TAKEOFF, NAN7), TAKEOFF), MavResult::MAV_RESULT_ACCEPTED);
        assert_eq!(rig.pilot.phase(), climbing);
    }
}

#[test]
fn takeoff_altitudes_above_home_are_amsl_and_the_others_relative() {
    let home_alt = Home::default().alt as f32;
    for personality in BOTH {
        for (param7, height) in [(home_alt + 10.0, 10.0), (7.0, 7.0), (home_alt - 1.0, f64::from(home_alt - 1.0))] {
            let mut rig = Rig::armed(personality);
            let out = rig.long(TAKEOFF, [0.0, 0.0, 0.0, f32::NAN, f32::NAN, f32::NAN, param7]);
            assert_eq!(ack(&out, TAKEOFF), MavResult::MAV_RESULT_ACCEPTED, "param7 {param7}");
            let Phase::Takeoff { target, .. } = rig.pilot.phase() else { panic!("{:?}", rig.pilot.phase()) };
            assert!((target.z - height).abs() < 1e-4, "param7 {param7}: target {:?}", target.as_slice());
        }
        // Via COMMAND_INT too (z is param7).
        let mut rig = Rig::armed(personality);
        let out = rig.int(TAKEOFF, MavFrame::MAV_FRAME_GLOBAL_INT, [0.0; 4], 0, 0, home_alt + 10.0);
        assert_eq!(ack(&out, TAKEOFF), MavResult::MAV_RESULT_ACCEPTED);
        assert!(matches!(rig.pilot.phase(), Phase::Takeoff { target, .. } if (target.z - 10.0).abs() < 1e-4));
    }
}

#[test]
fn a_command_int_takeoff_in_a_relative_frame_is_relative_even_above_home_altitude() {
    // A coastal home at 5 m AMSL: a relative take-off to 10 m must climb 10 m, not 5.
    for personality in BOTH {
        let mut rig = Rig::at_home(personality, Home { alt: 5.0, ..Home::default() });
        rig.pilot.step(0, &at(0.0));
        assert_eq!(ack(&rig.long(ARM, p12(1.0, 0.0)), ARM), MavResult::MAV_RESULT_ACCEPTED);
        let out = rig.int(TAKEOFF, MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, [0.0; 4], 0, 0, 10.0);
        assert_eq!(ack(&out, TAKEOFF), MavResult::MAV_RESULT_ACCEPTED);
        let Phase::Takeoff { target, .. } = rig.pilot.phase() else { panic!("{:?}", rig.pilot.phase()) };
        assert!((target.z - 10.0).abs() < 1e-4, "target {:?}", target.as_slice());
    }
}

#[test]
fn land_return_and_loiter_commands_in_the_air() {
    use MavCmd as C;
    for personality in BOTH {
        let mut rig = Rig::flying(personality);
        let out = rig.long(C::MAV_CMD_NAV_LAND, NAN7);
        assert_eq!(ack(&out, C::MAV_CMD_NAV_LAND), MavResult::MAV_RESULT_ACCEPTED);
        assert_eq!(heartbeat_mode(&out), pick(personality, PX4_LAND, AP_LAND));
        assert_eq!(rig.pilot.mode(), Mode::Land);

        let out = rig.long(C::MAV_CMD_NAV_LOITER_UNLIM, NAN7);
        assert_eq!(ack(&out, C::MAV_CMD_NAV_LOITER_UNLIM), MavResult::MAV_RESULT_ACCEPTED);
        assert_eq!(heartbeat_mode(&out), pick(personality, PX4_LOITER, AP_LOITER));
        assert_eq!(rig.pilot.mode(), Mode::Hold);
        // Loiter while loitering: accepted, nothing changes, no heartbeat.
        let out = rig.long(C::MAV_CMD_NAV_LOITER_UNLIM, NAN7);
        assert_eq!(ack(&out, C::MAV_CMD_NAV_LOITER_UNLIM), MavResult::MAV_RESULT_ACCEPTED);
        assert!(heartbeats(&out).is_empty());

        let out = rig.long(C::MAV_CMD_NAV_RETURN_TO_LAUNCH, NAN7);
        assert_eq!(ack(&out, C::MAV_CMD_NAV_RETURN_TO_LAUNCH), MavResult::MAV_RESULT_ACCEPTED);
        assert_eq!(heartbeat_mode(&out), pick(personality, PX4_RTL, AP_RTL));
        assert_eq!(rig.pilot.mode(), Mode::ReturnToLaunch);
        assert!(texts(&out).is_empty());
    }
}

#[test]
fn land_return_and_loiter_commands_on_the_ground() {
    use MavCmd as C;
    for personality in BOTH {
        let mut rig = Rig::armed(personality);
        let out = rig.long(C::MAV_CMD_NAV_LAND, NAN7);
        assert_eq!(ack(&out, C::MAV_CMD_NAV_LAND), MavResult::MAV_RESULT_DENIED);
        assert!(refusal(&out).contains("already on the ground"));
        let out = rig.long(C::MAV_CMD_NAV_RETURN_TO_LAUNCH, NAN7);
        assert_eq!(ack(&out, C::MAV_CMD_NAV_RETURN_TO_LAUNCH), MavResult::MAV_RESULT_DENIED);
        assert!(refusal(&out).contains("take off first"));
        assert_eq!(rig.pilot.phase(), Phase::Idle);

        let mut rig = Rig::on_ground(personality);
        let out = rig.long(C::MAV_CMD_NAV_RETURN_TO_LAUNCH, NAN7);
        assert_eq!(ack(&out, C::MAV_CMD_NAV_RETURN_TO_LAUNCH), MavResult::MAV_RESULT_DENIED);
        assert!(refusal(&out).contains("not armed"));
        // Loiter selects the mode for the next flight.
        let out = rig.long(C::MAV_CMD_NAV_LOITER_UNLIM, NAN7);
        assert_eq!(ack(&out, C::MAV_CMD_NAV_LOITER_UNLIM), MavResult::MAV_RESULT_ACCEPTED);
        assert_eq!(rig.pilot.phase(), Phase::Disarmed);
    }
}

// ---------------------------------------------------------------------------------------------
// Commands: modes
// ---------------------------------------------------------------------------------------------

const SET_MODE: MavCmd = MavCmd::MAV_CMD_DO_SET_MODE;

#[test]
fn do_set_mode_takes_px4_main_and_sub_modes() {
    let mut rig = Rig::flying(Personality::Px4);
    for ((main, sub), mode, custom) in [
        ((4.0, 5.0), Mode::ReturnToLaunch, PX4_RTL),
        ((4.0, 6.0), Mode::Land, PX4_LAND),
        ((4.0, 3.0), Mode::Hold, PX4_LOITER),
    ] {
        let out = rig.long(SET_MODE, mode_params(main, sub));
        assert_eq!(ack(&out, SET_MODE), MavResult::MAV_RESULT_ACCEPTED, "{main}/{sub}");
        assert_eq!(heartbeat_mode(&out), custom);
        assert_eq!(rig.pilot.mode(), mode);
        assert!(texts(&out).is_empty());
    }
    // AUTO.TAKEOFF from the ground climbs to MIS_TAKEOFF_ALT.
    let mut rig = Rig::armed(Personality::Px4);
    let out = rig.long(SET_MODE, mode_params(4.0, 2.0));
    assert_eq!(ack(&out, SET_MODE), MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(heartbeat_mode(&out), PX4_TAKEOFF);
    assert_eq!(rig.pilot.phase(), Phase::Takeoff { target: V3::new(0.0, 0.0, 2.5), yaw: 0.0 });
}

#[test]
fn do_set_mode_takes_ardupilot_mode_numbers() {
    let mut rig = Rig::flying(Personality::ArduPilot);
    for (number, mode, custom) in [
        (AP_RTL, Mode::ReturnToLaunch, AP_RTL),
        (AP_LAND, Mode::Land, AP_LAND),
        (AP_LOITER, Mode::Hold, AP_LOITER),
        (AP_GUIDED, Mode::Guided, AP_GUIDED),
    ] {
        let out = rig.long(SET_MODE, mode_params(number as f32, 0.0));
        assert_eq!(ack(&out, SET_MODE), MavResult::MAV_RESULT_ACCEPTED, "mode {number}");
        assert_eq!(heartbeat_mode(&out), custom);
        assert_eq!(rig.pilot.mode(), mode);
    }
    // GUIDED on the ground is selected for the take-off, which then flies GUIDED.
    let mut rig = Rig::armed(Personality::ArduPilot);
    let out = rig.long(SET_MODE, mode_params(4.0, 0.0));
    assert_eq!(ack(&out, SET_MODE), MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(heartbeat_mode(&out), AP_GUIDED);
    assert_eq!(rig.pilot.phase(), Phase::Idle);
}

#[test]
fn do_set_mode_of_a_mode_not_flown_is_unsupported_and_a_missing_mode_denied() {
    for personality in BOTH {
        let unsupported: &[(f32, f32)] = match personality {
            // MANUAL, ALTCTL, AUTO.FOLLOW_TARGET, ACRO, STABILIZED.
            Personality::Px4 => &[(1.0, 0.0), (2.0, 0.0), (4.0, 8.0), (5.0, 0.0), (7.0, 0.0)],
            // STABILIZE, ACRO, ALT_HOLD, FLIP, CIRCLE.
            Personality::ArduPilot => &[(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (14.0, 0.0), (7.0, 0.0)],
        };
        let mut rig = Rig::flying(personality);
        for &(main, sub) in unsupported {
            let out = rig.long(SET_MODE, mode_params(main, sub));
            assert_eq!(ack(&out, SET_MODE), MavResult::MAV_RESULT_UNSUPPORTED, "{personality:?} {main}/{sub}");
            assert!(refusal(&out).contains("not supported"));
            assert!(heartbeats(&out).is_empty());
            assert_eq!(rig.pilot.mode(), Mode::Hold);
        }
        let out = rig.long(SET_MODE, [1.0, f32::NAN, f32::NAN, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(ack(&out, SET_MODE), MavResult::MAV_RESULT_DENIED);
        assert!(refusal(&out).contains("no mode"));
        assert_eq!(rig.pilot.mode(), Mode::Hold);
    }
}

#[test]
fn an_accepted_position_mode_shows_in_the_heartbeat() {
    for (personality, request, custom) in [
        (Personality::Px4, mode_params(3.0, 0.0), PX4_POSCTL),
        (Personality::ArduPilot, mode_params(AP_POSHOLD as f32, 0.0), AP_POSHOLD),
    ] {
        let mut rig = Rig::flying(personality);
        let out = rig.long(SET_MODE, request);
        assert_eq!(ack(&out, SET_MODE), MavResult::MAV_RESULT_ACCEPTED);
        let MavMessage::HEARTBEAT(hb) = rig.gs.heartbeat(&rig.pilot) else { unreachable!() };
        assert_eq!(hb.custom_mode, custom, "{personality:?}: a client waiting for its mode never sees it");
    }
}

#[test]
fn px4_offboard_needs_a_set_point_first() {
    let mut rig = Rig::flying(Personality::Px4);
    let out = rig.long(SET_MODE, mode_params(6.0, 0.0));
    assert_eq!(ack(&out, SET_MODE), MavResult::MAV_RESULT_DENIED);
    assert!(refusal(&out).contains("no offboard set point"));
    assert_eq!(rig.pilot.mode(), Mode::Hold);
    // MAVSDK's order: a set point, then the switch.
    let out = rig.send(local_msg(MavFrame::MAV_FRAME_LOCAL_NED, POSITION_YAW, [1.0, 2.0, -3.0], (1, 1)));
    assert!(out.is_empty(), "a set point outside offboard is kept silently: {:?}", out.frames);
    let out = rig.long(SET_MODE, mode_params(6.0, 0.0));
    assert_eq!(ack(&out, SET_MODE), MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(heartbeat_mode(&out), PX4_OFFBOARD);
    let Phase::Offboard { setpoint: Some(Setpoint::Position { position, .. }), guided: false, .. } = rig.pilot.phase()
    else {
        panic!("{:?}", rig.pilot.phase())
    };
    assert_eq!(position, Some(V3::new(1.0, -2.0, 3.0)));
}

// ---------------------------------------------------------------------------------------------
// Commands: moves and speed
// ---------------------------------------------------------------------------------------------

const REPOSITION: MavCmd = MavCmd::MAV_CMD_DO_REPOSITION;
const CHANGE_SPEED: MavCmd = MavCmd::MAV_CMD_DO_CHANGE_SPEED;

#[test]
fn reposition_as_command_int_takes_deg_e7_in_relative_and_amsl_frames() {
    let home_alt = Home::default().alt as f32;
    for personality in BOTH {
        for (frame, z, height) in [
            (MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 5.0, 5.0),
            (MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT, 4.0, 4.0),
            (MavFrame::MAV_FRAME_GLOBAL_INT, home_alt + 6.0, 6.0),
        ] {
            let mut rig = Rig::flying(personality);
            let g = rig.gs.plane().to_geodetic(10.0, 20.0, 0.0);
            let out = rig.int(REPOSITION, frame, [2.0, 0.0, 0.0, 1.0], g.lat_e7(), g.lon_e7(), z);
            assert_eq!(ack(&out, REPOSITION), MavResult::MAV_RESULT_ACCEPTED, "{frame:?}");
            assert!(texts(&out).is_empty() && heartbeats(&out).is_empty(), "{:?}", out.frames);
            let (to, speed, yaw) = move_of(rig.pilot.phase());
            // NED (10, 20) is paper (10, −20); NED yaw 1 rad is paper −1.
            assert!(near(to, V3::new(10.0, -20.0, height), 0.05), "{frame:?}: {:?}", to.as_slice());
            assert_eq!((speed, yaw), (2.0, -1.0));
            assert_eq!(rig.pilot.mode(), Mode::Hold);
        }
    }
}

#[test]
fn reposition_as_command_long_takes_degrees_amsl() {
    let home_alt = Home::default().alt as f32;
    for personality in BOTH {
        let mut rig = Rig::flying(personality);
        let g = rig.gs.plane().to_geodetic(30.0, -10.0, 0.0);
        let p = [-1.0, 0.0, 0.0, f32::NAN, g.lat as f32, g.lon as f32, home_alt + 8.0];
        let out = rig.long(REPOSITION, p);
        assert_eq!(ack(&out, REPOSITION), MavResult::MAV_RESULT_ACCEPTED);
        let (to, speed, yaw) = move_of(rig.pilot.phase());
        // Degrees in an f32 are good to about half a metre.
        assert!(near(to, V3::new(30.0, 10.0, 8.0), 0.5), "{:?}", to.as_slice());
        assert_eq!((speed, yaw), (5.0, 0.0), "−1 speed and NaN yaw keep the cruise speed and heading");
        // NaN lat/lon and altitude: stay where the vehicle is.
        let mut rig = Rig::flying(personality);
        let out = rig.long(REPOSITION, NAN7);
        assert_eq!(ack(&out, REPOSITION), MavResult::MAV_RESULT_ACCEPTED);
        assert!(near(move_of(rig.pilot.phase()).0, V3::new(0.0, 0.0, 2.5), 1e-9));
    }
}

#[test]
fn reposition_without_lat_lon_changes_only_the_altitude() {
    for personality in BOTH {
        let mut rig = Rig::flying(personality);
        let out = rig.long(REPOSITION, [f32::NAN, 0.0, 0.0, f32::NAN, f32::NAN, f32::NAN, 488.0 + 6.0]);
        assert_eq!(ack(&out, REPOSITION), MavResult::MAV_RESULT_ACCEPTED);
        let (to, _, _) = move_of(rig.pilot.phase());
        assert!(near(to, V3::new(0.0, 0.0, 6.0), 1e-6), "{:?}", to.as_slice());
    }
}

#[test]
fn reposition_as_command_int_with_unset_x_y_keeps_the_position() {
    for personality in BOTH {
        let mut rig = Rig::flying(personality);
        let frame = MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT;
        let out = rig.int(REPOSITION, frame, [f32::NAN; 4], i32::MAX, i32::MAX, f32::NAN);
        assert_eq!(ack(&out, REPOSITION), MavResult::MAV_RESULT_ACCEPTED);
        let (to, _, _) = move_of(rig.pilot.phase());
        assert!(near(to, V3::new(0.0, 0.0, 2.5), 1e-6), "flies to {:?}", to.as_slice());
    }
}

#[test]
fn reposition_on_the_ground_or_disarmed_is_denied() {
    for personality in BOTH {
        for mut rig in [Rig::armed(personality), Rig::on_ground(personality)] {
            let before = rig.state();
            let g = rig.gs.plane().to_geodetic(10.0, 0.0, 0.0);
            let out =
                rig.int(REPOSITION, MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, [0.0; 4], g.lat_e7(), g.lon_e7(), 5.0);
            assert_eq!(ack(&out, REPOSITION), MavResult::MAV_RESULT_DENIED);
            refusal(&out);
            assert_eq!(rig.state(), before);
        }
    }
}

/// The cruise speed of the next reposition (to 10 m north).
fn cruise_speed(rig: &mut Rig) -> f64 {
    let g = rig.gs.plane().to_geodetic(10.0, 0.0, 0.0);
    let out =
        rig.int(REPOSITION, MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, [f32::NAN; 4], g.lat_e7(), g.lon_e7(), 2.5);
    assert_eq!(ack(&out, REPOSITION), MavResult::MAV_RESULT_ACCEPTED);
    move_of(rig.pilot.phase()).1
}

#[test]
fn change_speed_sets_the_cruise_speed_and_minus_one_or_nan_leave_it() {
    for personality in BOTH {
        let mut rig = Rig::flying(personality);
        for p2 in [-1.0, f32::NAN] {
            let out = rig.long(CHANGE_SPEED, [1.0, p2, -1.0, 0.0, 0.0, 0.0, 0.0]);
            assert_eq!(ack(&out, CHANGE_SPEED), MavResult::MAV_RESULT_ACCEPTED, "speed {p2}");
            assert!(texts(&out).is_empty());
        }
        assert_eq!(cruise_speed(&mut rig), 5.0, "MPC_XY_CRUISE");

        let out = rig.long(CHANGE_SPEED, [1.0, 3.0, -1.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(ack(&out, CHANGE_SPEED), MavResult::MAV_RESULT_ACCEPTED);
        assert_eq!(cruise_speed(&mut rig), 3.0);
        for p2 in [-1.0, f32::NAN] {
            assert_eq!(
                ack(&rig.long(CHANGE_SPEED, [1.0, p2, -1.0, 0.0, 0.0, 0.0, 0.0]), CHANGE_SPEED),
                MavResult::MAV_RESULT_ACCEPTED
            );
        }
        assert_eq!(cruise_speed(&mut rig), 3.0, "−1 and NaN leave the speed");
    }
}

#[test]
fn a_parameter_set_keeps_the_commanded_speed() {
    for personality in BOTH {
        let mut rig = Rig::flying(personality);
        let out = rig.long(CHANGE_SPEED, [1.0, 3.0, -1.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(ack(&out, CHANGE_SPEED), MavResult::MAV_RESULT_ACCEPTED);
        // Tuning an unrelated gain in flight.
        echo(&rig.set(Param::AC_K1_P, 30.0, MavParamType::MAV_PARAM_TYPE_REAL32));
        assert_eq!(cruise_speed(&mut rig), 3.0);
    }
}

// ---------------------------------------------------------------------------------------------
// Commands: messages, storage, the unsupported
// ---------------------------------------------------------------------------------------------

const INTERVAL: MavCmd = MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL;
const REQUEST: MavCmd = MavCmd::MAV_CMD_REQUEST_MESSAGE;
const STORAGE: MavCmd = MavCmd::MAV_CMD_PREFLIGHT_STORAGE;
const ATTITUDE_ID: u32 = 30;

#[test]
fn set_message_interval_changes_the_telemetry_schedule() {
    for personality in BOTH {
        let mut rig = Rig::on_ground(personality);
        let out = rig.long(INTERVAL, p12(ATTITUDE_ID as f32, 200_000.0));
        assert_eq!(ack(&out, INTERVAL), MavResult::MAV_RESULT_ACCEPTED);
        assert_eq!(out.frames.len(), 1);
        assert_eq!(rig.gs.telemetry.interval(ATTITUDE_ID), 200_000);
        assert!(rig.due(0).contains(&ATTITUDE_ID));
        assert!(!rig.due(100_000).contains(&ATTITUDE_ID), "the 50 ms default would send it here");
        assert!(rig.due(200_000).contains(&ATTITUDE_ID));
        // −1 switches it off, 0 restores the default.
        assert_eq!(ack(&rig.long(INTERVAL, p12(ATTITUDE_ID as f32, -1.0)), INTERVAL), MavResult::MAV_RESULT_ACCEPTED);
        assert_eq!(rig.gs.telemetry.interval(ATTITUDE_ID), -1);
        assert!(!rig.due(400_000).contains(&ATTITUDE_ID));
        assert_eq!(ack(&rig.long(INTERVAL, p12(ATTITUDE_ID as f32, 0.0)), INTERVAL), MavResult::MAV_RESULT_ACCEPTED);
        assert_eq!(rig.gs.telemetry.interval(ATTITUDE_ID), 50_000);
        // Via COMMAND_INT too.
        let out = rig.int(INTERVAL, MavFrame::MAV_FRAME_GLOBAL, [ATTITUDE_ID as f32, 1e5, 0.0, 0.0], 0, 0, 0.0);
        assert_eq!(ack(&out, INTERVAL), MavResult::MAV_RESULT_ACCEPTED);
        assert_eq!(rig.gs.telemetry.interval(ATTITUDE_ID), 100_000);
    }
}

#[test]
fn set_message_interval_of_a_message_that_does_not_stream_is_denied() {
    for personality in BOTH {
        let mut rig = Rig::on_ground(personality);
        for id in [AUTOPILOT_VERSION_DATA::ID as f32, 9999.0, f32::NAN] {
            let out = rig.long(INTERVAL, p12(id, 1e5));
            assert_eq!(ack(&out, INTERVAL), MavResult::MAV_RESULT_DENIED, "message {id}");
            assert!(refusal(&out).contains("cannot stream"));
        }
        assert_eq!(rig.gs.telemetry.interval(AUTOPILOT_VERSION_DATA::ID), -1);
    }
}

/// Checks that `out` is the ack of `command` (ACCEPTED) followed by one message, and returns it.
fn ack_then_message(out: &Outbox, command: MavCmd) -> MavMessage {
    assert_eq!(ack(out, command), MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(out.frames.len(), 2, "{:?}", out.frames);
    let all = messages(out);
    assert!(matches!(all[0].1, MavMessage::COMMAND_ACK(_)), "the ack comes first");
    assert!(matches!(all[1].0, Dest::All) || all[1].0 == Dest::Reply(route()), "{:?}", all[1].0);
    all[1].1.clone()
}

#[test]
fn request_message_sends_autopilot_version_after_the_ack_with_the_parameter_encoding() {
    for personality in BOTH {
        let mut rig = Rig::new(personality);
        let requests = [
            (REQUEST, p12(AUTOPILOT_VERSION_DATA::ID as f32, 0.0)),
            (MavCmd::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, p12(1.0, 0.0)),
        ];
        for (command, p) in requests {
            let MavMessage::AUTOPILOT_VERSION(v) = ack_then_message(&rig.long(command, p), command) else {
                panic!("{command:?}: expected AUTOPILOT_VERSION")
            };
            let (mine, other) = match personality {
                Personality::Px4 => (
                    MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE,
                    MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST,
                ),
                Personality::ArduPilot => (
                    MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST,
                    MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE,
                ),
            };
            assert!(v.capabilities.contains(mine), "{personality:?}: {:?}", v.capabilities);
            assert!(!v.capabilities.contains(other), "{personality:?}: {:?}", v.capabilities);
            assert!(v.capabilities.contains(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_COMMAND_INT));
            assert!(v.capabilities.contains(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MAVLINK2));
        }
        // Any stream's message, e.g. HEARTBEAT.
        let hb = ack_then_message(&rig.long(REQUEST, p12(0.0, 0.0)), REQUEST);
        assert_eq!(hb, rig.gs.heartbeat(&rig.pilot));
    }
}

#[test]
fn request_message_sends_a_param_value_by_index() {
    for personality in BOTH {
        let mut rig = Rig::new(personality);
        let id = PARAM_VALUE_DATA::ID as f32;
        for param in [Param::RATE_LOOP_HZ, Param::AC_K1_P, Param::ALL[0]] {
            let out = rig.long(REQUEST, p12(id, param.index() as f32));
            let MavMessage::PARAM_VALUE(v) = ack_then_message(&out, REQUEST) else { panic!("expected PARAM_VALUE") };
            assert_value(&v, personality, param, param.def().default);
        }
        for index in [DEFINITIONS.len() as f32, f32::NAN] {
            let out = rig.long(REQUEST, p12(id, index));
            assert_eq!(ack(&out, REQUEST), MavResult::MAV_RESULT_DENIED, "index {index}");
            assert!(param_values(&out).is_empty());
            assert!(refusal(&out).contains("unavailable"));
        }
    }
}

#[test]
fn request_message_of_a_negative_param_index_is_denied() {
    for personality in BOTH {
        let mut rig = Rig::new(personality);
        let out = rig.long(REQUEST, p12(PARAM_VALUE_DATA::ID as f32, -1.0));
        assert_eq!(ack(&out, REQUEST), MavResult::MAV_RESULT_DENIED);
        assert!(param_values(&out).is_empty());
    }
}

#[test]
fn request_message_of_an_unavailable_message_is_denied() {
    for personality in BOTH {
        // No state yet: ATTITUDE has nothing to say.
        let mut rig = Rig::new(personality);
        for id in [ATTITUDE_ID as f32, 9999.0, f32::NAN] {
            let out = rig.long(REQUEST, p12(id, 0.0));
            assert_eq!(ack(&out, REQUEST), MavResult::MAV_RESULT_DENIED, "message {id}");
            assert!(refusal(&out).contains("unavailable"));
            assert_eq!(out.frames.len(), 2);
        }
        // Once a state has arrived, it is sent.
        rig.pilot.step(0, &at(0.0));
        let m = ack_then_message(&rig.long(REQUEST, p12(ATTITUDE_ID as f32, 0.0)), REQUEST);
        assert_eq!(m.message_id(), ATTITUDE_ID);
    }
}

#[test]
fn preflight_storage_write_is_the_shells_work_and_acknowledged_when_done() {
    for personality in BOTH {
        let mut rig = Rig::on_ground(personality);
        echo(&rig.set(Param::AC_K1_P, 30.0, MavParamType::MAV_PARAM_TYPE_REAL32));
        let out = rig.long(STORAGE, p12(1.0, 0.0));
        assert!(out.frames.is_empty(), "no ack before the file is written: {:?}", out.frames);
        assert_eq!(out.effects.len(), 1);
        let Effect::SaveParams { params, path, ack: pending } = &out.effects[0] else {
            panic!("expected SaveParams: {:?}", out.effects)
        };
        assert_eq!(**params, *rig.pilot.params());
        assert_eq!(params.get(Param::AC_K1_P), 30.0);
        assert_eq!(*path, rig.gs.params_file);
        assert_eq!(*pending, PendingAck { route: route(), command: STORAGE, target: GCS });

        let done = rig.gs.params_saved(Ok(()), *pending);
        assert_eq!(ack(&done, STORAGE), MavResult::MAV_RESULT_ACCEPTED);
        assert_eq!(done.frames.len(), 1);
        let failed = rig.gs.params_saved(Err("disk full".into()), *pending);
        assert_eq!(ack(&failed, STORAGE), MavResult::MAV_RESULT_FAILED);
        assert!(refusal(&failed).contains("disk full"));
    }
}

#[test]
fn preflight_storage_read_applies_the_loaded_values_then_acknowledges() {
    for personality in BOTH {
        let mut rig = Rig::on_ground(personality);
        let out = rig.long(STORAGE, p12(0.0, 0.0));
        assert!(out.frames.is_empty(), "{:?}", out.frames);
        assert_eq!(out.effects.len(), 1);
        let Effect::LoadParams { params, path, ack: pending } = out.effects[0].clone() else {
            panic!("expected LoadParams: {:?}", out.effects)
        };
        assert_eq!(*params, *rig.pilot.params());
        assert_eq!(path, rig.gs.params_file);
        assert_eq!(pending, PendingAck { route: route(), command: STORAGE, target: GCS });
        let mut loaded = ParamStore::default();
        loaded.set(Param::AC_K1_P, 30.0).unwrap();
        loaded.set(Param::RATE_CTRL, 2.0).unwrap();
        let done = rig.gs.params_loaded(&mut rig.pilot, Ok(loaded.clone()), pending);
        assert_eq!(ack(&done, STORAGE), MavResult::MAV_RESULT_ACCEPTED);
        assert!(texts(&done).is_empty());
        assert_eq!(*rig.pilot.params(), loaded);

        let failed = rig.gs.params_loaded(&mut rig.pilot, Err("no such file".into()), pending);
        assert_eq!(ack(&failed, STORAGE), MavResult::MAV_RESULT_FAILED);
        assert!(refusal(&failed).contains("no such file"));
        assert_eq!(*rig.pilot.params(), loaded);
    }
}

#[test]
fn preflight_storage_while_armed_is_temporarily_rejected_and_touches_no_file() {
    for personality in BOTH {
        let mut rig = Rig::armed(personality);
        for p1 in [0.0, 1.0] {
            let out = rig.long(STORAGE, p12(p1, 0.0));
            assert_eq!(ack(&out, STORAGE), MavResult::MAV_RESULT_TEMPORARILY_REJECTED, "param1 {p1}");
            assert!(refusal(&out).contains("armed"));
            assert!(out.effects.is_empty());
        }
    }
}

#[test]
fn a_parameter_load_while_armed_keeps_the_loop_rate_and_says_so() {
    for personality in BOTH {
        // The load was asked for on the ground; the vehicle armed before the file was read.
        let mut rig = Rig::on_ground(personality);
        let out = rig.long(STORAGE, p12(0.0, 0.0));
        let Some(Effect::LoadParams { ack: pending, .. }) = out.effects.first().cloned() else {
            panic!("expected LoadParams: {:?}", out.effects)
        };
        let mut armed = Rig::armed(personality);
        let mut loaded = ParamStore::default();
        loaded.set(Param::RATE_LOOP_HZ, 2000.0).unwrap();
        loaded.set(Param::AC_K1_P, 30.0).unwrap();
        let done = armed.gs.params_loaded(&mut armed.pilot, Ok(loaded), pending);
        assert_eq!(ack(&done, STORAGE), MavResult::MAV_RESULT_ACCEPTED);
        assert!(refusal(&done).contains("1 refused"));
        assert_eq!(armed.value(Param::RATE_LOOP_HZ), 1000.0);
        assert_eq!(armed.value(Param::AC_K1_P), 30.0);
    }
}

#[test]
fn preflight_storage_other_than_read_or_write_is_unsupported() {
    for personality in BOTH {
        let mut rig = Rig::on_ground(personality);
        for p1 in [5.0, 2.0, 3.0] {
            let out = rig.long(STORAGE, p12(p1, 0.0));
            assert_eq!(ack(&out, STORAGE), MavResult::MAV_RESULT_UNSUPPORTED, "param1 {p1}");
            assert!(refusal(&out).contains("param1"));
            assert!(out.effects.is_empty());
        }
        // NaN is "no action": accepted, nothing touched.
        let out = rig.long(STORAGE, p12(f32::NAN, 0.0));
        assert_eq!(ack(&out, STORAGE), MavResult::MAV_RESULT_ACCEPTED);
        assert!(out.effects.is_empty() && texts(&out).is_empty());
    }
}

#[test]
fn implemented_but_unsupported_commands_are_unsupported_with_a_status_text() {
    use MavCmd as C;
    for personality in BOTH {
        let mut rig = Rig::flying(personality);
        let before = rig.state();
        for command in [C::MAV_CMD_DO_FLIGHTTERMINATION, C::MAV_CMD_NAV_WAYPOINT, C::MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN]
        {
            let out = rig.long(command, p12(1.0, 0.0));
            assert_eq!(ack(&out, command), MavResult::MAV_RESULT_UNSUPPORTED, "{command:?}");
            assert!(refusal(&out).contains(&format!("{command:?}")));
            assert_eq!(out.frames.len(), 2);
            assert_eq!(rig.state(), before, "{command:?} changed nothing");
        }
    }
}

#[test]
fn an_unknown_command_id_gets_a_raw_unsupported_ack() {
    for personality in BOTH {
        let mut rig = Rig::on_ground(personality);
        for target in [(1, 1), (0, 0), (1, 0)] {
            let out = rig.unknown_command(60_123, target);
            assert_eq!(raw_acks(&out), vec![(60_123, MavResult::MAV_RESULT_UNSUPPORTED, GCS)]);
            assert!(acks(&out).is_empty());
            assert!(refusal(&out).contains("60123"));
            assert_eq!(out.frames.len(), 2);
        }
        assert!(rig.unknown_command(60_123, (2, 1)).is_empty());
        assert!(rig.unknown_command(60_123, (1, 2)).is_empty());
    }
}

/// One frame of every kind the core handles with a target system and component (PING aside:
/// its target says request or answer), each one that would be answered (or refused with a
/// STATUSTEXT) if it were for us, addressed to (`system`, `component`).
fn addressed(gs: &GroundStation, system: u8, component: u8) -> Vec<MavMessage> {
    let t = (system, component);
    vec![
        list_msg(t),
        MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
            param_index: 0,
            target_system: system,
            target_component: component,
            param_id: "".into(),
        }),
        MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: 30.0,
            target_system: system,
            target_component: component,
            param_id: "AC_K1_P".into(),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        }),
        long_msg(ARM, p12(1.0, 0.0), t),
        int_msg(ARM, MavFrame::MAV_FRAME_GLOBAL, [1.0, 0.0, 0.0, 0.0], 0, 0, 0.0, t),
        long_msg(MavCmd::MAV_CMD_DO_FLIGHTTERMINATION, p12(1.0, 0.0), t),
        local_msg(MavFrame::MAV_FRAME_LOCAL_NED, IGNORE_ALL, [0.0; 3], t),
        global_msg(gs, MavFrame::MAV_FRAME_LOCAL_NED, 0.0, 0.0, 0.0, t),
    ]
}

#[test]
fn frames_for_another_system_or_component_are_ignored() {
    for personality in BOTH {
        let mut rig = Rig::on_ground(personality);
        let before = rig.pilot.params().clone();
        for (system, component) in [(2, 1), (2, 0), (1, 2), (0, 2)] {
            for msg in addressed(&rig.gs, system, component) {
                let name = format!("{msg:?}");
                let out = rig.send(msg);
                assert!(out.is_empty(), "{system}/{component}: {name} answered {:?}", out.frames);
            }
        }
        // Messages without a target component: another system only.
        assert!(rig.send(set_mode_msg(pick(personality, PX4_RTL, AP_RTL), 2)).is_empty());
        let bad = attitude_msg([1.0, 0.0, 0.0, 0.0], 1.5, AttitudeTargetTypemask::empty(), (2, 1));
        assert!(rig.send(bad).is_empty());
        assert!(!rig.pilot.armed());
        assert_eq!(*rig.pilot.params(), before);
        // The same frames for this vehicle, or for everyone, are answered.
        for (system, component) in [(1, 1), (0, 0), (1, 0), (0, 1)] {
            for msg in addressed(&rig.gs, system, component) {
                let name = format!("{msg:?}");
                assert!(!rig.send(msg).is_empty(), "{system}/{component}: {name} unanswered");
            }
        }
    }
}

#[test]
fn an_attitude_target_for_another_component_is_ignored() {
    for personality in BOTH {
        let mut rig = Rig::flying(personality);
        let bad = attitude_msg([1.0, 0.0, 0.0, 0.0], 1.5, AttitudeTargetTypemask::empty(), (1, 2));
        let out = rig.send(bad);
        assert!(out.is_empty(), "{:?}", out.frames);
    }
}

/// Every MAV_CMD the core implements, with the parameters a client sends (PREFLIGHT_STORAGE
/// with a param1 that is acknowledged at once).
fn implemented() -> Vec<(MavCmd, [f32; 7])> {
    use MavCmd as C;
    vec![
        (C::MAV_CMD_COMPONENT_ARM_DISARM, p12(1.0, 0.0)),
        (C::MAV_CMD_NAV_TAKEOFF, [0.0, 0.0, 0.0, f32::NAN, 0.0, 0.0, f32::NAN]),
        (C::MAV_CMD_DO_CHANGE_SPEED, [1.0, 3.0, -1.0, 0.0, 0.0, 0.0, 0.0]),
        (C::MAV_CMD_DO_REPOSITION, [-1.0, 0.0, 0.0, f32::NAN, 0.0, 0.0, f32::NAN]),
        (C::MAV_CMD_DO_SET_MODE, mode_params(4.0, 3.0)),
        (C::MAV_CMD_NAV_LOITER_UNLIM, p12(0.0, 0.0)),
        (C::MAV_CMD_SET_MESSAGE_INTERVAL, p12(ATTITUDE_ID as f32, 1e5)),
        (C::MAV_CMD_REQUEST_MESSAGE, p12(AUTOPILOT_VERSION_DATA::ID as f32, 0.0)),
        (C::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, p12(1.0, 0.0)),
        (C::MAV_CMD_PREFLIGHT_STORAGE, p12(5.0, 0.0)),
        (C::MAV_CMD_DO_FLIGHTTERMINATION, p12(1.0, 0.0)),
        (C::MAV_CMD_NAV_RETURN_TO_LAUNCH, p12(0.0, 0.0)),
        (C::MAV_CMD_NAV_LAND, p12(0.0, 0.0)),
        (C::MAV_CMD_COMPONENT_ARM_DISARM, p12(0.0, 0.0)),
    ]
}

/// The rigs every command is tried in: no state, disarmed, armed on the ground, flying.
fn every_state(personality: Personality) -> [Rig; 4] {
    [Rig::new(personality), Rig::on_ground(personality), Rig::armed(personality), Rig::flying(personality)]
}

#[test]
fn every_command_gets_one_ack_and_command_long_and_command_int_agree() {
    for personality in BOTH {
        for (mut long, mut int) in every_state(personality).into_iter().zip(every_state(personality)) {
            for (command, p) in implemented() {
                let by_long = long.long(command, p);
                // COMMAND_INT carries param5/6 as x/y (0: no position) and param7 as z.
                let by_int = int.int(command, MavFrame::MAV_FRAME_GLOBAL_INT, [p[0], p[1], p[2], p[3]], 0, 0, p[6]);
                let (a, b) = (ack(&by_long, command), ack(&by_int, command));
                assert_eq!(a, b, "{personality:?} {command:?}");
                assert_eq!(long.state(), int.state(), "{personality:?} {command:?}");
            }
        }
    }
}

#[test]
fn command_retries_are_idempotent() {
    for personality in BOTH {
        for (command, p) in implemented() {
            for mut rig in every_state(personality) {
                let first = ack(&rig.long(command, p), command);
                let state = rig.state();
                let again = rig.long(command, p);
                assert_eq!(ack(&again, command), first, "{personality:?} {command:?} in {state:?}");
                assert_eq!(rig.state(), state, "{personality:?} {command:?}");
                assert!(heartbeats(&again).is_empty(), "a retry changes nothing: {command:?}");
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Modes: SET_MODE and the HEARTBEAT
// ---------------------------------------------------------------------------------------------

#[test]
fn px4_does_not_acknowledge_set_mode() {
    let mut rig = Rig::flying(Personality::Px4);
    let out = rig.send(set_mode_msg(PX4_RTL, 1));
    assert!(acks(&out).is_empty() && raw_acks(&out).is_empty());
    assert_eq!(out.frames.len(), 1);
    assert_eq!(heartbeat_mode(&out), PX4_RTL);
    assert_eq!(rig.pilot.mode(), Mode::ReturnToLaunch);
    // A retry: nothing at all.
    assert!(rig.send(set_mode_msg(PX4_RTL, 1)).is_empty());
    // Broadcast to every system: taken too.
    let out = rig.send(set_mode_msg(PX4_LAND, 0));
    assert_eq!(heartbeat_mode(&out), PX4_LAND);
    // A mode we do not fly: only the STATUSTEXT.
    let out = rig.send(set_mode_msg(1 << 16, 1));
    assert!(refusal(&out).contains("not supported"));
    assert_eq!(out.frames.len(), 1);
    assert_eq!(rig.pilot.mode(), Mode::Land);
}

#[test]
fn ardupilot_acknowledges_set_mode_with_its_message_id() {
    let set_mode_id = SET_MODE_DATA::ID as u16;
    assert_eq!(set_mode_id, 11);
    let mut rig = Rig::flying(Personality::ArduPilot);
    let out = rig.send(set_mode_msg(AP_RTL, 1));
    assert_eq!(raw_acks(&out), vec![(set_mode_id, MavResult::MAV_RESULT_ACCEPTED, GCS)]);
    assert!(acks(&out).is_empty());
    assert_eq!(heartbeat_mode(&out), AP_RTL);
    assert_eq!(out.frames.len(), 2);
    let out = rig.send(set_mode_msg(AP_RTL, 1));
    assert_eq!(raw_acks(&out), vec![(set_mode_id, MavResult::MAV_RESULT_ACCEPTED, GCS)]);
    assert_eq!(out.frames.len(), 1);
    // STABILIZE is not flown.
    let out = rig.send(set_mode_msg(0, 1));
    assert_eq!(raw_acks(&out), vec![(set_mode_id, MavResult::MAV_RESULT_UNSUPPORTED, GCS)]);
    assert!(refusal(&out).contains("not supported"));
    assert_eq!(rig.pilot.mode(), Mode::ReturnToLaunch);
    // LAND on the ground does not fit: DENIED.
    let mut rig = Rig::armed(Personality::ArduPilot);
    let out = rig.send(set_mode_msg(AP_LAND, 1));
    assert_eq!(raw_acks(&out), vec![(set_mode_id, MavResult::MAV_RESULT_DENIED, GCS)]);
    refusal(&out);
}

/// HEARTBEAT.custom_mode now.
fn custom_mode(rig: &Rig) -> u32 {
    let MavMessage::HEARTBEAT(hb) = rig.gs.heartbeat(&rig.pilot) else { unreachable!() };
    assert_eq!(hb.autopilot, rig.gs.personality.autopilot());
    hb.custom_mode
}

#[test]
fn px4_heartbeats_show_each_mode_of_a_flight() {
    let mut rig = Rig::on_ground(Personality::Px4);
    assert_eq!(custom_mode(&rig), PX4_LOITER);
    assert_eq!(ack(&rig.long(ARM, p12(1.0, 0.0)), ARM), MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(heartbeat_mode(&rig.long(TAKEOFF, NAN7)), PX4_TAKEOFF);
    assert_eq!(custom_mode(&rig), PX4_TAKEOFF);
    rig.climb(2.5);
    // PX4 goes to AUTO.LOITER at the take-off altitude.
    assert_eq!(custom_mode(&rig), PX4_LOITER);
    assert_eq!(heartbeat_mode(&rig.long(MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH, NAN7)), PX4_RTL);
    assert_eq!(heartbeat_mode(&rig.long(MavCmd::MAV_CMD_NAV_LAND, NAN7)), PX4_LAND);
    assert_eq!(heartbeat_mode(&rig.long(MavCmd::MAV_CMD_NAV_LOITER_UNLIM, NAN7)), PX4_LOITER);
    rig.send(local_msg(MavFrame::MAV_FRAME_LOCAL_NED, POSITION_YAW, [0.0, 0.0, -3.0], (1, 1)));
    assert_eq!(heartbeat_mode(&rig.long(SET_MODE, mode_params(6.0, 0.0))), PX4_OFFBOARD);
    assert_eq!(custom_mode(&rig), PX4_OFFBOARD);
    assert_eq!(rig.pilot.mode(), Mode::Offboard);
}

#[test]
fn ardupilot_heartbeats_show_each_mode_of_a_flight() {
    let mut rig = Rig::on_ground(Personality::ArduPilot);
    assert_eq!(custom_mode(&rig), AP_LOITER);
    // Scripts select GUIDED, arm, take off; the copter stays GUIDED at the top.
    assert_eq!(heartbeat_mode(&rig.long(SET_MODE, mode_params(4.0, 0.0))), AP_GUIDED);
    let out = rig.long(ARM, p12(1.0, 0.0));
    assert_eq!(heartbeat_mode(&out), AP_GUIDED);
    let out = rig.long(TAKEOFF, [0.0, 0.0, 0.0, f32::NAN, 0.0, 0.0, 5.0]);
    assert_eq!(ack(&out, TAKEOFF), MavResult::MAV_RESULT_ACCEPTED);
    assert!(heartbeats(&out).is_empty(), "still GUIDED");
    assert_eq!(custom_mode(&rig), AP_GUIDED);
    rig.climb(5.0);
    assert_eq!(rig.pilot.mode(), Mode::Guided);
    assert_eq!(custom_mode(&rig), AP_GUIDED);
    assert_eq!(heartbeat_mode(&rig.long(SET_MODE, mode_params(5.0, 0.0))), AP_LOITER);
    assert_eq!(heartbeat_mode(&rig.long(MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH, NAN7)), AP_RTL);
    assert_eq!(heartbeat_mode(&rig.long(MavCmd::MAV_CMD_NAV_LAND, NAN7)), AP_LAND);
    assert_eq!(custom_mode(&rig), AP_LAND);
}

// ---------------------------------------------------------------------------------------------
// Set points
// ---------------------------------------------------------------------------------------------

#[test]
fn bad_set_points_are_refused_with_a_status_text() {
    let quat = [1.0, 0.0, 0.0, 0.0];
    let none = AttitudeTargetTypemask::empty();
    for personality in BOTH {
        let mut rig = Rig::flying(personality);
        let before = rig.state();
        let cases = [
            (local_msg(MavFrame::MAV_FRAME_LOCAL_NED, IGNORE_ALL, [0.0; 3], (1, 1)), "neither position nor velocity"),
            (local_msg(MavFrame::MAV_FRAME_LOCAL_NED, POSITION_YAW, [f32::NAN, 0.0, 0.0], (1, 1)), "not finite"),
            (local_msg(MavFrame::MAV_FRAME_GLOBAL, POSITION_YAW, [0.0; 3], (1, 1)), "unsupported frame"),
            (global_msg(&rig.gs, MavFrame::MAV_FRAME_LOCAL_NED, 1.0, 0.0, 3.0, (1, 1)), "unsupported frame"),
            (attitude_msg(quat, 1.5, none, (1, 1)), "bad quaternion or thrust"),
            (attitude_msg(quat, f32::NAN, none, (1, 1)), "bad quaternion or thrust"),
            (attitude_msg([0.0; 4], 0.5, none, (1, 1)), "bad quaternion or thrust"),
            (
                attitude_msg(quat, 0.5, AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE, (1, 1)),
                "without an attitude",
            ),
        ];
        for (msg, why) in cases {
            let name = format!("{msg:?}");
            let out = rig.send(msg);
            assert_eq!(out.frames.len(), 1, "{name}: {:?}", out.frames);
            assert!(refusal(&out).contains(why), "{name}");
            assert_eq!(rig.state(), before, "{name}");
        }
    }
}

#[test]
fn good_set_points_outside_offboard_are_kept_silently() {
    for personality in BOTH {
        let mut rig = Rig::flying(personality);
        let before = rig.state();
        let local = local_msg(MavFrame::MAV_FRAME_LOCAL_NED, POSITION_YAW, [1.0, 0.0, -3.0], (1, 1));
        let attitude = attitude_msg([1.0, 0.0, 0.0, 0.0], 0.5, AttitudeTargetTypemask::empty(), (1, 1));
        for msg in [local, attitude] {
            let out = rig.send(msg);
            assert!(out.is_empty(), "{:?}", out.frames);
            assert_eq!(rig.state(), before);
        }
    }
}

#[test]
fn a_global_set_point_while_holding_enters_guided_for_ardupilot_only() {
    for personality in BOTH {
        let mut rig = Rig::flying(personality);
        let msg = global_msg(&rig.gs, MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 10.0, 20.0, 6.0, (1, 1));
        let out = rig.send(msg);
        match personality {
            Personality::Px4 => {
                assert!(out.is_empty(), "{:?}", out.frames);
                assert_eq!(rig.pilot.mode(), Mode::Hold);
            }
            Personality::ArduPilot => {
                assert_eq!(out.frames.len(), 1, "only the HEARTBEAT: {:?}", out.frames);
                assert_eq!(heartbeat_mode(&out), AP_GUIDED);
                assert_eq!(rig.pilot.mode(), Mode::Guided);
                let Phase::Offboard {
                    setpoint: Some(Setpoint::Position { position: Some(p), .. }), guided: true, ..
                } = rig.pilot.phase()
                else {
                    panic!("{:?}", rig.pilot.phase())
                };
                assert!(near(p, V3::new(10.0, -20.0, 6.0), 0.05), "{:?}", p.as_slice());
                // The next one is flown in GUIDED without another heartbeat.
                let msg = global_msg(&rig.gs, MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0.0, 0.0, 3.0, (1, 1));
                assert!(rig.send(msg).is_empty());
                assert_eq!(rig.pilot.mode(), Mode::Guided);
            }
        }
    }
}

#[test]
fn ardupilot_does_not_enter_guided_on_the_ground_or_for_a_local_set_point() {
    let mut rig = Rig::armed(Personality::ArduPilot);
    let msg = global_msg(&rig.gs, MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 10.0, 0.0, 5.0, (1, 1));
    assert!(rig.send(msg).is_empty());
    assert_eq!((rig.pilot.phase(), rig.pilot.mode()), (Phase::Idle, Mode::Hold));

    let mut rig = Rig::flying(Personality::ArduPilot);
    let out = rig.send(local_msg(MavFrame::MAV_FRAME_LOCAL_NED, POSITION_YAW, [10.0, 0.0, -5.0], (1, 1)));
    assert!(out.is_empty());
    assert_eq!(rig.pilot.mode(), Mode::Hold);
}

// ---------------------------------------------------------------------------------------------
// PING and telemetry
// ---------------------------------------------------------------------------------------------

#[test]
fn a_ping_to_everyone_is_answered_to_the_sender() {
    for personality in BOTH {
        let mut rig = Rig::new(personality);
        let ping = PING_DATA { time_usec: 123_456, seq: 42, target_system: 0, target_component: 0 };
        let out = rig.send_from(other_route(), MavMessage::PING(ping));
        assert_eq!(out.frames.len(), 1);
        let (dest, m) = messages(&out)[0];
        assert_eq!(dest, Dest::Reply(other_route()));
        let expected = PING_DATA { time_usec: 123_456, seq: 42, target_system: GCS.0, target_component: GCS.1 };
        assert_eq!(*m, MavMessage::PING(expected));
        // A PING addressed to a system is an answer to one of its own: not answered again.
        for (system, component) in [(1, 1), (1, 0), (2, 1), (255, 190)] {
            let answer = PING_DATA { time_usec: 1, seq: 1, target_system: system, target_component: component };
            assert!(rig.send(MavMessage::PING(answer)).is_empty(), "{system}/{component}");
        }
    }
}

#[test]
fn telemetry_at_time_zero_broadcasts_every_default_stream_that_has_something_to_say() {
    // Message ids in the order they go out (by id).
    let always = vec![0, 1, 2, 42, 49, 147, 242, 245];
    let with_state = vec![0, 1, 2, 24, 30, 31, 32, 33, 42, 49, 74, 147, 242, 245];
    let flying = vec![0, 1, 2, 24, 30, 31, 32, 33, 42, 49, 74, 147, 242, 245, 250, 251];
    // Every stream that is on by default (the raw sensor streams are off until asked for).
    let on_by_default = crate::link::telemetry::DEFAULT_STREAMS.iter().filter(|(_, interval)| *interval > 0).count();
    assert_eq!(flying.len(), on_by_default);
    for personality in BOTH {
        assert_eq!(Rig::new(personality).due(0), always, "{personality:?}: no state yet");
        assert_eq!(Rig::on_ground(personality).due(0), with_state, "{personality:?}: disarmed");
        let mut rig = Rig::flying(personality);
        assert_eq!(rig.due(0), flying, "{personality:?}: flying");
        // Nothing is due twice at one instant; 50 ms later the attitude streams are.
        assert!(rig.due(0).is_empty());
        assert_eq!(rig.due(50_000), vec![30, 31]);
        // The broadcast HEARTBEAT is the personality's.
        let mut out = Outbox::default();
        rig.gs.telemetry_due(&rig.pilot, 1_000_000, &mut out);
        let hb = heartbeats(&out);
        assert_eq!(hb.len(), 1);
        assert_eq!(hb[0].autopilot, personality.autopilot());
        assert_eq!(hb[0].custom_mode, pick(personality, PX4_LOITER, AP_LOITER));
        assert!(hb[0].base_mode.contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED));
    }
}

mod limits;
mod system_id;

// ---------------------------------------------------------------------------------------------
// Failure injection and the simulator's parameters (relayed to the plant, `plant`)
// ---------------------------------------------------------------------------------------------

/// MAV_CMD_INJECT_FAILURE's parameters: unit, type, instance.
fn failure_params(unit: f32, kind: f32, instance: f32) -> [f32; 7] {
    [unit, kind, instance, 0.0, 0.0, 0.0, 0.0]
}

/// What the bridge sends the plant at the next step.
fn plant_requests(rig: &mut Rig) -> (Vec<MavMessage>, Outbox) {
    let (mut requests, mut out) = (Vec::new(), Outbox::default());
    rig.gs.plant_step(&rig.pilot, vec![], &mut requests, &mut out);
    (requests, out)
}

#[test]
fn inject_failure_is_denied_unless_sys_failure_en_and_then_waits_for_the_plant() {
    const MOTOR: f32 = 101.0;
    const OFF: f32 = 1.0;
    for personality in BOTH {
        let mut rig = Rig::flying(personality);
        let _ = plant_requests(&mut rig);
        let out = rig.long(MavCmd::MAV_CMD_INJECT_FAILURE, failure_params(MOTOR, OFF, 1.0));
        assert_eq!(ack(&out, MavCmd::MAV_CMD_INJECT_FAILURE), MavResult::MAV_RESULT_DENIED);
        assert!(refusal(&out).contains("SYS_FAILURE_EN"));
        assert!(plant_requests(&mut rig).0.is_empty(), "nothing reaches the plant");
        rig.set(Param::SYS_FAILURE_EN, 1.0, MavParamType::MAV_PARAM_TYPE_REAL32);
        let (requests, _) = plant_requests(&mut rig);
        assert!(requests.is_empty(), "SYS_FAILURE_EN is the autopilot's, not the plant's");
        // A unit the dialect does not know, a bad instance: answered at once.
        let out = rig.long(MavCmd::MAV_CMD_INJECT_FAILURE, failure_params(55.0, OFF, 0.0));
        assert_eq!(ack(&out, MavCmd::MAV_CMD_INJECT_FAILURE), MavResult::MAV_RESULT_UNSUPPORTED);
        let out = rig.long(MavCmd::MAV_CMD_INJECT_FAILURE, failure_params(MOTOR, OFF, 1.5));
        assert_eq!(ack(&out, MavCmd::MAV_CMD_INJECT_FAILURE), MavResult::MAV_RESULT_DENIED);
        // A good one: no ack yet, a COMMAND_LONG to the plant's component at the next step.
        let out = rig.long(MavCmd::MAV_CMD_INJECT_FAILURE, failure_params(MOTOR, OFF, f32::NAN));
        assert!(acks(&out).is_empty(), "the ack waits for the plant: {:?}", out.frames);
        let (requests, _) = plant_requests(&mut rig);
        let [MavMessage::COMMAND_LONG(c)] = &requests[..] else { panic!("{requests:?}") };
        assert_eq!((c.command, c.param1, c.param2, c.param3), (MavCmd::MAV_CMD_INJECT_FAILURE, MOTOR, OFF, 0.0));
        assert_eq!((c.target_system, c.target_component), (1, hil::ports::SIM_COMPONENT_ID));
        let answer = crate::link::sim::PlantReply::Ack(COMMAND_ACK_DATA {
            command: MavCmd::MAV_CMD_INJECT_FAILURE,
            result: MavResult::MAV_RESULT_ACCEPTED,
            ..Default::default()
        });
        let (mut requests, mut out) = (Vec::new(), Outbox::default());
        rig.gs.plant_step(&rig.pilot, vec![answer], &mut requests, &mut out);
        assert_eq!(ack(&out, MavCmd::MAV_CMD_INJECT_FAILURE), MavResult::MAV_RESULT_ACCEPTED);
        assert_eq!(texts(&out), vec!["Failure injected: all motors off".to_string()]);
    }
}

#[test]
fn a_sim_parameter_set_in_flight_goes_to_the_plant_and_a_bad_one_keeps_the_old_value() {
    let mut rig = Rig::flying(Personality::Px4);
    let (requests, _) = plant_requests(&mut rig);
    assert_eq!(requests.len(), hil::sim_params::SIM_PARAMS.len(), "all of them at the first step");
    let out = rig.set(Param::SIM_I_SCALE_Y, 1.5, MavParamType::MAV_PARAM_TYPE_REAL32);
    assert_value(&echo(&out), Personality::Px4, Param::SIM_I_SCALE_Y, 1.5);
    let (requests, _) = plant_requests(&mut rig);
    let [MavMessage::PARAM_SET(p)] = &requests[..] else { panic!("{requests:?}") };
    assert_eq!((params::id_of(&p.param_id).as_str(), p.param_value), ("SIM_I_SCALE_Y", 1.5));
    let out = rig.set(Param::SIM_I_SCALE_Y, 9.0, MavParamType::MAV_PARAM_TYPE_REAL32);
    assert_value(&echo(&out), Personality::Px4, Param::SIM_I_SCALE_Y, 1.5);
    assert!(refusal(&out).contains("SIM_I_SCALE_Y"));
    assert!(plant_requests(&mut rig).0.is_empty());
}
