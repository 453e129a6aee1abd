//! A ULog file's topics (the names of the ULog contract, PX4's) as [`FlightData`].

use super::events::{changes, message_color, status_markers, FAULT};
use super::flight::{break_wraps, Axes3, Battery, Estimates, FlightData, Series, Truth, PX4_FRAMES};
use crate::control::rate::RateKind;
use crate::plotting::Marker;
use crate::ulog::reader::{Topic, ULog};

/// µs per s.
const US_PER_S: f64 = 1e6;
/// Rotor count of `actuator_motors.control`.
const MOTORS: usize = 4;

/// `field` of `topic` (multi_id 0) over time in s; `None` if the log lacks either.
fn series(log: &ULog, topic: &str, field: &str) -> Option<Series> {
    let t = log.topic(topic, 0)?;
    let s = t.series(field)?;
    Some(s.into_iter().map(|(ts, v)| (ts as f64 / US_PER_S, v)).collect())
}

/// Three fields of one topic; `None` unless all three are there.
fn triple(log: &ULog, topic: &str, fields: [&str; 3]) -> Option<Axes3> {
    Some([series(log, topic, fields[0])?, series(log, topic, fields[1])?, series(log, topic, fields[2])?])
}

/// `name[0..3]` of a topic.
fn vector(log: &ULog, topic: &str, name: &str) -> Option<Axes3> {
    triple(log, topic, [&format!("{name}[0]"), &format!("{name}[1]"), &format!("{name}[2]")])
}

/// Roll, pitch, yaw (ZYX) from `vehicle_attitude.q` (w, x, y, z).
fn euler(log: &ULog) -> Option<Axes3> {
    let t = log.topic("vehicle_attitude", 0)?;
    let names = ["q[0]", "q[1]", "q[2]", "q[3]"];
    if names.iter().any(|n| t.layout.field(n).is_none()) {
        return None;
    }
    let mut out: Axes3 = Default::default();
    for (i, &ts) in t.timestamps().iter().enumerate() {
        let q: Vec<f64> = names.iter().map(|n| t.value(i, n).unwrap_or(f64::NAN)).collect();
        let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
        let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
        let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
        let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
        let t = ts as f64 / US_PER_S;
        for (axis, v) in [roll, pitch, yaw].into_iter().enumerate() {
            out[axis].push((t, v));
        }
    }
    out[2] = break_wraps(std::mem::take(&mut out[2]));
    Some(out)
}

/// Keeps the samples of `a` where `keep(law)` holds for the rate law then flying; NaN elsewhere.
fn masked(a: Axes3, laws: &[Option<RateKind>], keep: impl Fn(RateKind) -> bool) -> Option<Axes3> {
    let mut any = false;
    let out = a.map(|s| {
        s.into_iter()
            .zip(laws)
            .map(|((t, v), law)| {
                let k = law.is_some_and(&keep);
                any |= k;
                (t, if k { v } else { f64::NAN })
            })
            .collect()
    });
    any.then_some(out)
}

fn laws(topic: &Topic) -> Vec<Option<RateKind>> {
    (0..topic.len()).map(|i| topic.value(i, "rate_law").and_then(|v| RateKind::from_index(v as i32))).collect()
}

/// `adaptive_rate_control`: θ̂ while ECAA / new scheme flew, K̂ while the ASMC flew.
fn estimates(log: &ULog) -> Option<Estimates> {
    const TOPIC: &str = "adaptive_rate_control";
    let laws = laws(log.topic(TOPIC, 0)?);
    let adaptive = |k: RateKind| matches!(k, RateKind::Ecaa | RateKind::NewScheme);
    let theta = ["theta1", "theta2", "theta3"].map(|n| vector(log, TOPIC, n).and_then(|a| masked(a, &laws, adaptive)));
    let k_hat = vector(log, TOPIC, "k_hat").and_then(|a| masked(a, &laws, |k| k == RateKind::Asmc));
    let mut names: Vec<String> = Vec::new();
    for law in laws.iter().flatten() {
        if names.last().map(String::as_str) != Some(law.name()) {
            names.push(law.name().to_string());
        }
    }
    Some(Estimates { theta, k_hat, nu2_error: vector(log, TOPIC, "nu2_error"), laws: names })
}

/// The prefix of the plant's parameters.
const SIM_PREFIX: &str = "SIM_";

/// Every logged message, the `vehicle_status` changes, the changes of the plant's `SIM_*`
/// parameters, and the guard trips.
fn events(log: &ULog) -> Vec<Marker> {
    let mut m: Vec<Marker> = log
        .messages
        .iter()
        .map(|msg| Marker {
            t: msg.timestamp as f64 / US_PER_S,
            label: msg.text.clone(),
            color: message_color(msg.level, &msg.text),
        })
        .collect();
    let status = |f| series(log, "vehicle_status", f).unwrap_or_default();
    m.extend(status_markers(&status("nav_state"), &status("arming_state"), &status("failsafe")));
    // The plant's uncertainties changed in flight (the `SIM_*` parameters) are injected
    // faults as much as a motor failure is.
    m.extend(log.parameter_changes.iter().filter(|p| p.name.starts_with(SIM_PREFIX)).map(|p| Marker {
        t: p.timestamp as f64 / US_PER_S,
        label: format!("{} = {}", p.name, p.value.as_f64().map_or_else(|| "?".into(), |v| format!("{v}"))),
        color: FAULT,
    }));
    if let Some(guard) = series(log, "adaptive_rate_control", "guard_tripped") {
        m.extend(changes(&guard, FAULT, |v| if v != 0.0 { "guard tripped" } else { "guard reset" }.to_string()));
    }
    m.sort_by(|a, b| a.t.total_cmp(&b.t));
    m
}

/// The figures' data from a parsed log named `source`.
pub fn flight_data(log: &ULog, source: &str) -> FlightData {
    let mut d = FlightData::new(source, PX4_FRAMES);
    d.attitude = euler(log);
    d.attitude_sp = triple(log, "vehicle_attitude_setpoint", ["roll_body", "pitch_body", "yaw_body"])
        .map(|[r, p, y]| [r, p, break_wraps(y)]);
    d.rates = vector(log, "vehicle_angular_velocity", "xyz");
    d.rates_sp = triple(log, "vehicle_rates_setpoint", ["roll", "pitch", "yaw"]);
    d.torque = vector(log, "vehicle_torque_setpoint", "xyz");
    d.thrust = series(log, "vehicle_thrust_setpoint", "xyz[2]");
    d.motors = (0..MOTORS).map(|i| series(log, "actuator_motors", &format!("control[{i}]"))).collect();
    d.position = triple(log, "vehicle_local_position", ["x", "y", "z"]);
    d.position_sp = triple(log, "vehicle_local_position_setpoint", ["x", "y", "z"]);
    d.estimates = estimates(log);
    d.truth =
        Truth { inertia: vector(log, "sim_truth", "inertia"), disturbance: vector(log, "sim_truth", "disturbance") };
    d.battery = (|| {
        Some(Battery {
            voltage: series(log, "battery_status", "voltage_v")?,
            current: series(log, "battery_status", "current_a")?,
            remaining: series(log, "battery_status", "remaining")?,
        })
    })();
    d.events = events(log);
    d
}
