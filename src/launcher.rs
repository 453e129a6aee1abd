//! `autopilot sim`: the whole SITL from one command. The plant (`sitl` binary) is spawned as its
//! own process; the autopilot runs in this one. Ctrl-C or SIGTERM stops both.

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
}

/// The `sitl` binary next to this executable (cargo puts both in the same target directory).
pub fn default_plant_binary() -> PathBuf {
    let exe = std::env::current_exe().unwrap_or_else(|_| PathBuf::from("autopilot"));
    exe.parent().unwrap_or(Path::new(".")).join("sitl")
}

/// When this executable runs from the workspace's own `target/` directory (`cargo run`), makes
/// sure the plant binary beside it is built and current, so one `cargo run -- sim` starts the
/// whole SITL on a fresh checkout.
pub fn ensure_plant_built(binary: &Path) -> anyhow::Result<()> {
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR"));
    let Some(dir) = binary.parent() else { return Ok(()) };
    let profile = dir.file_name().and_then(|n| n.to_str()).unwrap_or("");
    if !dir.starts_with(workspace.join("target")) || !workspace.join("Cargo.toml").exists() {
        return Ok(());
    }
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let mut cmd = Command::new(cargo);
    cmd.current_dir(workspace).args(["build", "--quiet", "-p", "sitl", "--bin", "sitl"]);
    match profile {
        "release" => {
            cmd.arg("--release");
        }
        "debug" => {}
        other => {
            cmd.args(["--profile", other]);
        }
    }
    let status = cmd.status().map_err(|e| anyhow::anyhow!("building the plant with cargo: {e}"))?;
    if !status.success() {
        anyhow::bail!("building the plant failed ({status})");
    }
    Ok(())
}

/// Pins this thread (and the children it spawns afterwards) to one core.
pub fn pin_to_core(core: usize) -> anyhow::Result<()> {
    let ids = core_affinity::get_core_ids().unwrap_or_default();
    let id = ids.into_iter().find(|c| c.id == core).ok_or_else(|| anyhow::anyhow!("--pin {core}: no such core"))?;
    if !core_affinity::set_for_current(id) {
        anyhow::bail!("--pin {core}: could not set the CPU affinity");
    }
    Ok(())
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
    cmd.stdin(Stdio::null());
    cmd.spawn().map_err(|e| {
        anyhow::anyhow!("starting the plant {}: {e} (build it with `cargo build --release`)", o.binary.display())
    })
}

/// Asks the plant to stop (SIGTERM) and waits up to two seconds before killing it.
pub fn stop_plant(child: &mut Child) {
    if let Ok(Some(_)) = child.try_wait() {
        return;
    }
    // SAFETY: kill(2) with a pid we spawned and a valid signal number has no memory effects.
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
    let _ = child.kill();
    let _ = child.wait();
}

/// Owns the plant process and stops it when dropped.
pub struct PlantGuard(pub Child);

impl Drop for PlantGuard {
    fn drop(&mut self) {
        stop_plant(&mut self.0);
    }
}
