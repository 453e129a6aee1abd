//! Helpers for tests that start the real processes.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A parameter file in `dir` that flies on the simulator's ground truth (EST_SOURCE 1), for
/// tests of the controllers or the link that need exact state.
pub fn ground_truth_params(dir: &Path) -> String {
    let path = dir.join("truth.params");
    std::fs::write(&path, "1\t1\tEST_SOURCE\t1\t6\n").unwrap();
    path.to_str().unwrap().to_string()
}

pub fn autopilot_bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_autopilot"))
}

/// The plant binary, built beside the autopilot by `cargo test --workspace`.
pub fn sitl_bin() -> PathBuf {
    let p = autopilot_bin().with_file_name("sitl");
    assert!(p.exists(), "{} missing: run `cargo build --workspace` (scripts/test.sh does)", p.display());
    p
}

pub fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh scratch directory for one test.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("autopilot-test-{name}-{}", std::process::id()));
    if d.exists() {
        std::fs::remove_dir_all(&d).unwrap();
    }
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Where the processes these tests start write their flight logs (`--log-dir`, unless a
/// test gives its own): a scratch directory, never the repository (the default, the
/// directory of `--params-save`, is the working directory there).
pub fn test_log_dir() -> PathBuf {
    std::env::temp_dir().join(format!("autopilot-test-logs-{}", std::process::id()))
}

/// `args` with `--log-dir` [`test_log_dir`] unless they have one.
fn with_log_dir(args: &[&str]) -> Vec<String> {
    let mut a: Vec<String> = args.iter().map(|s| s.to_string()).collect();
    if !args.contains(&"--log-dir") {
        a.extend(["--log-dir".to_string(), test_log_dir().display().to_string()]);
    }
    a
}

/// Runs `autopilot sim ...` to completion (it stops by itself at --max-time), killing it after
/// `limit`. Returns (stdout, stderr).
pub fn run_sim_in(dir: &Path, limit: Duration, args: &[&str]) -> (String, String) {
    let (o, e) = (dir.join("sim.stdout"), dir.join("sim.stderr"));
    let mut child = Command::new(autopilot_bin())
        .arg("sim")
        .args(["--sitl-bin", sitl_bin().to_str().unwrap()])
        .args(with_log_dir(args))
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&o).unwrap())
        .stderr(std::fs::File::create(&e).unwrap())
        .spawn()
        .expect("autopilot runs");
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > limit {
            terminate(&child);
            std::thread::sleep(Duration::from_secs(3));
            // It may have exited after the SIGTERM: the panic below is the point.
            #[allow(clippy::let_underscore_must_use)]
            let _ = child.kill();
            panic!(
                "autopilot sim {args:?} did not finish within {limit:?}: {}",
                std::fs::read_to_string(&e).unwrap_or_default()
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let (out, err) = (std::fs::read_to_string(&o).unwrap_or_default(), std::fs::read_to_string(&e).unwrap_or_default());
    assert!(status.success(), "autopilot sim failed ({status}): {err}\n{out}");
    (out, err)
}

/// Starts `bin` (the autopilot with [`test_log_dir`] for its flight logs).
pub fn spawn(bin: &Path, args: &[&str]) -> Child {
    let args = if bin == autopilot_bin() { with_log_dir(args) } else { args.iter().map(|s| s.to_string()).collect() };
    Command::new(bin)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn")
}

/// Columns of the plant's truth log: t, x, y, z, ...
pub const T: usize = 0;
pub const X: usize = 1;
pub const Z: usize = 3;

/// The worst distance from (0, 0, `alt`) after `from` s in a truth log.
pub fn worst_hover_error(rows: &[Vec<f64>], from: f64, alt: f64) -> f64 {
    rows.iter()
        .filter(|r| r[T] >= from)
        .map(|r| (r[X].powi(2) + r[X + 1].powi(2) + (r[Z] - alt).powi(2)).sqrt())
        .fold(0.0, f64::max)
}

/// The number after `key` in `text` (e.g. `missed=` in the plant's counters line).
pub fn counter(text: &str, key: &str) -> u64 {
    let at = text.rfind(key).unwrap_or_else(|| panic!("no {key} in {text}")) + key.len();
    text[at..].chars().take_while(char::is_ascii_digit).collect::<String>().parse().unwrap()
}

/// Rows of a CSV log with a header line; every field parsed as f64.
pub fn read_csv(path: &Path) -> Vec<Vec<f64>> {
    parse_rows(read_text(path).lines().skip(1).filter(|l| !l.is_empty()))
}

/// Rows of a CSV log written by a process that was killed: only lines that end in a newline
/// count, since a killed writer may leave a torn last line.
pub fn read_csv_complete_lines(path: &Path) -> Vec<Vec<f64>> {
    let text = read_text(path);
    parse_rows(text.split_inclusive('\n').filter(|l| l.ends_with('\n')).skip(1).map(str::trim_end))
}

fn read_text(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// CSV rows, every field parsed as f64.
fn parse_rows<'a>(lines: impl Iterator<Item = &'a str>) -> Vec<Vec<f64>> {
    lines.map(|l| l.split(',').map(|f| f.parse().unwrap()).collect()).collect()
}

/// Sends SIGTERM.
pub fn terminate(child: &Child) {
    unsafe {
        libc::kill(child.id() as libc::pid_t, libc::SIGTERM);
    }
}
