//! The HIL lockstep client: flies any plant that speaks PX4's simulator MAVLink interface
//! (the wire contract is the `hil` crate).
//!
//! The plant is the time master. Its step k ends with HIL_SENSOR (id 0), which triggers one
//! control step, answered with HIL_ACTUATOR_CONTROLS stamped with the same `time_usec`. Every
//! other message of the step goes to the state estimator. A repeated step (the plant resent it
//! after a lost answer) is answered with the cached bytes without running the controller
//! again, so lockstep stays deterministic. A step whose time goes backwards means the plant
//! restarted.
//!
//! Until the plant talks, and whenever it falls silent, a HEARTBEAT goes to it every second
//! of wall time: PX4 sends one first so that the simulator knows where to send.

use crate::estimator::StateEstimator;
use hil::datagram::{encode_into, for_each_frame};
use hil::transport::{LockstepSocket, Received, Spin, SpinMode, Waker};
use hil::Actuation;
use mavlink::dialects::common::{
    MavAutopilot, MavMessage, MavModeFlag, MavState, MavType, HEARTBEAT_DATA, HIL_SENSOR_DATA,
};
use mavlink::MavHeader;
use std::net::SocketAddr;
use std::time::{Duration, Instant};

/// How long the plant may be silent before the link counts as lost.
pub const LOST_AFTER: Duration = Duration::from_millis(500);
/// Heartbeats to a silent plant, wall time.
const HEARTBEAT_EVERY: Duration = Duration::from_secs(1);
/// A plant that steps faster than this (wall time between steps) is worth spinning for
/// ([`hil::transport::SpinWait`] probes only then).
const FAST_STEP: Duration = Duration::from_micros(200);
/// Largest datagram read.
const RX_BUFFER: usize = 4096;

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
    /// Another thread has work for this one (the ground-station inbox).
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
    pub send_errors: u64,
}

/// The link to one plant.
pub struct SimLink {
    socket: LockstepSocket,
    plant: SocketAddr,
    rx: Vec<u8>,
    tx: Vec<u8>,
    sequence: u8,
    /// The last answer: (time_usec, encoded bytes).
    answered: Option<(u64, Vec<u8>)>,
    /// The last HIL_SENSOR (id 0): the plant's IMU, magnetometer and barometer.
    sensor: Option<HIL_SENSOR_DATA>,
    last_rx: Option<Instant>,
    last_heartbeat: Option<Instant>,
    last_step: Option<Instant>,
    /// Smoothed wall time between steps, µs.
    step_interval_us: f64,
    lost: bool,
    pub counters: SimCounters,
}

impl SimLink {
    /// Opens an ephemeral local socket connected to the plant at `plant` (datagrams from
    /// anyone else are dropped by the kernel); `spin` says whether waits for the plant may spin.
    pub fn connect(plant: SocketAddr, spin: SpinMode) -> std::io::Result<Self> {
        let socket = LockstepSocket::bind(SocketAddr::new(plant.ip(), 0), spin)?;
        socket.connect(plant)?;
        Ok(Self {
            socket,
            plant,
            rx: vec![0; RX_BUFFER],
            tx: Vec::with_capacity(128),
            sequence: 0,
            answered: None,
            sensor: None,
            last_rx: None,
            last_heartbeat: None,
            last_step: None,
            step_interval_us: f64::INFINITY,
            lost: false,
            counters: SimCounters::default(),
        })
    }

    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// A handle that makes a waiting [`Self::poll`] return [`SimEvent::Wake`].
    pub fn waker(&mut self) -> std::io::Result<Waker> {
        self.socket.waker()
    }

    /// True while waits for the plant spin before blocking.
    pub fn spinning(&self) -> bool {
        self.socket.spinning()
    }

    fn send(&mut self, msg: &MavMessage) {
        let h = MavHeader { system_id: 1, component_id: 1, sequence: self.sequence };
        self.sequence = self.sequence.wrapping_add(1);
        encode_into(&mut self.tx, h, msg);
        if self.socket.send(&self.tx).is_err() {
            self.counters.send_errors += 1;
        }
    }

    /// A HEARTBEAT every second of wall time while the plant is silent.
    fn heartbeat_if_due(&mut self, now: Instant) {
        let silent = self.last_rx.is_none_or(|t| now - t > LOST_AFTER);
        if silent && self.last_heartbeat.is_none_or(|t| now - t >= HEARTBEAT_EVERY) {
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

    /// Waits up to `timeout` for the plant; feeds its messages to `estimator`. `pending` says
    /// whether another thread has queued work (the wait then ends as [`SimEvent::Wake`]).
    pub fn poll(
        &mut self,
        estimator: &mut dyn StateEstimator,
        timeout: Duration,
        pending: impl FnMut() -> bool,
    ) -> SimEvent {
        let now = Instant::now();
        self.heartbeat_if_due(now);
        if !self.lost && self.last_rx.is_some_and(|t| now - t > LOST_AFTER) {
            self.lost = true;
            return SimEvent::LinkLost;
        }
        let peer_fast = self.step_interval_us < FAST_STEP.as_secs_f64() * 1e6;
        let (n, from) = match self.socket.recv(&mut self.rx, timeout, Spin::Adaptive { peer_fast }, pending) {
            Ok(Received::Datagram(n, from)) => (n, from),
            Ok(Received::Woken) => return SimEvent::Wake,
            Ok(Received::TimedOut) | Err(_) => return SimEvent::Idle,
        };
        if from != self.plant {
            self.counters.foreign += 1;
            return SimEvent::Idle;
        }
        let received_at = Instant::now();
        self.last_rx = Some(received_at);
        let mut sensor = None;
        let tally = for_each_frame(
            &self.rx[..n],
            |_, msg| match msg {
                MavMessage::HIL_SENSOR(s) if s.id == 0 => sensor = Some(s),
                other => estimator.observe(other),
            },
            |_| {},
        );
        if tally.messages == 0 {
            self.counters.malformed += 1;
            return SimEvent::Idle;
        }
        let regained = std::mem::take(&mut self.lost);
        let mut event = if regained { SimEvent::LinkRegained } else { SimEvent::Idle };
        if let Some(s) = sensor {
            let time_usec = s.time_usec;
            self.sensor = Some(s);
            event = self.on_sensor(time_usec, received_at, event);
        }
        event
    }

    fn on_sensor(&mut self, time_usec: u64, received_at: Instant, pending: SimEvent) -> SimEvent {
        match &self.answered {
            Some((t, bytes)) if *t == time_usec => {
                // The plant lost our answer and resent the step: answer again, identically.
                self.counters.duplicates += 1;
                if self.socket.send(bytes).is_err() {
                    self.counters.send_errors += 1;
                }
                pending
            }
            Some((t, _)) if time_usec < *t => {
                self.counters.resets += 1;
                self.answered = None;
                SimEvent::Reset { time_usec }
            }
            _ => {
                if let Some(prev) = self.last_step {
                    let us = (received_at - prev).as_secs_f64() * 1e6;
                    self.step_interval_us =
                        if self.step_interval_us.is_finite() { 0.9 * self.step_interval_us + 0.1 * us } else { us };
                }
                self.last_step = Some(received_at);
                SimEvent::Step { time_usec }
            }
        }
    }

    /// Answers step `time_usec`.
    pub fn answer(&mut self, time_usec: u64, actuation: &Actuation) {
        self.send(&MavMessage::HIL_ACTUATOR_CONTROLS(actuation.encode(time_usec)));
        self.counters.steps += 1;
        let mut cached = self.answered.take().map(|(_, v)| v).unwrap_or_default();
        cached.clear();
        cached.extend_from_slice(&self.tx);
        self.answered = Some((time_usec, cached));
    }

    /// The plant's last HIL_SENSOR sample (id 0), if one arrived.
    pub fn sensor(&self) -> Option<&HIL_SENSOR_DATA> {
        self.sensor.as_ref()
    }

    /// True while the plant is silent.
    pub fn is_lost(&self) -> bool {
        self.lost || self.last_rx.is_none()
    }
}
