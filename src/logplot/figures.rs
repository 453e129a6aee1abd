//! The flight-log figures, built from [`FlightData`]; each one the log lacks the data for is
//! skipped with a note.

use super::flight::{Axes3, FlightData, Series};
use crate::plotting::{
    color, full_range, write_figure, Curve, Marker, Panel, PlaneFigure, StackedFigure, Stroke, REFERENCE,
};
use anyhow::Result;
use std::path::{Path, PathBuf};

/// What `autopilot plot` wrote, what it skipped (and why), and what it noticed in the file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Report {
    pub written: Vec<PathBuf>,
    pub skipped: Vec<String>,
    pub notes: Vec<String>,
}

/// A figure to write, or the reason it is skipped.
enum Built {
    Stacked(StackedFigure),
    Plane(PlaneFigure),
}

type Build = fn(&FlightData, &Ctx) -> Result<Built, String>;

/// What every figure shares.
struct Ctx {
    t_range: (f64, f64),
    markers: Vec<Marker>,
}

impl Ctx {
    fn stacked(&self, d: &FlightData, title: &str, panels: Vec<Panel>) -> Built {
        Built::Stacked(StackedFigure {
            caption: format!("{} — {title}", d.source),
            t_range: self.t_range,
            panels,
            markers: self.markers.clone(),
            windows: Vec::new(),
            shared_legend: false,
        })
    }
}

/// The figures, by file-name suffix.
const FIGURES: [(&str, Build); 11] = [
    ("attitude", attitude),
    ("rates", rates),
    ("rate_errors", rate_errors),
    ("torques", torques),
    ("motors", motors),
    ("theta1", |d, c| theta(d, c, 0)),
    ("theta2", |d, c| theta(d, c, 1)),
    ("theta3", |d, c| theta(d, c, 2)),
    ("k_hat", k_hat),
    ("position", position),
    ("path_top", path_top),
];
/// The battery figure, after the others.
const BATTERY: (&str, Build) = ("battery", battery);

/// Writes every figure the data allows as `{dir}/{prefix}_{name}.{png,svg}`.
pub fn write_all(d: &FlightData, dir: &Path, prefix: &str) -> Result<Report> {
    let ctx = Ctx { t_range: full_range(d.times()), markers: d.events.clone() };
    let mut report = Report::default();
    for (name, build) in FIGURES.iter().chain(std::iter::once(&BATTERY)) {
        let stem = format!("{prefix}_{name}");
        match build(d, &ctx) {
            Ok(Built::Stacked(f)) => report.written.extend(write_figure(dir, &stem, &f)?),
            Ok(Built::Plane(f)) => report.written.extend(write_figure(dir, &stem, &f)?),
            Err(why) => report.skipped.push(format!("{name}: {why}")),
        }
    }
    Ok(report)
}

fn curve(label: &str, i: usize, s: &Series) -> Curve<(f64, f64)> {
    Curve::xy(label, color(i), Stroke::nth(i), s.iter().copied())
}

/// The only curve of its panel: a colour of its own, solid (a pattern only blurs noisy data).
fn alone(label: &str, i: usize, s: &Series) -> Curve<(f64, f64)> {
    Curve::xy(label, color(i), Stroke::Solid, s.iter().copied())
}

fn reference(label: &str, s: &Series) -> Curve<(f64, f64)> {
    Curve::xy(label, REFERENCE, Stroke::Reference, s.iter().copied())
}

/// Three panels: the measured values, with the set points (or true values) where given.
fn tracking(actual: &Axes3, desired: Option<&Axes3>, y_descs: [String; 3], labels: (&str, &str)) -> Vec<Panel> {
    (0..3)
        .map(|axis| {
            let mut curves = vec![curve(labels.0, 0, &actual[axis])];
            if let Some(desired) = desired {
                curves.push(reference(labels.1, &desired[axis]));
            }
            Panel { y_desc: y_descs[axis].clone(), curves }
        })
        .collect()
}

fn missing(what: &str) -> String {
    format!("the log has no {what}")
}

fn attitude(d: &FlightData, c: &Ctx) -> Result<Built, String> {
    let a = d.attitude.as_ref().ok_or_else(|| missing("attitude"))?;
    let descs = ["roll φ (rad)", "pitch θ (rad)", "yaw ψ (rad)"].map(String::from);
    let title = format!("attitude with set points (Euler ZYX, {} → {})", d.frames.body, d.frames.inertial);
    Ok(c.stacked(d, &title, tracking(a, d.attitude_sp.as_ref(), descs, ("attitude", "set point"))))
}

fn rates(d: &FlightData, c: &Ctx) -> Result<Built, String> {
    let r = d.rates.as_ref().ok_or_else(|| missing("body rates"))?;
    let descs = ["p", "q", "r"].map(|n| format!("{n} (rad/s, {})", d.frames.body));
    let title = format!("body rates with set points ({})", d.frames.body);
    Ok(c.stacked(d, &title, tracking(r, d.rates_sp.as_ref(), descs, ("rate", "set point"))))
}

/// ν̃2 from the adaptive law's topic, else rate − set point where both share their samples.
fn rate_errors(d: &FlightData, c: &Ctx) -> Result<Built, String> {
    let (errors, frame) = match (d.estimates.as_ref().and_then(|e| e.nu2_error.clone()), &d.rates, &d.rates_sp) {
        (Some(e), _, _) => (e, "FLU"),
        (None, Some(r), Some(sp)) if (0..3).all(|i| r[i].iter().map(|p| p.0).eq(sp[i].iter().map(|p| p.0))) => {
            let diff = |i: usize| r[i].iter().zip(&sp[i]).map(|(a, b)| (a.0, a.1 - b.1)).collect();
            ([diff(0), diff(1), diff(2)], d.frames.body)
        }
        _ => return Err(missing("rate tracking errors (adaptive_rate_control.nu2_error)")),
    };
    let panels = ["p", "q", "r"]
        .iter()
        .enumerate()
        .map(|(i, n)| Panel { y_desc: format!("e_{n} (rad/s)"), curves: vec![curve("ν2 − ν2d", 0, &errors[i])] })
        .collect();
    Ok(c.stacked(d, &format!("rate tracking errors ν2 − ν2d ({frame})"), panels))
}

fn torques(d: &FlightData, c: &Ctx) -> Result<Built, String> {
    let tau = d.torque.as_ref().ok_or_else(|| missing("torque set points"))?;
    let mut panels: Vec<Panel> = ["τ_x", "τ_y", "τ_z"]
        .iter()
        .enumerate()
        .map(|(i, n)| Panel {
            y_desc: format!("{n} (N·m, {})", d.frames.body),
            curves: vec![alone("torque command", i, &tau[i])],
        })
        .collect();
    if let Some(thrust) = &d.thrust {
        let desc = if d.frames.body == "FRD" { "thrust z (N, FRD)" } else { "thrust u (N)" };
        panels.push(Panel { y_desc: desc.into(), curves: vec![alone("thrust command", 3, thrust)] });
    }
    Ok(c.stacked(d, "torque and thrust commands", panels))
}

fn motors(d: &FlightData, c: &Ctx) -> Result<Built, String> {
    let m = d.motors.as_ref().ok_or_else(|| missing("motor commands (actuator_motors)"))?;
    let curves = m.iter().enumerate().map(|(i, s)| curve(&format!("motor {}", i + 1), i, s)).collect();
    Ok(c.stacked(d, "motor commands", vec![Panel { y_desc: "command (0..1)".into(), curves }]))
}

/// θ̂1, θ̂2, θ̂3 (index 0..2) with the true value where the log has it.
fn theta(d: &FlightData, c: &Ctx, k: usize) -> Result<Built, String> {
    let est = d.estimates.as_ref().ok_or_else(|| missing("adaptive estimates (adaptive_rate_control)"))?;
    let laws = est.laws.join(", ");
    let theta =
        est.theta[k].as_ref().ok_or_else(|| format!("no ECAA / new-scheme estimates (rate laws flown: {laws})"))?;
    let (truth, what, unit) = match k {
        0 => (None, "w1", "–"),
        1 => (d.truth.disturbance.as_ref(), "w2(t)", "rad/s²"),
        _ => (d.truth.inertia.as_ref(), "I_M(t)", "kg·m²"),
    };
    let descs = ["x", "y", "z"].map(|a| format!("θ{}_{a} ({unit})", k + 1));
    // No combining accents (θ̂): the text layout of plotters does not place them.
    let label = format!("estimate θ{}", k + 1);
    let title = match truth {
        Some(_) => format!("adaptive estimate θ{} of {what}, true values dashed (FLU; {laws})", k + 1),
        None => format!("adaptive estimate θ{} of {what} (FLU; {laws})", k + 1),
    };
    Ok(c.stacked(d, &title, tracking(theta, truth, descs, (&label, "true"))))
}

fn k_hat(d: &FlightData, c: &Ctx) -> Result<Built, String> {
    let est = d.estimates.as_ref().ok_or_else(|| missing("adaptive estimates (adaptive_rate_control)"))?;
    let k =
        est.k_hat.as_ref().ok_or_else(|| format!("the ASMC did not fly (rate laws flown: {})", est.laws.join(", ")))?;
    let descs = ["x", "y", "z"].map(|a| format!("K_{a} (rad/s²)"));
    let panels =
        (0..3).map(|i| Panel { y_desc: descs[i].clone(), curves: vec![curve("estimate K", 0, &k[i])] }).collect();
    Ok(c.stacked(d, "ASMC switching gain estimate K (FLU)", panels))
}

fn position(d: &FlightData, c: &Ctx) -> Result<Built, String> {
    let p = d.position.as_ref().ok_or_else(|| missing("position"))?;
    let descs = ["x", "y", "z"].map(|a| format!("{a} (m, {})", d.frames.inertial));
    let title = format!("position with set points ({})", d.frames.inertial);
    Ok(c.stacked(d, &title, tracking(p, d.position_sp.as_ref(), descs, ("position", "set point"))))
}

/// Top view, north up and east to the right.
fn path_top(d: &FlightData, _c: &Ctx) -> Result<Built, String> {
    let p = d.position.as_ref().ok_or_else(|| missing("position"))?;
    // East from y: NED's y points east, NWU's west.
    let east_sign = if d.frames.inertial == "NED" { 1.0 } else { -1.0 };
    let top = |a: &Axes3| a[1].iter().zip(&a[0]).map(|(y, x)| (east_sign * y.1, x.1)).collect::<Vec<_>>();
    let mut curves = vec![Curve::xy("path", color(0), Stroke::Solid, top(p).into_iter())];
    if let Some(sp) = &d.position_sp {
        curves.push(Curve::xy("set point", REFERENCE, Stroke::Reference, top(sp).into_iter()));
    }
    Ok(Built::Plane(PlaneFigure {
        caption: format!("{} — path, top view (dot: start)", d.source),
        x_desc: "east (m)".into(),
        y_desc: "north (m)".into(),
        curves,
    }))
}

fn battery(d: &FlightData, c: &Ctx) -> Result<Built, String> {
    let b = d.battery.as_ref().ok_or_else(|| missing("battery_status"))?;
    let panels = vec![
        Panel { y_desc: "voltage (V)".into(), curves: vec![alone("voltage", 0, &b.voltage)] },
        Panel { y_desc: "current (A)".into(), curves: vec![alone("current", 1, &b.current)] },
        Panel { y_desc: "remaining (0..1)".into(), curves: vec![alone("remaining", 2, &b.remaining)] },
    ];
    Ok(c.stacked(d, "battery", panels))
}
