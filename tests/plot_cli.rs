//! `autopilot plot`: on a ULog file built here (the topics of the ULog contract), on the CSV of
//! a short real flight, and on bad files.

mod common;

use common::*;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

/// ULog magic and version.
const MAGIC: [u8; 8] = [b'U', b'L', b'o', b'g', 0x01, 0x12, 0x35, 1];

/// A test-only ULog writer: header, formats, subscriptions, records, logged strings.
struct ULogBytes {
    bytes: Vec<u8>,
    formats: Vec<(String, u16)>,
}

impl ULogBytes {
    fn new() -> Self {
        let mut bytes = MAGIC.to_vec();
        bytes.extend_from_slice(&0u64.to_le_bytes());
        Self { bytes, formats: Vec::new() }
    }

    fn msg(&mut self, msg_type: u8, body: &[u8]) {
        self.bytes.extend_from_slice(&u16::try_from(body.len()).unwrap().to_le_bytes());
        self.bytes.push(msg_type);
        self.bytes.extend_from_slice(body);
    }

    /// `F` and `A` for topic `name` with `fields` ("type name"), as msg_id = its index.
    fn topic(&mut self, name: &str, fields: &[&str]) {
        self.msg(b'F', format!("{name}:{};", fields.join(";")).as_bytes());
        let msg_id = u16::try_from(self.formats.len()).unwrap();
        self.formats.push((name.to_string(), msg_id));
        let mut add = vec![0u8];
        add.extend_from_slice(&msg_id.to_le_bytes());
        add.extend_from_slice(name.as_bytes());
        self.msg(b'A', &add);
    }

    fn data(&mut self, name: &str, record: Rec) {
        let id = self.formats.iter().find(|f| f.0 == name).unwrap().1;
        let mut body = id.to_le_bytes().to_vec();
        body.extend(record.0);
        self.msg(b'D', &body);
    }

    fn log(&mut self, level: u8, t: u64, text: &str) {
        let mut body = vec![b'0' + level];
        body.extend_from_slice(&t.to_le_bytes());
        body.extend_from_slice(text.as_bytes());
        self.msg(b'L', &body);
    }
}

/// A record's bytes.
struct Rec(Vec<u8>);

impl Rec {
    fn at(t: u64) -> Self {
        Rec(t.to_le_bytes().to_vec())
    }
    fn f(mut self, values: &[f64]) -> Self {
        for v in values {
            self.0.extend_from_slice(&(*v as f32).to_le_bytes());
        }
        self
    }
    fn u64(mut self, v: u64) -> Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    fn u8(mut self, v: u8) -> Self {
        self.0.push(v);
        self
    }
}

/// RateKind indices of `adaptive_rate_control.rate_law`.
const ECAA: u8 = 1;
const ASMC: u8 = 3;

/// Ten seconds of a made-up flight at 50 Hz: ECAA until 6 s, then the ASMC; a fault at 4 s.
fn flight_ulog() -> Vec<u8> {
    let mut w = ULogBytes::new();
    let topics: [(&str, &[&str]); 11] = [
        ("vehicle_attitude", &["uint64_t timestamp", "uint64_t timestamp_sample", "float[4] q"]),
        (
            "vehicle_attitude_setpoint",
            &[
                "uint64_t timestamp",
                "float roll_body",
                "float pitch_body",
                "float yaw_body",
                "float[4] q_d",
                "float[3] thrust_body",
            ],
        ),
        ("vehicle_angular_velocity", &["uint64_t timestamp", "uint64_t timestamp_sample", "float[3] xyz"]),
        (
            "vehicle_rates_setpoint",
            &["uint64_t timestamp", "float roll", "float pitch", "float yaw", "float[3] thrust_body"],
        ),
        ("vehicle_local_position", &["uint64_t timestamp", "float x", "float y", "float z"]),
        ("vehicle_local_position_setpoint", &["uint64_t timestamp", "float x", "float y", "float z"]),
        ("vehicle_torque_setpoint", &["uint64_t timestamp", "float[3] xyz"]),
        ("actuator_motors", &["uint64_t timestamp", "float[4] control"]),
        ("vehicle_status", &["uint64_t timestamp", "uint8_t nav_state", "uint8_t arming_state", "bool failsafe"]),
        (
            "adaptive_rate_control",
            &[
                "uint64_t timestamp",
                "uint8_t rate_law",
                "uint8_t guard_tripped",
                "float[3] nu2_error",
                "float[3] theta1",
                "float[3] theta2",
                "float[3] theta3",
                "float[3] k_hat",
                "uint8_t[2] _padding0",
            ],
        ),
        ("sim_truth", &["uint64_t timestamp", "float[3] inertia", "float[3] disturbance"]),
    ];
    for (name, fields) in topics {
        w.topic(name, fields);
    }
    w.log(6, 0, "Armed by GCS");
    for k in 0..500u64 {
        let t = k * 20_000;
        let s = t as f64 * 1e-6;
        let roll = 0.2 * (0.8 * s).sin();
        let (sin, cos) = ((roll / 2.0).sin(), (roll / 2.0).cos());
        w.data("vehicle_attitude", Rec::at(t).u64(t).f(&[cos, sin, 0.0, 0.0]));
        w.data(
            "vehicle_attitude_setpoint",
            Rec::at(t).f(&[0.2 * (0.8 * s - 0.1).sin(), 0.05, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, -0.5]),
        );
        w.data("vehicle_angular_velocity", Rec::at(t).u64(t).f(&[0.16 * (0.8 * s).cos(), 0.01, 0.0]));
        w.data("vehicle_rates_setpoint", Rec::at(t).f(&[0.16 * (0.8 * s - 0.1).cos(), 0.0, 0.0, 0.0, 0.0, -0.5]));
        w.data("vehicle_local_position", Rec::at(t).f(&[s.sin() * 3.0, (1.0 - s.cos()) * 3.0, -2.0]));
        w.data(
            "vehicle_local_position_setpoint",
            Rec::at(t).f(&[(s - 0.2).sin() * 3.0, (1.0 - (s - 0.2).cos()) * 3.0, -2.0]),
        );
        w.data("vehicle_torque_setpoint", Rec::at(t).f(&[0.02 * (3.0 * s).sin(), -0.01, 0.001 * s]));
        let fault = if s >= 4.0 { 0.5 } else { 1.0 };
        w.data("actuator_motors", Rec::at(t).f(&[0.5 * fault, 0.52, 0.48, 0.5]));
        let nav = if s < 2.0 { 17 } else { 2 };
        w.data("vehicle_status", Rec::at(t).u8(nav).u8(2).u8(u8::from(s >= 8.0)));
        let law = if s < 6.0 { ECAA } else { ASMC };
        let decay = 1.0 - (-s).exp();
        let rec = Rec::at(t)
            .u8(law)
            .u8(0)
            .f(&[0.01 * (5.0 * s).sin(), 0.0, -0.002])
            .f(&[0.5 * decay, -0.5 * decay, 0.1 * decay])
            .f(&[0.1 * (0.5 * s).sin() * decay, 0.4 * (0.5 * s).cos() * decay, 0.0])
            .f(&[0.0082 + 0.002 * (-s).exp(), 0.0082, 0.0149])
            .f(&[0.3 * decay, 0.3, 0.1]);
        w.data("adaptive_rate_control", Rec(rec.0.into_iter().chain([0, 0]).collect()));
        w.data("sim_truth", Rec::at(t).f(&[0.0082, 0.0082, 0.0149, 0.1 * (0.5 * s).sin(), 0.4 * (0.5 * s).cos(), 0.0]));
        if k == 200 {
            w.log(4, t, "Fault injected: motor 1 at 50 %");
        }
        if k == 400 {
            w.log(3, t, "Failsafe: battery low, returning");
        }
    }
    // A crash: the file ends inside a message.
    let mut bytes = w.bytes;
    bytes.extend_from_slice(&[40, 0, b'D', 0, 0]);
    bytes
}

fn plot(file: &Path, out: &Path) -> std::process::Output {
    Command::new(autopilot_bin()).arg("plot").arg(file).arg("--out").arg(out).output().expect("autopilot plot runs")
}

/// Checks that each figure of `names` was written, as a non-trivial PNG and an SVG with `texts`.
fn check_figures(out: &Path, prefix: &str, names: &[(&str, &[&str])]) {
    for (name, texts) in names {
        let png: PathBuf = out.join(format!("{prefix}_{name}.png"));
        let len = std::fs::metadata(&png).unwrap_or_else(|e| panic!("{}: {e}", png.display())).len();
        assert!(len > 20_000, "{} is only {len} bytes", png.display());
        let svg = std::fs::read_to_string(out.join(format!("{prefix}_{name}.svg"))).unwrap();
        for text in *texts {
            assert!(svg.contains(text), "{prefix}_{name}.svg lacks '{text}'");
        }
    }
}

#[test]
fn plot_draws_every_figure_of_a_ulog_with_its_events() {
    let dir = scratch("plot-ulog");
    let file = dir.join("flight.ulg");
    std::fs::write(&file, flight_ulog()).unwrap();
    let out = dir.join("plots");
    let run = plot(&file, &out);
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "plot failed: {}{stdout}", String::from_utf8_lossy(&run.stderr));
    let events: &[&str] = &["Fault injected: motor 1 at 50 %", "Failsafe: battery low", "mode POSCTL", "failsafe on"];
    check_figures(
        &out,
        "flight",
        &[
            ("attitude", &["attitude with set points", "roll φ (rad)", "set point", "Fault injected"]),
            ("rates", &["body rates with set points (FRD)", "rate", "set point"]),
            ("rate_errors", &["rate tracking errors", "ν2 − ν2d"]),
            ("torques", &["torque and thrust commands", "τ_x (N·m, FRD)"]),
            ("motors", &["motor commands", "motor 1", "motor 4"]),
            ("theta1", &["adaptive estimate θ1", "ecaa, asmc"]),
            ("theta2", &["estimate θ2", "true"]),
            ("theta3", &["θ3 of I_M(t)", "true"]),
            ("k_hat", &["ASMC switching gain estimate K"]),
            ("position", &["position with set points (NED)"]),
            ("path_top", &["top view", "east (m)", "north (m)", "set point"]),
        ],
    );
    check_figures(&out, "flight", &[("position", events)]);
    assert!(stdout.contains("note: flight.ulg is cut short at byte"), "{stdout}");
    // No battery_status in this log: skipped with a note, not a crash.
    assert!(stdout.contains("skipped battery"), "{stdout}");
    assert!(!out.join("flight_battery.png").exists());
}

#[test]
fn plot_draws_the_csv_of_a_real_flight() {
    let dir = scratch("plot-csv");
    let plan = dir.join("plan.toml");
    std::fs::write(
        &plan,
        "[[step]]\ntime = 0.0\naction = \"arm\"\n[[step]]\ntime = 0.0\naction = \"takeoff\"\naltitude = 2.0\n\
         [[step]]\ntime = 3.0\naction = \"goto\"\nposition = [2.0, 1.0, 2.0]\n",
    )
    .unwrap();
    let log = dir.join("steps.csv");
    run_sim_in(
        &dir,
        Duration::from_secs(60),
        &[
            "--instance",
            "83",
            "--plan",
            plan.to_str().unwrap(),
            "--speed",
            "max",
            "--max-time",
            "6",
            "--log",
            log.to_str().unwrap(),
        ],
    );
    let out = dir.join("plots");
    let run = plot(&log, &out);
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "plot failed: {}{stdout}", String::from_utf8_lossy(&run.stderr));
    check_figures(
        &out,
        "steps",
        &[
            ("attitude", &["steps.csv — attitude", "FLU → NWU"]),
            ("rates", &["body rates with set points (FLU)", "set point"]),
            ("rate_errors", &["rate tracking errors"]),
            ("torques", &["thrust u (N)"]),
            ("position", &["position with set points (NWU)"]),
            ("path_top", &["top view"]),
        ],
    );
    for missing in ["motors", "theta1", "k_hat", "battery"] {
        assert!(stdout.contains(&format!("skipped {missing}")), "{stdout}");
    }
}

#[test]
fn plot_refuses_empty_and_foreign_files_naming_them() {
    let dir = scratch("plot-bad");
    let header: Vec<u8> = MAGIC.iter().copied().chain([0u8; 8]).collect();
    let cases: [(&str, &[u8], &str); 6] = [
        ("empty.ulg", b"", "the file is empty"),
        ("photo.ulg", b"\x89PNG\r\n\x1a\n not a log", "neither a ULog file nor a step-log CSV"),
        ("short.ulg", b"ULog\x01\x12", "cut short"),
        ("header.ulg", &MAGIC, "cut short"),
        ("nodata.ulg", &header, "holds no data records"),
        ("bad.csv", b"t,x,y\n0,1,2\n1,oops,3\n2,1,2\n", "line 3, column x"),
    ];
    for (name, bytes, why) in cases {
        let file = dir.join(name);
        std::fs::write(&file, bytes).unwrap();
        let run = plot(&file, &dir.join("out"));
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(!run.status.success(), "{name} was accepted");
        assert!(stderr.contains(name) && stderr.contains(why), "{name}: {stderr}");
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
    }
    let run = plot(&dir.join("missing.ulg"), &dir.join("out"));
    assert!(String::from_utf8_lossy(&run.stderr).contains("missing.ulg"));
}
