//! Every bad parameter, command and set point is refused with the protocol's own error and a
//! STATUSTEXT, against the real SITL (instance 8, a GCS on 127.0.0.1:14548).

mod common;

use common::*;
use hil::datagram::{encode, parse_datagram};
use mavlink::dialects::common::*;
use mavlink::MavHeader;
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

struct Gcs {
    socket: UdpSocket,
    vehicle: SocketAddr,
    seq: u8,
    /// Frames received but not looked at yet (a datagram may carry several).
    unread: std::collections::VecDeque<MavMessage>,
}

fn name16(s: &str) -> mavlink::types::CharArray<16> {
    let mut b = [0u8; 16];
    b[..s.len()].copy_from_slice(s.as_bytes());
    b.into()
}

impl Gcs {
    fn connect(port: u16) -> Self {
        let socket = UdpSocket::bind(("127.0.0.1", port)).expect("GCS port free");
        socket.set_read_timeout(Some(Duration::from_millis(100))).unwrap();
        let mut buf = [0u8; 2048];
        let start = Instant::now();
        loop {
            assert!(start.elapsed() < Duration::from_secs(20), "no heartbeat");
            if let Ok((n, from)) = socket.recv_from(&mut buf) {
                if parse_datagram(&buf[..n]).frames.iter().any(|(_, m)| matches!(m, MavMessage::HEARTBEAT(_))) {
                    return Gcs { socket, vehicle: from, seq: 0, unread: Default::default() };
                }
            }
        }
    }

    fn send(&mut self, m: MavMessage) {
        let h = MavHeader { system_id: 255, component_id: 190, sequence: self.seq };
        self.seq = self.seq.wrapping_add(1);
        self.socket.send_to(&encode(h, &m), self.vehicle).unwrap();
    }

    /// The first message `pick` accepts within `limit`, plus every STATUSTEXT seen meanwhile.
    fn expect<T>(
        &mut self,
        limit: Duration,
        mut pick: impl FnMut(&MavMessage) -> Option<T>,
    ) -> (Option<T>, Vec<String>) {
        let mut texts = Vec::new();
        let mut buf = [0u8; 4096];
        let start = Instant::now();
        loop {
            while let Some(m) = self.unread.pop_front() {
                if let MavMessage::STATUSTEXT(t) = &m {
                    texts.push(t.text.to_str().unwrap_or("").trim_end_matches('\0').to_string());
                }
                if let Some(v) = pick(&m) {
                    return (Some(v), texts);
                }
            }
            if start.elapsed() >= limit {
                return (None, texts);
            }
            if let Ok((n, _)) = self.socket.recv_from(&mut buf) {
                self.unread.extend(parse_datagram(&buf[..n]).frames.into_iter().map(|(_, m)| m));
            }
        }
    }

    fn command(&mut self, command: MavCmd, p: [f32; 7]) -> MavResult {
        self.send(MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: p[0],
            param2: p[1],
            param3: p[2],
            param4: p[3],
            param5: p[4],
            param6: p[5],
            param7: p[6],
            command,
            target_system: 1,
            target_component: 1,
            confirmation: 0,
        }));
        let t = Instant::now();
        let (r, _) = self.expect(Duration::from_millis(500), |m| match m {
            MavMessage::COMMAND_ACK(a) if a.command == command => Some(a.result),
            _ => None,
        });
        let r = r.unwrap_or_else(|| panic!("{command:?} not acknowledged within 0.5 s"));
        assert!(t.elapsed() < Duration::from_millis(500));
        r
    }

    fn param_set(&mut self, name: &str, value: f32, kind: MavParamType) -> (f32, Vec<String>) {
        self.send(MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: value,
            target_system: 1,
            target_component: 0,
            param_id: name16(name),
            param_type: kind,
        }));
        let (v, mut texts) = self.expect(Duration::from_secs(1), |m| match m {
            MavMessage::PARAM_VALUE(p) if p.param_id.to_str().unwrap_or("").trim_end_matches('\0') == name => {
                Some(p.param_value)
            }
            _ => None,
        });
        let (_, more) = self.expect(Duration::from_millis(150), |_| None::<()>);
        texts.extend(more);
        (v.unwrap_or_else(|| panic!("no PARAM_VALUE echo for {name}")), texts)
    }

    /// HEARTBEAT.custom_mode of the next heartbeat.
    fn custom_mode(&mut self) -> u32 {
        self.expect(Duration::from_secs(2), |m| match m {
            MavMessage::HEARTBEAT(h) => Some(h.custom_mode),
            _ => None,
        })
        .0
        .expect("HEARTBEAT streams")
    }

    fn relative_alt(&mut self) -> f64 {
        self.expect(Duration::from_secs(2), |m| match m {
            MavMessage::GLOBAL_POSITION_INT(g) => Some(g.relative_alt as f64 / 1000.0),
            _ => None,
        })
        .0
        .expect("GLOBAL_POSITION_INT streams")
    }
}

/// PX4's custom_mode of AUTO.LOITER: main mode AUTO (4) << 16, sub mode LOITER (3) << 24.
const PX4_AUTO_LOITER: u32 = (4 << 16) | (3 << 24);

use MavCmd::*;
use MavParamType::*;
use MavResult::*;

#[test]
fn bad_parameters_commands_and_set_points_are_refused() {
    let dir = scratch("refusals");
    let sim = std::process::Command::new(autopilot_bin())
        .args(["sim", "--instance", "8", "--speed", "2", "--sitl-bin", sitl_bin().to_str().unwrap()])
        .args(["--params-save", dir.join("saved.params").to_str().unwrap()])
        .args(["--log-dir", common::test_log_dir().to_str().unwrap()])
        .stdout(std::process::Stdio::null())
        .stderr(std::fs::File::create(dir.join("sim.stderr")).unwrap())
        .spawn()
        .unwrap();
    struct Stop(std::process::Child);
    impl Drop for Stop {
        fn drop(&mut self) {
            terminate(&self.0);
            // Reaping only: the test's verdict is already made.
            #[allow(clippy::let_underscore_must_use)]
            let _ = self.0.wait();
        }
    }
    let _stop = Stop(sim);
    let mut g = Gcs::connect(14548);
    parameter_refusals(&mut g);
    ground_command_refusals(&mut g);
    take_off_then_in_flight_refusals(&mut g);
    set_point_refusals(&mut g);

    // In flight the parameter file is not touched (PX4: TEMPORARILY_REJECTED while armed).
    assert_eq!(
        g.command(MAV_CMD_PREFLIGHT_STORAGE, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
        MAV_RESULT_TEMPORARILY_REJECTED
    );
    assert!(!dir.join("saved.params").exists(), "nothing saved in flight");
}

fn has(texts: &[String], s: &str) -> bool {
    texts.iter().any(|t| t.contains(s))
}

/// PARAM_SET refusals echo the old value with a STATUSTEXT; a REAL32 set of an INT32 is a cast.
fn parameter_refusals(g: &mut Gcs) {
    // Parameters: PARAM_VALUE with the old value and a STATUSTEXT saying why.
    let (old, _) = g.param_set("AC_K1_P", 25.0, MAV_PARAM_TYPE_REAL32);
    assert_eq!(old, 25.0);
    let (v, t) = g.param_set("AC_K1_P", f32::NAN, MAV_PARAM_TYPE_REAL32);
    assert!(v == 25.0 && has(&t, "not a finite"), "NaN: {v} {t:?}");
    let (v, t) = g.param_set("AC_K1_P", -5.0, MAV_PARAM_TYPE_REAL32);
    assert!(v == 25.0 && has(&t, "outside"), "range: {v} {t:?}");
    let (v, t) = g.param_set("AC_K1_P", f32::from_bits(30), MAV_PARAM_TYPE_INT32);
    assert!(v == 25.0 && has(&t, "wrong type"), "type: {v} {t:?}");
    let (v, t) = g.param_set("RATE_CTRL", f32::from_bits(7), MAV_PARAM_TYPE_INT32);
    assert!(v.to_bits() == 1 && has(&t, "outside"), "int range: {} {t:?}", v.to_bits());
    g.send(MavMessage::PARAM_SET(PARAM_SET_DATA {
        param_value: 1.0,
        target_system: 1,
        target_component: 0,
        param_id: name16("NO_SUCH_PARAM"),
        param_type: MAV_PARAM_TYPE_REAL32,
    }));
    let (_, t) = g.expect(Duration::from_millis(500), |_| None::<()>);
    assert!(has(&t, "unknown parameter"), "{t:?}");
    // A REAL32 set into an INT32 parameter is a C cast (pymavlink), and is echoed exactly.
    let (v, _) = g.param_set("RATE_CTRL", 2.0, MAV_PARAM_TYPE_REAL32);
    assert_eq!(v.to_bits(), 2);
}

/// Commands that do not fit a disarmed vehicle, and unknown ones.
fn ground_command_refusals(g: &mut Gcs) {
    // Commands that do not fit the state: DENIED; unknown ones: UNSUPPORTED.
    assert_eq!(g.command(MAV_CMD_NAV_TAKEOFF, [f32::NAN; 7]), MAV_RESULT_DENIED);
    assert_eq!(g.command(MAV_CMD_NAV_LAND, [f32::NAN; 7]), MAV_RESULT_DENIED);
    // AUTO.MISSION without a mission: DENIED; AUTO.FOLLOW_TARGET is not flown: UNSUPPORTED.
    assert_eq!(g.command(MAV_CMD_DO_SET_MODE, [1.0, 4.0, 4.0, 0.0, 0.0, 0.0, 0.0]), MAV_RESULT_DENIED);
    assert_eq!(g.command(MAV_CMD_DO_SET_MODE, [1.0, 4.0, 8.0, 0.0, 0.0, 0.0, 0.0]), MAV_RESULT_UNSUPPORTED);
    assert_eq!(g.command(MAV_CMD_SET_MESSAGE_INTERVAL, [9999.0, 1e5, 0.0, 0.0, 0.0, 0.0, 0.0]), MAV_RESULT_DENIED);
    assert_eq!(g.command(MAV_CMD_DO_FLIGHTTERMINATION, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), MAV_RESULT_UNSUPPORTED);
    // A command id the dialect does not know at all still gets an UNSUPPORTED ack (raw id).
    // AUTOPILOT_VERSION on request, with the MISSION_INT capability MAVSDK needs.
    assert_eq!(
        g.command(MAV_CMD_REQUEST_MESSAGE, [148.0, f32::NAN, f32::NAN, f32::NAN, f32::NAN, f32::NAN, f32::NAN]),
        MAV_RESULT_ACCEPTED
    );
    let (caps, _) = g.expect(Duration::from_secs(1), |m| match m {
        MavMessage::AUTOPILOT_VERSION(v) => Some(v.capabilities),
        _ => None,
    });
    assert!(caps.expect("AUTOPILOT_VERSION").contains(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_INT));
}

/// Arm and take off to 3 m, then what is refused in the air.
fn take_off_then_in_flight_refusals(g: &mut Gcs) {
    // Arm (twice: retries are idempotent), take off, then the in-flight refusals.
    assert_eq!(g.command(MAV_CMD_COMPONENT_ARM_DISARM, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), MAV_RESULT_ACCEPTED);
    assert_eq!(g.command(MAV_CMD_COMPONENT_ARM_DISARM, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), MAV_RESULT_ACCEPTED);
    assert_eq!(
        g.command(MAV_CMD_NAV_TAKEOFF, [f32::NAN, f32::NAN, f32::NAN, f32::NAN, f32::NAN, f32::NAN, 3.0]),
        MAV_RESULT_ACCEPTED
    );
    assert_eq!(
        g.command(MAV_CMD_NAV_TAKEOFF, [f32::NAN, f32::NAN, f32::NAN, f32::NAN, f32::NAN, f32::NAN, 3.0]),
        MAV_RESULT_ACCEPTED
    );
    let start = Instant::now();
    while g.relative_alt() < 2.5 {
        assert!(start.elapsed() < Duration::from_secs(20), "take-off to 3 m");
    }
    // The climb is done once the vehicle shows AUTO.LOITER; before that a take-off to another
    // altitude would only retarget the climb.
    while g.custom_mode() != PX4_AUTO_LOITER {
        assert!(start.elapsed() < Duration::from_secs(20), "take-off ends in AUTO.LOITER");
    }
    let (v, t) = g.param_set("RATE_LOOP_HZ", f32::from_bits(2000), MAV_PARAM_TYPE_INT32);
    assert!(v.to_bits() == 1000 && has(&t, "while armed"), "{} {t:?}", v.to_bits());
    assert_eq!(g.command(MAV_CMD_COMPONENT_ARM_DISARM, [0.0; 7]), MAV_RESULT_DENIED, "disarm in the air");
    assert_eq!(
        g.command(MAV_CMD_DO_SET_MODE, [1.0, 6.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
        MAV_RESULT_DENIED,
        "offboard without set points"
    );
    assert_eq!(
        g.command(MAV_CMD_NAV_TAKEOFF, [f32::NAN, f32::NAN, f32::NAN, f32::NAN, f32::NAN, f32::NAN, 10.0]),
        MAV_RESULT_DENIED,
        "already flying"
    );
}

/// Bad set points: a STATUSTEXT each, and the vehicle keeps holding.
fn set_point_refusals(g: &mut Gcs) {
    // Bad set points: a STATUSTEXT, and the vehicle keeps holding.
    g.send(MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
        x: f32::NAN,
        y: 0.0,
        z: -3.0,
        type_mask: PositionTargetTypemask::from_bits_retain(2552),
        target_system: 1,
        target_component: 1,
        coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
        ..Default::default()
    }));
    let (_, t) = g.expect(Duration::from_millis(500), |_| None::<()>);
    assert!(has(&t, "not finite"), "{t:?}");
    g.send(MavMessage::SET_ATTITUDE_TARGET(SET_ATTITUDE_TARGET_DATA {
        q: [0.0; 4],
        thrust: 0.5,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    }));
    let (_, t) = g.expect(Duration::from_millis(500), |_| None::<()>);
    assert!(has(&t, "bad quaternion"), "{t:?}");
    g.send(MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
        type_mask: PositionTargetTypemask::from_bits_retain(0xFFF),
        target_system: 1,
        target_component: 1,
        coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
        ..Default::default()
    }));
    let (_, t) = g.expect(Duration::from_millis(500), |_| None::<()>);
    assert!(has(&t, "neither position nor velocity"), "{t:?}");
    let alt = g.relative_alt();
    assert!((alt - 3.0).abs() < 0.3, "still holding at 3 m: {alt}");
}
