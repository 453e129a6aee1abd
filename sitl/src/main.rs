//! `sitl`: the plant process. A MAVLink HIL lockstep server on UDP or TCP (see `sitl/README.md`).
//!
//! ```text
//! sitl [--profile paper|generic] [--scenario FILE] [--seed N] [--instance N | --bind ADDR]
//!      [--tcp] [--rate HZ] [--speed N|max] [--reply-window-ms MS] [--timeout-ms MS]
//!      [--peer-timeout-ms MS] [--max-time S] [--log FILE] [--cpu N]
//!      [--battery-capacity MAH] [--battery-cells N] [--battery-start FRACTION]
//!      [--state-messages] [--state-rates-flu]
//! ```

use anyhow::Context;
use clap::Parser;
use hil::ports::sim_port;
use hil::transport::pin_to_cpu;
use sitl::link::{note, LinkConfig, LockstepServer};
use sitl::pacing::Speed;
use sitl::profile::Profile;
use sitl::sim::Simulation;
use std::io::Write;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// Quadrotor plant for software-in-the-loop: a MAVLink HIL lockstep server on UDP.
#[derive(Parser, Debug)]
#[command(name = "sitl", version)]
struct Cli {
    /// Plant defaults: `paper` (2.4 kg, 1 kHz, truth messages) or `generic` (1.0 kg small quad,
    /// quadratic thrust, 250 Hz, only HIL_SENSOR and HIL_GPS; `sitl/scenarios/generic.toml`).
    #[arg(long, value_enum, default_value_t = Profile::Paper, value_name = "NAME")]
    profile: Profile,
    /// Also send HIL_STATE_QUATERNION and ODOMETRY (the truth) every step.
    #[arg(long)]
    state_messages: bool,
    /// HIL_STATE_QUATERNION's body rates in FLU (q and r negated), the frame bug of some plants.
    #[arg(long)]
    state_rates_flu: bool,
    /// Scenario TOML (default: the profile's; `generic` reads the file over its own, key by key).
    #[arg(long, value_name = "FILE")]
    scenario: Option<PathBuf>,
    /// Noise seed, overriding the scenario's `seed`.
    #[arg(long, value_name = "N")]
    seed: Option<u64>,
    /// Vehicle instance: listen on 127.0.0.1:(4560 + N).
    #[arg(long, default_value_t = 0, value_name = "N")]
    instance: u16,
    /// Listen address, overrides --instance (port 0: any free port, printed on stdout).
    #[arg(long, value_name = "ADDR")]
    bind: Option<SocketAddr>,
    /// Lockstep rate, Hz (default: the profile's or scenario's, 1000 or 250); 1e6 / rate must be
    /// a whole number of microseconds.
    #[arg(long, value_name = "HZ")]
    rate: Option<u32>,
    /// Simulated seconds per wall second, or `max` for no sleeping.
    #[arg(long, default_value = "1", value_name = "N|max")]
    speed: Speed,
    /// Wall milliseconds to wait for an answer before resending the step.
    #[arg(long, default_value_t = 50, value_name = "MS", value_parser = clap::value_parser!(u64).range(1..))]
    timeout_ms: u64,
    /// Wall milliseconds without a frame from the autopilot after which it counts as gone and
    /// another address may take the link over with a HEARTBEAT.
    #[arg(long, default_value_t = 3000, value_name = "MS", value_parser = clap::value_parser!(u64).range(1..=3_600_000))]
    peer_timeout_ms: u64,
    /// Battery capacity, mAh (overrides the scenario's `[battery] capacity_mah`).
    #[arg(long, value_name = "MAH")]
    battery_capacity: Option<f64>,
    /// Battery cells in series (overrides `[battery] cells`).
    #[arg(long, value_name = "N")]
    battery_cells: Option<u8>,
    /// State of charge at start, 0..1 (overrides `[battery] start_charge`).
    #[arg(long, value_name = "FRACTION")]
    battery_start: Option<f64>,
    /// Stop after this much simulated time, s.
    #[arg(long, value_name = "SECONDS")]
    max_time: Option<f64>,
    /// One MAVLink frame per datagram (default: all of a step's frames in one datagram).
    #[arg(long)]
    split_datagrams: bool,
    /// Ground-truth CSV (paper frame, one row per step).
    #[arg(long, value_name = "FILE")]
    log: Option<PathBuf>,
    /// Carrier of the HIL link: udp, or tcp (listen on the same address; the autopilot
    /// connects, as PX4 does to Gazebo).
    #[arg(long, default_value = "udp", value_name = "udp|tcp")]
    transport: sitl::wire::Transport,
    /// Same as `--transport tcp`.
    #[arg(long)]
    tcp: bool,
    /// Do not wait for ever for an answer: after MS of wall time without it, integrate the step
    /// with the motors off (counted as `missed`) and go on; 0 = strict lockstep (default: the
    /// profile's, strict for `paper`, 10 ms for `generic`).
    #[arg(long, value_name = "MS")]
    reply_window_ms: Option<u64>,
    /// Pin the plant to this CPU (Linux).
    #[arg(long, value_name = "N")]
    cpu: Option<usize>,
    /// Whether waiting for the autopilot's answer may spin at `--speed max`: auto (when this
    /// process may use more than one CPU), always (the autopilot is on another CPU), never.
    #[arg(long, default_value = "auto", value_name = "auto|always|never")]
    spin: hil::transport::SpinMode,
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    if let Some(t) = cli.max_time {
        anyhow::ensure!(
            t.is_finite() && t >= 0.0,
            "--max-time must be a finite, non-negative number of seconds, got {t}"
        );
    }
    if let Some(cpu) = cli.cpu {
        pin_to_cpu(cpu).with_context(|| format!("--cpu {cpu}"))?;
    }
    let mut scenario = match &cli.scenario {
        Some(path) => cli.profile.load(path)?,
        None => cli.profile.scenario(),
    };
    scenario.lockstep.state_messages |= cli.state_messages;
    scenario.lockstep.state_rates_flu |= cli.state_rates_flu;
    let rate = cli.rate.unwrap_or(scenario.lockstep.rate_hz);
    if let Some(seed) = cli.seed {
        scenario.plant.seed = seed;
    }
    let battery = &mut scenario.battery;
    battery.capacity_mah = cli.battery_capacity.unwrap_or(battery.capacity_mah);
    battery.cells = cli.battery_cells.unwrap_or(battery.cells);
    battery.start_charge = cli.battery_start.unwrap_or(battery.start_charge);
    if let Err((field, why)) = battery.check() {
        anyhow::bail!("battery {field} {why} (--battery-capacity, --battery-cells, --battery-start)");
    }
    let sim = Simulation::new(&scenario, scenario.plant.initial_state_or_zero(), rate)?;
    let (dt_us, substeps) = (sim.dt_us(), sim.substeps());
    let bind = match cli.bind {
        Some(addr) => addr,
        None => {
            let port = sim_port(cli.instance).context("--instance too large for a UDP port")?;
            SocketAddr::from(([127, 0, 0, 1], port))
        }
    };
    let cfg = LinkConfig {
        timeout: Duration::from_millis(cli.timeout_ms),
        speed: cli.speed,
        max_time: cli.max_time,
        spin: cli.spin,
        split: cli.split_datagrams,
        peer_timeout: Duration::from_millis(cli.peer_timeout_ms),
        transport: if cli.tcp { sitl::wire::Transport::Tcp } else { cli.transport },
        reply_window: cli
            .reply_window_ms
            .or(cli.profile.reply_window_ms())
            .filter(|&ms| ms > 0)
            .map(Duration::from_millis),
    };
    let mut server =
        LockstepServer::bind(bind, sim, cfg).with_context(|| format!("cannot bind {:?} {bind}", cfg.transport))?;
    if let Some(path) = &cli.log {
        let file = std::fs::File::create(path).with_context(|| format!("cannot create --log {}", path.display()))?;
        server.set_log(Box::new(file))?;
    }
    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed))
        .context("cannot install the SIGINT/SIGTERM handler")?;
    let speed = match cli.speed {
        Speed::Max => "max".to_string(),
        Speed::Factor(f) => format!("{f}x"),
    };
    let line = format!(
        "sitl: listening on {}{} (scenario {:?}, rate {} Hz, dt {} us, {} substeps, speed {}, timeout {} ms, battery {} mAh {}S at {:.1} %)",
        if cfg.transport == sitl::wire::Transport::Tcp { "tcp://" } else { "" },
        server.local_addr()?,
        scenario.plant.name,
        rate,
        dt_us,
        substeps,
        speed,
        cli.timeout_ms,
        scenario.battery.capacity_mah,
        scenario.battery.cells,
        scenario.battery.start_charge * 100.0
    );
    // A closed stdout (the reader went away) must not stop the plant.
    let mut out = std::io::stdout().lock();
    if writeln!(out, "{line}").and_then(|()| out.flush()).is_err() {
        note("sitl: stdout is closed");
    }
    drop(out);
    let counters = server.run(&stop)?;
    let b = server.simulation().battery();
    note(&format!(
        "sitl: {counters} t={} battery={:.1}% consumed={:.0}mAh",
        server.simulation().time(),
        b.charge() * 100.0,
        b.consumed_mah()
    ));
    Ok(())
}
