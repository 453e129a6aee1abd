//! The autopilot process. The lockstep thread (this one) waits for each HIL step, runs the
//! pilot, answers, and serves the ground-station core between steps; the GCS sockets live on
//! the I/O thread ([`crate::link::io`]), which wakes this one when frames arrive.
//!
//! Nothing here blocks on anything but the plant's socket: log lines go through a bounded,
//! lossy queue to their writer thread (`tracing-appender`), the step CSV through a bounded
//! queue to its own ([`crate::steplog`]), the flight log (ULog) through its writer thread's
//! ([`crate::ulog`], which drops rather than waits), outgoing frames and file work through the
//! I/O thread's queue.

use crate::estimator::{Estimators, Source, StateEstimator};
use crate::flight::plan::Plan;
use crate::link::ground::mission::{self, PlanFiles};
use crate::link::ground::outbox::status_text;
use crate::link::ground::{signing, Effect, GroundStation, Outbox};
use crate::link::io::{tlog, Io, IoConfig};
use crate::link::personality::Personality;
use crate::link::sim::{SimEvent, SimLink};
use crate::params::ParamStore;
use crate::pilot::Pilot;
use crate::replay::journal::{Input, Stamped};
use crate::replay::{Recorder, Script};
use crate::steplog::StepLog;
use crate::ulog::{FlightLog, LogConfig};
use hil::geo::Home;
use hil::transport::SpinMode;
use hil::Actuation;
use mavlink::dialects::common::MavSeverity;
use std::io::Write;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Why file work could not be done.
const STOPPED: &str = "the I/O thread has stopped";
/// The longest one wait for the plant lasts before the loop looks at its timers.
const POLL_TIMEOUT: Duration = Duration::from_millis(5);
/// While spinning (a free-running plant), telemetry is handed to the I/O thread at most this
/// often: one wake-up of that thread per batch instead of one per step.
const TELEMETRY_BATCH: Duration = Duration::from_millis(5);
/// Heartbeats to the ground stations on wall time while no plant drives simulated time.
const WALL_HEARTBEAT: Duration = Duration::from_secs(1);

/// What the autopilot process needs.
pub struct RunOptions {
    /// The plant's HIL endpoint (default UDP 127.0.0.1:4560 + instance).
    pub plant: crate::link::sim::SimEndpoint,
    pub instance: u16,
    pub params: ParamStore,
    pub plan: Plan,
    pub home: Home,
    /// The estimators' fixed local origin; None: the first valid fix sets it (EKF2's way).
    pub origin: Option<Home>,
    /// CSV of the autopilot's measured state and commands at every step.
    pub log: Option<PathBuf>,
    /// Where the ULog flight logs go, `<log_dir>/log/<YYYY-MM-DD>/<HH_MM_SS>.ulg`
    /// ([`crate::ulog`]); log download lists and serves them.
    pub log_dir: PathBuf,
    /// How the plant was started (scenario, seed, extra arguments), for the flight log.
    pub sim_args: String,
    /// CSV of the plant's truth report (inertia, w2) at every step ([`crate::steplog`]).
    pub truth_log: Option<PathBuf>,
    /// Stop after this much simulated time.
    pub max_time: Option<f64>,
    pub personality: Personality,
    /// Where MAV_CMD_PREFLIGHT_STORAGE saves the parameters.
    pub params_file: PathBuf,
    /// Where the mission, fence and rally plans persist (read at start, written on upload).
    pub plans_dir: PathBuf,
    /// The MAVLink 2 signing key file (read at start, no file = signing off; written on
    /// SETUP_SIGNING).
    pub signing_key_file: PathBuf,
    /// Record every frame of the ground-station links, both ways, in this `.tlog` file.
    pub tlog: Option<PathBuf>,
    /// Where the GCS link sends telemetry (`--gcs`); empty: 127.0.0.1:14550.
    pub gcs: Vec<SocketAddr>,
    /// The CPU to pin the lockstep thread to (the plant runs on another): then waits for the
    /// plant always spin. `None`: the OS places it, and spinning is decided as
    /// [`SpinMode::Auto`] does.
    pub lockstep_cpu: Option<usize>,
    /// Replay this journal ([`crate::replay`]) instead of opening the ground-station links.
    pub replay: Option<Script>,
    /// Info strings for the flight log's header (key, value): how this flight was started,
    /// for a replay ([`crate::replay::recording::info`]).
    pub log_info: Vec<(String, String)>,
}

/// A line on stdout; a closed stdout (the reader went away) is not an error of the flight.
pub fn say(line: &str) {
    let mut out = std::io::stdout().lock();
    if writeln!(out, "{line}").and_then(|()| out.flush()).is_err() {
        tracing::debug!("stdout is closed");
    }
}

/// The wall clock as Unix time, µs: read once at start, as SYSTEM_TIME's Unix time at simulated
/// time 0 (the core adds simulated time to it). Before 1970: the core's fixed default.
pub(crate) fn unix_time_usec() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(crate::link::ground::DEFAULT_UNIX_START_USEC, |d| d.as_micros() as u64)
}

/// Frames waiting for the I/O thread.
struct Pending {
    outbox: Outbox,
    /// A reply is waiting: hand over now.
    urgent: bool,
    since: Instant,
}

impl Pending {
    fn new() -> Self {
        Self { outbox: Outbox::default(), urgent: false, since: Instant::now() }
    }

    /// Queues `out`; its STATUSTEXTs (every one the autopilot sends passes here or through
    /// the refusals of [`Self::flush`]) go to the flight log too.
    fn add(&mut self, mut out: Outbox, urgent: bool, flight_log: &mut FlightLog) {
        out.broadcast_refusals();
        flight_log.outbox(&out);
        if self.outbox.frames.is_empty() {
            self.since = Instant::now();
        }
        self.urgent |= urgent;
        self.outbox.extend(out);
    }

    /// Hands frames, effects and log lines over when due (`now`: replies waiting, or the loop
    /// is not spinning and would only add latency by holding them).
    fn flush(
        &mut self,
        io: Option<&Io>,
        ground: &mut GroundStation,
        pilot: &mut Pilot,
        flight_log: &mut FlightLog,
        now: bool,
    ) {
        for line in self.outbox.log.drain(..) {
            tracing::warn!("autopilot: {line}");
        }
        let Some(io) = io else {
            // A replay: nobody to send to, and file work was done by the flight replayed (its
            // outcomes are in the journal).
            self.outbox.effects.clear();
            self.outbox.frames.clear();
            return;
        };
        for effect in self.outbox.effects.drain(..) {
            if let Err(effect) = io.effect(effect) {
                let refused = match effect {
                    Effect::SaveParams { ack, .. } => ground.params_saved(Err(STOPPED.into()), ack),
                    Effect::LoadParams { ack, .. } => ground.params_loaded(pilot, Err(STOPPED.into()), ack),
                    Effect::SavePlan { .. } => ground.plan_saved(Err(STOPPED.into())),
                    Effect::SetupSigning { route, .. } => signing::key_stored(Err(STOPPED.into()), route),
                    // Its answers come from the I/O thread, which has gone.
                    Effect::Logs(_) => Outbox::default(),
                };
                flight_log.outbox(&refused);
                self.outbox.frames.extend(refused.frames);
            }
        }
        if self.outbox.frames.is_empty() {
            return;
        }
        if now || self.urgent || self.since.elapsed() >= TELEMETRY_BATCH {
            io.send(std::mem::take(&mut self.outbox.frames));
            self.urgent = false;
        }
    }
}

/// Speed-factor bookkeeping: (wall, sim µs) of the first and the last step.
#[derive(Default)]
struct Span {
    first: Option<(Instant, u64)>,
    last: Option<(Instant, u64)>,
}

impl Span {
    fn step(&mut self, time_usec: u64) {
        let now = Instant::now();
        self.first.get_or_insert((now, time_usec));
        self.last = Some((now, time_usec));
    }

    fn report(&self) {
        let (Some((w0, s0)), Some((w1, s1))) = (self.first, self.last) else { return };
        let (sim_s, wall_s) = (s1.saturating_sub(s0) as f64 * 1e-6, (w1 - w0).as_secs_f64());
        if wall_s > 0.0 {
            say(&format!(
                "autopilot: simulated {sim_s:.3} s in {wall_s:.3} s of wall time: speed factor {:.1}",
                sim_s / wall_s
            ));
        }
    }
}

/// The speed factor (simulated over wall time): client timeouts scale with it. It is
/// measured over short windows ([`SPEED_WINDOW`], the first one shorter still, so that the
/// factor is known before a client's first timeout could run out at full speed) and the
/// largest of the last [`SPEED_HOLD`] windows is used: a short dip in speed (the OS, a busy
/// client) must not make a healthy stream look lost when the speed comes back.
#[derive(Default)]
struct SpeedGauge {
    mark: Option<(Instant, u64)>,
    recent: std::collections::VecDeque<f64>,
}

/// How often the speed factor is measured.
const SPEED_WINDOW: Duration = Duration::from_millis(250);
/// The first measurement, right after the start.
const FIRST_SPEED_WINDOW: Duration = Duration::from_millis(50);
/// Windows the peak is held over (2 s).
const SPEED_HOLD: usize = 8;

impl SpeedGauge {
    /// The factor to use, at wall time `now`, once a window has passed (and simulated time
    /// moved forward).
    fn sample(&mut self, now: Instant, sim_usec: u64) -> Option<f64> {
        let Some((t0, s0)) = self.mark else {
            self.mark = Some((now, sim_usec));
            return None;
        };
        let wall = now.duration_since(t0);
        let window = if self.recent.is_empty() { FIRST_SPEED_WINDOW } else { SPEED_WINDOW };
        if wall < window {
            return None;
        }
        self.mark = Some((now, sim_usec));
        if sim_usec <= s0 {
            return None;
        }
        if self.recent.len() == SPEED_HOLD {
            self.recent.pop_front();
        }
        self.recent.push_back((sim_usec - s0) as f64 * 1e-6 / wall.as_secs_f64());
        self.recent.iter().copied().reduce(f64::max)
    }
}

/// The lockstep thread's state.
struct Vehicle {
    sim: SimLink,
    /// The ground-station links; none in a replay.
    io: Option<Io>,
    /// The `--tlog` recorder's writer thread.
    tlog_writer: Option<tlog::TlogWriter>,
    /// The inputs from outside the plant, recorded while the flight log wants them.
    journal: Option<Recorder>,
    /// The journal being replayed.
    script: Option<Script>,
    /// Lockstep steps run.
    steps: u64,
    /// Both estimators; EST_SOURCE picks the one flown on.
    estimator: Estimators,
    pilot: Pilot,
    ground: GroundStation,
    log: Option<StepLog>,
    flight_log: FlightLog,
    truth_log: Option<StepLog>,
    /// Scratch: the requests for the plant that go with a step's answer.
    requests: Vec<mavlink::dialects::common::MavMessage>,
    pending: Pending,
    span: Span,
    sim_time_usec: u64,
}

impl Vehicle {
    /// One HIL step; false when `max_time` is reached.
    fn step(&mut self, time_usec: u64, max_time: Option<f64>) -> bool {
        self.sim_time_usec = time_usec;
        self.span.step(time_usec);
        if let Some(b) = self.sim.take_battery() {
            self.pilot.set_battery(crate::link::sim::battery_reading(&b));
        }
        let source = Source::of_param(self.pilot.params().get(crate::params::Param::EST_SOURCE));
        let estimator = self.estimator.of(source);
        let estimate = estimator.estimate(time_usec);
        let position_valid = estimator.position_valid(time_usec);
        if let Some(origin) = estimator.origin().filter(|o| *o != self.ground.home) {
            // The plant's first fix: home and the local frame's origin, as PX4's EKF2 sets them.
            self.ground.set_origin(origin);
            self.flight_log.set_home(origin);
        }
        if estimate.is_some() {
            self.pilot.set_position_valid(position_valid);
        }
        let cmd = match estimate {
            Some(m) => self.pilot.step(time_usec, &m),
            None => Actuation::Off,
        };
        let mut out = Outbox::default();
        self.ground.plant_step(&self.pilot, self.sim.take_replies(), &mut self.requests, &mut out);
        self.requests.drain(..).for_each(|r| self.sim.queue(r));
        self.sim.answer(time_usec, &cmd);
        if let (Some(log), Some(m)) = (self.log.as_mut(), self.pilot.last_measurement) {
            log.row(time_usec, &m, &self.pilot.last_output.unwrap_or_default());
        }
        let truth = self.sim.truth().filter(|t| t.time_usec == time_usec);
        if let (Some(log), Some(truth)) = (self.truth_log.as_mut(), truth) {
            log.truth_row(&truth);
        }
        self.ground.gps_fix = self.sim.gps_fix(time_usec);
        self.flight_log.step(time_usec, &self.pilot, &cmd);
        // The truth's estimate is only worked out while a log wants the difference.
        let truth_estimate = if self.flight_log.logging() { self.estimator.truth.estimate(time_usec) } else { None };
        if let (Some(flown), Some(truth)) = (estimate, truth_estimate) {
            let source = u8::from(source == Source::GroundTruth);
            self.flight_log.estimator_error(time_usec, &flown, &truth, source, position_valid);
        }
        if let Some(truth) = truth {
            self.flight_log.truth(time_usec, &truth);
        }
        self.ground.sensors = self.sim.sensor().cloned();
        self.ground.telemetry_due(&self.pilot, time_usec, &mut out);
        self.ground.after_step(&mut self.pilot, &mut out);
        if self.pilot.has_notices() {
            out.log.extend(self.pilot.take_notices());
        }
        self.pending.add(out, false, &mut self.flight_log);
        self.steps += 1;
        self.replay_due();
        !max_time.is_some_and(|m| time_usec as f64 * 1e-6 >= m)
    }

    /// Takes one input from outside the plant (live, or from the journal being replayed),
    /// recording it when a journal is kept.
    fn take_input(&mut self, stamped: Stamped) -> Outbox {
        if let Some(journal) = self.journal.as_mut() {
            journal.record(self.steps, self.sim_time_usec, &stamped);
        }
        self.ground.clock = stamped.clock;
        match stamped.input {
            Input::Frame(f) => self.ground.handle(&mut self.pilot, f),
            Input::ParamsSaved { result, ack } => self.ground.params_saved(result, ack),
            Input::ParamsLoaded { result, ack } => self.ground.params_loaded(&mut self.pilot, result, ack),
            Input::PlanSaved { result } => self.ground.plan_saved(result),
            Input::SigningSet { result, route } => signing::key_stored(result, route),
            Input::Tick => self.ground.tick(stamped.clock),
            Input::SpeedFactor(factor) => {
                self.pilot.set_speed_factor(factor);
                Outbox::default()
            }
        }
    }

    /// The journal's new records into the flight log. Before the first step they wait for the
    /// log that step starts; once no log runs (it stopped, or could not start), a replay
    /// could not use the rest and the journal ends.
    fn write_journal(&mut self) {
        let Some(journal) = self.journal.as_mut() else { return };
        if journal.is_empty() || (self.steps == 0 && !self.flight_log.logging()) {
            return;
        }
        if !self.flight_log.journal(&journal.take()) {
            self.journal = None;
        }
    }

    /// In a replay, the journal's inputs due after the steps run so far.
    fn replay_due(&mut self) {
        while let Some(input) = self.script.as_mut().and_then(|s| s.next_due(self.steps)) {
            let out = self.take_input(input);
            self.pending.add(out, true, &mut self.flight_log);
        }
    }

    fn event(&mut self, severity: MavSeverity, text: &str, log: &str) {
        let mut out = Outbox::default();
        out.broadcast(status_text(severity, text));
        tracing::warn!("autopilot: {log}");
        self.pending.add(out, true, &mut self.flight_log);
    }

    /// Everything the I/O thread has brought.
    fn serve_ground_stations(&mut self) {
        while let Some(inbound) = self.io.as_mut().and_then(|io| io.inbox.try_recv().ok()) {
            let out = self.take_input(Stamped { clock: self.ground.clock, input: Input::from(inbound) });
            self.pending.add(out, true, &mut self.flight_log);
        }
    }

    /// Wall-clock work: the mission transfer's retries and timeouts, the speed factor (in a
    /// replay, both come from the journal).
    fn wall_clock(&mut self, started: Instant, speed: &mut SpeedGauge) {
        if self.script.is_some() {
            return;
        }
        let now = Instant::now();
        let clock = now.duration_since(started);
        let ticked = self.ground.tick(clock);
        if !ticked.is_empty() {
            if let Some(journal) = self.journal.as_mut() {
                journal.record(self.steps, self.sim_time_usec, &Stamped { clock, input: Input::Tick });
            }
            self.pending.add(ticked, true, &mut self.flight_log);
        }
        if let Some(factor) = speed.sample(now, self.sim_time_usec) {
            let out = self.take_input(Stamped { clock, input: Input::SpeedFactor(factor) });
            self.pending.add(out, false, &mut self.flight_log);
        }
    }

    /// The plant started a new session back at time zero (`link::sim`: a late or duplicated
    /// step never gets here): the flight goes on from where it is.
    fn simulator_restarted(&mut self, time_usec: u64) {
        let log = format!(
            "simulator restarted (a new session at {time_usec} us after {} us); resuming the flight",
            self.sim_time_usec
        );
        self.event(MavSeverity::MAV_SEVERITY_WARNING, "Simulator restarted, resuming", &log);
        self.pilot.simulator_reset();
        self.estimator.reset();
        let mut out = Outbox::default();
        self.ground.plant.reconnected(&mut out);
        self.pending.add(out, true, &mut self.flight_log);
        self.ground.telemetry.rebase();
        self.sim_time_usec = 0;
    }

    fn flush(&mut self, now: bool) {
        self.write_journal();
        self.pending.flush(self.io.as_ref(), &mut self.ground, &mut self.pilot, &mut self.flight_log, now);
    }
}

/// This vehicle's MAVLink system id: `MAV_SYS_ID` at the start (a change applies at the next).
fn system_id(params: &ParamStore) -> u8 {
    params.get(crate::params::Param::MAV_SYS_ID) as u8
}

/// Removes what a writer killed mid-save left beside the files this process writes (the
/// parameter file and the plans; `fsutil`), before anything is read or written.
fn remove_stale_saves(opts: &RunOptions) {
    let plans = PlanFiles { dir: opts.plans_dir.clone(), instance: opts.instance };
    let written = [opts.params_file.clone()].into_iter().chain(mission::TYPES.iter().map(|&k| plans.path(k)));
    for path in written {
        for stale in crate::fsutil::remove_stale_temporaries(&path) {
            say(&format!("autopilot: removed {}, left by a writer stopped mid-save", stale.display()));
        }
    }
}

impl Vehicle {
    /// Connects to the plant, opens the ground-station links (not in a replay) and sets the
    /// vehicle up from the options.
    fn start(opts: &mut RunOptions) -> anyhow::Result<Self> {
        remove_stale_saves(opts);
        let spin = if opts.lockstep_cpu.is_some() { SpinMode::Always } else { SpinMode::Auto };
        let mut sim = SimLink::connect(opts.plant, spin)
            .map_err(|e| anyhow::anyhow!("the simulator link to {}: {e}", opts.plant))?;
        let script = opts.replay.take();
        let (io, tlog_writer) = if script.is_some() {
            (None, None)
        } else {
            let (waker, signing_key_file) = (Arc::new(sim.waker()?), opts.signing_key_file.clone());
            let (tlog, tlog_writer) = opts.tlog.as_deref().map(tlog::start).transpose()?.unzip();
            let log_dir = opts.log_dir.clone();
            let (instance, system_id, gcs) = (opts.instance, system_id(&opts.params), opts.gcs.clone());
            let config = IoConfig { instance, system_id, gcs, waker, signing_key_file, log_dir, tlog };
            (Some(Io::start(config)?), tlog_writer)
        };
        let links = io.as_ref().map_or_else(|| "none (a replay)".to_string(), |io| io.endpoints.join(", "));
        let id = system_id(&opts.params);
        say(&format!(
            "autopilot: simulator {} (from {}), system id {id}, GCS links {links}",
            opts.plant,
            sim.local_addr()?
        ));
        let log = opts.log.as_deref().map(StepLog::create).transpose()?;
        let truth_log = opts.truth_log.as_deref().map(StepLog::create_truth).transpose()?;
        let files = PlanFiles { dir: opts.plans_dir.clone(), instance: opts.instance };
        let plans = files.load().map_err(|e| anyhow::anyhow!("stored plan {e} (fix or delete the file)"))?;
        for kind in mission::TYPES {
            if let Ok(text) = std::fs::read_to_string(files.path(kind)) {
                let key = format!("{}{}", crate::replay::recording::info::STORED_PREFIX, mission::kind_name(kind));
                opts.log_info.push((key, text));
            }
        }
        let mut v = Vehicle {
            sim,
            io,
            tlog_writer,
            // A journal only for logs that start at boot: a replay needs every input.
            journal: matches!(opts.params.get(crate::params::Param::SDLOG_MODE) as i32, 1 | 2).then(Recorder::default),
            script,
            steps: 0,
            estimator: Estimators::new(opts.origin),
            pilot: Pilot::new(opts.params.clone(), opts.plan.clone()),
            ground: GroundStation::new(opts.personality, opts.home, opts.params_file.clone()),
            log,
            truth_log,
            requests: Vec::new(),
            flight_log: FlightLog::new(LogConfig {
                log_dir: opts.log_dir.clone(),
                home: opts.home,
                sim_args: opts.sim_args.clone(),
                info: opts.log_info.clone(),
            }),
            pending: Pending::new(),
            span: Span::default(),
            sim_time_usec: 0,
        };
        v.ground.unix_start_usec = unix_time_usec();
        v.ground.system_id = system_id(&opts.params);
        v.pilot.set_conventions(opts.personality.conventions());
        mission::install_all(&mut v.ground, &mut v.pilot, plans, files);
        v.replay_due();
        // Last, once every other thread has started (I/O, the log writers: threads inherit
        // the CPU mask), so that only this thread is pinned.
        if let Some(cpu) = opts.lockstep_cpu {
            hil::transport::pin_to_cpu(cpu)
                .map_err(|e| anyhow::anyhow!("pinning the lockstep thread to CPU {cpu}: {e}"))?;
        }
        Ok(v)
    }
}

/// Runs until `stop` is set, `max_time` of simulated time has passed, or `plant_gone` says the
/// plant process (when we started it) has exited.
pub fn run(mut opts: RunOptions, stop: Arc<AtomicBool>, mut plant_gone: impl FnMut() -> bool) -> anyhow::Result<()> {
    let mut v = Vehicle::start(&mut opts)?;
    let started = Instant::now();
    let mut speed = SpeedGauge::default();
    let mut last_wall_heartbeat = Instant::now() - WALL_HEARTBEAT * 2;
    while !stop.load(Ordering::Relaxed) {
        v.wall_clock(started, &mut speed);
        let inbox = v.io.as_ref().map(|io| &io.inbox);
        let event = v.sim.poll(&mut v.estimator, POLL_TIMEOUT, || inbox.is_some_and(|i| !i.is_empty()));
        match event {
            SimEvent::Step { time_usec } => {
                if !v.step(time_usec, opts.max_time) {
                    break;
                }
                if let Some(n) = v.sim.late_notice(time_usec) {
                    let log = format!(
                        "{n} simulator steps went without our answer by t = {:.3} s ({} in all): the plant does not wait",
                        time_usec as f64 * 1e-6,
                        v.sim.counters.late
                    );
                    v.event(MavSeverity::MAV_SEVERITY_WARNING, &format!("Sim: {n} steps missed our answer"), &log);
                }
            }
            SimEvent::Reset { time_usec } => v.simulator_restarted(time_usec),
            SimEvent::LinkLost => {
                let log = format!("lost link to the simulator at t = {:.3} s", v.sim_time_usec as f64 * 1e-6);
                v.event(MavSeverity::MAV_SEVERITY_CRITICAL, "Simulator link lost", &log);
            }
            SimEvent::LinkRegained => {
                v.event(MavSeverity::MAV_SEVERITY_INFO, "Simulator link regained", "simulator link regained");
            }
            SimEvent::Wake => {}
            SimEvent::Idle => {
                if plant_gone() {
                    tracing::warn!("autopilot: the plant process has exited");
                    break;
                }
            }
        }
        v.serve_ground_stations();
        if v.sim.is_lost() && last_wall_heartbeat.elapsed() >= WALL_HEARTBEAT {
            // Without a plant, simulated time stands still: keep the GCS links alive on wall time.
            last_wall_heartbeat = Instant::now();
            let mut out = Outbox::default();
            out.broadcast(v.ground.heartbeat(&v.pilot));
            v.pending.add(out, true, &mut v.flight_log);
        }
        let spinning = v.sim.spinning();
        v.flush(!spinning);
    }
    v.flush(true);
    v.span.report();
    let c = v.sim.counters;
    let (received, malformed, sent, dropped) = v.io.as_ref().map_or((0, 0, 0, 0), |io| io.counters.snapshot());
    tracing::info!(
        "autopilot: stopped; steps {}, duplicate steps {}, stale steps {}, malformed sim datagrams {}, foreign {}, \
         simulator resets {}, late steps {}, skipped steps {}, GCS frames in {received}, malformed GCS datagrams {malformed}, \
         frames out {sent}, dropped {dropped}",
        c.steps,
        c.duplicates,
        c.stale,
        c.malformed,
        c.foreign,
        c.resets,
        c.late,
        c.skipped
    );
    if let Some(io) = v.io.take() {
        io.shutdown();
    }
    if let Some(w) = v.tlog_writer.take() {
        w.finish()?;
    }
    v.flight_log.finish();
    if let Some(left) = v.script.as_ref().map(Script::len).filter(|&n| n > 0) {
        tracing::warn!("autopilot: replay ended with {left} journal inputs not yet due (the log runs longer)");
    }
    if let Some(log) = v.log {
        log.finish()?;
    }
    if let Some(log) = v.truth_log {
        log.finish()?;
    }
    Ok(())
}
