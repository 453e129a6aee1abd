//! `autopilot`: the command line.

use anyhow::bail;
use autopilot::experiment::study::{run_study, StudyOptions};
use autopilot::experiment::Variant;
use autopilot::flight::plan::Plan;
use autopilot::flight::Action;
use autopilot::link::personality::Personality;
use autopilot::params::{self, Param, ParamStore};
use autopilot::{fleet, launcher, runtime};
use clap::{Parser, Subcommand};
use hil::geo::Home;
use std::io::Write as _;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

#[derive(Parser)]
#[command(
    name = "autopilot",
    version,
    about = "Adaptive quadrotor autopilot (ECAA, new scheme, ASMC, PID) and its SITL"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Options shared by `run` and `sim`.
#[derive(clap::Args)]
struct VehicleArgs {
    /// Instance N: plant port 4560+N, GCS ports 18570+N/14580+N -> 14550/14540+N.
    #[arg(long, default_value_t = 0)]
    instance: u16,
    /// Parameter file (QGroundControl format) applied over the defaults.
    #[arg(long, value_name = "FILE")]
    params: Vec<PathBuf>,
    /// Timed flight plan (TOML) in simulated time.
    #[arg(long, value_name = "FILE")]
    plan: Option<PathBuf>,
    /// Arm and take off to this altitude at start (m), then hold.
    #[arg(long, value_name = "M")]
    takeoff: Option<f64>,
    /// CSV of the autopilot's state and commands at every step.
    #[arg(long, value_name = "FILE")]
    log: Option<PathBuf>,
    /// Where the ULog flight logs go: DIR/log/YYYY-MM-DD/HH_MM_SS.ulg (UTC at the log's
    /// start; SDLOG_MODE says when logs run), listed and served by log download
    /// (LOG_REQUEST_LIST / LOG_REQUEST_DATA, erased by LOG_ERASE) [default: the directory of
    /// --params-save].
    #[arg(long, value_name = "DIR")]
    log_dir: Option<PathBuf>,
    /// CSV of the plant's truth report at every step: t, true inertia ix,iy,iz (kg m^2),
    /// disturbance w2_p,w2_q,w2_r (rad/s^2, FLU).
    #[arg(long, value_name = "FILE")]
    truth: Option<PathBuf>,
    /// Stop after this much simulated time (s).
    #[arg(long, value_name = "S")]
    max_time: Option<f64>,
    /// Identity on the GCS links: px4 (default) or ardupilot (ArduCopter modes and encodings).
    #[arg(long, default_value = "px4")]
    personality: String,
    /// Where MAV_CMD_PREFLIGHT_STORAGE saves the parameters (atomically).
    #[arg(long, value_name = "FILE", default_value = "autopilot.params")]
    params_save: PathBuf,
    /// Where the mission, geofence and rally plans persist, as QGC WPL 110 files
    /// `mission-N.waypoints`, `fence-N.waypoints`, `rally-N.waypoints` (N = instance), written
    /// atomically on every accepted upload [default: the directory of --params-save].
    #[arg(long, value_name = "DIR")]
    plans_dir: Option<PathBuf>,
    /// MAVLink 2 signing key file (`key <64 hex digits>`; written, mode 0600, on SETUP_SIGNING):
    /// while it holds a key every link requires frames signed with it. No file: signing off
    /// [default: signing-N.key (N = instance) in the directory of --params-save].
    #[arg(long, value_name = "FILE")]
    signing_key: Option<PathBuf>,
    /// Record every MAVLink frame of the ground-station links, both ways, in this telemetry log
    /// (QGC's and MAVProxy's .tlog: per frame a big-endian Unix time in µs, then the frame).
    #[arg(long, value_name = "FILE")]
    tlog: Option<PathBuf>,
    /// Send the GCS link's telemetry to HOST:PORT instead of 127.0.0.1:14550 (repeatable; e.g.
    /// a QGroundControl outside a Docker container or WSL; give 127.0.0.1:14550 too to keep it).
    #[arg(long, value_name = "HOST:PORT", value_parser = fleet::parse_gcs)]
    gcs: Vec<std::net::SocketAddr>,
}

/// `autopilot sim`'s own options.
#[derive(clap::Args)]
struct SimArgs {
    /// Real time x N, or `max` for as fast as possible.
    #[arg(long, default_value = "1")]
    speed: String,
    /// Plant scenario (TOML).
    #[arg(long, value_name = "FILE")]
    scenario: Option<PathBuf>,
    /// Seed of the plant's random processes (overrides the scenario's).
    #[arg(long)]
    seed: Option<u64>,
    /// Pin both processes to this CPU core; neither spins then. By default, at `--speed max` on
    /// a machine with two or more CPUs, the lockstep thread and the plant are pinned to two
    /// different CPUs and wait for each other spinning (the fastest lockstep on a VM).
    #[arg(long, value_name = "CORE", conflicts_with = "no_pin")]
    pin: Option<usize>,
    /// Leave the placement of both processes to the OS.
    #[arg(long)]
    no_pin: bool,
    /// CSV of the plant's ground truth at every step.
    #[arg(long, value_name = "FILE")]
    plant_log: Option<PathBuf>,
    /// The plant binary (default: `sitl` next to this executable).
    #[arg(long, value_name = "PATH")]
    sitl_bin: Option<PathBuf>,
    /// Never build the plant, even when `cargo run` finds it missing or stale.
    #[arg(long)]
    no_build: bool,
    /// The HIL link to the plant: udp, or tcp (the plant listens with `--tcp`, the autopilot
    /// connects, as PX4 does to Gazebo).
    #[arg(long, default_value = "udp", value_name = "udp|tcp")]
    hil_transport: String,
    /// An argument for the plant, e.g. `--sitl-arg=--battery-start=0.2` (repeatable; see
    /// `sitl --help`).
    #[arg(long, value_name = "ARG", allow_hyphen_values = true)]
    sitl_arg: Vec<String>,
    /// Fly N vehicles: instances --instance .. --instance + N - 1 (system ids instance + 1),
    /// each its own `autopilot sim` process and plant; files get the instance in their name.
    #[arg(long, value_name = "N", default_value_t = 1)]
    count: u16,
    /// One vehicle of a `--count` fleet (set by the fleet for its members).
    #[arg(long = "fleet-member", hide = true)]
    fleet_member: bool,
}

/// `autopilot repro`'s options.
#[derive(clap::Args)]
struct ReproArgs {
    /// Output directory (report.md, summary.json, csv/, plots/).
    #[arg(long, default_value = "repro")]
    out: PathBuf,
    /// Continuous-mode RK4 step, s (reference 1e-5).
    #[arg(long, default_value_t = 1e-5)]
    dt: f64,
    /// Sampled-mode controller period, s.
    #[arg(long, default_value_t = 1e-4)]
    ts: f64,
    /// Plant RK4 substeps per sample in sampled mode.
    #[arg(long, default_value_t = 10)]
    substeps: u32,
    /// Scenarios to run (1, 2).
    #[arg(long, value_delimiter = ',', default_values_t = [1u8, 2])]
    scenario: Vec<u8>,
    /// Controllers: ecaa, new, new-exact, asmc, pid.
    #[arg(long, value_delimiter = ',', default_value = "ecaa,new,new-exact,asmc,pid")]
    controllers: Vec<String>,
    /// Desired yaw 0.2 sin(0.5 t) instead of the paper's implicit 0 (meaningful r fitness).
    #[arg(long)]
    yaw_sine: bool,
    /// Skip the PNG/SVG figures.
    #[arg(long)]
    no_plots: bool,
    /// Skip the CSV time series.
    #[arg(long)]
    no_csv: bool,
}

/// `autopilot sweep`'s options.
#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
struct SweepArgs {
    #[command(subcommand)]
    merge: Option<SweepCommand>,
    /// The sweep spec (TOML; README "Sweeps" lists every field).
    #[arg(required = true, value_name = "SPEC.toml")]
    spec: Option<PathBuf>,
    /// Output directory (runs.jsonl, timings.jsonl, manifest.json; aggregate.md and figures/
    /// unless --shard).
    #[arg(long, default_value = "sweep")]
    out: PathBuf,
    /// Run only slice K of N (0-based): the runs whose index i has i mod N = K.
    #[arg(long, value_name = "K/N")]
    shard: Option<autopilot::experiment::sweep::shard::Shard>,
    /// Worker threads [default: RAYON_NUM_THREADS or one per CPU].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    jobs: Option<u16>,
    /// No progress bar (it is hidden anyway when stderr is not a terminal).
    #[arg(long)]
    quiet: bool,
}

#[derive(Subcommand)]
enum SweepCommand {
    /// Join the output directories of shards into one sweep (checks the spec hash and that
    /// every run is there exactly once) and write its aggregate and figures.
    Merge {
        /// The shards' output directories.
        #[arg(required = true, value_name = "DIR")]
        dirs: Vec<PathBuf>,
        /// Where the merged sweep goes.
        #[arg(long)]
        out: PathBuf,
    },
}

/// `autopilot replay`'s options.
#[derive(clap::Args)]
struct ReplayArgs {
    /// The flight's ULog, logged from boot (SDLOG_MODE 1 or 2) by `autopilot sim`.
    log: PathBuf,
    /// Where the replay writes its own log (and CSVs when the flight wrote them).
    #[arg(long, value_name = "DIR", default_value = "replay")]
    out: PathBuf,
    /// Fly the replay as instance N (ports of N) [default: the flight's instance].
    #[arg(long)]
    instance: Option<u16>,
    /// Real time x N, or `max`: the replay is the same at any speed.
    #[arg(long, default_value = "max")]
    speed: String,
}

#[derive(Subcommand)]
enum Command {
    /// The whole SITL: start the plant process and fly it (ready for a ground station).
    Sim {
        #[command(flatten)]
        vehicle: VehicleArgs,
        #[command(flatten)]
        sim: SimArgs,
    },
    /// Measurement clients for scripts/bench_*.sh.
    Bench {
        #[command(subcommand)]
        what: BenchKind,
    },
    /// Run the autopilot alone against a plant that speaks PX4's simulator interface.
    Run {
        #[command(flatten)]
        vehicle: VehicleArgs,
        /// The plant's HIL endpoint: `tcp://HOST:PORT` (connect to a plant that listens, as PX4
        /// does to Gazebo; retried until it listens), `udp://HOST:PORT` or `HOST:PORT` (UDP;
        /// default 127.0.0.1:4560+instance).
        #[arg(long, value_name = "[tcp://|udp://]HOST:PORT")]
        sim: Option<autopilot::link::sim::SimEndpoint>,
    },
    /// Reproduce the paper's simulation study in process (Tables 2-5, Figures 3-12).
    Repro(ReproArgs),
    /// The study's closed loop over a sampled set of conditions (`sweep SPEC.toml`), and
    /// `sweep merge` of its shards.
    Sweep(SweepArgs),
    /// Fly a logged `autopilot sim` flight again from its ULog, and check that it is the same.
    Replay(ReplayArgs),
    /// Figures (PNG and SVG) of one flight from a ULog file (.ulg) or a `--log` CSV.
    Plot(PlotArgs),
}

/// `autopilot plot`'s options.
#[derive(clap::Args)]
struct PlotArgs {
    /// The flight log: a ULog file or the per-step CSV of `--log`.
    #[arg(value_name = "FILE")]
    file: PathBuf,
    /// Output directory [default: FILE without its extension, plus `_plots`].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

#[derive(Subcommand)]
enum BenchKind {
    /// Loopback UDP round trips between two threads (the lockstep floor).
    UdpFloor {
        #[arg(long, default_value_t = 20000)]
        n: usize,
        /// Both threads on this core (they block); by default they run on two CPUs, spinning.
        #[arg(long, conflicts_with = "no_pin")]
        pin: Option<usize>,
        /// Leave the placement to the OS.
        #[arg(long)]
        no_pin: bool,
    },
    /// The lockstep thread's cost of the ULog flight log per step, in process.
    Ulog {
        #[arg(long, default_value_t = 100_000)]
        steps: u64,
    },
    /// A GCS client against a running autopilot: parameter download and command round trips.
    Gcs {
        #[arg(long, default_value_t = 0)]
        instance: u16,
        #[arg(long, default_value_t = 1000)]
        n: usize,
    },
}

fn load_params(files: &[PathBuf]) -> anyhow::Result<ParamStore> {
    let mut p = ParamStore::default();
    for f in files {
        params::file::load(&mut p, f)?;
    }
    Ok(p)
}

fn run_options(v: &VehicleArgs, plant: autopilot::link::sim::SimEndpoint) -> anyhow::Result<runtime::RunOptions> {
    let params = load_params(&v.params)?;
    let mut plan = match &v.plan {
        Some(p) => Plan::load(p)?,
        None => Plan::default(),
    };
    if let Some(alt) = v.takeoff {
        if !(alt.is_finite() && alt > 0.0) {
            bail!("--takeoff must be a positive altitude");
        }
        plan.steps.insert(0, (0.0, Action::Takeoff { altitude: alt }));
        plan.steps.insert(0, (0.0, Action::Arm));
    }
    let params_dir = params_dir(v);
    Ok(runtime::RunOptions {
        plant,
        instance: v.instance,
        params,
        plan,
        home: Home::default(),
        // No --home: the estimators take the first fix (our plant's is PX4's default home).
        origin: None,
        log: v.log.clone(),
        log_dir: v.log_dir.clone().unwrap_or_else(|| params_dir.to_path_buf()),
        sim_args: String::new(),
        truth_log: v.truth.clone(),
        max_time: v.max_time,
        personality: Personality::parse(&v.personality)
            .ok_or_else(|| anyhow::anyhow!("--personality {}: use px4 or ardupilot", v.personality))?,
        params_file: v.params_save.clone(),
        plans_dir: v.plans_dir.clone().unwrap_or_else(|| params_dir.to_path_buf()),
        signing_key_file: v
            .signing_key
            .clone()
            .unwrap_or_else(|| params_dir.join(format!("signing-{}.key", v.instance))),
        tlog: v.tlog.clone(),
        gcs: v.gcs.clone(),
        lockstep_cpu: None,
        replay: None,
        log_info: start_info(v)?,
    })
}

/// The directory of `--params-save`, the default of the other file locations.
fn params_dir(v: &VehicleArgs) -> &std::path::Path {
    v.params_save.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(std::path::Path::new("."))
}

/// How this flight was started, for the flight log's header (a replay reads it): the command
/// line and the text of the files it names that are not logged otherwise.
fn start_info(v: &VehicleArgs) -> anyhow::Result<Vec<(String, String)>> {
    use autopilot::replay::recording::info;
    let args: Vec<String> = std::env::args().collect();
    let mut out = vec![(info::ARGS.to_string(), serde_json::to_string(&args)?)];
    if let Some(plan) = &v.plan {
        let text = std::fs::read_to_string(plan).map_err(|e| anyhow::anyhow!("--plan {}: {e}", plan.display()))?;
        out.push((info::PLAN.to_string(), text));
    }
    Ok(out)
}

/// Set once Ctrl-C or SIGTERM has asked this process to stop.
static SIGNALLED: AtomicBool = AtomicBool::new(false);

fn stop_flag() -> anyhow::Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    ctrlc::set_handler(move || {
        SIGNALLED.store(true, Ordering::Relaxed);
        s.store(true, Ordering::Relaxed);
    })?;
    Ok(stop)
}

fn default_plant(instance: u16) -> anyhow::Result<std::net::SocketAddr> {
    let port = hil::ports::sim_port(instance).ok_or_else(|| anyhow::anyhow!("--instance {instance} is too large"))?;
    Ok(std::net::SocketAddr::from(([127, 0, 0, 1], port)))
}

/// Log lines go to stderr through a bounded, lossy queue and a writer thread, so a slow or
/// closed stderr never stalls or stops the lockstep thread. The guard flushes on exit.
fn init_logging() -> tracing_appender::non_blocking::WorkerGuard {
    let (writer, guard) = tracing_appender::non_blocking(std::io::stderr());
    tracing_subscriber::fmt()
        .with_writer(writer)
        .with_ansi(false)
        .without_time()
        .with_level(false)
        .with_target(false)
        .init();
    guard
}

fn bench(what: BenchKind) -> anyhow::Result<()> {
    match what {
        BenchKind::UdpFloor { n, pin, no_pin } => {
            let split = launcher::place_lockstep(pin, !no_pin, 0)?;
            let (rate, p50, p99) = autopilot::bench::udp_floor(n, split)?;
            println!("udp floor: {rate:.0} round trips/s, rtt p50 {p50:.1} us, p99 {p99:.1} us");
        }
        BenchKind::Ulog { steps } => {
            let dir = std::env::temp_dir().join(format!("autopilot-bench-ulog-{}", std::process::id()));
            let (without, with, bytes) = autopilot::bench::ulog_step_cost(steps, &dir);
            std::fs::remove_dir_all(&dir).ok();
            println!(
                "ulog step cost: pilot step {without:.0} ns, with the flight log {with:.0} ns (+{:.0} ns, {:.1} %), {bytes:.0} bytes per step",
                with - without,
                100.0 * (with - without) / without
            );
        }
        BenchKind::Gcs { instance, n } => {
            let mut b = autopilot::bench::GcsBench::listen(instance)?;
            b.wait_heartbeat()?;
            let mut downloads = Vec::new();
            let mut count = 0;
            for _ in 0..20 {
                let (t, c) = b.param_download()?;
                downloads.push(t * 1e3);
                count = c;
            }
            let (d50, d99, _) = autopilot::bench::percentiles(downloads);
            let (p50, p99, mean) = autopilot::bench::percentiles(b.command_rtts(n)?);
            println!("gcs: full parameter download ({count} params) p50 {d50:.2} ms, max of 20 {d99:.2} ms");
            println!("gcs: command round trip p50 {p50:.0} us, p99 {p99:.0} us, mean {mean:.0} us ({n} commands)");
        }
    }
    Ok(())
}

fn sim(mut vehicle: VehicleArgs, mut a: SimArgs) -> anyhow::Result<()> {
    let instances = fleet::instances(vehicle.instance, a.count).map_err(anyhow::Error::msg)?;
    let member = a.count > 1 || a.fleet_member;
    if !member {
        return sim_with(vehicle, a, |_| {});
    }
    member_files(&mut vehicle, &mut a);
    // PX4's multi-vehicle rule, over any --params file (as PX4's start-up script sets it
    // after loading the saved parameters): a shared file cannot give each its own id.
    let sysid = fleet::system_id_of(vehicle.instance).map(f64::from).unwrap_or(f64::from(u8::MAX));
    let own_id = move |opts: &mut runtime::RunOptions| {
        if let Err(e) = opts.params.set(Param::MAV_SYS_ID, sysid) {
            runtime::say(&format!("autopilot: MAV_SYS_ID {sysid}: {e}"));
        }
    };
    if a.count == 1 {
        return sim_with(vehicle, a, own_id);
    }
    if a.sitl_bin.is_none() {
        // Once here, rather than by every member at the same time.
        let build = if a.no_build { launcher::Build::Never } else { launcher::Build::IfStale };
        launcher::ensure_plant_built(&launcher::default_plant_binary(), build)?;
    }
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut others = fleet::Fleet::spawn(&std::env::current_exe()?, &args, instances.skip(1))?;
    let timed = vehicle.max_time.is_some();
    sim_with(vehicle, a, own_id)?;
    // Timed flights end by themselves, a moment apart; after a signal, dropping the fleet
    // stops the others.
    if timed && !SIGNALLED.load(Ordering::Relaxed) {
        let failed = others.wait(FLEET_GRACE);
        if !failed.is_empty() {
            bail!("vehicles of instances {failed:?} failed or did not stop");
        }
    }
    Ok(())
}

/// How long the other vehicles of a timed fleet may take to finish after the first.
const FLEET_GRACE: std::time::Duration = std::time::Duration::from_secs(30);

/// A fleet member's files: the instance in every file name (`fleet::member_path`) and its own
/// log directory, so that no two vehicles write or serve the same file.
fn member_files(v: &mut VehicleArgs, a: &mut SimArgs) {
    let k = v.instance;
    v.log_dir = Some(fleet::member_log_dir(v.log_dir.as_deref().unwrap_or(params_dir(v)), k));
    v.params_save = fleet::member_path(&v.params_save, k);
    for path in [&mut v.log, &mut v.truth, &mut v.tlog, &mut a.plant_log].into_iter().flatten() {
        *path = fleet::member_path(path, k);
    }
}

/// `sim`, with the options adjusted by `adjust` before the flight.
fn sim_with(vehicle: VehicleArgs, a: SimArgs, adjust: impl FnOnce(&mut runtime::RunOptions)) -> anyhow::Result<()> {
    if a.speed != "max" && !a.speed.parse::<f64>().is_ok_and(|s| s.is_finite() && s > 0.0) {
        bail!("--speed must be a positive number or `max`");
    }
    let tcp = a.hil_transport == "tcp";
    if !tcp && a.hil_transport != "udp" {
        bail!("--hil-transport {}: use udp or tcp", a.hil_transport);
    }
    let plant = default_plant(vehicle.instance)?;
    let endpoint = autopilot::link::sim::SimEndpoint { addr: plant, tcp };
    let mut opts = run_options(&vehicle, endpoint)?;
    if let Some(scenario) = &a.scenario {
        let text =
            std::fs::read_to_string(scenario).map_err(|e| anyhow::anyhow!("--scenario {}: {e}", scenario.display()))?;
        opts.log_info.push((autopilot::replay::recording::info::SCENARIO.to_string(), text));
    }
    // A free-running lockstep gets two CPUs, one per end, unless told otherwise (see
    // `SimArgs::pin`). A paced one is left to the OS: it blocks between steps, and the OS puts
    // two processes that wake each other on one CPU, where a wake-up is cheapest.
    adjust(&mut opts);
    let split = launcher::place_lockstep(a.pin, !a.no_pin && a.speed == "max", vehicle.instance)?;
    opts.lockstep_cpu = split.map(|(lockstep, _)| lockstep);
    let stop = stop_flag()?;
    let binary = match a.sitl_bin {
        Some(b) => b,
        None => {
            let b = launcher::default_plant_binary();
            let build = if a.no_build { launcher::Build::Never } else { launcher::Build::IfStale };
            launcher::ensure_plant_built(&b, build)?;
            b
        }
    };
    let plant_options = launcher::PlantOptions {
        binary,
        instance: vehicle.instance,
        speed: a.speed,
        rate_hz: opts.params.get(Param::RATE_LOOP_HZ) as u32,
        scenario: a.scenario,
        seed: a.seed,
        log: a.plant_log,
        max_time: vehicle.max_time,
        cpu: split.map(|(_, plant)| plant),
        tcp,
        extra_args: a.sitl_arg,
    };
    opts.sim_args = plant_options.flight_args();
    let child = launcher::spawn_plant(&plant_options)?;
    // Stops the plant however this scope is left (including a panic).
    let mut plant = launcher::PlantGuard(child);
    runtime::run(opts, stop, || matches!(plant.0.try_wait(), Ok(Some(_))))
}

/// `autopilot replay`: the flight's own command line, with its files taken from the log and
/// everything it writes moved to `--out`, flown against the journal (`autopilot::replay`).
fn replay(r: ReplayArgs) -> anyhow::Result<()> {
    use autopilot::replay::{recording, Script};
    use autopilot::ulog::reader::ULog;
    let log = ULog::read(&r.log)?;
    let mode = log.parameters.get(Param::SDLOG_MODE.name()).and_then(|v| v.as_f64()).unwrap_or(0.0);
    if !(mode == 1.0 || mode == 2.0) {
        bail!("{}: logged with SDLOG_MODE {mode}; a replay needs a log from boot (SDLOG_MODE 1 or 2)", r.log.display());
    }
    let args: Vec<String> = serde_json::from_str(log.info_str(recording::info::ARGS).unwrap_or("[]"))?;
    let Ok(Cli { command: Command::Sim { mut vehicle, sim: mut plant } }) = Cli::try_parse_from(&args) else {
        bail!("{}: not a log of `autopilot sim` (its command line: {args:?})", r.log.display());
    };
    std::fs::create_dir_all(&r.out)?;
    let write = |name: &str, key: &str| -> anyhow::Result<Option<PathBuf>> {
        let Some(text) = log.info_str(key) else { return Ok(None) };
        let path = r.out.join(name);
        std::fs::write(&path, text)?;
        Ok(Some(path))
    };
    vehicle.instance = r.instance.unwrap_or(vehicle.instance);
    vehicle.plan = write("plan.toml", recording::info::PLAN)?;
    plant.scenario = write("scenario.toml", recording::info::SCENARIO)?;
    for kind in autopilot::link::ground::mission::TYPES {
        let name = autopilot::link::ground::mission::kind_name(kind);
        write(&format!("{name}-{}.waypoints", vehicle.instance), &format!("{}{name}", recording::info::STORED_PREFIX))?;
    }
    vehicle.params = Vec::new();
    vehicle.plans_dir = Some(r.out.clone());
    vehicle.params_save = r.out.join("replay.params");
    vehicle.log = vehicle.log.map(|_| r.out.join("replay.csv"));
    vehicle.log_dir = Some(r.out.clone());
    plant.plant_log = plant.plant_log.map(|_| r.out.join("truth.csv"));
    plant.speed = r.speed;
    // One vehicle, whatever the flight was part of.
    (plant.count, plant.fleet_member) = (1, false);
    let until = log.topics.iter().filter_map(|t| t.timestamps().last()).copied().max().unwrap_or(0);
    let (params, unknown) = recording::parameters(&log);
    // One step past the last one logged (the flight ended there, or at its --max-time).
    let end = until as f64 * 1e-6 + 1.0 / params.get(Param::RATE_LOOP_HZ).max(1.0);
    vehicle.max_time = Some(vehicle.max_time.map_or(end, |m| m.min(end)));
    if !unknown.is_empty() {
        println!("replay: parameters of the log this version does not have: {}", unknown.join(", "));
    }
    let script = Script::from_records(&recording::records(&log).map_err(anyhow::Error::msg)?)?;
    let inputs = script.len();
    let started = std::time::SystemTime::now();
    sim_with(vehicle, plant, |opts| {
        opts.params = params;
        opts.replay = Some(script);
        opts.log_info = log.info.iter().filter_map(|(k, v)| Some((k.clone(), v.as_str()?.to_string()))).collect();
    })?;
    let replayed = autopilot::ulog::files::newest_log(&r.out, started)?
        .ok_or_else(|| anyhow::anyhow!("the replay wrote no log under {}", r.out.display()))?;
    let c = recording::compare(&log, &ULog::read(&replayed)?, until);
    println!(
        "replay: {inputs} journal inputs, {} records and {} messages compared up to t = {:.3} s; log {}",
        c.records,
        c.messages,
        until as f64 * 1e-6,
        replayed.display()
    );
    if c.differences.is_empty() {
        println!("replay: bit-identical");
        Ok(())
    } else {
        bail!("the replay differs:\n  {}", c.differences.join("\n  "))
    }
}

fn repro(a: ReproArgs) -> anyhow::Result<()> {
    if !(a.dt.is_finite() && a.dt > 0.0 && a.ts.is_finite() && a.ts > 0.0) || a.substeps == 0 {
        bail!("--dt, --ts and --substeps must be positive");
    }
    if let Some(s) = a.scenario.iter().find(|s| **s != 1 && **s != 2) {
        bail!("--scenario {s}: the paper has scenarios 1 and 2");
    }
    let variants = a
        .controllers
        .iter()
        .map(|c| {
            Variant::from_name(c).ok_or_else(|| {
                anyhow::anyhow!("--controllers: unknown controller `{c}` (ecaa, new, new-exact, asmc, pid)")
            })
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let opts = StudyOptions {
        out: a.out,
        dt: a.dt,
        ts: a.ts,
        substeps: a.substeps,
        scenarios: a.scenario,
        variants,
        yaw_sine: a.yaw_sine,
        plots: !a.no_plots,
        csv: !a.no_csv,
    };
    let started = std::time::Instant::now();
    let study = run_study(&opts)?;
    println!("{}", study.report);
    println!(
        "wrote {} files under {} in {:.1} s",
        study.files.len(),
        opts.out.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

fn sweep(a: SweepArgs) -> anyhow::Result<()> {
    use autopilot::experiment::sweep::{merge::merge, run_sweep, SweepOptions};
    let started = std::time::Instant::now();
    let (out, done) = match (a.merge, a.spec) {
        (Some(SweepCommand::Merge { dirs, out }), _) => {
            let done = merge(&dirs, &out)?;
            (out, done)
        }
        (None, Some(spec)) => {
            let opts = SweepOptions { spec, out: a.out, shard: a.shard, quiet: a.quiet, jobs: a.jobs.map(usize::from) };
            (opts.out.clone(), run_sweep(&opts)?)
        }
        (None, None) => bail!("sweep: give SPEC.toml, or `sweep merge DIR... --out DIR`"),
    };
    println!(
        "{} runs ({} diverged); wrote {} files under {} in {:.1} s",
        done.runs,
        done.diverged,
        done.files.len(),
        out.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

fn plot(a: PlotArgs) -> anyhow::Result<()> {
    let out = a.out.unwrap_or_else(|| autopilot::logplot::default_out_dir(&a.file));
    let report = autopilot::logplot::plot_file(&a.file, &out)?;
    // Written, not printed: a closed pipe (`| head`) is an error to report, not a panic.
    let mut stdout = std::io::stdout().lock();
    for path in &report.written {
        writeln!(stdout, "wrote {}", path.display())?;
    }
    for note in &report.skipped {
        writeln!(stdout, "skipped {note}")?;
    }
    for note in &report.notes {
        writeln!(stdout, "note: {note}")?;
    }
    Ok(())
}

fn main() -> anyhow::Result<()> {
    let _logging = init_logging();
    match Cli::parse().command {
        Command::Bench { what } => bench(what),
        Command::Run { vehicle, sim } => {
            let plant = match sim {
                Some(addr) => addr,
                None => autopilot::link::sim::SimEndpoint::udp(default_plant(vehicle.instance)?),
            };
            runtime::run(run_options(&vehicle, plant)?, stop_flag()?, || false)
        }
        Command::Sim { vehicle, sim: args } => sim(vehicle, args),
        Command::Repro(args) => repro(args),
        Command::Sweep(args) => sweep(args),
        Command::Replay(args) => replay(args),
        Command::Plot(args) => plot(args),
    }
}
