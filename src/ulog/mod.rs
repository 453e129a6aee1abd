//! Flight logs in PX4's ULog format (pyulog, PlotJuggler and Flight Review read them), and
//! reading them back ([`reader`]).
//!
//! [`FlightLog`] is owned by the lockstep thread: once per step ([`FlightLog::step`]) it
//! decides from `SDLOG_MODE` and the arming state whether a log runs, and encodes the due
//! topics ([`topics`], filled from the pilot by [`sample`]) into a buffer; STATUSTEXTs
//! ([`FlightLog::outbox`]) become logged strings and parameter writes `P` messages. Full
//! buffers go to the writer thread ([`writer`]), which owns the files ([`files`]): the
//! lockstep thread never touches the disk and never waits for it. When the writer's queue is
//! full the buffer's data is dropped and a dropout (`O`) message marks the gap (counted,
//! reported at the end; the queue holds seconds of data, so a working disk never drops).
//!
//! Every timestamp is simulated time (µs), and nothing in the data section depends on the
//! wall clock: the same flight gives the same bytes at any `--speed`. Only the file's name
//! (the UTC wall clock at its start) tells when it was flown.

pub mod encoder;
pub mod files;
pub mod reader;
pub mod sample;
pub mod topics;
pub mod writer;

use crate::control::Measurement;
use crate::link::ground::Outbox;
use crate::params::{Param, ParamStore, ParamType};
use crate::pilot::Pilot;
use encoder::Record;
use hil::geo::Home;
use hil::Actuation;
use mavlink::dialects::common::MavMessage;
use std::collections::VecDeque;
use std::path::PathBuf;
use topics::{Layout, TopicId, TOPICS};
use writer::{Writer, CHUNK};

/// A sync message this often (µs of simulated time).
const SYNC_PERIOD_USEC: u64 = 1_000_000;
/// STATUSTEXTs kept while no log runs, for the log that the next step may start (the
/// "Armed" of the command that starts it).
const PENDING_LINES: usize = 64;

/// What the log says about its flight (`I` messages) and where it goes.
#[derive(Clone, Debug, Default)]
pub struct LogConfig {
    /// `--log-dir`: files go to `<log_dir>/log/<date>/<time>.ulg`.
    pub log_dir: PathBuf,
    /// The local frame's origin (vehicle_local_position.ref_*).
    pub home: Home,
    /// How the plant was started (`sim_args` info, for replay).
    pub sim_args: String,
    /// More info strings for the header (how the autopilot was started, for replay).
    pub info: Vec<(String, String)>,
}

/// `SDLOG_MODE`: when logs start and stop (PX4's values).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LogMode {
    /// -1: never.
    Disabled,
    /// 0 (and 3, PX4's "RC AUX1", which this vehicle has not): from arming to disarm.
    ArmToDisarm,
    /// 1: from boot until the first disarm, then from arming to disarm.
    BootToDisarm,
    /// 2: from boot until shutdown.
    BootToShutdown,
    /// 4: from the first arming until shutdown.
    ArmToShutdown,
}

impl LogMode {
    pub fn from_param(v: i32) -> Self {
        match v {
            i32::MIN..=-1 => LogMode::Disabled,
            1 => LogMode::BootToDisarm,
            2 => LogMode::BootToShutdown,
            4 => LogMode::ArmToShutdown,
            _ => LogMode::ArmToDisarm,
        }
    }

    fn starts_at_boot(self) -> bool {
        matches!(self, LogMode::BootToDisarm | LogMode::BootToShutdown)
    }

    fn starts_at_arming(self) -> bool {
        !matches!(self, LogMode::Disabled)
    }

    fn stops_at_disarm(self) -> bool {
        matches!(self, LogMode::ArmToDisarm | LogMode::BootToDisarm)
    }
}

/// The encoding buffer: data messages with their subscriptions.
pub struct Sink {
    buf: Vec<u8>,
    /// Field bytes of each topic's sample (checked in debug builds).
    sizes: Vec<usize>,
    /// Topics subscribed (`A`) in this file since the last dropout.
    added: Vec<bool>,
    /// Timestamp of the buffer's first sample.
    first_ts: Option<u64>,
    /// A dropout message waits at the start of the buffer for its duration.
    dropout: bool,
}

impl Sink {
    /// Writes one sample of `topic` at `t`, subscribing the topic first if needed; `fill`
    /// writes its fields in the order of its format.
    #[inline]
    pub fn write(&mut self, topic: TopicId, t: u64, fill: impl FnOnce(&mut Record)) {
        let id = topic as usize;
        if !self.added[id] {
            encoder::add_logged(&mut self.buf, 0, topic.msg_id(), topic.def().name);
            self.added[id] = true;
        }
        self.first_ts.get_or_insert(t);
        let size = encoder::data(&mut self.buf, topic.msg_id(), fill);
        debug_assert_eq!(size, self.sizes[id], "{}: the fields written do not match its format", topic.def().name);
    }

    /// Starts a new buffer (`buf`, emptied).
    fn next_buffer(&mut self, buf: Vec<u8>) {
        self.buf = buf;
        self.buf.clear();
        self.first_ts = None;
        self.dropout = false;
    }

    /// Starts a new buffer and forgets the subscriptions (a new file, or after a dropout).
    fn reset(&mut self, buf: Vec<u8>) {
        self.next_buffer(buf);
        self.added.iter_mut().for_each(|a| *a = false);
    }
}

/// The next due time of a topic group.
#[derive(Clone, Copy, Debug, Default)]
struct Schedule {
    /// µs between samples; 0 every step.
    period: u64,
    next: u64,
}

impl Schedule {
    fn due(&mut self, t: u64) -> bool {
        if self.period == 0 {
            return true;
        }
        if t < self.next {
            return false;
        }
        self.next = (t / self.period + 1) * self.period;
        true
    }

    fn set_rate(&mut self, hz: f64) {
        self.period = if hz > 0.0 { (1e6 / hz).round() as u64 } else { 0 };
        self.next = 0;
    }
}

/// Counts of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    /// Logs started.
    pub files: usize,
    /// Buffers dropped because the writer's queue was full, and their bytes.
    pub dropped_chunks: usize,
    pub dropped_bytes: usize,
}

/// The flight log of one vehicle (see the module docs).
pub struct FlightLog {
    config: LogConfig,
    layouts: Vec<Layout>,
    writer: Option<Writer>,
    sink: Sink,
    logging: bool,
    /// Disarmed at the last step: stop at this one (after the STATUSTEXTs of that step).
    stop_next: bool,
    was_armed: bool,
    booted: bool,
    last_time: u64,
    inner: Schedule,
    outer: Schedule,
    status: Schedule,
    /// `sim_truth`, at the rate-loop topics' rate.
    truth_schedule: Schedule,
    /// `estimator_error`, at the position loop topics' rate.
    error_schedule: Schedule,
    next_sync: u64,
    /// The parameters as last logged, and the pilot's generation of them.
    params: ParamStore,
    params_generation: u64,
    /// STATUSTEXTs while no log runs: (time, level, text).
    pending: VecDeque<(u64, u8, String)>,
    /// Arrival time of the sticks last logged.
    sticks_at: Option<f64>,
    /// vehicle_status as last logged (it is also written when it changes).
    last_status: Option<(u8, u8, bool)>,
    /// Start of the data lost since the last buffer that reached the writer.
    dropped_since: Option<u64>,
    pub counters: Counters,
}

impl FlightLog {
    /// Starts the writer thread (a thread that cannot start loses the logs, not the flight).
    pub fn new(config: LogConfig) -> Self {
        let writer = Writer::spawn(config.log_dir.clone())
            .map_err(|e| tracing::warn!("ulog: cannot start the writer thread: {e}; no flight logs"))
            .ok();
        let layouts = topics::layouts();
        let sink = Sink {
            buf: Vec::new(),
            sizes: layouts.iter().map(|l| l.size).collect(),
            added: vec![false; TOPICS.len()],
            first_ts: None,
            dropout: false,
        };
        Self {
            config,
            layouts,
            writer,
            sink,
            logging: false,
            stop_next: false,
            was_armed: false,
            booted: false,
            last_time: 0,
            inner: Schedule::default(),
            outer: Schedule::default(),
            status: Schedule::default(),
            truth_schedule: Schedule::default(),
            error_schedule: Schedule::default(),
            next_sync: 0,
            params: ParamStore::default(),
            params_generation: u64::MAX,
            pending: VecDeque::new(),
            sticks_at: None,
            last_status: None,
            dropped_since: None,
            counters: Counters::default(),
        }
    }

    /// The geodetic origin of the local frame changed (the plant's first fix): global
    /// positions are logged against it from now on.
    pub fn set_home(&mut self, home: Home) {
        self.config.home = home;
    }

    /// True while a log is being written.
    pub fn logging(&self) -> bool {
        self.logging
    }

    /// The file being written now, if any (once the writer has created it).
    pub fn current_file(&self) -> Option<PathBuf> {
        self.writer.as_ref().and_then(Writer::current)
    }

    /// One lockstep step at `t` (µs), after the pilot's: starts or stops the log as
    /// `SDLOG_MODE` says and writes the topics due.
    pub fn step(&mut self, t: u64, pilot: &Pilot, cmd: &Actuation) {
        if self.logging && t < self.last_time {
            // The simulator restarted at time zero: a file's timestamps only go forward.
            self.stop();
            self.start(t, pilot);
        }
        self.last_time = t;
        if self.stop_next {
            self.stop();
        }
        let mode = LogMode::from_param(pilot.params().get(Param::SDLOG_MODE) as i32);
        let armed = pilot.armed();
        if !self.booted {
            self.booted = true;
            if mode.starts_at_boot() {
                self.start(t, pilot);
            }
        }
        if armed && !self.was_armed && !self.logging && mode.starts_at_arming() {
            self.start(t, pilot);
        }
        if !armed && self.was_armed && self.logging && mode.stops_at_disarm() {
            self.stop_next = true;
        }
        self.was_armed = armed;
        if !self.logging {
            self.pending.clear();
            return;
        }
        self.write_pending();
        if pilot.params_generation() != self.params_generation {
            self.params_changed(pilot);
        }
        if t >= self.next_sync {
            encoder::sync(&mut self.sink.buf);
            self.next_sync = (t / SYNC_PERIOD_USEC + 1) * SYNC_PERIOD_USEC;
        }
        self.topics(t, pilot, cmd);
        if self.sink.buf.len() >= CHUNK {
            self.hand_over();
        }
    }

    /// Every STATUSTEXT in `out` (what the autopilot sends) as a logged string at the time
    /// of the last step, its severity as the level.
    pub fn outbox(&mut self, out: &Outbox) {
        for (_, msg) in out.messages() {
            let MavMessage::STATUSTEXT(s) = msg else { continue };
            let text = s.text.to_str().unwrap_or("<not UTF-8>").trim_end_matches('\0');
            let level = encoder::level_of_severity(s.severity as u8);
            if self.logging {
                encoder::logged_string(&mut self.sink.buf, level, self.last_time, text);
            } else {
                if self.pending.len() == PENDING_LINES {
                    self.pending.pop_front();
                }
                self.pending.push_back((self.last_time, level, text.to_string()));
            }
        }
    }

    /// The plant's truth report of the step at `t` (the `sim_truth` topic, at the rate-loop
    /// topics' rate).
    pub fn truth(&mut self, t: u64, truth: &crate::link::sim::SimTruth) {
        if self.logging && self.truth_schedule.due(t) {
            self.sink.write(TopicId::SimTruth, t, |r| {
                r.u64(t).f32s(truth.inertia).f32s(truth.disturbance);
            });
        }
    }

    /// The flown estimate `flown` against the truth `truth` at step `t` (`estimator_error`).
    pub fn estimator_error(&mut self, t: u64, flown: &Measurement, truth: &Measurement, source: u8, valid: bool) {
        if self.logging && self.error_schedule.due(t) {
            let d = |a: &crate::control::V3, b: &crate::control::V3| [a.x - b.x, a.y - b.y, a.z - b.z];
            let mut euler = d(&flown.euler, &truth.euler);
            euler[2] = (euler[2] + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
            self.sink.write(TopicId::EstimatorError, t, |r| {
                r.u64(t).f32s(euler).f32s(d(&flown.rates, &truth.rates));
                r.f32s(d(&flown.position, &truth.position)).f32s(d(&flown.velocity, &truth.velocity));
                r.u8(source).u8(u8::from(valid));
            });
        }
    }

    /// Journal records of the replay (`crate::replay`), as `replay_input` samples; false (and
    /// nothing written) while no log runs.
    pub fn journal(&mut self, records: &[crate::replay::Record]) -> bool {
        if !self.logging {
            return false;
        }
        for record in records {
            for (piece, more) in crate::replay::recording::pieces(&record.bytes) {
                self.sink.write(TopicId::ReplayInput, record.time_usec, |r| {
                    r.u64(record.time_usec).u64(record.steps).u16(piece.len() as u16).u8(u8::from(more));
                    r.u8s(piece, crate::replay::recording::CHUNK);
                });
            }
        }
        true
    }

    /// Closes the log (if one runs) and waits for the writer.
    pub fn finish(&mut self) {
        if self.logging {
            self.stop();
        }
        if let Some(mut w) = self.writer.take() {
            w.finish();
            let c = self.counters;
            tracing::info!(
                "ulog: {} logs, {} bytes written, {} buffers ({} bytes) dropped",
                c.files,
                w.written(),
                c.dropped_chunks,
                c.dropped_bytes
            );
        }
    }

    /// The topics due at `t`.
    fn topics(&mut self, t: u64, pilot: &Pilot, cmd: &Actuation) {
        if self.inner.due(t) {
            sample::inner(&mut self.sink, t, pilot, cmd);
        }
        if self.outer.due(t) {
            sample::outer(&mut self.sink, t, pilot, &self.config.home);
        }
        let status = sample::status_of(pilot);
        if self.status.due(t) {
            sample::status(&mut self.sink, t, pilot);
        } else if self.last_status != Some(status) {
            sample::vehicle_status(&mut self.sink, t, status);
        }
        self.last_status = Some(status);
        let sticks_at = pilot.sticks().map(|(_, at)| at);
        if sticks_at != self.sticks_at {
            self.sticks_at = sticks_at;
            sample::sticks(&mut self.sink, t, pilot);
        }
    }

    fn write_pending(&mut self) {
        for (t, level, text) in self.pending.drain(..) {
            encoder::logged_string(&mut self.sink.buf, level, t, &text);
        }
    }

    /// The parameters that changed since the last look, as `P` messages.
    fn params_changed(&mut self, pilot: &Pilot) {
        self.params_generation = pilot.params_generation();
        for (p, v) in pilot.params().iter() {
            if v.to_bits() != self.params.get(p).to_bits() {
                parameter(&mut self.sink.buf, p, v);
            }
        }
        self.params = pilot.params().clone();
        self.set_rates();
    }

    fn set_rates(&mut self) {
        self.inner.set_rate(self.params.get(Param::SDLOG_RATE_INNER));
        self.truth_schedule.set_rate(self.params.get(Param::SDLOG_RATE_INNER));
        self.outer.set_rate(self.params.get(Param::SDLOG_RATE_OUTER));
        self.error_schedule.set_rate(self.params.get(Param::SDLOG_RATE_OUTER));
        self.status.set_rate(self.params.get(Param::SDLOG_RATE_STAT));
    }

    /// The header and definitions of a log starting at `t`.
    fn head(&self, t: u64, params: &ParamStore) -> Vec<u8> {
        let mut head = Vec::with_capacity(16 << 10);
        encoder::file_header(&mut head, t);
        for (topic, layout) in TOPICS.iter().zip(&self.layouts) {
            encoder::format(&mut head, topic.name, &layout.format);
        }
        encoder::info_str(&mut head, "sys_name", "autopilot");
        encoder::info_str(&mut head, "ver_sw", env!("CARGO_PKG_VERSION"));
        encoder::info_str(&mut head, "ver_hw", "SITL");
        encoder::info_str(&mut head, "sim_args", &self.config.sim_args);
        for (key, value) in &self.config.info {
            encoder::info_str(&mut head, key, value);
        }
        for (p, v) in params.iter() {
            parameter(&mut head, p, v);
        }
        head
    }

    /// Starts a log at step `t`.
    fn start(&mut self, t: u64, pilot: &Pilot) {
        let Some(w) = &self.writer else { return };
        let params = pilot.params();
        let dirs_max = params.get(Param::SDLOG_DIRS_MAX).max(0.0) as usize;
        w.start(crate::runtime::unix_time_usec(), dirs_max, self.head(t, params));
        self.sink.reset(w.buffer());
        self.params = params.clone();
        self.params_generation = pilot.params_generation();
        self.set_rates();
        (self.logging, self.stop_next, self.next_sync) = (true, false, 0);
        (self.sticks_at, self.last_status, self.dropped_since) = (None, None, None);
        self.counters.files += 1;
    }

    /// Closes the log.
    fn stop(&mut self) {
        self.write_pending();
        self.hand_over();
        if let Some(w) = &self.writer {
            w.stop();
        }
        (self.logging, self.stop_next) = (false, false);
    }

    /// Hands the buffer to the writer; when its queue is full the data is dropped and a
    /// dropout message starts the next buffer (its duration set when a buffer gets through).
    fn hand_over(&mut self) {
        let Some(w) = &self.writer else { return };
        let s = &mut self.sink;
        if s.buf.len() <= if s.dropout { encoder::DROPOUT_LEN } else { 0 } {
            return;
        }
        if s.dropout {
            let since = self.dropped_since.unwrap_or(self.last_time);
            let until = s.first_ts.unwrap_or(self.last_time);
            let ms = (until.saturating_sub(since) / 1000).min(u64::from(u16::MAX)) as u16;
            encoder::patch_dropout(&mut s.buf, 0, ms);
        }
        let first_ts = s.first_ts;
        let next = w.buffer();
        match w.chunk(std::mem::replace(&mut s.buf, next)) {
            Ok(()) => {
                let buf = std::mem::take(&mut s.buf);
                s.next_buffer(buf);
                self.dropped_since = None;
            }
            Err(dropped) => {
                self.counters.dropped_chunks += 1;
                self.counters.dropped_bytes += dropped.len();
                self.dropped_since.get_or_insert(first_ts.unwrap_or(self.last_time));
                // Subscriptions are written again: the dropped ones never reach the file.
                s.reset(dropped);
                encoder::dropout(&mut s.buf, 0);
                s.dropout = true;
            }
        }
    }
}

/// A `P` message of parameter `p` with value `v` (int32 or float as its type).
fn parameter(out: &mut Vec<u8>, p: Param, v: f64) {
    match p.def().kind {
        ParamType::Int32 => encoder::parameter_i32(out, p.name(), v as i32),
        ParamType::Real32 => encoder::parameter_f32(out, p.name(), v as f32),
    }
}

#[cfg(test)]
mod tests;
