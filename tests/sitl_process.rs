//! The two processes in MAVLink lockstep: autopilot (`autopilot sim`/`run`) + plant (`sitl`).
//! Every test uses its own `--instance` so that they can run in parallel.

mod common;

use common::*;
use std::time::{Duration, Instant};

/// Columns of the plant's truth log: t, x, y, z, vx, vy, vz, phi, theta, psi, p, q, r.
const T: usize = 0;
const X: usize = 1;
const Z: usize = 3;

#[test]
fn hover_holds_position_within_2_cm() {
    // The controllers' precision on exact state: the ground truth (the sensor estimate's own
    // hover figures are in tests/estimator_flight.rs).
    let dir = scratch("hover");
    let log = dir.join("truth.csv");
    let params = ground_truth_params(&dir);
    run_sim_in(
        &dir,
        Duration::from_secs(120),
        &[
            "--instance",
            "1",
            "--params",
            &params,
            "--takeoff",
            "5",
            "--speed",
            "max",
            "--max-time",
            "30",
            "--plant-log",
            log.to_str().unwrap(),
        ],
    );
    let rows = read_csv(&log);
    assert!(rows.last().unwrap()[T] >= 29.99, "the flight ran 30 s");
    let mut worst: f64 = 0.0;
    for r in rows.iter().filter(|r| r[T] >= 15.0) {
        let e = ((r[X] - 0.0).powi(2) + r[X + 1].powi(2) + (r[Z] - 5.0).powi(2)).sqrt();
        worst = worst.max(e);
    }
    println!("hover: worst position error after settling {worst:.4} m");
    assert!(worst < 0.02, "hover error {worst} m");
}

#[test]
fn a_5_m_position_step_settles_without_more_than_10_percent_overshoot() {
    let dir = scratch("step");
    let plan = dir.join("plan.toml");
    std::fs::write(
        &plan,
        "[[step]]\ntime = 0.0\naction = \"arm\"\n[[step]]\ntime = 0.0\naction = \"takeoff\"\naltitude = 5.0\n\
         [[step]]\ntime = 12.0\naction = \"goto\"\nposition = [5.0, 0.0, 5.0]\n",
    )
    .unwrap();
    let log = dir.join("truth.csv");
    run_sim_in(
        &dir,
        Duration::from_secs(120),
        &[
            "--instance",
            "2",
            "--plan",
            plan.to_str().unwrap(),
            "--speed",
            "max",
            "--max-time",
            "35",
            "--plant-log",
            log.to_str().unwrap(),
        ],
    );
    let rows = read_csv(&log);
    let after: Vec<_> = rows.iter().filter(|r| r[T] >= 12.0).collect();
    let peak = after.iter().map(|r| r[X]).fold(f64::MIN, f64::max);
    let overshoot = (peak - 5.0) / 5.0;
    let settled = after.iter().filter(|r| r[T] >= 27.0).all(|r| (r[X] - 5.0).abs() < 0.1 && (r[Z] - 5.0).abs() < 0.1);
    let t90 = after.iter().find(|r| r[X] >= 4.5).map(|r| r[T] - 12.0);
    println!("step: overshoot {:.2} %, 90 % rise time {t90:?} s", overshoot * 100.0);
    assert!(overshoot <= 0.10, "overshoot {:.1} %", overshoot * 100.0);
    assert!(t90.is_some_and(|t| t < 10.0), "reaches 90 % within 10 s: {t90:?}");
    assert!(settled, "settled within 10 cm after 15 s");
}

#[test]
fn the_same_seed_gives_bit_identical_plant_logs_at_speed_1_and_max() {
    let dir = scratch("determinism");
    let (a, b) = (dir.join("speed1.csv"), dir.join("max.csv"));
    for (speed, log) in [("1", &a), ("max", &b)] {
        let args =
            ["--instance", "3", "--takeoff", "1", "--seed", "7", "--speed", speed, "--max-time", "5", "--plant-log"];
        let mut args = args.to_vec();
        args.push(log.to_str().unwrap());
        run_sim_in(&dir, Duration::from_secs(120), &args);
    }
    let (ta, tb) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert!(ta.len() > 1000 && ta == tb, "the two truth logs differ");
    // And the vehicle did fly (on the sensor estimate, the default): it is about 1 m up at the
    // end, 5 s after the take-off began.
    let z = read_csv(&a).last().unwrap()[Z];
    assert!((z - 1.0).abs() < 0.1, "z = {z}");
}

#[test]
fn the_autopilot_survives_the_plant_dying_and_resumes_when_it_restarts() {
    let dir = scratch("restart");
    let instance = "4";
    // A ground station on the API port of instance 4 (127.0.0.1:14544).
    let gcs = std::net::UdpSocket::bind("127.0.0.1:14544").expect("GCS port free");
    gcs.set_read_timeout(Some(Duration::from_millis(200))).unwrap();
    let mut ap = spawn(&autopilot_bin(), &["run", "--instance", instance, "--takeoff", "5"]);
    let first = dir.join("first.csv");
    let mut plant = spawn(&sitl_bin(), &["--instance", instance, "--speed", "4", "--log", first.to_str().unwrap()]);
    // The plant's log is buffered; let the flight go on, then kill the plant without warning.
    std::thread::sleep(Duration::from_secs(3));
    plant.kill().unwrap();
    plant.wait().unwrap();
    // The ground station hears about it.
    let start = Instant::now();
    let mut heard = false;
    let mut buf = [0u8; 512];
    while start.elapsed() < Duration::from_secs(5) && !heard {
        if let Ok(n) = gcs.recv(&mut buf) {
            heard = buf[..n].windows(b"Simulator link lost".len()).any(|w| w == b"Simulator link lost");
        }
    }
    assert!(heard, "STATUSTEXT 'Simulator link lost' reached the GCS");
    assert!(ap.try_wait().unwrap().is_none(), "the autopilot keeps running");
    // Restart the plant: it starts over on the ground; the autopilot flies back to its hold point.
    let second = dir.join("second.csv");
    let mut plant = spawn(
        &sitl_bin(),
        &["--instance", instance, "--speed", "max", "--max-time", "20", "--log", second.to_str().unwrap()],
    );
    assert!(plant.wait().unwrap().success());
    terminate(&ap);
    let out = ap.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "autopilot exit: {stderr}");
    assert!(stderr.contains("lost link to the simulator"), "{stderr}");
    assert!(stderr.contains("simulator restarted") || stderr.contains("regained"), "{stderr}");
    let rows = read_csv(&second);
    let last = rows.last().unwrap();
    assert!((last[Z] - 5.0).abs() < 0.05 && last[X].abs() < 0.05, "resumed hold at 5 m: {last:?}");
}
