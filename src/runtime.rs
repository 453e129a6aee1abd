//! The autopilot process: one thread, synchronous on the arrival of each HIL step. Between
//! steps (and while the plant is silent) it serves the ground-station links, which never block.

use crate::estimator::ground_truth::GroundTruth;
use crate::estimator::StateEstimator;
use crate::flight::plan::Plan;
use crate::geo::Home;
use crate::link::gcs::GcsLink;
use crate::link::ground::GroundStation;
use crate::link::personality::Personality;
use crate::link::sim::{SimEvent, SimLink};
use crate::link::telemetry;
use crate::params::ParamStore;
use crate::pilot::{ActuatorCommand, Pilot};
use mavlink::dialects::common::*;
use std::io::Write;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// What the autopilot process needs.
pub struct RunOptions {
    /// The plant's HIL endpoint (default 127.0.0.1:4560 + instance).
    pub plant: SocketAddr,
    pub instance: u16,
    pub params: ParamStore,
    pub plan: Plan,
    pub home: Home,
    /// CSV of the autopilot's measured state and commands at every step.
    pub log: Option<PathBuf>,
    /// Stop after this much simulated time.
    pub max_time: Option<f64>,
    pub personality: Personality,
    /// Where MAV_CMD_PREFLIGHT_STORAGE saves the parameters.
    pub params_file: PathBuf,
}

/// A thread that waits on the GCS sockets and, when one becomes readable, sends a one-byte
/// datagram to the simulator link's socket: the main loop's blocking read returns and serves the
/// ground station. (The main thread does all reading and all protocol work.)
struct Watcher {
    addr: SocketAddr,
    pending: Arc<AtomicBool>,
}

impl Watcher {
    fn start(fds: Vec<std::os::fd::RawFd>, target: SocketAddr, stop: Arc<AtomicBool>) -> std::io::Result<Self> {
        let socket = std::net::UdpSocket::bind("127.0.0.1:0")?;
        let addr = socket.local_addr()?;
        let pending = Arc::new(AtomicBool::new(false));
        let p = pending.clone();
        std::thread::Builder::new().name("gcs-watcher".into()).spawn(move || {
            let mut set: Vec<libc::pollfd> =
                fds.iter().map(|&fd| libc::pollfd { fd, events: libc::POLLIN, revents: 0 }).collect();
            while !stop.load(Ordering::Relaxed) {
                if p.load(Ordering::Acquire) {
                    // Woken already: wait for the main loop to drain the sockets.
                    std::thread::sleep(Duration::from_micros(50));
                    continue;
                }
                // SAFETY: `set` is a valid, exclusively borrowed pollfd array during the call.
                let n = unsafe { libc::poll(set.as_mut_ptr(), set.len() as libc::nfds_t, 100) };
                if n > 0 && !p.swap(true, Ordering::AcqRel) {
                    let _ = socket.send_to(&[0], target);
                }
            }
        })?;
        Ok(Self { addr, pending })
    }

    /// The main loop has read everything that was waiting.
    fn drained(&self) {
        self.pending.store(false, Ordering::Release);
    }
}

/// A line on stdout; a closed stdout (the reader went away) is not an error of the flight.
fn say(line: &str) {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{line}").and_then(|_| out.flush());
}

/// Runs until `stop` is set, `max_time` of simulated time has passed, or `plant_gone` says the
/// plant process (when we started it) has exited.
pub fn run(opts: RunOptions, stop: Arc<AtomicBool>, mut plant_gone: impl FnMut() -> bool) -> anyhow::Result<()> {
    let mut sim = SimLink::connect(opts.plant)?;
    let mut gcs = GcsLink::bind(opts.instance, 1)?;
    let mut estimator = GroundTruth::new(opts.home);
    let mut pilot = Pilot::new(opts.params, opts.plan);
    let mut ground = GroundStation::new(opts.personality, opts.home, opts.params_file.clone());
    let mut log = match &opts.log {
        Some(p) => Some(std::io::BufWriter::new(std::fs::File::create(p)?)),
        None => None,
    };
    if let Some(l) = log.as_mut() {
        writeln!(l, "t,x,y,z,vx,vy,vz,phi,theta,psi,p,q,r,thrust,tau_p,tau_q,tau_r,p_d,q_d,r_d")?;
    }
    let addrs: Vec<String> = gcs.local_addrs().iter().map(|a| a.to_string()).collect();
    say(&format!(
        "autopilot: simulator {} (from {}), GCS links {} -> udp 127.0.0.1:14550 and 127.0.0.1:{}",
        opts.plant,
        sim.local_addr()?,
        addrs.join(", "),
        14540 + opts.instance.min(9)
    ));
    let mut last_gcs_poll = Instant::now();
    let watcher = Watcher::start(gcs.raw_fds(), sim.local_addr()?, stop.clone())?;
    sim.set_waker(watcher.addr);
    let mut last_wall_heartbeat = Instant::now() - Duration::from_secs(2);
    let mut sim_time_usec: u64 = 0;
    // (wall, sim µs) of the first and the last step, for the speed factor.
    let mut span: Option<(Instant, u64)> = None;
    let mut last_step = (Instant::now(), 0u64);
    while !stop.load(Ordering::Relaxed) {
        // One blocking read per step on the plant's socket; a ground station's datagram wakes
        // this read through the watcher thread, so commands are served at once.
        let event = sim.poll(&mut estimator, Duration::from_millis(5));
        let gcs_ready = matches!(event, SimEvent::Wake);
        match event {
            SimEvent::Step { time_usec } => {
                sim_time_usec = time_usec;
                let now = Instant::now();
                span.get_or_insert((now, time_usec));
                last_step = (now, time_usec);
                let cmd = match estimator.estimate(time_usec) {
                    Some(m) => pilot.step(time_usec, &m),
                    None => ActuatorCommand::Off,
                };
                sim.answer(time_usec, &cmd);
                if let (Some(l), Some(m)) = (log.as_mut(), pilot.last_measurement) {
                    let o = pilot.last_output.unwrap_or_default();
                    let t = time_usec as f64 * 1e-6;
                    let v = [m.position, m.velocity, m.euler, m.rates];
                    let mut row = t.to_string();
                    for x in v
                        .iter()
                        .flat_map(|v| v.iter())
                        .chain(std::iter::once(&o.thrust))
                        .chain(o.torque.iter())
                        .chain(o.rate_command.iter())
                    {
                        row.push(',');
                        row.push_str(&x.to_string());
                    }
                    writeln!(l, "{row}")?;
                }
                for id in ground.telemetry.due(time_usec) {
                    if let Some(m) = telemetry::build(id, &pilot, &ground.home, ground.personality) {
                        gcs.broadcast(&m);
                    }
                }
                if opts.max_time.is_some_and(|m| time_usec as f64 * 1e-6 >= m) {
                    break;
                }
            }
            SimEvent::Reset { time_usec } => {
                eprintln!(
                    "autopilot: simulator restarted (time {time_usec} us < {sim_time_usec} us); resuming the flight"
                );
                gcs.status_text(MavSeverity::MAV_SEVERITY_WARNING, "Simulator restarted, resuming");
                pilot.simulator_reset();
                estimator.reset();
                ground.telemetry.rebase();
                sim_time_usec = 0;
            }
            SimEvent::LinkLost => {
                eprintln!("autopilot: lost link to the simulator at t = {:.3} s", sim_time_usec as f64 * 1e-6);
                gcs.status_text(MavSeverity::MAV_SEVERITY_CRITICAL, "Simulator link lost");
            }
            SimEvent::LinkRegained => {
                eprintln!("autopilot: simulator link regained");
                gcs.status_text(MavSeverity::MAV_SEVERITY_INFO, "Simulator link regained");
            }
            SimEvent::Wake => {}
            SimEvent::Idle => {
                if plant_gone() {
                    eprintln!("autopilot: the plant process has exited");
                    break;
                }
            }
        }
        let now = Instant::now();
        if sim.is_lost() && now - last_wall_heartbeat >= Duration::from_secs(1) {
            // Without a plant, simulated time stands still: keep the GCS link alive on wall time.
            last_wall_heartbeat = now;
            gcs.broadcast(&telemetry::heartbeat(&pilot, ground.personality));
        }
        if gcs_ready || now - last_gcs_poll >= Duration::from_millis(1) {
            last_gcs_poll = now;
            let incoming = gcs.poll();
            watcher.drained();
            for inc in incoming {
                ground.handle(&mut gcs, &mut pilot, inc);
            }
            if std::mem::take(&mut ground.heartbeat_now) {
                gcs.broadcast(&telemetry::heartbeat(&pilot, ground.personality));
            }
        }
    }
    if let Some(l) = log.as_mut() {
        l.flush()?;
    }
    if let Some((w0, s0)) = span {
        let (sim_s, wall_s) = ((last_step.1 - s0) as f64 * 1e-6, (last_step.0 - w0).as_secs_f64());
        if wall_s > 0.0 {
            say(&format!(
                "autopilot: simulated {sim_s:.3} s in {wall_s:.3} s of wall time: speed factor {:.1}",
                sim_s / wall_s
            ));
        }
    }
    let c = sim.counters;
    eprintln!(
        "autopilot: stopped; steps {}, duplicate steps {}, malformed sim datagrams {}, foreign {}, simulator resets {}, malformed GCS datagrams {}",
        c.steps, c.duplicates, c.malformed, c.foreign, c.resets, gcs.counters.malformed
    );
    Ok(())
}
