//! The `sitl` binary: port 0 printed on stdout, --max-time, --log determinism across --speed,
//! SIGTERM, and CLI errors.

mod common;

use common::FakeAutopilot;
use std::io::{BufRead, BufReader, Read};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

fn spawn(args: &[&str]) -> (Child, SocketAddr) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_sitl"))
        .args(["--bind", "127.0.0.1:0"])
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
    let addr = line
        .strip_prefix("sitl: listening on ")
        .and_then(|rest| rest.split_whitespace().next())
        .unwrap_or_else(|| panic!("unexpected first line {line:?}"))
        .parse()
        .unwrap();
    (child, addr)
}

fn stderr_of(child: &mut Child) -> String {
    let mut s = String::new();
    child.stderr.take().unwrap().read_to_string(&mut s).unwrap();
    s
}

fn temp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("sitl-test-{}-{name}", std::process::id()))
}

/// Answers every step up to `last_usec` with a slowly varying motor command; then checks that
/// nothing more comes.
fn drive_to_the_end(ap: &mut FakeAutopilot, last_usec: u64) -> u64 {
    let mut steps = 0;
    loop {
        let step = ap.recv_step();
        let k = step.time_usec() / 1000;
        let c = 0.55 + 0.1 * ((k % 50) as f32 / 50.0);
        ap.answer_motors(step.time_usec(), [c, c, c * 1.01, c], false);
        steps += 1;
        if step.time_usec() >= last_usec {
            break;
        }
    }
    ap.set_timeout(Duration::from_millis(200));
    assert!(ap.try_recv_step().is_none(), "the plant went past --max-time");
    steps
}

fn run_logged(speed: &str, log: &Path) -> (String, u64) {
    let (mut child, addr) = spawn(&["--speed", speed, "--max-time", "0.2", "--log", log.to_str().unwrap()]);
    let mut ap = FakeAutopilot::new(addr);
    ap.heartbeat(false);
    let answered = drive_to_the_end(&mut ap, 199_000);
    assert!(child.wait().unwrap().success());
    (stderr_of(&mut child), answered)
}

#[test]
fn the_log_is_byte_identical_whatever_the_speed_and_max_time_stops_the_run() {
    let (a, b) = (temp("fast.csv"), temp("paced.csv"));
    let (err_a, answered_a) = run_logged("max", &a);
    let (err_b, answered_b) = run_logged("5", &b);
    assert_eq!((answered_a, answered_b), (200, 200));
    for err in [&err_a, &err_b] {
        assert!(err.contains("steps=200 "), "{err}");
    }
    let (ta, tb) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    std::fs::remove_file(&a).unwrap();
    std::fs::remove_file(&b).unwrap();
    assert_eq!(ta, tb);
    let text = String::from_utf8(ta).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "t,x,y,z,vx,vy,vz,phi,theta,psi,p,q,r");
    assert_eq!(lines.len(), 1 + 201);
    assert!(lines[1].starts_with("0,0,0,0,"));
    assert!(lines[201].starts_with("0.2,"), "{}", lines[201]);
    // The commands above weight: the vehicle has left the ground.
    let z: f64 = lines[201].split(',').nth(3).unwrap().parse().unwrap();
    assert!(z > 0.0);
}

#[test]
fn sigterm_stops_cleanly_flushes_the_log_and_prints_the_counters() {
    let log = temp("term.csv");
    let (mut child, addr) = spawn(&["--speed", "max", "--log", log.to_str().unwrap()]);
    let mut ap = FakeAutopilot::new(addr);
    ap.heartbeat(false);
    for _ in 0..10 {
        let s = ap.recv_step();
        ap.answer_motors(s.time_usec(), [0.0; 4], false);
    }
    ap.recv_step();
    let status = Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap();
    assert!(status.success());
    assert!(child.wait().unwrap().success());
    let err = stderr_of(&mut child);
    assert!(err.contains("steps=10 resends=0 stale=0 garbage=0 other=1"), "{err}");
    let text = std::fs::read_to_string(&log).unwrap();
    std::fs::remove_file(&log).unwrap();
    assert_eq!(text.lines().count(), 1 + 11);
}

#[test]
fn a_rate_that_is_not_whole_microseconds_is_a_clear_error() {
    let out = Command::new(env!("CARGO_BIN_EXE_sitl")).args(["--rate", "3", "--bind", "127.0.0.1:0"]).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--rate 3"), "{err}");
    let out = Command::new(env!("CARGO_BIN_EXE_sitl")).args(["--speed", "0"]).output().unwrap();
    assert!(!out.status.success());
}

#[test]
fn a_bad_scenario_names_the_field() {
    let path = temp("bad.toml");
    std::fs::write(&path, "[[faults]]\nkind = \"motor\"\ntime = 1.0\nmotor = 9\nefficiency = 0.5\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_sitl"))
        .args(["--scenario", path.to_str().unwrap(), "--bind", "127.0.0.1:0"])
        .output()
        .unwrap();
    std::fs::remove_file(&path).unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("faults[0].motor"));
}

#[test]
fn battery_flags_are_range_checked_and_shown_at_start() {
    for (flag, value, field) in [
        ("--battery-start", "1.5", "start_charge"),
        ("--battery-start", "nan", "start_charge"),
        ("--battery-capacity", "0", "capacity_mah"),
        ("--battery-cells", "15", "cells"),
    ] {
        let out =
            Command::new(env!("CARGO_BIN_EXE_sitl")).args([flag, value, "--bind", "127.0.0.1:0"]).output().unwrap();
        assert!(!out.status.success(), "{flag} {value}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(field), "{flag} {value}: {err}");
    }
    let mut child = Command::new(env!("CARGO_BIN_EXE_sitl"))
        .args(["--bind", "127.0.0.1:0", "--battery-capacity", "2200", "--battery-cells", "3", "--battery-start", "0.2"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(line.contains("battery 2200 mAh 3S at 20.0 %"), "{line}");
}

/// The first `n` steps of a plant started with `args`, answered with idle motors.
fn first_steps(args: &[&str], n: usize) -> Vec<common::Step> {
    let (mut child, addr) = spawn(args);
    let mut ap = FakeAutopilot::new(addr);
    ap.heartbeat(false);
    let steps = (0..n)
        .map(|_| {
            let step = ap.recv_step();
            ap.answer_motors(step.time_usec(), [0.0; 4], false);
            step
        })
        .collect();
    child.kill().unwrap();
    child.wait().unwrap();
    steps
}

#[test]
fn the_generic_profile_steps_at_250_hz_with_only_sensor_and_gps_unless_told() {
    let plain = first_steps(&["--profile", "generic"], 3);
    assert_eq!(plain.iter().map(|s| s.time_usec()).collect::<Vec<_>>(), vec![0, 4000, 8000]);
    assert!(plain[0].gps.is_some() && plain[0].battery.is_some());
    assert!(plain.iter().all(|s| s.state.is_none() && s.odometry.is_none()), "no truth messages");
    let told = first_steps(&["--profile", "generic", "--state-messages", "--rate", "500"], 2);
    assert_eq!(told[1].time_usec(), 2000, "--rate overrides the profile");
    assert!(told.iter().all(|s| s.state.is_some() && s.odometry.is_some()));
    let paper = first_steps(&[], 2);
    assert_eq!(paper[1].time_usec(), 1000);
    assert!(paper.iter().all(|s| s.state.is_some() && s.odometry.is_some()), "the paper profile sends the truth");
}
