//! The plant's part of a scenario: vehicle, initial state, inertia schedule, disturbance,
//! wind, actuator, ground and seed, loaded from TOML.
//!
//! ```toml
//! name = "paper scenario 1"
//! seed = 1
//! dt = 1e-5                      # largest plant integration step, s
//! [vehicle]                      # Table 1 (these are the defaults)
//! mass = 2.4
//! inertia = [0.16, 0.16, 0.32]
//! [initial]                      # any field left out: the harness chooses (e.g. on the trajectory)
//! rates = [0.12, -1.0, 0.003]
//! [[inertia_schedule]]           # piecewise constant: all inertias x1.5 from t = 4 s
//! time = 4.0
//! scale = 1.5
//! [disturbance]                  # w2(t); scale = 1.5 in scenario 2
//! scale = 1.0
//! [actuator]
//! model = "ideal"                # or "rotors", with [actuator.rotors]
//! ```
//!
//! The `sitl` process reads the same file with three more sections beside these (`[home]`,
//! `[sensors]`, `[[faults]]`); see its `scenario` module. Every number is checked on load and
//! an error names the offending field ([`ScenarioError`]); the helpers [`finite`],
//! [`positive`] and [`invalid`] are shared with those sections.

use crate::disturbance::Disturbance;
use crate::rotors::{Actuator, ActuatorModel};
use crate::state::PlantState;
use crate::vehicle::Vehicle;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A scenario file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    /// Free text shown in reports.
    pub name: String,
    /// Seed of every random process (sensor noise); same seed, same run.
    pub seed: u64,
    /// Largest plant integration step, s.
    pub dt: f64,
    pub vehicle: Vehicle,
    pub initial: InitialState,
    /// Piecewise-constant inertia changes (Assumption 1), applied on the first step boundary at
    /// or after `time`.
    pub inertia_schedule: Vec<InertiaSwitch>,
    pub disturbance: Disturbance,
    /// Constant wind, m/s, inertial frame (drag acts on the air-relative velocity).
    pub wind: [f64; 3],
    pub actuator: Actuator,
    /// A flat ground at z = 0 that the vehicle rests on (off for the paper's free-flight runs).
    pub ground: bool,
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            name: String::new(),
            seed: 0,
            dt: 1e-5,
            vehicle: Vehicle::default(),
            initial: InitialState::default(),
            inertia_schedule: vec![InertiaSwitch { time: 4.0, scale: Some(1.5), inertia: None }],
            disturbance: Disturbance::default(),
            wind: [0.0; 3],
            actuator: Actuator::default(),
            ground: false,
        }
    }
}

/// Initial state; `None` lets the caller decide.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitialState {
    pub position: Option<[f64; 3]>,
    pub velocity: Option<[f64; 3]>,
    /// (φ, θ, ψ), rad.
    pub attitude: Option<[f64; 3]>,
    /// ν2(0) = (p, q, r), rad/s; eq (50) gives the paper's three.
    pub rates: Option<[f64; 3]>,
}

/// One step of the inertia schedule: either a factor on the Table-1 inertia or new values.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InertiaSwitch {
    /// Switching time, s.
    pub time: f64,
    /// Factor applied to all of `vehicle.inertia`.
    #[serde(default)]
    pub scale: Option<f64>,
    /// Absolute (Ix, Iy, Iz), kg·m².
    #[serde(default)]
    pub inertia: Option<[f64; 3]>,
}

/// A scenario that failed to load, naming the offending field.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("cannot read scenario {path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("scenario {path}: {message}")]
    Parse { path: String, message: String },
    #[error("scenario field `{field}` {reason}")]
    Invalid { field: String, reason: String },
}

/// The error for `field` with `reason`.
pub fn invalid(field: impl Into<String>, reason: impl Into<String>) -> ScenarioError {
    ScenarioError::Invalid { field: field.into(), reason: reason.into() }
}

/// `v` if it is finite, else an error naming `field`.
pub fn finite(field: &str, v: f64) -> Result<f64, ScenarioError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(invalid(field, format!("must be a finite number, got {v}")))
    }
}

/// `v` if it is finite and positive, else an error naming `field`.
pub fn positive(field: &str, v: f64) -> Result<f64, ScenarioError> {
    if finite(field, v)? > 0.0 {
        Ok(v)
    } else {
        Err(invalid(field, format!("must be positive, got {v}")))
    }
}

fn finite3(field: &str, v: &[f64; 3]) -> Result<(), ScenarioError> {
    for (i, x) in v.iter().enumerate() {
        finite(&format!("{field}[{i}]"), *x)?;
    }
    Ok(())
}

fn positive3(field: &str, v: &[f64; 3]) -> Result<(), ScenarioError> {
    for (i, x) in v.iter().enumerate() {
        positive(&format!("{field}[{i}]"), *x)?;
    }
    Ok(())
}

impl Scenario {
    /// Parses and validates TOML text; `origin` names the source in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ScenarioError> {
        let s: Scenario = toml::from_str(text)
            .map_err(|e| ScenarioError::Parse { path: origin.to_string(), message: e.to_string() })?;
        s.validate()?;
        Ok(s)
    }

    /// Reads, parses and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| ScenarioError::Io { path: path.display().to_string(), source })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// Checks every number: finite everywhere, positive where physics needs it.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        positive("dt", self.dt)?;
        positive("vehicle.mass", self.vehicle.mass)?;
        positive("vehicle.gravity", self.vehicle.gravity)?;
        finite("vehicle.drag", self.vehicle.drag)?;
        if self.vehicle.drag < 0.0 {
            return Err(invalid("vehicle.drag", "must not be negative"));
        }
        positive3("vehicle.inertia", &self.vehicle.inertia)?;
        let i = &self.initial;
        for (name, v) in
            [("position", i.position), ("velocity", i.velocity), ("attitude", i.attitude), ("rates", i.rates)]
        {
            if let Some(v) = v {
                finite3(&format!("initial.{name}"), &v)?;
            }
        }
        let mut last = f64::NEG_INFINITY;
        for (k, sw) in self.inertia_schedule.iter().enumerate() {
            let field = format!("inertia_schedule[{k}]");
            finite(&format!("{field}.time"), sw.time)?;
            if sw.time < 0.0 || sw.time < last {
                return Err(invalid(format!("{field}.time"), "must be non-negative and non-decreasing"));
            }
            last = sw.time;
            match (sw.scale, sw.inertia) {
                (Some(s), None) => {
                    positive(&format!("{field}.scale"), s)?;
                }
                (None, Some(v)) => positive3(&format!("{field}.inertia"), &v)?,
                _ => return Err(invalid(field, "needs exactly one of `scale` or `inertia`")),
            }
        }
        let d = &self.disturbance;
        finite3("disturbance.amplitude", &d.amplitude)?;
        finite3("disturbance.phase", &d.phase)?;
        finite("disturbance.frequency", d.frequency)?;
        finite("disturbance.scale", d.scale)?;
        finite3("wind", &self.wind)?;
        let r = &self.actuator.rotors;
        if self.actuator.model == ActuatorModel::Rotors {
            positive("actuator.rotors.arm_length", r.arm_length)?;
            positive("actuator.rotors.max_thrust", r.max_thrust)?;
            positive("actuator.rotors.yaw_moment_ratio", r.yaw_moment_ratio)?;
            positive("actuator.rotors.time_constant", r.time_constant)?;
            if !(0.0..=1.0).contains(&finite("actuator.rotors.thrust_model_factor", r.thrust_model_factor)?) {
                return Err(invalid("actuator.rotors.thrust_model_factor", "must be within [0, 1]"));
            }
        }
        Ok(())
    }

    /// The plant the `sitl` process flies when no file is given: rotor actuators, a ground the
    /// vehicle starts on at the origin at rest, no inertia switch, no disturbance.
    /// `dt = 1 ms`: one RK4 step per 1 kHz lockstep step, 20 steps per motor time constant.
    pub fn sitl_default() -> Self {
        let mut s = Self {
            name: "sitl default".to_string(),
            dt: 1e-3,
            inertia_schedule: Vec::new(),
            ground: true,
            ..Self::default()
        };
        s.disturbance.scale = 0.0;
        s.actuator.model = ActuatorModel::Rotors;
        s
    }

    /// The initial plant state with every unset `[initial]` field at zero (rotor thrusts zero).
    pub fn initial_state_or_zero(&self) -> PlantState {
        let v = |x: Option<[f64; 3]>| Vector3::from(x.unwrap_or_default());
        let i = &self.initial;
        PlantState {
            position: v(i.position),
            velocity: v(i.velocity),
            euler: v(i.attitude),
            rates: v(i.rates),
            ..PlantState::default()
        }
    }

    /// The inertia in force from each switch on, starting with Table 1 at t = 0:
    /// `(switch time, (Ix, Iy, Iz))`.
    pub fn inertia_regimes(&self) -> Vec<(f64, Vector3<f64>)> {
        let base = Vector3::from(self.vehicle.inertia);
        let mut out = vec![(0.0, base)];
        for sw in &self.inertia_schedule {
            let i = match (sw.scale, sw.inertia) {
                (Some(s), _) => base * s,
                (None, Some(v)) => Vector3::from(v),
                (None, None) => continue,
            };
            out.push((sw.time, i));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> String {
        Scenario::from_toml_str(text, "test").unwrap_err().to_string()
    }

    #[test]
    fn empty_file_gives_the_papers_scenario_one() {
        let s = Scenario::from_toml_str("", "test").unwrap();
        assert_eq!(s, Scenario::default());
        assert_eq!(s.inertia_regimes()[1], (4.0, Vector3::new(0.24, 0.24, 0.48)));
    }

    #[test]
    fn unknown_keys_are_named() {
        assert!(err("[vehicle]\nmas = 2.0").contains("mas"));
        assert!(err("bogus = 1").contains("bogus"));
    }

    #[test]
    fn nan_and_non_positive_values_are_named() {
        assert!(err("[vehicle]\nmass = nan").contains("vehicle.mass"));
        assert!(err("[vehicle]\nmass = -1.0").contains("vehicle.mass"));
        assert!(err("[vehicle]\ninertia = [0.1, 0.0, 0.3]").contains("vehicle.inertia[1]"));
        assert!(err("dt = 0.0").contains("`dt`"));
        assert!(err("[initial]\nrates = [0.0, inf, 0.0]").contains("initial.rates[1]"));
        assert!(err("[[inertia_schedule]]\ntime = 1.0").contains("inertia_schedule[0]"));
        assert!(err("[actuator]\nmodel = \"rotors\"\n[actuator.rotors]\ntime_constant = 0.0")
            .contains("actuator.rotors.time_constant"));
        let curve = |f: &str| format!("[actuator]\nmodel = \"rotors\"\n[actuator.rotors]\nthrust_model_factor = {f}");
        assert!(err(&curve("1.5")).contains("actuator.rotors.thrust_model_factor"));
        assert!(err(&curve("nan")).contains("actuator.rotors.thrust_model_factor"));
        let quadratic = Scenario::from_toml_str(&curve("1.0"), "test").unwrap();
        assert_eq!(quadratic.actuator.rotors.thrust_model_factor, 1.0);
    }
}
