//! The HIL lockstep client: flies any plant that speaks PX4's simulator MAVLink interface
//! (the wire contract is the `hil` crate).
//!
//! The plant is the time master. Its step k ends with HIL_SENSOR (id 0), which triggers one
//! control step, answered with HIL_ACTUATOR_CONTROLS stamped with the same `time_usec`. Every
//! other message of the step goes to the state estimator (BATTERY_STATUS to [`SimLink::take_battery`]),
//! and the HIL_SENSOR of a new step last, after them.
//!
//! What a step's time means, against the last step answered (time t_a):
//!
//! * after t_a: a new step, run and answered;
//! * equal to t_a: the plant lost our answer and resent the step (or the network duplicated
//!   it): answered again with the cached bytes, without running the controller, so lockstep
//!   stays deterministic;
//! * before t_a: a late, reordered or duplicated datagram of an old step. Counted as `stale`
//!   and dropped with every message in it; it never moves the flight's clock;
//! * a restart of the plant only when both hold: the time is back to about zero
//!   (≤ [`RESTART_WINDOW_US`]) and the datagram opens a new session, i.e. the plant had been
//!   silent for at least [`LOST_AFTER`]. A restarted plant cannot but be: it learns where we
//!   are only from our HEARTBEATs, and those go out only to a plant silent for that long,
//!   while a live plant resends its step every few tens of milliseconds. A stale datagram of
//!   the first steps, however late, is therefore never taken for a restart.
//!
//! The messages that carry a time (HIL_STATE_QUATERNION, ODOMETRY, HIL_GPS) reach the
//! estimator only when newer than the last answered step, so a late datagram changes nothing
//! also when each message travels alone (`--split-datagrams`); BATTERY_STATUS, which has no
//! time, is taken with its step when that is new.
//!
//! A plant that does not wait for our answers (it moves on after a reply window of wall time,
//! as some third-party simulators do) shows in the times: a new step more than one step
//! period (the smallest step seen) past the last answered means the plant went through the
//! steps between without our answer. They are counted as `late`, and from then on the link
//! catches up: when several new steps are already waiting, only the newest is run (the older
//! ones are `skipped`, their messages still reach the estimator in order). A plant that waits
//! never shows such a jump, so none of this changes anything in strict lockstep: no extra
//! system call, the same steps answered.
//!
//! Over TCP ([`super::sim_wire`]) a step is the frames up to its HIL_SENSOR; a new connection
//! opens a new session at once (a restarted plant), without the silence UDP needs.
//!
//! Until the plant talks, and whenever it falls silent, a HEARTBEAT goes to it every second
//! of wall time: PX4 sends one first so that the simulator knows where to send.
//!
//! Requests to the plant (PARAM_SET of the `SIM_*` parameters, MAV_CMD_INJECT_FAILURE,
//! [`hil::sim_params`]) queued with [`SimLink::queue`] travel in the datagram of the next
//! answer, so the plant applies them at that step boundary; they are part of the cached
//! answer, so a resent step gets them again byte for byte. The plant's replies (COMMAND_ACK,
//! PARAM_VALUE) and its truth report of a new step are kept for [`SimLink::take_replies`]
//! and [`SimLink::truth`]; those of a repeated or stale step were seen before and are dropped.
//! With `--split-datagrams` a reply travels alone, without a time to judge it by: it is taken
//! as it comes, so a network duplicate of it is taken twice (a duplicated COMMAND_ACK would
//! then answer the next failure request still waiting, if one was sent in the very next step).

pub use super::sim_wire::SimEndpoint;
use super::sim_wire::{Got, SimWire};
use crate::estimator::StateEstimator;
use crate::flight::battery::BatteryReading;
use hil::datagram::{append, encode_into, for_each_frame};
use hil::sim_params::parse_truth;
use hil::transport::{Spin, SpinMode, Waker};
use hil::Actuation;
use mavlink::dialects::common::{
    MavAutopilot, MavMessage, MavModeFlag, MavState, MavType, BATTERY_STATUS_DATA, COMMAND_ACK_DATA, HEARTBEAT_DATA,
    HIL_SENSOR_DATA, PARAM_VALUE_DATA,
};
use mavlink::MavHeader;
use std::net::SocketAddr;
use std::time::{Duration, Instant};

/// How long the plant may be silent before the link counts as lost (and the next datagram
/// opens a new session).
pub const LOST_AFTER: Duration = Duration::from_millis(500);
/// A new session whose first step is at most this far into simulated time is a restarted
/// plant, µs: a few steps at any lockstep rate (20 at 1 kHz, 5 at 250 Hz).
pub const RESTART_WINDOW_US: u64 = 20_000;
/// Heartbeats to a silent plant, wall time.
const HEARTBEAT_EVERY: Duration = Duration::from_secs(1);
/// A plant that steps faster than this (wall time between steps) is worth spinning for
/// ([`hil::transport::SpinWait`] probes only then).
const FAST_STEP: Duration = Duration::from_micros(200);
/// Largest datagram read (over TCP: the largest unit, a step's frames).
const RX_BUFFER: usize = 65_536;
/// Late steps are reported at most this often (simulated time), µs.
pub const LATE_REPORT_EVERY_US: u64 = 10_000_000;

/// The plant's own account of the uncertainties at a step (its truth report,
/// [`hil::sim_params::truth_message`]), for logs and plots.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimTruth {
    /// The step's `time_usec`.
    pub time_usec: u64,
    /// The true inertia diagonal (Ix, Iy, Iz), kg·m².
    pub inertia: [f64; 3],
    /// The true disturbance w2(t) of eq (4), rad/s², body frame Forward-Left-Up.
    pub disturbance: [f64; 3],
}

/// A reply of the plant to one of our requests.
#[derive(Clone, Debug, PartialEq)]
pub enum PlantReply {
    Ack(COMMAND_ACK_DATA),
    Param(PARAM_VALUE_DATA),
}

/// A HIL_GPS older than this (simulated time) means the plant's GPS is off, µs: five periods
/// of a 10 Hz receiver.
pub const GPS_STALE_US: u64 = 500_000;

/// What one poll of the link produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SimEvent {
    /// Run one control step for this time and answer it.
    Step { time_usec: u64 },
    /// The plant restarted: a new session whose time is back to about zero (module docs).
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

/// BATTERY_STATUS's markers: an unused cell (`voltages`), an unused extension cell, and
/// "not measured" for the current, the consumed charge and energy and the remaining charge.
const NO_CELL: u16 = u16::MAX;
const NO_EXT_CELL: u16 = 0;
const NOT_MEASURED: i32 = -1;
/// The largest plausible pack voltage, V (a 14S pack is under 60 V).
const MAX_VOLTAGE: f64 = 100.0;

/// The flight layer's reading of a BATTERY_STATUS, every field range-checked: cell voltages
/// summed over the cells in use (a total in cell 0 alone, as the dialect allows, is one
/// "cell"), −1 fields are unknown, the remaining charge is clamped to 0..100 %.
pub fn battery_reading(m: &BATTERY_STATUS_DATA) -> BatteryReading {
    let cells = m
        .voltages
        .iter()
        .copied()
        .take_while(|&v| v != NO_CELL)
        .chain(m.voltages_ext.iter().copied().take_while(|&v| v != NO_EXT_CELL));
    let (count, mv) = cells.fold((0u8, 0.0), |(n, sum), v| (n + 1, sum + f64::from(v)));
    let volts = mv * 1e-3;
    let known = |v: i32| (v != NOT_MEASURED).then_some(f64::from(v));
    BatteryReading {
        voltage: (count > 0 && volts <= MAX_VOLTAGE).then_some(volts),
        cells: count,
        current: known(i32::from(m.current_battery)).map(|ca| ca * 0.01),
        consumed_mah: known(m.current_consumed).filter(|&q| q >= 0.0),
        consumed_joules: known(m.energy_consumed).filter(|&e| e >= 0.0).map(|hj| hj * 100.0),
        remaining: known(i32::from(m.battery_remaining)).map(|p| p.clamp(0.0, 100.0) * 0.01),
        time_remaining: (m.time_remaining > 0).then_some(f64::from(m.time_remaining)),
    }
}

/// What a step's time means (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum StepKind {
    New,
    Repeat,
    Stale,
    Restart,
}

/// Counters of the link (malformed datagrams are counted and dropped).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SimCounters {
    pub steps: u64,
    /// Steps seen again (resent by the plant or duplicated on the way): answered from cache.
    pub duplicates: u64,
    /// Datagrams (or, split, messages) of steps older than the last answered: dropped.
    pub stale: u64,
    pub malformed: u64,
    pub foreign: u64,
    pub resets: u64,
    pub send_errors: u64,
    /// Steps of the plant that went without our answer: a new step more than one step period
    /// after the last answered (a plant that does not wait for answers moved on).
    pub late: u64,
    /// New steps not run because a newer one was already waiting (only once steps were late).
    pub skipped: u64,
}

/// The link to one plant.
pub struct SimLink {
    wire: SimWire,
    rx: Vec<u8>,
    tx: Vec<u8>,
    sequence: u8,
    /// The last answer: (time_usec, encoded bytes).
    answered: Option<(u64, Vec<u8>)>,
    /// The last HIL_SENSOR (id 0): the plant's IMU, magnetometer and barometer.
    sensor: Option<HIL_SENSOR_DATA>,
    /// The last BATTERY_STATUS not yet taken.
    battery: Option<BATTERY_STATUS_DATA>,
    /// Requests for the plant, sent with the next answer.
    outgoing: Vec<MavMessage>,
    /// The plant's replies not yet taken, and its last truth report.
    replies: Vec<PlantReply>,
    truth: Option<SimTruth>,
    /// `time_usec` of the last HIL_GPS.
    last_gps_usec: Option<u64>,
    /// The plant was silent for [`LOST_AFTER`]: the next step may be a restart.
    new_session: bool,
    last_rx: Option<Instant>,
    last_heartbeat: Option<Instant>,
    last_step: Option<Instant>,
    /// Smoothed wall time between steps, µs.
    step_interval_us: f64,
    lost: bool,
    /// The plant's step period as seen (the smallest step between two new steps), µs.
    period_us: Option<u64>,
    /// Steps have been late: the plant does not wait, so only the newest step waiting is run.
    catching_up: bool,
    /// The `late` count last reported, and the simulated time of the report, µs.
    late_reported: (u64, Option<u64>),
    pub counters: SimCounters,
}

impl SimLink {
    /// Opens the link to the plant at `plant`: over UDP an ephemeral local socket connected to
    /// it (datagrams from anyone else are dropped by the kernel), over TCP a client that
    /// connects once the plant listens ([`super::sim_wire`]); `spin` says whether waits for
    /// the plant may spin.
    pub fn connect(plant: SimEndpoint, spin: SpinMode) -> std::io::Result<Self> {
        Ok(Self {
            wire: SimWire::open(plant, spin)?,
            rx: vec![0; RX_BUFFER],
            tx: Vec::with_capacity(128),
            sequence: 0,
            answered: None,
            sensor: None,
            battery: None,
            outgoing: Vec::new(),
            replies: Vec::new(),
            truth: None,
            last_gps_usec: None,
            new_session: true,
            last_rx: None,
            last_heartbeat: None,
            last_step: None,
            step_interval_us: f64::INFINITY,
            lost: false,
            period_us: None,
            catching_up: false,
            late_reported: (0, None),
            counters: SimCounters::default(),
        })
    }

    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.wire.local_addr()
    }

    /// A handle that makes a waiting [`Self::poll`] return [`SimEvent::Wake`].
    pub fn waker(&mut self) -> std::io::Result<Waker> {
        self.wire.waker()
    }

    /// True while waits for the plant spin before blocking.
    pub fn spinning(&self) -> bool {
        self.wire.spinning()
    }

    fn send(&mut self, msg: &MavMessage) {
        let h = MavHeader { system_id: 1, component_id: 1, sequence: self.sequence };
        self.sequence = self.sequence.wrapping_add(1);
        encode_into(&mut self.tx, h, msg);
        if self.wire.send(&self.tx).is_err() {
            self.counters.send_errors += 1;
        }
    }

    /// A HEARTBEAT every second of wall time while the plant is silent (over TCP only while
    /// connected: the connection itself sends one).
    fn heartbeat_if_due(&mut self, now: Instant) {
        let silent = self.last_rx.is_none_or(|t| now - t > LOST_AFTER);
        if silent && self.wire.connected() && self.last_heartbeat.is_none_or(|t| now - t >= HEARTBEAT_EVERY) {
            self.heartbeat(now);
        }
    }

    fn heartbeat(&mut self, now: Instant) {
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
        let n = match self.wire.recv(&mut self.rx, timeout, Spin::Adaptive { peer_fast }, pending) {
            Got::Unit(n) => n,
            Got::Foreign => {
                self.counters.foreign += 1;
                return SimEvent::Idle;
            }
            Got::Connected => {
                // A new TCP connection is a new session (a restarted plant), and the plant
                // hears from us at once.
                self.new_session = true;
                self.heartbeat(now);
                return SimEvent::Idle;
            }
            Got::Woken => return SimEvent::Wake,
            Got::Idle => return SimEvent::Idle,
        };
        let event = self.on_datagram(n, Instant::now(), estimator);
        match event {
            SimEvent::Step { time_usec } if self.catching_up || self.wire.queued() => {
                self.newest_step(time_usec, estimator)
            }
            other => other,
        }
    }

    /// With a plant that does not wait: the newest of the steps already here, the older ones
    /// skipped (their messages still reach the estimator, in order).
    fn newest_step(&mut self, mut time_usec: u64, estimator: &mut dyn StateEstimator) -> SimEvent {
        while let Some(n) = self.wire.recv_now(&mut self.rx) {
            match self.on_datagram(n, Instant::now(), estimator) {
                SimEvent::Step { time_usec: t } if t == time_usec => self.counters.duplicates += 1,
                SimEvent::Step { time_usec: t } => {
                    self.counters.skipped += 1;
                    time_usec = t;
                }
                reset @ SimEvent::Reset { .. } => return reset,
                _ => {}
            }
        }
        SimEvent::Step { time_usec }
    }

    /// Counts the steps the plant went through without our answer, from how far step
    /// `time_usec` is past the last answered (module docs).
    fn count_late(&mut self, time_usec: u64) {
        let Some(answered) = self.answered.as_ref().map(|(t, _)| *t) else { return };
        let gap = time_usec - answered;
        let period = *self.period_us.get_or_insert(gap);
        if gap < period {
            self.period_us = Some(gap);
        } else if gap > period {
            let missed = ((gap + period / 2) / period).saturating_sub(1).max(1);
            self.counters.late += missed;
            self.catching_up = true;
        }
    }

    /// Steps late since the last report, when a report is due at simulated time `time_usec`:
    /// at the first late step, then at most every [`LATE_REPORT_EVERY_US`].
    pub fn late_notice(&mut self, time_usec: u64) -> Option<u64> {
        let (reported, at) = self.late_reported;
        let new = self.counters.late - reported;
        let due = at.is_none_or(|t| time_usec.saturating_sub(t) >= LATE_REPORT_EVERY_US || time_usec < t);
        if new == 0 || !due {
            return None;
        }
        self.late_reported = (self.counters.late, Some(time_usec));
        Some(new)
    }

    /// Datagram `rx[..n]` from the plant, received at `received_at`.
    fn on_datagram(&mut self, n: usize, received_at: Instant, estimator: &mut dyn StateEstimator) -> SimEvent {
        if self.last_rx.is_none_or(|t| received_at.saturating_duration_since(t) >= LOST_AFTER) {
            self.new_session = true;
        }
        self.last_rx = Some(received_at);
        // Messages that carry a time go to the estimator only when newer than the last step
        // answered (a late datagram's are older); BATTERY_STATUS, which has no time, waits
        // for the step's verdict (or, alone in its datagram, is taken as it comes).
        let answered = self.answered.as_ref().map(|(t, _)| *t);
        let fresh = |t: u64| answered.is_none_or(|a| t > a);
        let (mut sensor, mut battery, mut stale_messages) = (None, None, 0u64);
        let (mut replies, mut truth, mut gps) = (Vec::new(), None, None);
        let tally = for_each_frame(
            &self.rx[..n],
            |_, msg| match msg {
                MavMessage::HIL_SENSOR(s) if s.id == 0 => sensor = Some(s),
                MavMessage::BATTERY_STATUS(b) => battery = Some(b),
                MavMessage::COMMAND_ACK(a) => replies.push(PlantReply::Ack(a)),
                MavMessage::PARAM_VALUE(p) => replies.push(PlantReply::Param(p)),
                MavMessage::DEBUG_FLOAT_ARRAY(ref d) if fresh(d.time_usec) => {
                    truth = parse_truth(d).map(|(inertia, disturbance)| SimTruth {
                        time_usec: d.time_usec,
                        inertia,
                        disturbance,
                    });
                }
                MavMessage::HIL_STATE_QUATERNION(ref m) if !fresh(m.time_usec) => stale_messages += 1,
                MavMessage::ODOMETRY(ref m) if !fresh(m.time_usec) => stale_messages += 1,
                MavMessage::HIL_GPS(ref m) if !fresh(m.time_usec) => stale_messages += 1,
                other => {
                    if let MavMessage::HIL_GPS(g) = &other {
                        gps = Some(g.time_usec);
                    }
                    estimator.observe(other);
                }
            },
            |_| {},
        );
        if tally.messages == 0 {
            self.counters.malformed += 1;
            return SimEvent::Idle;
        }
        let regained = std::mem::take(&mut self.lost);
        let pending = if regained { SimEvent::LinkRegained } else { SimEvent::Idle };
        if gps.is_some() {
            self.last_gps_usec = gps;
        }
        let Some(s) = sensor else {
            // Split datagrams: each message stands alone, judged by its own time (a reply has
            // none: one alone in its datagram is taken as it comes).
            self.counters.stale += stale_messages;
            if battery.is_some() {
                self.battery = battery;
            }
            self.replies.append(&mut replies);
            self.truth = truth.or(self.truth);
            return pending;
        };
        match self.classify(s.time_usec) {
            StepKind::New => {
                self.new_session = false;
                self.count_late(s.time_usec);
                if battery.is_some() {
                    self.battery = battery;
                }
                self.replies.append(&mut replies);
                self.truth = truth.or(self.truth);
                let time_usec = s.time_usec;
                // After the step's other messages: the estimator predicts to this time, then
                // applies the step's fix.
                estimator.observe(MavMessage::HIL_SENSOR(s.clone()));
                self.sensor = Some(s);
                self.measure_interval(received_at);
                SimEvent::Step { time_usec }
            }
            StepKind::Repeat => {
                self.counters.duplicates += 1;
                if let Some((_, bytes)) = &self.answered {
                    if self.wire.send(bytes).is_err() {
                        self.counters.send_errors += 1;
                    }
                }
                pending
            }
            StepKind::Stale => {
                self.counters.stale += 1;
                pending
            }
            StepKind::Restart => {
                self.new_session = false;
                self.counters.resets += 1;
                self.answered = None;
                (self.truth, self.last_gps_usec) = (None, None);
                self.replies.clear();
                SimEvent::Reset { time_usec: s.time_usec }
            }
        }
    }

    /// What a step at `time_usec` is (module docs).
    fn classify(&self, time_usec: u64) -> StepKind {
        match &self.answered {
            None => StepKind::New,
            Some((t, _)) if time_usec > *t => StepKind::New,
            Some((t, _)) if time_usec == *t => StepKind::Repeat,
            Some(_) if time_usec <= RESTART_WINDOW_US && self.new_session => StepKind::Restart,
            Some(_) => StepKind::Stale,
        }
    }

    fn measure_interval(&mut self, received_at: Instant) {
        if let Some(prev) = self.last_step {
            let us = (received_at - prev).as_secs_f64() * 1e6;
            self.step_interval_us =
                if self.step_interval_us.is_finite() { 0.9 * self.step_interval_us + 0.1 * us } else { us };
        }
        self.last_step = Some(received_at);
    }

    /// Queues a request for the plant: it goes out with the next answer.
    pub fn queue(&mut self, msg: MavMessage) {
        self.outgoing.push(msg);
    }

    /// Answers step `time_usec`, with the queued requests in the same datagram.
    pub fn answer(&mut self, time_usec: u64, actuation: &Actuation) {
        let msg = MavMessage::HIL_ACTUATOR_CONTROLS(actuation.encode(time_usec));
        if self.outgoing.is_empty() {
            self.send(&msg);
        } else {
            let mut h = MavHeader { system_id: 1, component_id: 1, sequence: self.sequence };
            encode_into(&mut self.tx, h, &msg);
            for request in self.outgoing.drain(..) {
                h.sequence = h.sequence.wrapping_add(1);
                append(&mut self.tx, h, &request);
            }
            self.sequence = h.sequence.wrapping_add(1);
            if self.wire.send(&self.tx).is_err() {
                self.counters.send_errors += 1;
            }
        }
        self.counters.steps += 1;
        let mut cached = self.answered.take().map(|(_, v)| v).unwrap_or_default();
        cached.clear();
        cached.extend_from_slice(&self.tx);
        self.answered = Some((time_usec, cached));
    }

    /// The plant's last BATTERY_STATUS since the last call, if one arrived.
    pub fn take_battery(&mut self) -> Option<BATTERY_STATUS_DATA> {
        self.battery.take()
    }

    /// The plant's replies to our requests since the last call.
    pub fn take_replies(&mut self) -> Vec<PlantReply> {
        std::mem::take(&mut self.replies)
    }

    /// True when the plant has replies waiting.
    pub fn has_replies(&self) -> bool {
        !self.replies.is_empty()
    }

    /// The plant's last truth report (inertia and w2), if it sends one.
    pub fn truth(&self) -> Option<SimTruth> {
        self.truth
    }

    /// False once the plant's HIL_GPS has been silent for [`GPS_STALE_US`] of simulated time
    /// at step `time_usec` (a GPS failure); true before any HIL_GPS (a plant without GPS).
    pub fn gps_fix(&self, time_usec: u64) -> bool {
        self.last_gps_usec.is_none_or(|t| time_usec.saturating_sub(t) < GPS_STALE_US)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::ground_truth::GroundTruth;
    use hil::datagram::append;
    use hil::geo::Home;
    use mavlink::dialects::common::ODOMETRY_DATA;
    use std::net::UdpSocket;

    /// A link to a plant socket of our own; datagrams are fed to it by hand.
    struct Rig {
        link: SimLink,
        plant: UdpSocket,
        estimator: GroundTruth,
        t0: Instant,
    }

    impl Rig {
        fn new() -> Self {
            let plant = UdpSocket::bind("127.0.0.1:0").unwrap();
            plant.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
            let link = SimLink::connect(SimEndpoint::udp(plant.local_addr().unwrap()), SpinMode::Never).unwrap();
            Self { link, plant, estimator: GroundTruth::new(Some(Home::default())), t0: Instant::now() }
        }

        /// Step `time_usec` (ODOMETRY at x = time in ms, then HIL_SENSOR) arriving at `at_ms`.
        fn step(&mut self, time_usec: u64, at_ms: u64) -> SimEvent {
            let mut bytes = Vec::new();
            let h = MavHeader { system_id: 1, component_id: 51, sequence: 0 };
            let odometry = ODOMETRY_DATA { time_usec, x: time_usec as f32 * 1e-3, ..Default::default() };
            append(&mut bytes, h, &MavMessage::ODOMETRY(odometry));
            append(&mut bytes, h, &MavMessage::HIL_SENSOR(HIL_SENSOR_DATA { time_usec, ..Default::default() }));
            self.link.rx[..bytes.len()].copy_from_slice(&bytes);
            let at = self.t0 + Duration::from_millis(at_ms);
            self.link.on_datagram(bytes.len(), at, &mut self.estimator)
        }

        /// Runs step `time_usec` at `at_ms` and answers it if it is one to run.
        fn run(&mut self, time_usec: u64, at_ms: u64) -> SimEvent {
            let e = self.step(time_usec, at_ms);
            if let SimEvent::Step { time_usec } = e {
                self.link.answer(time_usec, &Actuation::Off);
            }
            e
        }

        /// x of the estimator's state at `time_usec`.
        fn x(&self, time_usec: u64) -> f64 {
            self.estimator.estimate(time_usec).unwrap().position.x
        }
    }

    #[test]
    fn late_and_duplicated_steps_are_stale_never_a_restart() {
        let mut r = Rig::new();
        for k in 0..50 {
            assert_eq!(r.run(k * 1000, k), SimEvent::Step { time_usec: k * 1000 });
        }
        // A duplicate of step 49: answered again from cache, not run.
        assert_eq!(r.run(49_000, 50), SimEvent::Idle);
        let mut buf = [0u8; 512];
        let n = r.plant.recv(&mut buf).unwrap();
        assert!(n > 0);
        // Steps of the start arriving 100 ms late, and an old step: stale, dropped with their
        // messages.
        for old in [0, 1000, 5000, 30_000] {
            assert_eq!(r.run(old, 150), SimEvent::Idle);
        }
        assert!((r.x(49_000) - 49.0).abs() < 1e-4, "the estimator kept the newest state");
        assert_eq!(r.link.counters.stale, 4);
        assert_eq!(r.link.counters.duplicates, 1);
        assert_eq!(r.link.counters.resets, 0);
        assert_eq!(r.run(50_000, 151), SimEvent::Step { time_usec: 50_000 });
        assert_eq!(r.link.counters.steps, 51);
        // One message per datagram (`--split-datagrams`): an old ODOMETRY alone is stale too.
        let mut bytes = Vec::new();
        let h = MavHeader { system_id: 1, component_id: 51, sequence: 0 };
        append(&mut bytes, h, &MavMessage::ODOMETRY(ODOMETRY_DATA { time_usec: 3000, x: 3.0, ..Default::default() }));
        r.link.rx[..bytes.len()].copy_from_slice(&bytes);
        assert_eq!(
            r.link.on_datagram(bytes.len(), r.t0 + Duration::from_millis(152), &mut r.estimator),
            SimEvent::Idle
        );
        assert_eq!(r.link.counters.stale, 5);
        assert!((r.x(50_000) - 50.0).abs() < 1e-4);
    }

    #[test]
    fn a_restart_is_a_new_session_back_at_time_zero() {
        let mut r = Rig::new();
        for k in 0..100 {
            r.run(k * 1000, k);
        }
        // After a silence of LOST_AFTER a step back, but not to about zero, is still stale
        // (a datagram held up somewhere), and a step back at 0 is the restarted plant.
        let silent = 99 + LOST_AFTER.as_millis() as u64;
        assert_eq!(r.run(30_000, silent), SimEvent::Idle);
        assert_eq!(r.run(0, silent + 1), SimEvent::Reset { time_usec: 0 });
        // Its resend is the first step of the new session.
        assert_eq!(r.run(0, silent + 50), SimEvent::Step { time_usec: 0 });
        assert!(r.x(0).abs() < 1e-9);
        assert_eq!(r.run(1000, silent + 51), SimEvent::Step { time_usec: 1000 });
        assert_eq!((r.link.counters.resets, r.link.counters.stale), (1, 1));
        // Nor is a step back near zero without the silence.
        let mut r = Rig::new();
        for k in 0..100 {
            r.run(k * 1000, k);
        }
        assert_eq!(r.run(0, 100), SimEvent::Idle);
        assert_eq!((r.link.counters.resets, r.link.counters.stale), (0, 1));
    }

    #[test]
    fn steps_the_plant_moved_past_are_late_and_reported_at_most_every_10_s() {
        let mut r = Rig::new();
        for k in 0..10 {
            r.run(k * 1000, k);
        }
        assert_eq!((r.link.counters.late, r.link.late_notice(9000)), (0, None));
        assert!(!r.link.catching_up, "strict lockstep never catches up");
        // The plant went on without our answers to steps 10 and 11.
        assert_eq!(r.run(12_000, 12), SimEvent::Step { time_usec: 12_000 });
        assert_eq!(r.link.counters.late, 2);
        assert!(r.link.catching_up);
        assert_eq!(r.link.late_notice(12_000), Some(2), "the first occurrence is reported at once");
        r.run(14_000, 13);
        assert_eq!(r.link.late_notice(14_000), None, "then not within 10 s");
        assert_eq!(r.link.late_notice(10_012_000), Some(1), "and then with the count since");
        assert_eq!(r.link.late_notice(10_013_000), None);
        // A resend of the last answered step is a duplicate, not late.
        assert_eq!(r.run(14_000, 14), SimEvent::Idle);
        assert_eq!((r.link.counters.late, r.link.counters.duplicates), (3, 1));
    }

    #[test]
    fn battery_status_is_read_with_every_field_checked() {
        let mut voltages = [u16::MAX; 10];
        voltages[..4].fill(3900);
        let mut m = BATTERY_STATUS_DATA {
            voltages,
            current_battery: 1712,
            current_consumed: 1234,
            energy_consumed: 680,
            battery_remaining: 42,
            time_remaining: 600,
            ..Default::default()
        };
        let r = battery_reading(&m);
        assert_eq!(r.cells, 4);
        assert!((r.voltage.unwrap() - 15.6).abs() < 1e-9);
        assert!((r.current.unwrap() - 17.12).abs() < 1e-9);
        assert_eq!((r.consumed_mah, r.consumed_joules), (Some(1234.0), Some(68_000.0)));
        assert_eq!((r.remaining, r.time_remaining), (Some(0.42), Some(600.0)));
        // Unknown fields, an absurd remaining charge, no cells.
        m.voltages = [u16::MAX; 10];
        (m.current_battery, m.current_consumed, m.energy_consumed, m.battery_remaining) = (-1, -1, -1, 127);
        m.time_remaining = 0;
        let r = battery_reading(&m);
        assert_eq!((r.voltage, r.current, r.consumed_mah, r.consumed_joules), (None, None, None, None));
        assert_eq!((r.remaining, r.time_remaining), (Some(1.0), None));
        m.battery_remaining = -1;
        assert_eq!(battery_reading(&m).remaining, None);
        // A 12S pack spills into the extension.
        m.voltages = [4000; 10];
        m.voltages_ext = [4000, 4000, 0, 0];
        let r = battery_reading(&m);
        assert_eq!(r.cells, 12);
        assert!((r.voltage.unwrap() - 48.0).abs() < 1e-9);
    }
}
