//! Many vehicles at once, as PX4's multi-vehicle SITL: `autopilot sim --count N --instance i`
//! flies instances i..i+N-1. Instance k is a whole `autopilot sim` of its own (plant port
//! 4560+k, GCS ports 18570+k / 14580+k, system id k+1): the first in this process, the others
//! child processes of it started with the same command line and `--instance k`, which die with
//! it (`PR_SET_PDEATHSIG`, as the plant does). One process per vehicle keeps each lockstep
//! thread, its I/O thread and its plant as they are for one vehicle, and a vehicle that fails
//! cannot take the others down.
//!
//! The files a vehicle writes get its instance in their name, so that the vehicles of a fleet
//! never share one ([`member_path`], [`member_log_dir`]); the plans and signing keys already
//! carry it.

use std::net::{SocketAddr, ToSocketAddrs};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The hidden flag that tells a child `autopilot sim` it is one vehicle of a fleet.
pub const MEMBER_FLAG: &str = "--fleet-member";

/// PX4's default system id for `instance`: instance + 1 (its SITL start-up script), or `None`
/// past the last one.
pub fn system_id_of(instance: u16) -> Option<u8> {
    u8::try_from(instance.checked_add(1)?).ok()
}

/// Parses a `--gcs HOST:PORT` address: a host name or IPv4 address with a non-zero port. The
/// GCS link's socket is IPv4, so a host is resolved to its first IPv4 address.
pub fn parse_gcs(text: &str) -> Result<SocketAddr, String> {
    let usage = "use HOST:PORT, e.g. 127.0.0.1:14550 or host.docker.internal:14550";
    // A numeric host is a whole dotted quad (the resolver would take `1.2.3` for 1.2.0.3).
    let host = text.rsplit_once(':').map_or(text, |(h, _)| h);
    if host.chars().all(|c| c.is_ascii_digit() || c == '.') && host.parse::<std::net::Ipv4Addr>().is_err() {
        return Err(format!("`{text}`: `{host}` is not an IPv4 address ({usage})"));
    }
    let addrs = text.to_socket_addrs().map_err(|e| format!("`{text}`: {e} ({usage})"))?;
    let mut addrs = addrs.peekable();
    if addrs.peek().is_none() {
        return Err(format!("`{text}` resolves to no address ({usage})"));
    }
    let addr = addrs.find(SocketAddr::is_ipv4).ok_or_else(|| format!("`{text}` has no IPv4 address ({usage})"))?;
    if addr.port() == 0 {
        return Err(format!("`{text}`: port 0 is no ground station's port ({usage})"));
    }
    if addr.ip().is_unspecified() || addr.ip().is_multicast() {
        return Err(format!("`{text}`: {} is not a ground station's address ({usage})", addr.ip()));
    }
    Ok(addr)
}

/// The instances of `--count count --instance first`, or why there are none.
pub fn instances(first: u16, count: u16) -> Result<std::ops::Range<u16>, String> {
    if count == 0 {
        return Err("--count must be at least 1".into());
    }
    let end = first.checked_add(count).filter(|&e| system_id_of(e - 1).is_some());
    end.map(|e| first..e).ok_or_else(|| format!("--instance {first} --count {count}: past the last system id 255"))
}

/// `path` for the vehicle of `instance` in a fleet: `dir/name-N.ext`.
pub fn member_path(path: &Path, instance: u16) -> PathBuf {
    let stem = path.file_stem().map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let name = match path.extension() {
        Some(ext) => format!("{stem}-{instance}.{}", ext.to_string_lossy()),
        None => format!("{stem}-{instance}"),
    };
    path.with_file_name(name)
}

/// The log directory of the vehicle of `instance` in a fleet, `DIR/instance_N` (PX4's
/// per-instance working directory): log download lists only the vehicle's own logs, and
/// `SDLOG_DIRS_MAX` removes only its own.
pub fn member_log_dir(dir: &Path, instance: u16) -> PathBuf {
    dir.join(format!("instance_{instance}"))
}

/// The command line (without the program) of the fleet member `instance`, from the fleet's
/// own `args`: `--count` and `--instance` removed, `--instance N` and [`MEMBER_FLAG`] added.
pub fn member_args(args: &[String], instance: u16) -> Vec<String> {
    let mut out = Vec::with_capacity(args.len() + 3);
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--count" | "--instance" => {
                it.next();
            }
            _ if a.starts_with("--count=") || a.starts_with("--instance=") || a == MEMBER_FLAG => {}
            // The value of an option that takes hyphenated values is kept as it is.
            "--sitl-arg" => {
                out.push(a.clone());
                out.extend(it.next().cloned());
            }
            _ => out.push(a.clone()),
        }
    }
    out.extend(["--instance".to_string(), instance.to_string(), MEMBER_FLAG.to_string()]);
    out
}

/// The other vehicles of a fleet: child processes, stopped (SIGTERM) when dropped.
#[derive(Default)]
pub struct Fleet {
    members: Vec<(u16, Child)>,
}

impl Fleet {
    /// Starts `autopilot` (`program`) once per instance with [`member_args`] of `args`.
    pub fn spawn(program: &Path, args: &[String], instances: impl Iterator<Item = u16>) -> anyhow::Result<Self> {
        let mut fleet = Self::default();
        for k in instances {
            let mut cmd = Command::new(program);
            cmd.args(member_args(args, k)).stdin(Stdio::null());
            crate::launcher::die_with_parent(&mut cmd);
            let child =
                cmd.spawn().map_err(|e| anyhow::anyhow!("starting vehicle {k} ({}): {e}", program.display()))?;
            fleet.members.push((k, child));
        }
        Ok(fleet)
    }

    /// Waits up to `timeout` for every member to exit by itself (`--max-time`); the instances
    /// that failed (an error exit, or still running at the deadline).
    pub fn wait(&mut self, timeout: Duration) -> Vec<u16> {
        let deadline = Instant::now() + timeout;
        let mut failed = Vec::new();
        for (k, child) in &mut self.members {
            let status = loop {
                match child.try_wait() {
                    Ok(Some(s)) => break Some(s),
                    Ok(None) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(20)),
                    _ => break None,
                }
            };
            if !status.is_some_and(|s| s.success()) {
                failed.push(*k);
            }
        }
        failed
    }
}

impl Drop for Fleet {
    fn drop(&mut self) {
        for (_, child) in &mut self.members {
            crate::launcher::stop_plant(child);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strings(a: &[&str]) -> Vec<String> {
        a.iter().map(ToString::to_string).collect()
    }

    #[test]
    fn system_ids_are_the_instance_plus_one_up_to_255() {
        assert_eq!(system_id_of(0), Some(1));
        assert_eq!(system_id_of(100), Some(101));
        assert_eq!(system_id_of(254), Some(255));
        assert_eq!(system_id_of(255), None);
        assert_eq!(system_id_of(u16::MAX), None);
    }

    #[test]
    fn a_fleet_is_its_instances_and_never_runs_past_system_id_255() {
        assert_eq!(instances(100, 4), Ok(100..104));
        assert_eq!(instances(0, 1), Ok(0..1));
        assert_eq!(instances(250, 5), Ok(250..255));
        assert!(instances(250, 6).is_err());
        assert!(instances(3, 0).is_err());
        assert!(instances(u16::MAX, 2).is_err());
    }

    #[test]
    fn gcs_addresses_are_checked() {
        assert_eq!(parse_gcs("127.0.0.1:14550"), Ok("127.0.0.1:14550".parse().unwrap()));
        assert_eq!(parse_gcs("localhost:14551").map(|a| a.port()), Ok(14551));
        for bad in [
            "127.0.0.1",
            "127.0.0.1:0",
            "0.0.0.0:14550",
            "224.0.0.1:14550",
            "1.2.3.4:99999",
            "1.2.3:14550",
            "[::1]:14550",
            "",
        ] {
            assert!(parse_gcs(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn member_files_carry_the_instance() {
        assert_eq!(member_path(Path::new("autopilot.params"), 3), PathBuf::from("autopilot-3.params"));
        assert_eq!(member_path(Path::new("/tmp/x/flight.csv"), 12), PathBuf::from("/tmp/x/flight-12.csv"));
        assert_eq!(member_path(Path::new("out/tlog"), 1), PathBuf::from("out/tlog-1"));
        assert_eq!(member_log_dir(Path::new("logs"), 7), PathBuf::from("logs/instance_7"));
    }

    #[test]
    fn a_member_gets_the_fleet_command_line_with_its_own_instance() {
        let args = strings(&[
            "sim",
            "--count",
            "4",
            "--instance",
            "100",
            "--speed",
            "2",
            "--sitl-arg",
            "--instance",
            "--count=3",
            "--instance=9",
            "--takeoff",
            "5",
        ]);
        let want = strings(&[
            "sim",
            "--speed",
            "2",
            "--sitl-arg",
            "--instance",
            "--takeoff",
            "5",
            "--instance",
            "102",
            MEMBER_FLAG,
        ]);
        assert_eq!(member_args(&args, 102), want);
        // A member's own command line gives the same for another member.
        assert_eq!(member_args(&member_args(&args, 101), 102), want);
    }
}
