//! The answers of the services, the requested messages and the streams added with them, driven
//! through the whole core ([`GroundStation::handle`] and [`GroundStation::telemetry_due`]) as a
//! ground station sees them. No socket: frames are built here, the [`Outbox`] is read back.

// PROTOCOL_VERSION and MAV_CMD_REQUEST_PROTOCOL_VERSION are deprecated in the dialect, but
// clients still ask for them.
#![allow(deprecated)]

use crate::control::{Measurement, V3};
use crate::flight::plan::Plan;
use crate::link::ground::outbox::{Dest, Incoming, LinkId, Outbox, Route};
use crate::link::ground::{GroundStation, DEFAULT_UNIX_START_USEC};
use crate::link::personality::Personality;
use crate::params::ParamStore;
use crate::pilot::Pilot;
use hil::geo::Home;
use mavlink::dialects::common::{
    HilSensorUpdatedFlags, MavCmd, MavMessage, MavResult, MavSysStatusSensor, MavSysStatusSensorExtended,
    ALTITUDE_DATA, COMMAND_ACK_DATA, COMMAND_LONG_DATA, COMPONENT_INFORMATION_DATA, COMPONENT_METADATA_DATA,
    FILE_TRANSFER_PROTOCOL_DATA, GPS_GLOBAL_ORIGIN_DATA, HIGHRES_IMU_DATA, HIL_SENSOR_DATA, LOG_ERASE_DATA,
    LOG_REQUEST_DATA_DATA, LOG_REQUEST_END_DATA, LOG_REQUEST_LIST_DATA, PROTOCOL_VERSION_DATA, SCALED_PRESSURE_DATA,
    SYSTEM_TIME_DATA, SYS_STATUS_DATA, TIMESYNC_DATA,
};
use mavlink::{MavHeader, Message, MessageData};
use std::net::SocketAddr;
use std::path::PathBuf;

const BOTH: [Personality; 2] = [Personality::Px4, Personality::ArduPilot];
/// The ground station's (system, component).
const GCS: (u8, u8) = (255, 190);
const REQUEST: MavCmd = MavCmd::MAV_CMD_REQUEST_MESSAGE;
const INTERVAL: MavCmd = MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL;

fn route() -> Route {
    Route { link: LinkId::Udp(0), peer: SocketAddr::from(([127, 0, 0, 1], 14550)) }
}

/// A ground station and a pilot.
struct Rig {
    gs: GroundStation,
    pilot: Pilot,
}

impl Rig {
    /// Just started: no state and no sensor sample yet.
    fn new(personality: Personality) -> Self {
        let gs = GroundStation::new(personality, Home::default(), PathBuf::from("services-tests.params"));
        Self { gs, pilot: Pilot::new(ParamStore::default(), Plan::default()) }
    }

    /// Standing `z` metres above home at simulated time `t_usec`, with a sensor sample.
    fn at(personality: Personality, t_usec: u64, z: f64) -> Self {
        let mut rig = Self::new(personality);
        rig.pilot.step(t_usec, &Measurement { position: V3::new(0.0, 0.0, z), ..Default::default() });
        rig.gs.sensors = Some(sensor_sample(t_usec));
        rig
    }

    fn send(&mut self, msg: MavMessage) -> Outbox {
        let header = MavHeader { system_id: u32::from(GCS.0), component_id: GCS.1, sequence: 3 };
        self.gs.handle(&mut self.pilot, Incoming::message(route(), header, msg))
    }

    fn long(&mut self, command: MavCmd, p1: f32, p2: f32) -> Outbox {
        self.send(MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: p1,
            param2: p2,
            command,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        }))
    }

    /// REQUEST_MESSAGE of `id`: the ack's result and the one message that followed it.
    fn request(&mut self, id: u32) -> (MavResult, Option<MavMessage>) {
        let out = self.long(REQUEST, id as f32, 0.0);
        let ack = ack_of(&out);
        assert_eq!(ack.command, REQUEST);
        let all = messages(&out);
        assert!(matches!(all[0].1, MavMessage::COMMAND_ACK(_)), "the ack comes first: {all:?}");
        assert!(all.len() <= 2, "{all:?}");
        (ack.result, all.get(1).map(|(_, m)| (*m).clone()))
    }

    /// A REQUEST_MESSAGE of `id` that is refused: DENIED, and a STATUSTEXT saying why.
    fn refused(&mut self, id: u32) -> Vec<String> {
        let out = self.long(REQUEST, id as f32, 0.0);
        assert_eq!(out.frames.len(), 2, "the ack and one STATUSTEXT: {:?}", out.frames);
        assert_eq!(ack_of(&out).result, MavResult::MAV_RESULT_DENIED, "message {id}");
        texts(&out)
    }

    /// The messages of the telemetry due at `t_us`.
    fn due(&mut self, t_us: u64) -> Vec<MavMessage> {
        let mut out = Outbox::default();
        self.gs.telemetry_due(&self.pilot, t_us, &mut out);
        messages(&out).into_iter().map(|(_, m)| m.clone()).collect()
    }

    fn due_ids(&mut self, t_us: u64) -> Vec<u32> {
        self.due(t_us).iter().map(Message::message_id).collect()
    }
}

/// A HIL_SENSOR as the plant sends it: at rest, level, 15 °C.
fn sensor_sample(time_usec: u64) -> HIL_SENSOR_DATA {
    HIL_SENSOR_DATA {
        time_usec,
        xacc: 0.01,
        yacc: -0.02,
        zacc: -9.81,
        xgyro: 0.001,
        ygyro: -0.002,
        zgyro: 0.003,
        xmag: 0.21,
        ymag: 0.015,
        zmag: 0.42,
        abs_pressure: 955.1,
        diff_pressure: 0.0,
        pressure_alt: 488.4,
        temperature: 15.0,
        fields_updated: HilSensorUpdatedFlags::from_bits_retain(0x1FFF)
            | HilSensorUpdatedFlags::HIL_SENSOR_UPDATED_RESET,
        id: 0,
    }
}

/// Every message frame with its destination.
fn messages(out: &Outbox) -> Vec<(Dest, &MavMessage)> {
    out.messages().collect()
}

/// The one COMMAND_ACK of `out`, checked to go back to the sender.
fn ack_of(out: &Outbox) -> COMMAND_ACK_DATA {
    let acks: Vec<_> = messages(out)
        .into_iter()
        .filter_map(|(dest, m)| match m {
            MavMessage::COMMAND_ACK(a) => Some((dest, a.clone())),
            _ => None,
        })
        .collect();
    assert_eq!(acks.len(), 1, "{:?}", out.frames);
    assert_eq!(acks[0].0, Dest::Reply(route()), "the ack goes back to the sender");
    assert_eq!((acks[0].1.target_system, acks[0].1.target_component), GCS);
    acks[0].1.clone()
}

/// The STATUSTEXTs of `out`.
fn texts(out: &Outbox) -> Vec<String> {
    messages(out)
        .iter()
        .filter_map(|(_, m)| match m {
            MavMessage::STATUSTEXT(t) => Some(t.text.to_str().unwrap_or_default().trim_end_matches('\0').to_string()),
            _ => None,
        })
        .collect()
}

/// The one message of `out`, checked to go back to the sender.
fn only_reply(out: &Outbox) -> MavMessage {
    let all = messages(out);
    assert_eq!(all.len(), 1, "{all:?}");
    assert_eq!(all[0].0, Dest::Reply(route()), "answers go back to the sender");
    all[0].1.clone()
}

// ---------------------------------------------------------------------------------------------
// PROTOCOL_VERSION
// ---------------------------------------------------------------------------------------------

fn assert_protocol_version(m: &MavMessage) {
    let MavMessage::PROTOCOL_VERSION(v) = m else { panic!("expected PROTOCOL_VERSION, got {m:?}") };
    assert_eq!((v.version, v.min_version, v.max_version), (200, 100, 200));
    assert_eq!((v.spec_version_hash, v.library_version_hash), ([0; 8], [0; 8]));
}

#[test]
fn protocol_version_follows_the_ack_of_request_message_and_of_request_protocol_version() {
    for personality in BOTH {
        let mut rig = Rig::new(personality);
        let (result, m) = rig.request(PROTOCOL_VERSION_DATA::ID);
        assert_eq!(result, MavResult::MAV_RESULT_ACCEPTED);
        assert_protocol_version(&m.expect("PROTOCOL_VERSION after the ack"));
        let out = rig.long(MavCmd::MAV_CMD_REQUEST_PROTOCOL_VERSION, 1.0, 0.0);
        let all = messages(&out);
        assert_eq!(all.len(), 2, "{all:?}");
        assert!(matches!(all[0].1, MavMessage::COMMAND_ACK(_)), "the ack comes first: {all:?}");
        let ack = ack_of(&out);
        assert_eq!(
            (ack.command, ack.result),
            (MavCmd::MAV_CMD_REQUEST_PROTOCOL_VERSION, MavResult::MAV_RESULT_ACCEPTED)
        );
        assert_protocol_version(all[1].1);
    }
}

// ---------------------------------------------------------------------------------------------
// TIMESYNC
// ---------------------------------------------------------------------------------------------

fn timesync(tc1: i64, ts1: i64, target: (u8, u8)) -> MavMessage {
    MavMessage::TIMESYNC(TIMESYNC_DATA { tc1, ts1, target_system: target.0, target_component: target.1 })
}

#[test]
fn a_timesync_request_is_answered_to_the_sender_with_simulated_time_in_ns() {
    for personality in BOTH {
        let mut rig = Rig::at(personality, 12_345_678, 0.0);
        for target in [(0, 0), (1, 1), (1, 0)] {
            let m = only_reply(&rig.send(timesync(0, 1_700_000_000_123_456_789, target)));
            let expected = TIMESYNC_DATA {
                tc1: 12_345_678_000,
                ts1: 1_700_000_000_123_456_789,
                target_system: GCS.0,
                target_component: GCS.1,
            };
            assert_eq!(m, MavMessage::TIMESYNC(expected), "request for {target:?}");
        }
    }
}

#[test]
fn timesync_answers_and_requests_for_others_are_not_answered() {
    for personality in BOTH {
        let mut rig = Rig::at(personality, 1_000_000, 0.0);
        // Somebody's answer (tc1 set), to us or to anyone.
        for target in [(1, 1), (0, 0), (255, 190)] {
            assert!(rig.send(timesync(5_000, 7, target)).is_empty(), "answer for {target:?}");
        }
        // A request for another system or component.
        for target in [(2, 1), (1, 2)] {
            assert!(rig.send(timesync(0, 7, target)).is_empty(), "request for {target:?}");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// SYSTEM_TIME and GPS_GLOBAL_ORIGIN
// ---------------------------------------------------------------------------------------------

fn system_time_of(msgs: &[MavMessage]) -> Option<SYSTEM_TIME_DATA> {
    msgs.iter().find_map(|m| match m {
        MavMessage::SYSTEM_TIME(t) => Some(t.clone()),
        _ => None,
    })
}

#[test]
fn system_time_streams_simulated_time_and_the_unix_time_derived_from_it() {
    for personality in BOTH {
        // Before the shell sets the wall clock: the documented fixed start.
        let mut rig = Rig::at(personality, 2_000_000, 0.0);
        let t = system_time_of(&rig.due(2_000_000)).expect("SYSTEM_TIME streams by default");
        assert_eq!(t, SYSTEM_TIME_DATA { time_unix_usec: DEFAULT_UNIX_START_USEC + 2_000_000, time_boot_ms: 2_000 });
        // With the wall clock at start, the Unix time is that plus simulated time.
        rig.gs.unix_start_usec = 1_750_000_000_000_000;
        rig.pilot.step(3_500_000, &Measurement::default());
        assert!(system_time_of(&rig.due(2_500_000)).is_none(), "1 Hz: not due half a second later");
        let t = system_time_of(&rig.due(3_000_000)).expect("due a second later");
        assert_eq!(t, SYSTEM_TIME_DATA { time_unix_usec: 1_750_000_003_500_000, time_boot_ms: 3_500 });
        // And on request.
        let (result, m) = rig.request(SYSTEM_TIME_DATA::ID);
        assert_eq!(result, MavResult::MAV_RESULT_ACCEPTED);
        assert_eq!(system_time_of(&[m.unwrap()]).unwrap().time_unix_usec, 1_750_000_003_500_000);
    }
}

#[test]
fn gps_global_origin_is_home_on_request_and_every_ten_seconds() {
    for personality in BOTH {
        let home = Home { lat: 47.397_742, lon: 8.545_594, alt: 488.0 };
        let mut rig = Rig::at(personality, 1_000_000, 0.0);
        let (result, m) = rig.request(GPS_GLOBAL_ORIGIN_DATA::ID);
        assert_eq!(result, MavResult::MAV_RESULT_ACCEPTED);
        let expected = GPS_GLOBAL_ORIGIN_DATA {
            latitude: 473_977_420,
            longitude: 85_455_940,
            altitude: 488_000,
            time_usec: 1_000_000,
        };
        assert_eq!(rig.gs.home, home);
        assert_eq!(m, Some(MavMessage::GPS_GLOBAL_ORIGIN(expected)));
        let sent: Vec<u64> = (0..=25u64)
            .map(|s| s * 1_000_000)
            .filter(|&t| rig.due_ids(t).contains(&GPS_GLOBAL_ORIGIN_DATA::ID))
            .collect();
        assert_eq!(sent, vec![0, 10_000_000, 20_000_000]);
    }
}

// ---------------------------------------------------------------------------------------------
// HIGHRES_IMU, SCALED_PRESSURE, ALTITUDE
// ---------------------------------------------------------------------------------------------

const RAW: [u32; 3] = [HIGHRES_IMU_DATA::ID, SCALED_PRESSURE_DATA::ID, ALTITUDE_DATA::ID];

#[test]
fn the_raw_sensor_messages_are_the_plants_last_sample_on_request() {
    for personality in BOTH {
        let mut rig = Rig::at(personality, 4_000_000, 2.5);
        let (result, m) = rig.request(HIGHRES_IMU_DATA::ID);
        assert_eq!(result, MavResult::MAV_RESULT_ACCEPTED);
        let Some(MavMessage::HIGHRES_IMU(imu)) = m else { panic!("expected HIGHRES_IMU, got {m:?}") };
        let s = sensor_sample(4_000_000);
        assert_eq!(imu.time_usec, 4_000_000);
        assert_eq!([imu.xacc, imu.yacc, imu.zacc], [s.xacc, s.yacc, s.zacc]);
        assert_eq!([imu.xgyro, imu.ygyro, imu.zgyro], [s.xgyro, s.ygyro, s.zgyro]);
        assert_eq!([imu.xmag, imu.ymag, imu.zmag], [s.xmag, s.ymag, s.zmag]);
        assert_eq!([imu.abs_pressure, imu.diff_pressure, imu.pressure_alt, imu.temperature], [955.1, 0.0, 488.4, 15.0]);
        assert_eq!(imu.fields_updated.bits(), 0x1FFF, "every field, without HIL_SENSOR's reset bit");
        assert_eq!(imu.id, 0);

        let (result, m) = rig.request(SCALED_PRESSURE_DATA::ID);
        assert_eq!(result, MavResult::MAV_RESULT_ACCEPTED);
        let expected = SCALED_PRESSURE_DATA {
            time_boot_ms: 4_000,
            press_abs: 955.1,
            press_diff: 0.0,
            temperature: 1_500,
            temperature_press_diff: 0,
        };
        assert_eq!(m, Some(MavMessage::SCALED_PRESSURE(expected)));

        let (result, m) = rig.request(ALTITUDE_DATA::ID);
        assert_eq!(result, MavResult::MAV_RESULT_ACCEPTED);
        let Some(MavMessage::ALTITUDE(a)) = m else { panic!("expected ALTITUDE, got {m:?}") };
        assert_eq!(a.time_usec, 4_000_000);
        assert_eq!((a.altitude_monotonic, a.altitude_amsl), (488.4, 490.5));
        assert_eq!((a.altitude_local, a.altitude_relative), (2.5, 2.5));
        assert!(a.altitude_terrain.is_nan() && a.bottom_clearance.is_nan(), "unknown: {a:?}");
    }
}

#[test]
fn the_raw_sensor_messages_are_refused_before_the_plant_sent_a_sample() {
    for personality in BOTH {
        let mut rig = Rig::new(personality);
        for id in RAW {
            assert_eq!(rig.refused(id), vec![format!("REQUEST_MESSAGE: message {id} unavailable")]);
        }
    }
}

#[test]
fn the_raw_sensor_streams_are_off_by_default_and_run_at_the_asked_rate() {
    for personality in BOTH {
        let mut rig = Rig::at(personality, 0, 1.0);
        assert!((0..100u64).all(|ms| !rig.due_ids(ms * 1000).iter().any(|id| RAW.contains(id))));
        // HIGHRES_IMU at 50 Hz, ALTITUDE at 4 Hz, SCALED_PRESSURE at 10 Hz of simulated time.
        for (id, interval) in
            [(HIGHRES_IMU_DATA::ID, 20_000.0), (ALTITUDE_DATA::ID, 250_000.0), (SCALED_PRESSURE_DATA::ID, 1e5)]
        {
            let out = rig.long(INTERVAL, id as f32, interval);
            assert_eq!(out.frames.len(), 1, "{:?}", out.frames);
            assert_eq!(ack_of(&out).result, MavResult::MAV_RESULT_ACCEPTED, "message {id}");
        }
        let mut counts = [0usize; 3];
        for ms in 1_000..2_000u64 {
            let ids = rig.due_ids(ms * 1000);
            for (count, id) in counts.iter_mut().zip(RAW) {
                *count += ids.iter().filter(|&&i| i == id).count();
            }
        }
        assert_eq!(counts, [50, 10, 4], "one second of HIGHRES_IMU, SCALED_PRESSURE, ALTITUDE");
        // 0 restores the default: off.
        let out = rig.long(INTERVAL, HIGHRES_IMU_DATA::ID as f32, 0.0);
        assert_eq!(ack_of(&out).result, MavResult::MAV_RESULT_ACCEPTED);
        assert!((2_000..2_100u64).all(|ms| !rig.due_ids(ms * 1000).contains(&HIGHRES_IMU_DATA::ID)));
    }
}

// ---------------------------------------------------------------------------------------------
// Component metadata: refused
// ---------------------------------------------------------------------------------------------

#[test]
fn component_information_and_metadata_are_denied_with_a_status_text() {
    for personality in BOTH {
        let mut rig = Rig::at(personality, 0, 0.0);
        for id in [COMPONENT_INFORMATION_DATA::ID, COMPONENT_METADATA_DATA::ID] {
            assert_eq!(rig.refused(id), vec![format!("REQUEST_MESSAGE: message {id} unavailable")]);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// SYS_STATUS
// ---------------------------------------------------------------------------------------------

fn sys_status(rig: &mut Rig) -> SYS_STATUS_DATA {
    let (result, m) = rig.request(SYS_STATUS_DATA::ID);
    assert_eq!(result, MavResult::MAV_RESULT_ACCEPTED);
    let Some(MavMessage::SYS_STATUS(s)) = m else { panic!("expected SYS_STATUS, got {m:?}") };
    s
}

#[test]
fn sys_status_reports_only_what_exists_and_health_once_the_data_arrives() {
    use MavSysStatusSensor as S;
    // Bit values of MAV_SYS_STATUS_SENSOR: gyro 1, accel 2, mag 4, absolute pressure 8, GPS 32,
    // rate control 0x400, attitude 0x800, xy position 0x4000, motor outputs 0x8000, AHRS
    // 0x200000, battery 0x2000000, pre-arm check 0x10000000.
    let expected: u32 =
        0x1 | 0x2 | 0x4 | 0x8 | 0x20 | 0x400 | 0x800 | 0x4000 | 0x8000 | 0x20_0000 | 0x200_0000 | 0x1000_0000;
    for personality in BOTH {
        let mut rig = Rig::new(personality);
        let s = sys_status(&mut rig);
        assert_eq!(s.onboard_control_sensors_present.bits(), expected, "{:?}", s.onboard_control_sensors_present);
        assert_eq!(s.onboard_control_sensors_enabled, s.onboard_control_sensors_present);
        // Bit 1 is the gyro; the recovery system is bit 1 of the extended bitmap, which is empty.
        assert_eq!(S::MAV_SYS_STATUS_SENSOR_3D_GYRO.bits(), 1);
        assert_eq!(MavSysStatusSensorExtended::MAV_SYS_STATUS_RECOVERY_SYSTEM.bits(), 1);
        assert!(s.onboard_control_sensors_present_extended.is_empty());
        assert!(s.onboard_control_sensors_enabled_extended.is_empty());
        assert!(s.onboard_control_sensors_health_extended.is_empty());
        // Nothing measured yet: the sensors, GPS, AHRS and the pre-arm check are not healthy.
        let unhealthy = S::MAV_SYS_STATUS_SENSOR_3D_GYRO
            | S::MAV_SYS_STATUS_SENSOR_3D_ACCEL
            | S::MAV_SYS_STATUS_SENSOR_3D_MAG
            | S::MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
            | S::MAV_SYS_STATUS_SENSOR_GPS
            | S::MAV_SYS_STATUS_AHRS
            | S::MAV_SYS_STATUS_PREARM_CHECK;
        assert_eq!(s.onboard_control_sensors_health, s.onboard_control_sensors_present - unhealthy);
        // With a sensor sample and a state, everything is.
        let mut rig = Rig::at(personality, 0, 0.0);
        let s = sys_status(&mut rig);
        assert_eq!(s.onboard_control_sensors_health, s.onboard_control_sensors_present);
    }
}

// ---------------------------------------------------------------------------------------------
// FTP
// ---------------------------------------------------------------------------------------------

fn ftp(seq: u16, opcode: u8, path: &str, target: (u8, u8)) -> MavMessage {
    let mut payload = [0u8; 251];
    payload[..2].copy_from_slice(&seq.to_le_bytes());
    payload[3] = opcode;
    payload[4] = path.len() as u8;
    payload[12..12 + path.len()].copy_from_slice(path.as_bytes());
    MavMessage::FILE_TRANSFER_PROTOCOL(FILE_TRANSFER_PROTOCOL_DATA {
        target_network: 0,
        target_system: target.0,
        target_component: target.1,
        payload,
    })
}

#[test]
fn every_ftp_request_is_answered_at_once_to_the_sender() {
    use super::ftp::{ACK, FILE_NOT_FOUND, NAK};
    /// MAV_FTP_OPCODE_OPENFILERO, _LISTDIRECTORY and _RESETSESSION.
    const OPEN_FILE_RO: u8 = 4;
    const LIST_DIRECTORY: u8 = 3;
    const RESET_SESSIONS: u8 = 2;
    for personality in BOTH {
        let mut rig = Rig::at(personality, 0, 0.0);
        for (opcode, path, answer, size, error) in [
            (OPEN_FILE_RO, "@PARAM/param.pck?withdefaults=1", NAK, 1, FILE_NOT_FOUND),
            (LIST_DIRECTORY, "/", NAK, 1, FILE_NOT_FOUND),
            (RESET_SESSIONS, "", ACK, 0, 0),
        ] {
            for target in [(1, 1), (0, 0), (1, 0)] {
                let m = only_reply(&rig.send(ftp(9, opcode, path, target)));
                let MavMessage::FILE_TRANSFER_PROTOCOL(f) = m else {
                    panic!("expected FILE_TRANSFER_PROTOCOL, got {m:?}")
                };
                assert_eq!((f.target_network, f.target_system, f.target_component), (0, GCS.0, GCS.1));
                assert_eq!(&f.payload[..6], &[10, 0, 0, answer, size, opcode], "opcode {opcode}");
                assert_eq!(f.payload[12], error, "opcode {opcode}");
            }
        }
        // For another system or component: not ours to answer.
        for target in [(2, 1), (1, 2)] {
            assert!(rig.send(ftp(9, OPEN_FILE_RO, "/x", target)).is_empty(), "{target:?}");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Logs
// ---------------------------------------------------------------------------------------------

#[test]
fn log_requests_go_to_the_shell_with_the_route_to_answer() {
    use crate::link::ground::outbox::Effect;
    use crate::link::ground::services::logs::{LogOp, LogRequest, ERASE_ARMED};
    for personality in BOTH {
        let mut rig = Rig::at(personality, 0, 0.0);
        let effect_of = |rig: &mut Rig, msg: MavMessage| {
            let out = rig.send(msg);
            assert!(out.frames.is_empty(), "the shell answers, not the core: {:?}", out.frames);
            match &out.effects[..] {
                [Effect::Logs(LogRequest { route: r, op })] if *r == route() => *op,
                other => panic!("expected one log request: {other:?}"),
            }
        };
        let list = LOG_REQUEST_LIST_DATA { start: 2, end: 0xFFFF, target_system: 1, target_component: 1 };
        assert_eq!(effect_of(&mut rig, MavMessage::LOG_REQUEST_LIST(list)), LogOp::List { start: 2, end: 0xFFFF });
        let data = LOG_REQUEST_DATA_DATA { ofs: 1024, count: u32::MAX, id: 3, target_system: 0, target_component: 0 };
        assert_eq!(
            effect_of(&mut rig, MavMessage::LOG_REQUEST_DATA(data)),
            LogOp::Data { id: 3, ofs: 1024, count: u32::MAX }
        );
        let end = LOG_REQUEST_END_DATA { target_system: 1, target_component: 1 };
        assert_eq!(effect_of(&mut rig, MavMessage::LOG_REQUEST_END(end)), LogOp::End);
        let erase = LOG_ERASE_DATA { target_system: 1, target_component: 1 };
        assert_eq!(effect_of(&mut rig, MavMessage::LOG_ERASE(erase.clone())), LogOp::Erase);
        // Requests for another system are not ours to answer.
        let other = LOG_REQUEST_LIST_DATA { start: 0, end: 0xFFFF, target_system: 2, target_component: 1 };
        assert!(rig.send(MavMessage::LOG_REQUEST_LIST(other)).is_empty());
        let other = LOG_ERASE_DATA { target_system: 1, target_component: 7 };
        assert!(rig.send(MavMessage::LOG_ERASE(other)).is_empty());
        // Armed: the erase is refused with a STATUSTEXT (the protocol has no ack).
        rig.pilot.apply(&crate::flight::Action::Arm).unwrap();
        let out = rig.send(MavMessage::LOG_ERASE(erase));
        assert!(out.effects.is_empty(), "{:?}", out.effects);
        assert_eq!(texts(&out), [ERASE_ARMED]);
    }
}

#[test]
fn under_sysid_enforce_a_foreign_station_may_list_and_download_but_not_erase() {
    use crate::link::ground::outbox::Effect;
    use crate::params::Param;
    let mut rig = Rig::at(Personality::Px4, 0, 0.0);
    rig.pilot.set_param(Param::SYSID_ENFORCE, 1.0).unwrap();
    rig.pilot.set_param(Param::SYSID_MYGCS, 200.0).unwrap();
    let erase = rig.send(MavMessage::LOG_ERASE(LOG_ERASE_DATA { target_system: 1, target_component: 1 }));
    assert!(erase.effects.is_empty(), "{:?}", erase.effects);
    assert!(texts(&erase)[0].contains("SYSID_ENFORCE"), "{:?}", texts(&erase));
    let list = LOG_REQUEST_LIST_DATA { start: 0, end: 0xFFFF, target_system: 1, target_component: 1 };
    assert!(matches!(&rig.send(MavMessage::LOG_REQUEST_LIST(list)).effects[..], [Effect::Logs(_)]));
}
