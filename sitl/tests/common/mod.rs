//! A fake autopilot for the lockstep tests: a UDP client on 127.0.0.1 that sends HEARTBEAT and
//! HIL_ACTUATOR_CONTROLS and collects the plant's messages step by step.
#![allow(dead_code)]

use mavlink::dialects::common::*;
use mavlink::{MavHeader, MavlinkReader};
use std::net::{SocketAddr, UdpSocket};
use std::time::Duration;

pub const ARMED: u8 = 128;
pub const LOCKSTEP: u64 = 1;
pub const WRENCH: u64 = 2;

/// Everything the plant sent for one step.
#[derive(Clone, Debug)]
pub struct Step {
    pub datagrams: Vec<Vec<u8>>,
    pub gps: Option<HIL_GPS_DATA>,
    pub state: Option<HIL_STATE_QUATERNION_DATA>,
    pub odometry: Option<ODOMETRY_DATA>,
    pub battery: Option<BATTERY_STATUS_DATA>,
    pub sensor: HIL_SENSOR_DATA,
    /// The truth report (DEBUG_FLOAT_ARRAY SIM_TRUTH).
    pub truth: Option<DEBUG_FLOAT_ARRAY_DATA>,
    /// Answers to the autopilot's requests (COMMAND_ACK, PARAM_VALUE).
    pub replies: Vec<MavMessage>,
    /// Message ids in arrival order.
    pub order: Vec<u32>,
}

impl Step {
    pub fn time_usec(&self) -> u64 {
        self.sensor.time_usec
    }
}

pub struct FakeAutopilot {
    pub sock: UdpSocket,
    pub server: SocketAddr,
    seq: u8,
}

fn header(seq: u8) -> MavHeader {
    MavHeader { system_id: 1, component_id: 1, sequence: seq }
}

/// Parses one datagram independently of the code under test (its first frame).
pub fn parse(datagram: &[u8]) -> Option<MavMessage> {
    parse_all(datagram).into_iter().next()
}

/// Every frame of one datagram (the plant packs a step's frames into one by default).
pub fn parse_all(datagram: &[u8]) -> Vec<MavMessage> {
    let mut r = MavlinkReader::new(datagram);
    let mut out = Vec::new();
    while let Ok((_, m)) = r.read_any_message::<MavMessage>() {
        out.push(m);
    }
    out
}

impl FakeAutopilot {
    pub fn new(server: SocketAddr) -> Self {
        let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
        sock.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
        Self { sock, server, seq: 0 }
    }

    pub fn encode(&mut self, msg: &MavMessage, v1: bool) -> Vec<u8> {
        let mut b = Vec::new();
        let h = header(self.seq);
        self.seq = self.seq.wrapping_add(1);
        if v1 {
            mavlink::write_v1_msg(&mut b, h, msg).unwrap();
        } else {
            mavlink::write_v2_msg(&mut b, h, msg).unwrap();
        }
        b
    }

    pub fn send_raw(&self, bytes: &[u8]) {
        self.sock.send_to(bytes, self.server).unwrap();
    }

    pub fn send(&mut self, msg: &MavMessage, v1: bool) {
        let b = self.encode(msg, v1);
        self.send_raw(&b);
    }

    pub fn heartbeat(&mut self, v1: bool) {
        let hb = HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_GENERIC,
            base_mode: MavModeFlag::empty(),
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        };
        self.send(&MavMessage::HEARTBEAT(hb), v1);
    }

    pub fn controls(time_usec: u64, flags: u64, mode: u8, c: [f32; 4]) -> MavMessage {
        let mut controls = [0.0; 16];
        controls[..4].copy_from_slice(&c);
        MavMessage::HIL_ACTUATOR_CONTROLS(HIL_ACTUATOR_CONTROLS_DATA {
            time_usec,
            flags: HilActuatorControlsFlags::from_bits_retain(flags),
            controls,
            mode: MavModeFlag::from_bits_retain(mode),
        })
    }

    /// Answers step `time_usec` with armed motor commands `c`.
    pub fn answer_motors(&mut self, time_usec: u64, c: [f32; 4], v1: bool) {
        self.send(&Self::controls(time_usec, LOCKSTEP, ARMED, c), v1);
    }

    /// Answers step `time_usec` with armed motor commands `c` and `requests` in the same
    /// datagram, as the autopilot sends its requests to the plant.
    pub fn answer_with(&mut self, time_usec: u64, c: [f32; 4], requests: &[MavMessage]) {
        let mut b = self.encode(&Self::controls(time_usec, LOCKSTEP, ARMED, c), false);
        for r in requests {
            b.extend(self.encode(r, false));
        }
        self.send_raw(&b);
    }

    /// Answers step `time_usec` in wrench mode: thrust (N), FRD torque (N·m).
    pub fn answer_wrench(&mut self, time_usec: u64, thrust: f32, torque_frd: [f32; 3]) {
        let m =
            Self::controls(time_usec, LOCKSTEP | WRENCH, ARMED, [thrust, torque_frd[0], torque_frd[1], torque_frd[2]]);
        self.send(&m, false);
    }

    /// Reads datagrams until a HIL_SENSOR arrives; `None` on a read timeout.
    pub fn try_recv_step(&self) -> Option<Step> {
        let mut buf = [0u8; 2048];
        let (mut datagrams, mut order) = (Vec::new(), Vec::new());
        let (mut gps, mut state, mut odometry, mut battery) = (None, None, None, None);
        let (mut truth, mut replies) = (None, Vec::new());
        loop {
            let (n, _) = self.sock.recv_from(&mut buf).ok()?;
            datagrams.push(buf[..n].to_vec());
            let msgs = parse_all(&buf[..n]);
            assert!(!msgs.is_empty(), "the plant sends valid frames only");
            for msg in msgs {
                order.push(mavlink::Message::message_id(&msg));
                match msg {
                    MavMessage::HIL_GPS(m) => gps = Some(m),
                    MavMessage::HIL_STATE_QUATERNION(m) => state = Some(m),
                    MavMessage::ODOMETRY(m) => odometry = Some(m),
                    MavMessage::BATTERY_STATUS(m) => battery = Some(m),
                    MavMessage::DEBUG_FLOAT_ARRAY(m) => truth = Some(m),
                    m @ (MavMessage::COMMAND_ACK(_) | MavMessage::PARAM_VALUE(_)) => replies.push(m),
                    MavMessage::HIL_SENSOR(sensor) => {
                        return Some(Step { datagrams, gps, state, odometry, battery, sensor, truth, replies, order })
                    }
                    other => panic!("unexpected message {other:?}"),
                }
            }
        }
    }

    pub fn recv_step(&self) -> Step {
        self.try_recv_step().expect("the plant stopped sending")
    }

    /// Shortens the read timeout (to check that nothing arrives).
    pub fn set_timeout(&self, t: Duration) {
        self.sock.set_read_timeout(Some(t)).unwrap();
    }
}
