//! `autopilot sim`: the whole SITL from one command. The plant (`sitl` binary) is spawned as its
//! own process; the autopilot runs in this one. Ctrl-C or SIGTERM stops both. The plant dies
//! with this process however it ends (kill -9 included): on Linux it is started with a
//! parent-death signal (SIGTERM, `prctl(PR_SET_PDEATHSIG)`), so an orphan never keeps the
//! plant's port for the next `autopilot sim`; and the autopilot stops when its plant exits
//! (`runtime::run`'s `plant_gone`).

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

/// How to start the plant.
pub struct PlantOptions {
    pub binary: PathBuf,
    pub instance: u16,
    /// "1", "10", "max", ...
    pub speed: String,
    pub rate_hz: u32,
    pub scenario: Option<PathBuf>,
    pub seed: Option<u64>,
    pub log: Option<PathBuf>,
    pub max_time: Option<f64>,
    /// Pin the plant to this CPU and let it spin for the answer (the autopilot's lockstep
    /// thread is on another CPU).
    pub cpu: Option<usize>,
    /// The HIL link over TCP (`sitl --tcp`) instead of UDP.
    pub tcp: bool,
    /// More arguments for the plant (`--sitl-arg`), after the ones above.
    pub extra_args: Vec<String>,
}

impl PlantOptions {
    /// The arguments that make the plant's flight (scenario, seed, extra arguments; not the
    /// instance, speed, placement or logs), as one line: an argument with a space or a quote
    /// in it is single-quoted, as a POSIX shell reads it.
    pub fn flight_args(&self) -> String {
        let mut args: Vec<String> = Vec::new();
        if let Some(s) = &self.scenario {
            args.extend(["--scenario".into(), s.display().to_string()]);
        }
        if let Some(seed) = self.seed {
            args.extend(["--seed".into(), seed.to_string()]);
        }
        args.extend(self.extra_args.iter().cloned());
        args.iter().map(|a| shell_quote(a)).collect::<Vec<_>>().join(" ")
    }
}

/// `a` as a POSIX shell word.
fn shell_quote(a: &str) -> String {
    if !a.is_empty() && a.bytes().all(|b| b.is_ascii_alphanumeric() || b"-_=./,:+@%".contains(&b)) {
        a.to_string()
    } else {
        format!("'{}'", a.replace('\'', "'\\''"))
    }
}

/// The `sitl` binary next to this executable (cargo puts both in the same target directory).
pub fn default_plant_binary() -> PathBuf {
    let exe = std::env::current_exe().unwrap_or_else(|_| PathBuf::from("autopilot"));
    exe.parent().unwrap_or(Path::new(".")).join("sitl")
}

/// Whether `autopilot sim` may build the plant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Build {
    /// Build it (visibly) when this executable runs from the workspace's `target/` and the
    /// plant binary is missing or older than its sources.
    IfStale,
    /// Never build (`--no-build`): a missing binary is an error.
    Never,
}

/// The crates the plant binary is built from, relative to the workspace.
const PLANT_CRATES: [&str; 3] = ["sitl", "sitl/hil", "sitl/plant"];

/// Why the plant binary needs a build, if it does: missing, or older than a source file or
/// manifest of the plant crates, or the workspace's manifest and lock file.
pub fn stale_reason(binary: &Path, workspace: &Path) -> Option<String> {
    let Ok(built) = std::fs::metadata(binary).and_then(|m| m.modified()) else {
        return Some(format!("{} does not exist", binary.display()));
    };
    let mut newest: Option<(std::time::SystemTime, PathBuf)> = None;
    let mut visit: Vec<PathBuf> = PLANT_CRATES.iter().map(|c| workspace.join(c).join("src")).collect();
    let mut files = vec![workspace.join("Cargo.toml"), workspace.join("Cargo.lock")];
    files.extend(PLANT_CRATES.iter().map(|c| workspace.join(c).join("Cargo.toml")));
    while let Some(dir) = visit.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        for e in entries.flatten() {
            let path = e.path();
            if path.is_dir() {
                visit.push(path);
            } else if path.extension().is_some_and(|x| x == "rs") {
                files.push(path);
            }
        }
    }
    for f in files {
        if let Ok(t) = std::fs::metadata(&f).and_then(|m| m.modified()) {
            if newest.as_ref().is_none_or(|(n, _)| t > *n) {
                newest = Some((t, f));
            }
        }
    }
    match newest {
        Some((t, f)) if t > built => Some(format!("{} changed after it was built", f.display())),
        _ => None,
    }
}

/// Makes sure the plant binary exists. When this executable runs from the workspace's own
/// `target/` directory (`cargo run`) and the plant is missing or stale, builds it with cargo,
/// saying so on stdout and showing cargo's own progress (including "Blocking waiting for
/// file lock" when another cargo holds the build directory): never a silent wait.
pub fn ensure_plant_built(binary: &Path, build: Build) -> anyhow::Result<()> {
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR"));
    let in_workspace = binary.parent().is_some_and(|d| d.starts_with(workspace.join("target")))
        && workspace.join("Cargo.toml").exists();
    let reason = if in_workspace { stale_reason(binary, workspace) } else { None };
    match (build, reason) {
        (Build::Never, _) | (_, None) => {
            if !binary.exists() {
                anyhow::bail!(
                    "the plant binary {} is missing: build it with `cargo build --release` (or pass --sitl-bin)",
                    binary.display()
                );
            }
            Ok(())
        }
        (Build::IfStale, Some(why)) => {
            let profile = binary.parent().and_then(|d| d.file_name()).and_then(|n| n.to_str()).unwrap_or("");
            let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
            let mut cmd = Command::new(cargo);
            cmd.current_dir(workspace).args(["build", "-p", "sitl", "--bin", "sitl"]);
            match profile {
                "release" => {
                    cmd.arg("--release");
                }
                "debug" => {}
                other => {
                    cmd.args(["--profile", other]);
                }
            }
            crate::runtime::say(&format!(
                "autopilot: building the plant ({why}): cargo build -p sitl --bin sitl{} (--no-build skips this)",
                if profile == "release" { " --release" } else { "" }
            ));
            let status = cmd.status().map_err(|e| anyhow::anyhow!("building the plant with cargo: {e}"))?;
            if !status.success() {
                anyhow::bail!("building the plant failed ({status}); build it with `cargo build --release`");
            }
            Ok(())
        }
    }
}

/// Places the two ends of a lockstep: `--pin CORE` pins this thread (and the threads and
/// children it starts afterwards) to that one core; otherwise, when `split` is asked for, the
/// lockstep thread and the plant get a CPU each, returned as `(lockstep, plant)` (`None` on a
/// machine with fewer than two); otherwise the OS decides.
pub fn place_lockstep(pin: Option<usize>, split: bool, instance: u16) -> anyhow::Result<Option<(usize, usize)>> {
    match pin {
        Some(core) => {
            hil::transport::pin_to_cpu(core).map_err(|e| anyhow::anyhow!("--pin {core}: {e}"))?;
            Ok(None)
        }
        None if split => Ok(hil::transport::split_cpus(instance)),
        None => Ok(None),
    }
}

/// Starts the plant process.
pub fn spawn_plant(o: &PlantOptions) -> anyhow::Result<Child> {
    let mut cmd = Command::new(&o.binary);
    cmd.arg("--instance")
        .arg(o.instance.to_string())
        .arg("--speed")
        .arg(&o.speed)
        .arg("--rate")
        .arg(o.rate_hz.to_string());
    if let Some(s) = &o.scenario {
        cmd.arg("--scenario").arg(s);
    }
    if let Some(seed) = o.seed {
        cmd.arg("--seed").arg(seed.to_string());
    }
    if let Some(l) = &o.log {
        cmd.arg("--log").arg(l);
    }
    if let Some(t) = o.max_time {
        cmd.arg("--max-time").arg(t.to_string());
    }
    if let Some(cpu) = o.cpu {
        cmd.arg("--cpu").arg(cpu.to_string()).args(["--spin", "always"]);
    }
    if o.tcp {
        cmd.arg("--tcp");
    }
    cmd.args(&o.extra_args);
    cmd.stdin(Stdio::null());
    die_with_parent(&mut cmd);
    cmd.spawn().map_err(|e| {
        anyhow::anyhow!("starting the plant {}: {e} (build it with `cargo build --release`)", o.binary.display())
    })
}

/// Makes the child get SIGTERM when the thread that spawns it dies (Linux; the main thread
/// of `autopilot sim`, which lives as long as the process). If this process died between
/// the fork and the `prctl`, the child exits at once instead.
#[cfg(target_os = "linux")]
pub fn die_with_parent(cmd: &mut Command) {
    use std::os::unix::process::CommandExt;
    let parent = std::process::id();
    // SAFETY: the closure runs between fork and exec and makes only async-signal-safe calls
    // (prctl, getppid, _exit); it allocates nothing.
    unsafe {
        cmd.pre_exec(move || {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            if u32::try_from(libc::getppid()).ok() != Some(parent) {
                libc::_exit(1);
            }
            Ok(())
        });
    }
}

/// Elsewhere the plant outlives a killed autopilot (it stops with `--max-time`).
#[cfg(not(target_os = "linux"))]
pub fn die_with_parent(_cmd: &mut Command) {}

/// Asks the plant to stop (SIGTERM) and waits up to two seconds before killing it.
pub fn stop_plant(child: &mut Child) {
    if let Ok(Some(_)) = child.try_wait() {
        return;
    }
    // SAFETY: kill(2) with a pid we spawned and a valid signal number has no memory effects.
    // A failure means the child has already exited, which the loop below sees.
    unsafe {
        libc::kill(child.id() as libc::pid_t, libc::SIGTERM);
    }
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(2);
    while std::time::Instant::now() < deadline {
        if let Ok(Some(_)) = child.try_wait() {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    // Already gone is fine: the point is that it is gone.
    if child.kill().is_ok() && child.wait().is_err() {
        tracing::warn!("autopilot: the plant did not stop");
    }
}

/// Owns the plant process and stops it when dropped.
pub struct PlantGuard(pub Child);

impl Drop for PlantGuard {
    fn drop(&mut self) {
        stop_plant(&mut self.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, SystemTime};

    fn touch(path: &Path, at: SystemTime) {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        let f = std::fs::File::create(path).unwrap();
        f.set_modified(at).unwrap();
    }

    #[test]
    fn the_plant_is_stale_when_missing_or_older_than_a_source_of_its_crates() {
        let ws = std::env::temp_dir().join(format!("launcher-test-{}", std::process::id()));
        if ws.exists() {
            std::fs::remove_dir_all(&ws).unwrap();
        }
        let t0 = SystemTime::now() - Duration::from_secs(3600);
        let bin = ws.join("target/release/sitl");
        for f in ["Cargo.toml", "Cargo.lock", "sitl/Cargo.toml", "sitl/src/main.rs", "sitl/hil/src/lib.rs"] {
            touch(&ws.join(f), t0);
        }
        assert!(stale_reason(&bin, &ws).unwrap().contains("does not exist"));
        touch(&bin, t0 + Duration::from_secs(10));
        assert_eq!(stale_reason(&bin, &ws), None);
        // A test or a scenario file is no source of the binary; a source of `hil` is.
        touch(&ws.join("sitl/tests/cli.rs"), t0 + Duration::from_secs(20));
        touch(&ws.join("sitl/scenarios/x.toml"), t0 + Duration::from_secs(20));
        assert_eq!(stale_reason(&bin, &ws), None);
        touch(&ws.join("sitl/hil/src/lib.rs"), t0 + Duration::from_secs(20));
        assert!(stale_reason(&bin, &ws).unwrap().contains("sitl/hil/src/lib.rs"));
        std::fs::remove_dir_all(&ws).unwrap();
    }

    #[test]
    fn flight_args_name_the_scenario_seed_and_extra_arguments_quoted() {
        let o = PlantOptions {
            binary: PathBuf::from("sitl"),
            instance: 3,
            speed: "max".into(),
            rate_hz: 1000,
            scenario: Some(PathBuf::from("sitl/scenarios/my gusts.toml")),
            seed: Some(7),
            log: Some(PathBuf::from("plant.csv")),
            max_time: Some(10.0),
            cpu: Some(1),
            tcp: false,
            extra_args: vec!["--battery-start=0.2".into(), "it's".into()],
        };
        assert_eq!(
            o.flight_args(),
            "--scenario 'sitl/scenarios/my gusts.toml' --seed 7 --battery-start=0.2 'it'\\''s'"
        );
    }

    #[test]
    fn without_building_a_missing_plant_is_a_clear_error() {
        let e = ensure_plant_built(Path::new("/nonexistent/sitl"), Build::Never).unwrap_err().to_string();
        assert!(e.contains("/nonexistent/sitl") && e.contains("cargo build --release"), "{e}");
        // Outside the workspace's target directory nothing is ever built either.
        assert!(ensure_plant_built(Path::new("/nonexistent/sitl"), Build::IfStale).is_err());
    }
}
