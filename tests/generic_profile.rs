//! The autopilot flies the generic plant profile (`sitl --profile generic`: a 1.0 kg small
//! quad, thrust quadratic in the command, 250 Hz lockstep) with each of the shipped parameter
//! files `params/generic_{ecaa,new,pid}.params`: take-off to 5 m, hover, a 10 m goto with a
//! 90° yaw change, land and disarm, through the sensor estimator (the plant sends only
//! HIL_SENSOR and HIL_GPS, with a 10 ms reply window instead of strict lockstep). The plant's
//! home is Madrid, not PX4's default: HOME_POSITION must be the plant's first fix, and the goto
//! goes east, where a wrong home's latitude would scale the distance. Instances 120-123 (plant
//! ports 4680-4683); a ground station on a free UDP port (`--gcs`) listens.
//!
//! `GENERIC_SENSING=truth` flies the same on the simulator's truth instead ([`Sensing::Truth`]:
//! `--state-messages`, `EST_SOURCE 1`). A fourth flight keeps the estimator while the plant
//! also sends HIL_STATE_QUATERNION with FLU rates (a bug of some plants), which must not
//! matter.

mod common;

use common::*;
use hil::datagram::parse_datagram;
use mavlink::dialects::common::{MavMessage, MavModeFlag, HOME_POSITION_DATA};
use std::net::UdpSocket;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// Columns of the plant's truth log: t, x, y, z, vx, vy, vz, phi, theta, psi, p, q, r.
const T: usize = 0;
const X: usize = 1;
const Y: usize = 2;
const Z: usize = 3;
const VX: usize = 4;
const PSI: usize = 9;
/// Column of the total thrust in the autopilot's step log.
const THRUST: usize = 13;

/// Take-off altitude, m.
const ALTITUDE: f64 = 5.0;
/// Hover window [start, end), s: from 10 s after the take-off climb (1 m/s) ends.
const HOVER: (f64, f64) = (15.0, 25.0);
/// When the goto starts and where it goes (paper frame, NWU), and the yaw it asks, rad.
const GOTO_TIME: f64 = 25.0;
/// 6 m north and 8 m east (the paper frame's y is west): east distances scale with the
/// latitude of home, so a wrong home shows here.
const GOTO: [f64; 3] = [6.0, -8.0, ALTITUDE];
const GOTO_YAW: f64 = std::f64::consts::FRAC_PI_2;
/// When the landing starts, and the end of the flight, s.
const LAND_TIME: f64 = 45.0;
const END_TIME: f64 = 60.0;

/// Hover: largest distance from the hover point, m.
const HOVER_MAX: f64 = 0.05;
/// Goto: arrival radius at the landing time, m; settle radius for the settle time, m.
const ARRIVAL_RADIUS: f64 = 0.10;
/// Goto: largest yaw error at the landing time, rad (1°).
const YAW_TOLERANCE: f64 = 0.0175;
/// Landed: highest altitude at the end, m.
const GROUND: f64 = 0.05;

/// What the autopilot measures the state with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sensing {
    /// The plant also sends HIL_STATE_QUATERNION and ODOMETRY (`--state-messages`).
    Truth,
    /// Only HIL_SENSOR and HIL_GPS, the generic profile's own message set.
    Sensors,
    /// The sensors, plus HIL_STATE_QUATERNION with FLU rates (`--state-rates-flu`), ignored.
    SensorsWithFluState,
}

/// How these flights measure the state unless `GENERIC_SENSING` says otherwise.
const SENSING: Sensing = Sensing::Sensors;

/// The plant's home, far from PX4's default: the autopilot must take it from the first fix.
const HOME: (f64, f64, f64) = (40.4168, -3.7038, 667.0);

/// [`SENSING`], or `GENERIC_SENSING=truth|sensors`.
fn sensing() -> Sensing {
    match std::env::var("GENERIC_SENSING").as_deref() {
        Ok("sensors") => Sensing::Sensors,
        Ok("truth") => Sensing::Truth,
        _ => SENSING,
    }
}

/// Figures of one flight.
#[derive(Debug)]
struct Figures {
    hover_rms: f64,
    hover_max: f64,
    /// Largest excursion past the goto's target along x, m.
    overshoot: f64,
    /// From the goto's start to the last time the vehicle was outside the arrival radius, s.
    settle: f64,
    /// Distance from the target and yaw at the landing time.
    arrival: f64,
    yaw: f64,
    final_z: f64,
    final_speed: f64,
    /// Thrust of the last 2 s of the autopilot's log, largest.
    final_thrust: f64,
    /// HEARTBEATs seen: (any armed, the last one armed).
    armed_seen: bool,
    last_armed: Option<bool>,
}

fn plan() -> String {
    format!(
        "[[step]]\ntime = 0.0\naction = \"arm\"\n[[step]]\ntime = 0.0\naction = \"takeoff\"\naltitude = {ALTITUDE}\n\
         [[step]]\ntime = {GOTO_TIME}\naction = \"goto\"\nposition = {GOTO:?}\nyaw = {GOTO_YAW}\n\
         [[step]]\ntime = {LAND_TIME}\naction = \"land\"\n"
    )
}

/// What the ground station heard: the armed flag of every HEARTBEAT, the last HOME_POSITION
/// and every STATUSTEXT.
type Heard = (Vec<bool>, Option<HOME_POSITION_DATA>, Vec<String>);

/// Collects what arrives on `socket` until `stop`.
fn listen(socket: UdpSocket, stop: Arc<AtomicBool>) -> std::thread::JoinHandle<Heard> {
    socket.set_read_timeout(Some(Duration::from_millis(20))).unwrap();
    std::thread::spawn(move || {
        let (mut armed, mut home, mut texts) = (Vec::new(), None, Vec::new());
        let mut buf = [0u8; 65536];
        loop {
            match socket.recv_from(&mut buf) {
                Ok((n, _)) => {
                    for (_, m) in parse_datagram(&buf[..n]).frames {
                        match m {
                            MavMessage::HEARTBEAT(h) => {
                                armed.push(h.base_mode.contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED))
                            }
                            MavMessage::HOME_POSITION(h) => home = Some(h),
                            MavMessage::STATUSTEXT(t) => texts.push(t.text.to_str().unwrap_or_default().to_string()),
                            _ => {}
                        }
                    }
                }
                Err(_) if stop.load(Ordering::Relaxed) => return (armed, home, texts),
                Err(_) => {}
            }
        }
    })
}

/// Flies the plan with `params` against `sitl --profile generic` on `instance`.
fn fly(name: &str, params: &str, instance: u16, sensing: Sensing) -> Figures {
    let dir = scratch(name);
    let (plan_file, truth, steps) = (dir.join("plan.toml"), dir.join("truth.csv"), dir.join("steps.csv"));
    std::fs::write(&plan_file, plan()).unwrap();
    let home_file = dir.join("home.toml");
    std::fs::write(&home_file, format!("[home]\nlat = {}\nlon = {}\nalt = {}\n", HOME.0, HOME.1, HOME.2)).unwrap();
    let home_arg = format!("--sitl-arg=--scenario={}", home_file.display());
    let truth_params = dir.join("truth.params");
    std::fs::write(&truth_params, "1\t1\tEST_SOURCE\t1\t6\n").unwrap();
    let gcs = UdpSocket::bind("127.0.0.1:0").unwrap();
    let gcs_addr = gcs.local_addr().unwrap().to_string();
    let stop = Arc::new(AtomicBool::new(false));
    let listener = listen(gcs, Arc::clone(&stop));
    let params = repo().join("params").join(params);
    let (instance, end) = (instance.to_string(), END_TIME.to_string());
    let mut args = vec![
        "--instance",
        &instance,
        "--params",
        params.to_str().unwrap(),
        "--plan",
        plan_file.to_str().unwrap(),
        "--speed",
        "max",
        "--max-time",
        &end,
        "--plant-log",
        truth.to_str().unwrap(),
        "--log",
        steps.to_str().unwrap(),
        "--gcs",
        &gcs_addr,
        "--sitl-arg=--profile=generic",
        &home_arg,
    ];
    match sensing {
        Sensing::Truth => args.extend(["--sitl-arg=--state-messages", "--params", truth_params.to_str().unwrap()]),
        Sensing::Sensors => {}
        Sensing::SensorsWithFluState => args.extend(["--sitl-arg=--state-messages", "--sitl-arg=--state-rates-flu"]),
    }
    let (out, _) = run_sim_in(&dir, Duration::from_secs(180), &args);
    assert!(out.contains("generic small quad") && out.contains("rate 250 Hz"), "the generic plant at 250 Hz: {out}");
    std::thread::sleep(Duration::from_millis(100));
    stop.store(true, Ordering::Relaxed);
    let (heartbeats, home, _) = listener.join().unwrap();
    let home = home.expect("HOME_POSITION heard");
    let (lat, lon, alt) =
        (f64::from(home.latitude) * 1e-7, f64::from(home.longitude) * 1e-7, f64::from(home.altitude) * 1e-3);
    assert!(
        (lat - HOME.0).abs() < 1e-6 && (lon - HOME.1).abs() < 1e-6 && (alt - HOME.2).abs() < 0.05,
        "home is the plant's first fix: {lat}, {lon}, {alt}"
    );
    figures(&read_csv(&truth), &read_csv(&steps), &heartbeats)
}

fn distance(r: &[f64], p: [f64; 3]) -> f64 {
    ((r[X] - p[0]).powi(2) + (r[Y] - p[1]).powi(2) + (r[Z] - p[2]).powi(2)).sqrt()
}

/// How far past the goto's target `r` is, along the goto's direction, m.
fn past(r: &[f64]) -> f64 {
    let length = GOTO[0].hypot(GOTO[1]);
    ((r[X] - GOTO[0]) * GOTO[0] + (r[Y] - GOTO[1]) * GOTO[1]) / length
}

fn figures(rows: &[Vec<f64>], steps: &[Vec<f64>], heartbeats: &[bool]) -> Figures {
    assert!(rows.last().unwrap()[T] >= END_TIME - 0.01, "the flight ran {END_TIME} s");
    assert!(
        !steps.is_empty(),
        "the autopilot flew no step: it had no state (without the truth it needs its sensor estimator)"
    );
    let hover: Vec<f64> =
        rows.iter().filter(|r| (HOVER.0..HOVER.1).contains(&r[T])).map(|r| distance(r, [0.0, 0.0, ALTITUDE])).collect();
    let hover_rms = (hover.iter().map(|e| e * e).sum::<f64>() / hover.len() as f64).sqrt();
    let goto: Vec<&Vec<f64>> = rows.iter().filter(|r| (GOTO_TIME..LAND_TIME).contains(&r[T])).collect();
    let outside = goto.iter().rev().find(|r| distance(r, GOTO) >= ARRIVAL_RADIUS).map_or(GOTO_TIME, |r| r[T]);
    let at_land = goto.last().unwrap();
    let last = rows.last().unwrap();
    let t_end = steps.last().unwrap()[T];
    Figures {
        hover_rms,
        hover_max: hover.iter().copied().fold(0.0, f64::max),
        overshoot: goto.iter().map(|r| past(r)).fold(f64::MIN, f64::max),
        settle: outside - GOTO_TIME,
        arrival: distance(at_land, GOTO),
        yaw: at_land[PSI],
        final_z: last[Z],
        final_speed: (last[VX].powi(2) + last[VX + 1].powi(2) + last[VX + 2].powi(2)).sqrt(),
        final_thrust: steps.iter().filter(|r| r[T] >= t_end - 2.0).map(|r| r[THRUST].abs()).fold(0.0, f64::max),
        armed_seen: heartbeats.iter().any(|&a| a),
        last_armed: heartbeats.last().copied(),
    }
}

fn flies_the_generic_quad(law: &str, instance: u16) {
    flies_the_generic_quad_on(law, instance, sensing());
}

fn flies_the_generic_quad_on(law: &str, instance: u16, sensing: Sensing) {
    let params = format!("generic_{law}.params");
    let f = fly(&format!("generic-{law}-{instance}"), &params, instance, sensing);
    println!(
        "generic {law} ({:?}): hover rms {:.2} mm, max {:.2} mm; goto overshoot {:.1} mm, settle ({} m) {:.2} s, \
         arrival {:.1} mm, yaw {:.3} deg; end z {:.3} m, speed {:.3} m/s, thrust {}, heartbeats armed {} last {:?}",
        sensing,
        f.hover_rms * 1e3,
        f.hover_max * 1e3,
        f.overshoot * 1e3,
        ARRIVAL_RADIUS,
        f.settle,
        f.arrival * 1e3,
        f.yaw.to_degrees(),
        f.final_z,
        f.final_speed,
        f.final_thrust,
        f.armed_seen,
        f.last_armed
    );
    assert!(f.hover_max < HOVER_MAX, "{law}: hover error up to {} m", f.hover_max);
    assert!(f.overshoot < ARRIVAL_RADIUS, "{law}: goto overshoot {} m", f.overshoot);
    assert!(f.settle < settle_limit(sensing), "{law}: the goto settles within {ARRIVAL_RADIUS} m after {} s", f.settle);
    assert!(f.arrival < ARRIVAL_RADIUS, "{law}: {} m from the target at {LAND_TIME} s", f.arrival);
    assert!((f.yaw - GOTO_YAW).abs() < YAW_TOLERANCE, "{law}: yaw {} deg", f.yaw.to_degrees());
    assert!(f.final_z < GROUND && f.final_speed < 0.01, "{law}: on the ground at rest, z {}", f.final_z);
    assert_eq!(f.final_thrust, 0.0, "{law}: the motors are stopped");
    assert!(f.armed_seen && f.last_armed == Some(false), "{law}: armed, then disarmed ({:?})", f.last_armed);
}

/// s: a goto settles within [`ARRIVAL_RADIUS`] this soon (on the estimate the vehicle lags
/// its estimate's velocity error during the move, and the GPS corrections settle it).
fn settle_limit(sensing: Sensing) -> f64 {
    match sensing {
        Sensing::Truth => 12.0,
        Sensing::Sensors | Sensing::SensorsWithFluState => 16.0,
    }
}

#[test]
fn ecaa_flies_the_generic_quad() {
    flies_the_generic_quad("ecaa", 120);
}

#[test]
fn the_new_scheme_flies_the_generic_quad() {
    flies_the_generic_quad("new", 121);
}

#[test]
fn pid_flies_the_generic_quad() {
    flies_the_generic_quad("pid", 122);
}

#[test]
fn flu_rates_in_the_plants_state_message_do_not_matter_on_the_estimator() {
    flies_the_generic_quad_on("ecaa", 123, Sensing::SensorsWithFluState);
}

#[test]
fn the_parameter_files_model_the_generic_airframe() {
    use autopilot::params::{file, Param, ParamStore};
    let text = std::fs::read_to_string(repo().join("sitl/scenarios/generic.toml")).unwrap();
    let plant: toml::Table = toml::from_str(&text).unwrap();
    let key = |path: &[&str]| -> f64 {
        let (last, tables) = path.split_last().unwrap();
        let t = tables.iter().fold(&plant, |t, k| t[*k].as_table().unwrap());
        t[*last].as_float().or(t[*last].as_integer().map(|i| i as f64)).unwrap()
    };
    let inertia: Vec<f64> =
        plant["vehicle"]["inertia"].as_array().unwrap().iter().map(|v| v.as_float().unwrap()).collect();
    let model = [
        (Param::VEH_MASS, key(&["vehicle", "mass"])),
        (Param::VEH_DRAG, key(&["vehicle", "drag"])),
        (Param::AC_I_X, inertia[0]),
        (Param::AC_I_Y, inertia[1]),
        (Param::AC_I_Z, inertia[2]),
        (Param::MIX_ARM_LEN, key(&["actuator", "rotors", "arm_length"])),
        (Param::MIX_THR_MAX, key(&["actuator", "rotors", "max_thrust"])),
        (Param::MIX_YAW_KM, key(&["actuator", "rotors", "yaw_moment_ratio"])),
        (Param::THR_MDL_FAC, key(&["actuator", "rotors", "thrust_model_factor"])),
        (Param::RATE_LOOP_HZ, key(&["lockstep", "rate_hz"])),
        (Param::POS_LOOP_HZ, key(&["lockstep", "rate_hz"])),
        (Param::HIL_ACT_MODE, 0.0),
    ];
    for (law, rate_ctrl) in [("ecaa", 1.0), ("new", 2.0), ("pid", 0.0)] {
        let mut store = ParamStore::default();
        file::load(&mut store, &repo().join(format!("params/generic_{law}.params"))).unwrap();
        assert_eq!(store.get(Param::RATE_CTRL), rate_ctrl, "{law}");
        for (p, v) in model {
            // The store holds REAL32 values.
            assert_eq!(store.get(p), f64::from(v as f32), "{law}: {p:?}");
        }
    }
}

#[test]
fn a_plant_stepping_at_another_rate_is_flown_in_its_seconds_and_announced() {
    // The generic plant at its own 250 Hz, the autopilot configured for 1 kHz (RATE_LOOP_HZ and
    // POS_LOOP_HZ 1000): the loops take their sample times from the plant's stamps, so it
    // hovers as well as at 250 Hz, and a STATUSTEXT warns of the mismatch.
    let dir = scratch("generic-rate");
    let (truth, rates) = (dir.join("truth.csv"), dir.join("rates.params"));
    std::fs::write(&rates, "1\t1\tRATE_LOOP_HZ\t1000\t6\n1\t1\tPOS_LOOP_HZ\t1000\t6\n").unwrap();
    let gcs = UdpSocket::bind("127.0.0.1:0").unwrap();
    let gcs_addr = gcs.local_addr().unwrap().to_string();
    let stop = Arc::new(AtomicBool::new(false));
    let listener = listen(gcs, Arc::clone(&stop));
    let plant_args = ["--profile", "generic", "--instance", "124", "--speed", "max", "--max-time", "25", "--log"];
    let plant = spawn(&sitl_bin(), &[&plant_args[..], &[truth.to_str().unwrap()]].concat());
    let params = repo().join("params/generic_ecaa.params");
    let ap_args = ["run", "--instance", "124", "--sim", "127.0.0.1:4684", "--takeoff", "5", "--gcs", &gcs_addr];
    let ap = spawn(
        &autopilot_bin(),
        &[&ap_args[..], &["--params", params.to_str().unwrap(), "--params", rates.to_str().unwrap()]].concat(),
    );
    let out = plant.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    std::thread::sleep(Duration::from_millis(200));
    terminate(&ap);
    ap.wait_with_output().unwrap();
    stop.store(true, Ordering::Relaxed);
    let (_, _, texts) = listener.join().unwrap();
    assert!(
        texts.iter().any(|t| t.contains("Plant steps at 250 Hz") && t.contains("RATE_LOOP_HZ is 1000")),
        "a warning names both rates: {texts:?}"
    );
    let rows = read_csv(&truth);
    let hover: Vec<f64> = rows.iter().filter(|r| r[T] >= 15.0).map(|r| distance(r, [0.0, 0.0, ALTITUDE])).collect();
    let worst = hover.iter().copied().fold(0.0, f64::max);
    println!("generic plant at 250 Hz under RATE_LOOP_HZ 1000: hover error max {:.1} mm", worst * 1e3);
    assert!(!hover.is_empty() && worst < HOVER_MAX, "hover error {worst} m");
}
