//! The HIL lockstep client: flies any plant that speaks PX4's simulator MAVLink interface.
//!
//! The plant is the time master. It sends HIL_STATE_QUATERNION (and, ours, ODOMETRY) and then
//! HIL_SENSOR for step k; HIL_SENSOR (id 0) triggers one control step, answered with
//! HIL_ACTUATOR_CONTROLS stamped with the same `time_usec`. A repeated step (the plant resent
//! it after a lost answer) is answered with the cached bytes without running the controller
//! again, so lockstep stays deterministic. A step whose time goes backwards means the plant
//! restarted.
//!
//! Actuator encoding: `flags` bit 0 = lockstep (as PX4). Motors (default): `controls[0..4]` =
//! normalized rotor commands in PX4 quad-X order. Wrench (`HIL_ACT_MODE = 1`, our extension,
//! `flags` bit 1): `controls[0]` = total thrust u (N), `controls[1..4]` = body torque in FRD (N·m).
//! `mode` has MAV_MODE_FLAG_SAFETY_ARMED while armed.

use super::frame::{encode_into, parse_datagram};
use crate::control::V3;
use crate::estimator::{OdometrySample, StateEstimator, TruthSample};
use crate::pilot::ActuatorCommand;
use mavlink::dialects::common::*;
use mavlink::MavHeader;
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

/// Our extension bit in HIL_ACTUATOR_CONTROLS.flags: controls carry (u, τ_FRD).
pub const FLAG_WRENCH: u64 = 2;

/// How long the plant may be silent before the link counts as lost.
pub const LOST_AFTER: Duration = Duration::from_millis(500);

/// What one poll of the link produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SimEvent {
    /// Run one control step for this time and answer it.
    Step { time_usec: u64 },
    /// The plant's time went backwards: it restarted.
    Reset { time_usec: u64 },
    /// Nothing heard from the plant for [`LOST_AFTER`].
    LinkLost,
    /// The plant is talking again.
    LinkRegained,
    /// A ground station sent something (the GCS watcher woke us up).
    Wake,
    /// Nothing to do yet.
    Idle,
}

/// Counters of the link (malformed datagrams are counted and dropped).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SimCounters {
    pub steps: u64,
    pub duplicates: u64,
    pub malformed: u64,
    pub foreign: u64,
    pub resets: u64,
}

/// The link to one plant.
pub struct SimLink {
    socket: UdpSocket,
    plant: SocketAddr,
    rx: Vec<u8>,
    tx: Vec<u8>,
    sequence: u8,
    /// The last answer: (time_usec, encoded bytes).
    answered: Option<(u64, Vec<u8>)>,
    last_rx: Option<Instant>,
    last_heartbeat: Option<Instant>,
    lost: bool,
    /// The address of the GCS watcher's wake-up datagrams.
    waker: Option<SocketAddr>,
    /// The socket's read timeout, set only when it changes (one syscall less per datagram).
    read_timeout: Option<Option<Duration>>,
    pub counters: SimCounters,
}

impl SimLink {
    /// Opens an ephemeral local socket towards the plant at `plant`.
    pub fn connect(plant: SocketAddr) -> std::io::Result<Self> {
        let socket = UdpSocket::bind(SocketAddr::new(plant.ip(), 0))?;
        Ok(Self {
            socket,
            plant,
            rx: vec![0; 4096],
            tx: Vec::with_capacity(128),
            sequence: 0,
            answered: None,
            last_rx: None,
            last_heartbeat: None,
            lost: false,
            read_timeout: None,
            waker: None,
            counters: SimCounters::default(),
        })
    }

    /// Datagrams from `addr` are wake-ups, not plant traffic.
    pub fn set_waker(&mut self, addr: SocketAddr) {
        self.waker = Some(addr);
    }

    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    fn send(&mut self, msg: &MavMessage) {
        let h = MavHeader { system_id: 1, component_id: 1, sequence: self.sequence };
        self.sequence = self.sequence.wrapping_add(1);
        encode_into(&mut self.tx, h, msg);
        let _ = self.socket.send_to(&self.tx, self.plant);
    }

    /// PX4 sends a HEARTBEAT first so that the simulator starts; we repeat it every second of
    /// wall time while the plant is silent.
    fn heartbeat_if_due(&mut self, now: Instant) {
        let silent = self.last_rx.is_none_or(|t| now - t > LOST_AFTER);
        if silent && self.last_heartbeat.is_none_or(|t| now - t >= Duration::from_secs(1)) {
            self.last_heartbeat = Some(now);
            self.send(&MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                custom_mode: 0,
                mavtype: MavType::MAV_TYPE_QUADROTOR,
                autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
                base_mode: MavModeFlag::empty(),
                system_status: MavState::MAV_STATE_STANDBY,
                mavlink_version: 3,
            }));
        }
    }

    /// Waits up to `timeout` (zero: not at all) for the plant; feeds state messages to `estimator`.
    pub fn poll(&mut self, estimator: &mut dyn StateEstimator, timeout: Duration) -> SimEvent {
        let now = Instant::now();
        self.heartbeat_if_due(now);
        if !self.lost && self.last_rx.is_some_and(|t| now - t > LOST_AFTER) {
            self.lost = true;
            return SimEvent::LinkLost;
        }
        // Zero: do not block (non-blocking socket); otherwise block up to `timeout`.
        let mode = if timeout.is_zero() { None } else { Some(timeout) };
        if self.read_timeout != Some(mode) {
            let _ = self.socket.set_nonblocking(mode.is_none());
            if let Some(t) = mode {
                let _ = self.socket.set_read_timeout(Some(t));
            }
            self.read_timeout = Some(mode);
        }
        let (n, from) = match self.socket.recv_from(&mut self.rx) {
            Ok(r) => r,
            Err(_) => return SimEvent::Idle,
        };
        if Some(from) == self.waker {
            return SimEvent::Wake;
        }
        if from != self.plant {
            self.counters.foreign += 1;
            return SimEvent::Idle;
        }
        self.last_rx = Some(Instant::now());
        let d = parse_datagram(&self.rx[..n]);
        if d.is_malformed() {
            self.counters.malformed += 1;
            return SimEvent::Idle;
        }
        let regained = std::mem::take(&mut self.lost);
        let mut event = if regained { SimEvent::LinkRegained } else { SimEvent::Idle };
        for (_, msg) in &d.frames {
            match msg {
                MavMessage::HIL_STATE_QUATERNION(s) => estimator.observe_truth(&truth_of(s)),
                MavMessage::ODOMETRY(o) => estimator.observe_odometry(&odometry_of(o)),
                MavMessage::HIL_SENSOR(s) if s.id == 0 => event = self.on_sensor(s.time_usec, event),
                _ => {}
            }
        }
        event
    }

    fn on_sensor(&mut self, time_usec: u64, pending: SimEvent) -> SimEvent {
        match &self.answered {
            Some((t, bytes)) if *t == time_usec => {
                // The plant lost our answer and resent the step: answer again, identically.
                self.counters.duplicates += 1;
                let _ = self.socket.send_to(bytes, self.plant);
                pending
            }
            Some((t, _)) if time_usec < *t => {
                self.counters.resets += 1;
                self.answered = None;
                SimEvent::Reset { time_usec }
            }
            _ => SimEvent::Step { time_usec },
        }
    }

    /// Answers step `time_usec` with `cmd`.
    pub fn answer(&mut self, time_usec: u64, cmd: &ActuatorCommand) {
        let mut controls = [0f32; 16];
        let mut flags = HilActuatorControlsFlags::HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP.bits();
        match *cmd {
            ActuatorCommand::Off => {}
            ActuatorCommand::Motors(m) => {
                for (c, v) in controls.iter_mut().zip(m) {
                    *c = v as f32;
                }
            }
            ActuatorCommand::Wrench { thrust, torque } => {
                flags |= FLAG_WRENCH;
                let frd = V3::new(torque.x, -torque.y, -torque.z);
                controls[0] = thrust as f32;
                controls[1] = frd.x as f32;
                controls[2] = frd.y as f32;
                controls[3] = frd.z as f32;
            }
        }
        let mode = if cmd.armed() { MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED } else { MavModeFlag::empty() };
        let msg = MavMessage::HIL_ACTUATOR_CONTROLS(HIL_ACTUATOR_CONTROLS_DATA {
            time_usec,
            flags: HilActuatorControlsFlags::from_bits_retain(flags),
            controls,
            mode,
        });
        self.send(&msg);
        self.counters.steps += 1;
        let mut cached = self.answered.take().map(|(_, v)| v).unwrap_or_default();
        cached.clear();
        cached.extend_from_slice(&self.tx);
        self.answered = Some((time_usec, cached));
    }

    /// True while the plant is silent.
    pub fn is_lost(&self) -> bool {
        self.lost || self.last_rx.is_none()
    }
}

fn truth_of(s: &HIL_STATE_QUATERNION_DATA) -> TruthSample {
    let q = s.attitude_quaternion;
    TruthSample {
        time_usec: s.time_usec,
        quaternion: [q[0] as f64, q[1] as f64, q[2] as f64, q[3] as f64],
        rates_frd: V3::new(s.rollspeed as f64, s.pitchspeed as f64, s.yawspeed as f64),
        lat: s.lat as f64 * 1e-7,
        lon: s.lon as f64 * 1e-7,
        alt: s.alt as f64 * 1e-3,
        velocity_ned: V3::new(s.vx as f64, s.vy as f64, s.vz as f64) * 0.01,
    }
}

fn odometry_of(o: &ODOMETRY_DATA) -> OdometrySample {
    let q = o.q;
    OdometrySample {
        time_usec: o.time_usec,
        position_ned: V3::new(o.x as f64, o.y as f64, o.z as f64),
        quaternion: [q[0] as f64, q[1] as f64, q[2] as f64, q[3] as f64],
        velocity_frd: V3::new(o.vx as f64, o.vy as f64, o.vz as f64),
        rates_frd: V3::new(o.rollspeed as f64, o.pitchspeed as f64, o.yawspeed as f64),
    }
}
