//! The HIL lockstep server: one UDP socket, one thread, the plant waits for the autopilot.
//!
//! Protocol (sitl/README.md has the full description):
//!
//! 1. The server binds `127.0.0.1:4560+instance` (or `--bind`). The autopilot is the client
//!    and speaks first (a HEARTBEAT). Until then the server polls with a 100 ms timeout.
//!    Replies go to the *peer*: the first address that sent a valid MAVLink frame. The link is
//!    one session: the peer keeps the plant while it is alive, i.e. while a valid frame from it
//!    arrived within the last [`LinkConfig::peer_timeout`] of wall time. Frames from any other
//!    address are counted as `intruder` and ignored, HEARTBEATs included; only once the peer
//!    is declared dead does a HEARTBEAT from another address take over (a restarted
//!    autopilot), and it is sent the pending step at once.
//! 2. Step k (`time_usec` = k·dt_us): the server sends HIL_GPS (when due), HIL_STATE_QUATERNION,
//!    ODOMETRY, BATTERY_STATUS (when due) and finally HIL_SENSOR (id 0, PX4's lockstep
//!    trigger), all in one datagram (or one datagram each with `--split-datagrams`), MAVLink 2,
//!    system 1 / component [`hil::ports::SIM_COMPONENT_ID`].
//! 3. It waits for HIL_ACTUATOR_CONTROLS with `time_usec` equal to step k's. Controls for other
//!    times are `stale` (a late or duplicated answer), other messages of the peer `other`,
//!    datagrams without a valid frame `garbage`;
//!    every datagram is parsed on its own (MAVLink 1 or 2), so nothing can stall the next one.
//! 4. On the answer it integrates [t_k, t_{k+1}) with the decoded input held
//!    ([`hil::Actuation`], [`plant_input`]), logs the truth, and sends step k+1 when the pacer
//!    allows.
//! 5. Without an answer within `timeout` it resends step k's datagrams byte for byte (they
//!    are cached) and counts a `resend`. Time never advances without an answer.
//!
//! Requests from the autopilot ([`hil::sim_params`]): `PARAM_SET` of a `SIM_*` parameter and
//! `COMMAND_LONG` `MAV_CMD_INJECT_FAILURE`, addressed to system 1 / component
//! [`SIM_COMPONENT_ID`], are taken from the peer's datagrams and applied at the next step
//! boundary, i.e. just before the step whose answer arrives is integrated (the autopilot sends
//! them in the datagram of that answer). A request in a datagram whose answer is stale (a
//! duplicate) is dropped with it. Each is answered (PARAM_VALUE with the value in force,
//! COMMAND_ACK ACCEPTED or UNSUPPORTED) in the next step's datagram and reported on stdout.
//!
//! Over TCP (`--tcp`, [`crate::wire`]) the same protocol runs on one connection: the peer is
//! the connection (no HEARTBEAT needed), a second connection while it is alive is refused, and
//! each read's complete frames are one "datagram" to the rules above.
//!
//! With a reply window (`--reply-window-ms`) the plant does not wait for ever, like some
//! third-party simulators: step 5 becomes "without an answer within the window, integrate the
//! step with the motors off, count it `missed`, and send the next one". An answer that then
//! arrives for the step already integrated is `late`, dropped with its requests.
//!
//! Waiting for the answer: at `--speed max` the server polls its socket for up to
//! [`MAX_SPEED_SPIN`] before it blocks, so that the autopilot's own short spins find it awake
//! and neither end pays for a wake-up (`hil::transport`); a paced plant only blocks.

use crate::pacing::{Pacer, Speed};
use crate::sim::Simulation;
use crate::truth_log::TruthLog;
use crate::wire::{Incoming, Transport, Wire};
use hil::actuation::{is_wrench, Actuation};
use hil::datagram::{append, for_each_frame};
use hil::ports::SIM_COMPONENT_ID;
use hil::sim_params::{describe_failure, failure_of, SimParam, SIM_PARAMS};
use hil::transport::{Spin, SpinMode, SPIN_BUDGET};
use mavlink::dialects::common::{
    MavCmd, MavMessage, MavParamType, MavResult, COMMAND_ACK_DATA, COMMAND_LONG_DATA, PARAM_SET_DATA, PARAM_VALUE_DATA,
};
use mavlink::MavHeader;
use nalgebra::Vector4;
use plant::rotors::ActuatorModel;
use plant::ActuatorInput;
use std::fmt;
use std::io::{self, Write};
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// MAVLink system id of the simulated vehicle's sensors.
pub const SYSTEM_ID: u32 = 1;
/// Poll period while idle, and the longest the server blocks without checking for a stop.
pub const POLL: Duration = Duration::from_millis(100);
/// How long a `--speed max` plant polls for the answer before blocking: long against the
/// autopilot's few µs of work, short enough that a stalled autopilot costs no CPU.
pub const MAX_SPEED_SPIN: Duration = Duration::from_millis(2);
const _: () = assert!(MAX_SPEED_SPIN.as_nanos() > SPIN_BUDGET.as_nanos());
/// Largest datagram read (bigger ones are truncated and counted as garbage unless a frame fits).
const RX_BUFFER: usize = 65_536;

/// A line on stdout (the plant's event log: injected failures, parameter changes). A closed
/// stdout must not stop the plant: the line is then lost.
pub fn say(line: &str) {
    let mut out = io::stdout().lock();
    if writeln!(out, "{line}").and_then(|()| out.flush()).is_err() {
        // Nobody is reading.
    }
}

/// A request of the autopilot to the plant (module docs).
#[derive(Clone, Debug, PartialEq)]
pub enum Request {
    Param(PARAM_SET_DATA),
    Command(COMMAND_LONG_DATA),
}

/// True for a frame addressed to the plant itself.
fn for_plant(system: u8, component: u8) -> bool {
    u32::from(system) == SYSTEM_ID && component == SIM_COMPONENT_ID
}

/// A line on stderr. A closed or failing stderr must not stop the plant (`eprintln!` would
/// panic): the line is then lost.
pub fn note(line: &str) {
    let mut err = io::stderr().lock();
    if writeln!(err, "{line}").is_err() {
        // Nothing else to tell it to.
    }
}

/// Link settings.
#[derive(Clone, Copy, Debug)]
pub struct LinkConfig {
    /// Wall time to wait for an answer before resending the step.
    pub timeout: Duration,
    pub speed: Speed,
    /// Stop once simulated time reaches this, s.
    pub max_time: Option<f64>,
    /// Whether waiting for the answer may spin (`Always` when the autopilot runs on another
    /// CPU that this process was pinned away from).
    pub spin: SpinMode,
    /// Send each message of a step as its own datagram (Gazebo-style) instead of all of a
    /// step's frames in one datagram (the default: one wake-up and one read per step for the
    /// autopilot; PX4 and any MAVLink UDP reader parse several frames per datagram).
    pub split: bool,
    /// Wall time without a frame from the peer after which it counts as dead and another
    /// address may take the link over with a HEARTBEAT.
    pub peer_timeout: Duration,
    /// UDP or TCP ([`crate::wire`]).
    pub transport: Transport,
    /// `None`: strict lockstep (wait for every answer, resending). `Some(w)`: a plant that
    /// does not wait: after `w` of wall time without the answer the step is integrated with
    /// the motors off, counted as `missed`, and the next step is sent.
    pub reply_window: Option<Duration>,
}

/// Default of [`LinkConfig::peer_timeout`]: long against any pause of a live autopilot (it
/// answers every step, and heartbeats every second while the plant is silent), short enough
/// that a restarted one gets the plant within a few seconds.
pub const PEER_TIMEOUT: Duration = Duration::from_secs(3);

impl Default for LinkConfig {
    fn default() -> Self {
        Self {
            timeout: Duration::from_millis(50),
            speed: Speed::Factor(1.0),
            max_time: None,
            spin: SpinMode::Auto,
            split: false,
            peer_timeout: PEER_TIMEOUT,
            transport: Transport::Udp,
            reply_window: None,
        }
    }
}

/// What happened on the link.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    /// Answered (integrated) steps.
    pub steps: u64,
    /// Steps sent again after a timeout.
    pub resends: u64,
    /// HIL_ACTUATOR_CONTROLS for another step's time.
    pub stale: u64,
    /// Datagrams without a valid MAVLink frame.
    pub garbage: u64,
    /// Valid frames of the peer's of other message types.
    pub other: u64,
    /// Valid frames from an address that is not the peer (while the peer is alive, or not a
    /// HEARTBEAT once it is dead): ignored.
    pub intruder: u64,
    /// Times another address took over the link from a dead peer.
    pub takeovers: u64,
    /// Sends the kernel refused (the step is resent after the timeout).
    pub send_errors: u64,
    /// TCP connections refused while the peer was alive.
    pub refused: u64,
    /// Steps integrated without an answer, the motors off (`--reply-window-ms`).
    pub missed: u64,
    /// Answers that came for a step already integrated without them (`--reply-window-ms`):
    /// dropped with the requests in their datagram.
    pub late: u64,
}

impl fmt::Display for Counters {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "steps={} resends={} stale={} garbage={} other={} intruder={} takeovers={} send_errors={} refused={} missed={} late={}",
            self.steps,
            self.resends,
            self.stale,
            self.garbage,
            self.other,
            self.intruder,
            self.takeovers,
            self.send_errors,
            self.refused,
            self.missed,
            self.late
        )
    }
}

/// The encoded datagrams of the current step, kept for byte-identical resends.
#[derive(Debug, Default)]
struct StepDatagrams {
    bytes: Vec<u8>,
    ends: Vec<usize>,
    sequence: u8,
}

impl StepDatagrams {
    fn clear(&mut self) {
        self.bytes.clear();
        self.ends.clear();
    }

    fn push(&mut self, msg: &MavMessage) {
        let header = MavHeader { system_id: SYSTEM_ID, component_id: SIM_COMPONENT_ID, sequence: self.sequence };
        self.sequence = self.sequence.wrapping_add(1);
        append(&mut self.bytes, header, msg);
        self.ends.push(self.bytes.len());
    }

    /// The datagrams, in send order.
    #[cfg(test)]
    fn slices(&self) -> Vec<&[u8]> {
        let mut start = 0;
        self.ends
            .iter()
            .map(|&end| {
                let s = &self.bytes[start..end];
                start = end;
                s
            })
            .collect()
    }
}

/// What one received datagram amounts to.
#[derive(Debug, Default)]
struct Classified {
    answer: Option<Actuation>,
    /// A HIL_ACTUATOR_CONTROLS of another step came with it (its requests are dropped).
    stale_answer: bool,
    wrench: bool,
    new_peer: bool,
    requests: Vec<Request>,
}

/// The plant's input for what the autopilot commands: disarmed is zero rotor commands (which
/// the ideal-wrench plant maps to zero thrust and torque).
pub fn plant_input(a: Actuation) -> ActuatorInput {
    match a {
        Actuation::Off => ActuatorInput::Motors(Vector4::zeros()),
        Actuation::Motors(m) => ActuatorInput::Motors(Vector4::from(m)),
        Actuation::Wrench { thrust, torque } => ActuatorInput::Wrench { thrust, torque },
    }
}

/// The lockstep server (see the module docs).
pub struct LockstepServer {
    wire: Wire,
    sim: Simulation,
    cfg: LinkConfig,
    peer: Option<SocketAddr>,
    /// When the last valid frame from the peer arrived (wall time).
    peer_seen: Option<Instant>,
    /// The last intruding address reported on stderr (each new one is reported once).
    intruder_seen: Option<SocketAddr>,
    counters: Counters,
    pacer: Pacer,
    tx: StepDatagrams,
    rx: Vec<u8>,
    log: Option<TruthLog<Box<dyn Write + Send>>>,
    warned_wrench: bool,
    /// Requests waiting for the next step boundary, and the answers for the next step.
    requests: Vec<Request>,
    replies: Vec<MavMessage>,
}

impl LockstepServer {
    /// Binds `addr` for `sim`.
    pub fn bind(addr: SocketAddr, sim: Simulation, cfg: LinkConfig) -> io::Result<Self> {
        let wire = Wire::bind(addr, cfg.transport, cfg.spin)?;
        Ok(Self {
            wire,
            sim,
            cfg,
            peer: None,
            peer_seen: None,
            intruder_seen: None,
            counters: Counters::default(),
            pacer: Pacer::new(cfg.speed),
            tx: StepDatagrams::default(),
            rx: vec![0; RX_BUFFER],
            log: None,
            warned_wrench: false,
            requests: Vec::new(),
            replies: Vec::new(),
        })
    }

    /// Writes the truth CSV to `out` ([`crate::truth_log`]).
    pub fn set_log(&mut self, out: Box<dyn Write + Send>) -> io::Result<()> {
        self.log = Some(TruthLog::new(out)?);
        Ok(())
    }

    /// The bound address (the real port when bound to port 0).
    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.wire.local_addr()
    }

    pub fn counters(&self) -> Counters {
        Counters { refused: self.wire.refused(), ..self.counters }
    }

    pub fn simulation(&self) -> &Simulation {
        &self.sim
    }

    pub fn peer(&self) -> Option<SocketAddr> {
        self.peer
    }

    /// Runs until `stop` is set or `max_time` is reached; flushes the log and returns the
    /// counters.
    pub fn run(&mut self, stop: &AtomicBool) -> io::Result<Counters> {
        let result = self.run_inner(stop);
        if let Some(log) = &mut self.log {
            log.flush()?;
        }
        result.map(|()| self.counters())
    }

    fn run_inner(&mut self, stop: &AtomicBool) -> io::Result<()> {
        self.log_row()?;
        if !self.wait_for_peer(stop)? {
            return Ok(());
        }
        loop {
            let t = self.sim.time();
            if stop.load(Ordering::Relaxed) || self.cfg.max_time.is_some_and(|m| t >= m - 1e-12) {
                return Ok(());
            }
            self.encode_step();
            self.pacer.wait_for(t);
            self.send_step();
            let Some((input, resent)) = self.await_answer(stop)? else { return Ok(()) };
            self.apply_requests();
            self.sim.advance(input);
            self.counters.steps += 1;
            self.log_row()?;
            if resent {
                self.pacer.reanchor(self.sim.time());
            }
        }
    }

    fn log_row(&mut self) -> io::Result<()> {
        match &mut self.log {
            Some(log) => log.row(self.sim.time(), self.sim.state()),
            None => Ok(()),
        }
    }

    /// Polls until some client sends a valid frame; false if stopped first.
    fn wait_for_peer(&mut self, stop: &AtomicBool) -> io::Result<bool> {
        while self.peer.is_none() {
            if stop.load(Ordering::Relaxed) {
                return Ok(false);
            }
            match self.receive(POLL)? {
                // Not an answer: step 0 has not been sent yet.
                Some(Incoming::Datagram(n, src)) => {
                    self.classify(n, src, u64::MAX);
                }
                Some(Incoming::Connected(src)) => self.connected(src),
                Some(Incoming::Closed) | None => {}
            }
        }
        self.pacer.reanchor(self.sim.time());
        Ok(true)
    }

    fn encode_step(&mut self) {
        let m = self.sim.messages();
        self.tx.clear();
        if let Some(gps) = m.gps {
            self.tx.push(&MavMessage::HIL_GPS(gps));
        }
        if let Some(state) = m.state {
            self.tx.push(&MavMessage::HIL_STATE_QUATERNION(state));
        }
        if let Some(odometry) = m.odometry {
            self.tx.push(&MavMessage::ODOMETRY(odometry));
        }
        if let Some(battery) = m.battery {
            self.tx.push(&MavMessage::BATTERY_STATUS(battery));
        }
        for reply in self.replies.drain(..) {
            self.tx.push(&reply);
        }
        self.tx.push(&MavMessage::DEBUG_FLOAT_ARRAY(m.truth));
        self.tx.push(&MavMessage::HIL_SENSOR(m.sensor));
    }

    /// Applies the autopilot's requests at this step boundary and queues their answers.
    fn apply_requests(&mut self) {
        let t = self.sim.time();
        for request in std::mem::take(&mut self.requests) {
            let reply = match request {
                Request::Param(p) => self.set_param(&p, t),
                Request::Command(c) => Some(self.command(&c, t)),
            };
            self.replies.extend(reply);
        }
    }

    /// A `SIM_*` PARAM_SET: PARAM_VALUE with the value in force; nothing for an unknown name
    /// (no value to echo: the autopilot's wait runs out and it says so).
    fn set_param(&mut self, p: &PARAM_SET_DATA, t: f64) -> Option<MavMessage> {
        let name = p.param_id.to_str().unwrap_or("").trim_end_matches('\0').to_string();
        let Some(param) = SimParam::from_name(&name) else {
            say(&format!("sitl: t={t:.3} s: unknown parameter {name} ignored"));
            return None;
        };
        let before = self.sim.world().get(param);
        let value = match self.sim.set_param(param, f64::from(p.param_value)) {
            Ok(v) if v != before => {
                say(&format!("sitl: t={t:.3} s: {name} = {v} (was {before})"));
                v
            }
            Ok(v) => v,
            Err(old) => {
                say(&format!("sitl: t={t:.3} s: {name} = {} refused (out of range), stays {old}", p.param_value));
                old
            }
        };
        Some(MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value: value as f32,
            param_count: SIM_PARAMS.len() as u16,
            param_index: param as u16,
            param_id: p.param_id,
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        }))
    }

    /// A COMMAND_LONG to the plant: MAV_CMD_INJECT_FAILURE, or UNSUPPORTED.
    fn command(&mut self, c: &COMMAND_LONG_DATA, t: f64) -> MavMessage {
        let failure = (c.command == MavCmd::MAV_CMD_INJECT_FAILURE).then(|| failure_of(c.param1, c.param2)).flatten();
        let instance = if c.param3.is_finite() && (0.0..=f32::from(u8::MAX)).contains(&c.param3) {
            Some(c.param3 as u8)
        } else {
            None
        };
        let result = match (failure, instance) {
            (Some((unit, kind)), Some(i)) => {
                let what = describe_failure(unit, kind, i);
                if self.sim.inject(unit, kind, i) {
                    say(&format!("sitl: t={t:.3} s: failure injected: {what}"));
                    MavResult::MAV_RESULT_ACCEPTED
                } else {
                    say(&format!("sitl: t={t:.3} s: failure {what} not supported"));
                    MavResult::MAV_RESULT_UNSUPPORTED
                }
            }
            _ => {
                say(&format!("sitl: t={t:.3} s: command {:?} not supported", c.command));
                MavResult::MAV_RESULT_UNSUPPORTED
            }
        };
        MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
            command: c.command,
            result,
            progress: 0,
            result_param2: 0,
            target_system: SYSTEM_ID as u8,
            target_component: 1,
        })
    }

    /// Sends the cached datagrams of the current step to the peer, in one system call where
    /// possible ([`LockstepSocket::send_batch`]). A failed send is counted, not fatal: the step
    /// is resent after the timeout.
    fn send_step(&mut self) {
        let Some(peer) = self.peer else { return };
        if self.wire.send_step(&self.tx.bytes, &self.tx.ends, self.cfg.split, peer).is_err() {
            self.counters.send_errors += 1;
        }
    }

    /// Waits for the current step's answer, resending on timeouts (or, with a reply window,
    /// giving up on it: the motors off). Returns the input and whether a resend happened, or
    /// `None` when stopped.
    fn await_answer(&mut self, stop: &AtomicBool) -> io::Result<Option<(ActuatorInput, bool)>> {
        let time_usec = self.sim.time_usec();
        let wait = self.cfg.reply_window.unwrap_or(self.cfg.timeout);
        let mut deadline = Instant::now() + wait;
        let mut resent = false;
        loop {
            if stop.load(Ordering::Relaxed) {
                return Ok(None);
            }
            let now = Instant::now();
            if now >= deadline {
                if self.cfg.reply_window.is_some() {
                    self.counters.missed += 1;
                    return Ok(Some((plant_input(Actuation::Off), false)));
                }
                self.send_step();
                self.counters.resends += 1;
                resent = true;
                deadline = now + self.cfg.timeout;
                continue;
            }
            let (n, src) = match self.receive(deadline - now)? {
                Some(Incoming::Datagram(n, src)) => (n, src),
                Some(Incoming::Connected(src)) => {
                    // A new connection: the peer now. It gets the current step at once.
                    self.connected(src);
                    self.pacer.reanchor(self.sim.time());
                    self.send_step();
                    deadline = Instant::now() + wait;
                    continue;
                }
                Some(Incoming::Closed) => {
                    self.peer_seen = None;
                    continue;
                }
                None => continue,
            };
            let mut r = self.classify(n, src, time_usec);
            if !r.stale_answer {
                self.requests.append(&mut r.requests);
            }
            if r.new_peer {
                // A restarted autopilot: give it the current step now, without catching up.
                self.pacer.reanchor(self.sim.time());
                self.send_step();
                deadline = Instant::now() + wait;
            }
            if let Some(answer) = r.answer {
                if r.wrench && !self.warned_wrench && self.sim.plant().actuator().model == ActuatorModel::Rotors {
                    self.warned_wrench = true;
                    note("sitl: warning: wrench-mode controls on a rotor plant: the rotors get no command");
                }
                return Ok(Some((plant_input(answer), resent)));
            }
        }
    }

    /// A TCP connection from `src` is the peer now (the wire refuses one while the peer is
    /// alive).
    fn connected(&mut self, src: SocketAddr) {
        if let Some(old) = self.peer {
            self.counters.takeovers += 1;
            note(&format!("sitl: new peer {src} (was {old})"));
        }
        self.peer = Some(src);
        self.peer_seen = Some(Instant::now());
    }

    /// True while the peer sent a valid frame within the peer timeout.
    fn peer_alive(&self) -> bool {
        self.peer.is_some() && self.peer_seen.is_some_and(|seen| seen.elapsed() <= self.cfg.peer_timeout)
    }

    /// What arrives within `timeout`, or `None`. A free-running plant (`--speed max`) spins
    /// for the answer up to [`MAX_SPEED_SPIN`], so the autopilot's own short spins always
    /// find it awake; a plant behind its pace spins adaptively; one on schedule only blocks.
    fn receive(&mut self, timeout: Duration) -> io::Result<Option<Incoming>> {
        let spin = if self.cfg.speed == Speed::Max {
            Spin::Fixed(MAX_SPEED_SPIN)
        } else if self.pacer.behind() {
            Spin::Adaptive { peer_fast: true }
        } else {
            Spin::Fixed(Duration::ZERO)
        };
        let alive = self.peer_alive();
        let got = self.wire.receive(&mut self.rx, timeout, spin, alive)?;
        self.counters.garbage += self.wire.take_garbage();
        Ok(got)
    }

    /// Parses datagram `rx[..n]` from `src` and updates the peer and the counters (see the
    /// module docs: one session per peer, taken over only from a dead peer by a HEARTBEAT).
    fn classify(&mut self, n: usize, src: SocketAddr, time_usec: u64) -> Classified {
        let now = Instant::now();
        let mut r = Classified::default();
        let from_peer = self.peer == Some(src);
        let peer_dead =
            self.peer.is_none() || self.peer_seen.is_none_or(|seen| now.duration_since(seen) > self.cfg.peer_timeout);
        // Without a peer any valid frame opens the session; a dead peer's session is taken over
        // by a HEARTBEAT only.
        let first = self.peer.is_none();
        let mut accepted = from_peer;
        let window = self.cfg.reply_window.is_some();
        let counters = &mut self.counters;
        let on_message = |_, msg| {
            if !accepted {
                if first || (peer_dead && matches!(msg, MavMessage::HEARTBEAT(_))) {
                    accepted = true;
                    r.new_peer = true;
                } else {
                    counters.intruder += 1;
                    return;
                }
            }
            match msg {
                MavMessage::HIL_ACTUATOR_CONTROLS(c) if r.answer.is_none() && c.time_usec == time_usec => {
                    r.answer = Some(Actuation::decode(&c));
                    r.wrench = is_wrench(&c);
                }
                MavMessage::HIL_ACTUATOR_CONTROLS(c) => {
                    if window && c.time_usec < time_usec {
                        counters.late += 1;
                    } else {
                        counters.stale += 1;
                    }
                    r.stale_answer = true;
                }
                MavMessage::PARAM_SET(p) if for_plant(p.target_system, p.target_component) => {
                    r.requests.push(Request::Param(p));
                }
                MavMessage::COMMAND_LONG(c) if for_plant(c.target_system, c.target_component) => {
                    r.requests.push(Request::Command(c));
                }
                _ => counters.other += 1,
            }
        };
        // A command the dialect does not know is no business of the plant's.
        let tally = for_each_frame(&self.rx[..n], on_message, |_| {});
        if tally.messages == 0 {
            self.counters.garbage += 1;
        }
        if accepted {
            self.peer_seen = Some(now);
        } else if tally.messages > 0 && self.intruder_seen != Some(src) {
            self.intruder_seen = Some(src);
            let peer = self.peer.map_or_else(String::new, |p| p.to_string());
            note(&format!("sitl: ignoring {src}: the link belongs to {peer} while it is alive"));
        }
        if r.new_peer {
            if let Some(old) = self.peer {
                self.counters.takeovers += 1;
                note(&format!("sitl: new peer {src} (was {old}, silent for more than {:?})", self.cfg.peer_timeout));
            }
            self.peer = Some(src);
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::HEARTBEAT_DATA;

    #[test]
    fn disarmed_answers_stop_the_rotors_and_wrenches_pass_through() {
        assert_eq!(plant_input(Actuation::Off), ActuatorInput::Motors(Vector4::zeros()));
        assert_eq!(
            plant_input(Actuation::Motors([0.1, 0.2, 0.3, 0.4])),
            ActuatorInput::Motors(Vector4::new(0.1, 0.2, 0.3, 0.4))
        );
        let torque = nalgebra::Vector3::new(0.1, -0.2, 0.3);
        assert_eq!(
            plant_input(Actuation::Wrench { thrust: 20.0, torque }),
            ActuatorInput::Wrench { thrust: 20.0, torque }
        );
    }

    #[test]
    fn step_datagrams_are_split_per_message() {
        let mut d = StepDatagrams::default();
        d.push(&MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()));
        d.push(&MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()));
        let parts = d.slices();
        assert_eq!(parts.len(), 2);
        assert_eq!(parts[0].len() + parts[1].len(), d.bytes.len());
        let tally = for_each_frame(parts[1], |h, _| assert_eq!(h.sequence, 1), |_| {});
        assert_eq!(tally.messages, 1);
    }

    #[test]
    fn counters_print_on_one_line() {
        let c = Counters {
            steps: 5,
            resends: 1,
            stale: 2,
            garbage: 3,
            other: 4,
            intruder: 7,
            takeovers: 8,
            send_errors: 6,
            refused: 9,
            missed: 10,
            late: 11,
        };
        assert_eq!(
            c.to_string(),
            "steps=5 resends=1 stale=2 garbage=3 other=4 intruder=7 takeovers=8 send_errors=6 refused=9 missed=10 late=11"
        );
    }
}
