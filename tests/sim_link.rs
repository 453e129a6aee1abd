//! The HIL link's carriers and plants that do not wait: the real processes over TCP
//! (`sitl --tcp`, `autopilot run --sim tcp://...`) and a fake plant that moves on without the
//! autopilot's answers. Instances 115-117 and 119 (the reply window, 118, has its own binary).

mod common;

use common::*;
use hil::datagram::{append, for_each_frame};
use mavlink::dialects::common::{MavMessage, HIL_SENSOR_DATA};
use mavlink::MavHeader;
use std::io::Read;
use std::net::{TcpStream, UdpSocket};
use std::time::{Duration, Instant};

/// True when the truth log at `path` has a complete row past sim time `t`.
fn logged_past(path: &std::path::Path, t: f64) -> bool {
    path.exists() && read_csv_complete_lines(path).last().is_some_and(|row| row[T] > t)
}

#[test]
fn a_hover_over_tcp_holds_position_within_2_cm() {
    let dir = scratch("tcp-hover");
    let log = dir.join("truth.csv");
    let truth = ground_truth_params(&dir);
    let (out, err) = run_sim_in(
        &dir,
        Duration::from_secs(120),
        &[
            "--params",
            &truth,
            "--instance",
            "115",
            "--hil-transport",
            "tcp",
            "--takeoff",
            "5",
            "--speed",
            "max",
            "--max-time",
            "25",
            "--plant-log",
            log.to_str().unwrap(),
        ],
    );
    assert!(out.contains("listening on tcp://127.0.0.1:4675"), "{out}");
    let rows = read_csv(&log);
    assert!(rows.last().unwrap()[T] >= 24.99, "the flight ran 25 s");
    let worst = worst_hover_error(&rows, 15.0, 5.0);
    println!("hover over TCP: worst position error after settling {worst:.4} m");
    assert!(worst < 0.02, "hover error {worst} m");
    assert_eq!(counter(&err, "resends="), 0, "{err}");
    assert_eq!(counter(&err, "garbage="), 0, "{err}");
}

#[test]
fn over_tcp_the_autopilot_waits_for_the_plant_and_survives_its_restart() {
    let dir = scratch("tcp-restart");
    let sim = "tcp://127.0.0.1:4676";
    // The autopilot first: it keeps trying until the plant listens.
    let mut ap = spawn(&autopilot_bin(), &["run", "--instance", "116", "--sim", sim, "--takeoff", "5"]);
    std::thread::sleep(Duration::from_millis(700));
    let first = dir.join("first.csv");
    let tcp = ["--instance", "116", "--tcp"];
    let mut plant = spawn(&sitl_bin(), &[&tcp[..], &["--speed", "4", "--log", first.to_str().unwrap()]].concat());
    // Killed once it has flown 5 s (about 1.3 s of wall time; a loaded machine takes longer).
    let deadline = Instant::now() + Duration::from_secs(60);
    while Instant::now() < deadline && !logged_past(&first, 5.0) {
        std::thread::sleep(Duration::from_millis(100));
    }
    plant.kill().unwrap();
    plant.wait().unwrap();
    std::thread::sleep(Duration::from_millis(300));
    assert!(ap.try_wait().unwrap().is_none(), "the autopilot keeps running");
    // A restarted plant is a new connection, and a new session at t = 0.
    let second = dir.join("second.csv");
    let args = [&tcp[..], &["--speed", "max", "--max-time", "20", "--log", second.to_str().unwrap()]].concat();
    let plant = spawn(&sitl_bin(), &args);
    let out = plant.wait_with_output().unwrap();
    assert!(out.status.success());
    terminate(&ap);
    let ap_out = ap.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&ap_out.stderr);
    assert!(ap_out.status.success(), "autopilot exit: {stderr}");
    assert!(stderr.contains("simulator restarted"), "{stderr}");
    assert!(stderr.contains("simulator resets 1"), "{stderr}");
    // The first plant was killed: its log may end in a torn line.
    let first_rows = read_csv_complete_lines(&first);
    assert!(first_rows.last().unwrap()[T] > 5.0, "the first plant flew: {:?}", first_rows.last());
    let rows = read_csv(&second);
    let last = rows.last().unwrap();
    assert!((last[Z] - 5.0).abs() < 0.05 && last[X].abs() < 0.05, "resumed hold at 5 m: {last:?}");
}

#[test]
fn a_second_tcp_connection_is_refused_while_the_first_is_alive() {
    let plant = spawn(&sitl_bin(), &["--instance", "117", "--tcp", "--speed", "1", "--max-time", "4"]);
    let mut ap = spawn(&autopilot_bin(), &["run", "--instance", "117", "--sim", "tcp://127.0.0.1:4677"]);
    std::thread::sleep(Duration::from_millis(1500));
    // An intruder connects: the plant closes the connection without a byte.
    let mut intruder = TcpStream::connect("127.0.0.1:4677").expect("the plant listens");
    intruder.set_read_timeout(Some(Duration::from_secs(3))).unwrap();
    let mut buf = [0u8; 64];
    let n = intruder.read(&mut buf).unwrap_or(0);
    assert_eq!(n, 0, "the intruder got bytes");
    let out = plant.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert_eq!(counter(&err, "refused="), 1, "{err}");
    assert_eq!(counter(&err, "takeovers="), 0, "{err}");
    assert!(counter(&err, "steps=") >= 3900, "the flight went on at speed 1: {err}");
    terminate(&ap);
    assert!(ap.wait().unwrap().success());
}

/// A step of the fake plant: HIL_SENSOR (id 0) alone, at `time_usec`.
fn step(time_usec: u64) -> Vec<u8> {
    let mut bytes = Vec::new();
    let h = MavHeader { system_id: 1, component_id: hil::ports::SIM_COMPONENT_ID, sequence: 0 };
    append(&mut bytes, h, &MavMessage::HIL_SENSOR(HIL_SENSOR_DATA { time_usec, ..Default::default() }));
    bytes
}

/// Waits up to 1 s for the autopilot's answer to `time_usec`.
fn await_answer(plant: &UdpSocket, time_usec: u64) -> bool {
    let start = Instant::now();
    let mut buf = [0u8; 2048];
    while start.elapsed() < Duration::from_secs(1) {
        let Ok(n) = plant.recv(&mut buf) else { continue };
        let mut answered = false;
        for_each_frame(
            &buf[..n],
            |_, m| answered |= matches!(m, MavMessage::HIL_ACTUATOR_CONTROLS(c) if c.time_usec == time_usec),
            |_| {},
        );
        if answered {
            return true;
        }
    }
    false
}

#[test]
fn steps_the_plant_moves_past_are_counted_late_and_reported_once_per_10_s() {
    let plant = UdpSocket::bind("127.0.0.1:4679").expect("plant port free");
    plant.set_read_timeout(Some(Duration::from_millis(50))).unwrap();
    let gcs = UdpSocket::bind("127.0.0.1:14659").expect("GCS port free");
    gcs.set_read_timeout(Some(Duration::from_millis(20))).unwrap();
    // The ground station reads all along, so that telemetry never fills its socket.
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let listening = std::sync::Arc::clone(&stop);
    let listener = std::thread::spawn(move || {
        let mut texts = Vec::new();
        let mut buf = [0u8; 2048];
        while !listening.load(std::sync::atomic::Ordering::Relaxed) {
            if let Ok(n) = gcs.recv(&mut buf) {
                let statustext = |_, m| {
                    if let MavMessage::STATUSTEXT(s) = m {
                        texts.push(String::from_utf8_lossy(&s.text[..]).trim_end_matches('\0').to_string());
                    }
                };
                for_each_frame(&buf[..n], statustext, |_| {});
            }
        }
        texts
    });
    // Instances past 9 share the API port: the ground station listens where `--gcs` says.
    let ap = spawn(&autopilot_bin(), &["run", "--instance", "119", "--gcs", "127.0.0.1:14659"]);
    // The autopilot speaks first.
    let mut buf = [0u8; 2048];
    let start = Instant::now();
    let autopilot = loop {
        assert!(start.elapsed() < Duration::from_secs(10), "no HEARTBEAT from the autopilot");
        if let Ok((_, from)) = plant.recv_from(&mut buf) {
            break from;
        }
    };
    plant.connect(autopilot).unwrap();
    // 2 s of 1 kHz steps; every 100 steps the plant moves on past two steps without their
    // answers, and 50 steps later sends two steps at once (the autopilot may run only the
    // newer one).
    let (mut t, mut jumps) = (0u64, 0u64);
    for k in 0..2000u64 {
        if k % 100 == 50 {
            t += 2000;
            jumps += 1;
        }
        if k % 100 == 0 && k > 0 {
            plant.send(&step(t)).unwrap();
            t += 1000;
        }
        plant.send(&step(t)).unwrap();
        assert!(await_answer(&plant, t), "no answer to step {t}");
        t += 1000;
    }
    std::thread::sleep(Duration::from_millis(300));
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let statustexts = listener.join().unwrap();
    terminate(&ap);
    let out = ap.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let (late, skipped) = (counter(&err, "late steps "), counter(&err, "skipped steps "));
    println!("fake plant: {jumps} jumps of two steps; late {late}, skipped {skipped}; {statustexts:?}");
    // Each jump is two late steps; a pair run as one is one more (the older never answered).
    assert_eq!(late, 2 * jumps + skipped, "{err}");
    assert!(skipped <= 19, "{err}");
    let warnings: Vec<_> = statustexts.iter().filter(|s| s.contains("missed our answer")).collect();
    assert_eq!(warnings.len(), 1, "one warning in 2 s of simulated time: {statustexts:?} {err}");
    assert!(warnings[0].contains("2 steps"), "{warnings:?}");
}
