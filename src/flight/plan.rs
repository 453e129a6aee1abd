//! Timed flight plans in simulated time, from TOML: scripted experiments that replay
//! bit-identically at any speed.
//!
//! ```toml
//! [[step]]
//! time = 0.0
//! action = "arm"
//! [[step]]
//! time = 0.0
//! action = "takeoff"
//! altitude = 5.0
//! [[step]]
//! time = 15.0
//! action = "goto"
//! position = [5.0, 0.0, 5.0]   # paper frame: North, West, Up (m)
//! [[step]]
//! time = 30.0
//! action = "land"
//! ```
//! `action = "param"` with `name` and `value` sets a parameter at that time, checked as a
//! PARAM_SET would be (e.g. `name = "SIM_I_SCALE_Y"`, `value = 1.5`: the plant's inertia
//! changes at that step, in every replay).
//! `action = "helix"` follows the study's helix from t = 0 of the simulation: x = R cos ωt,
//! y = R sin ωt, z = z0 + v_z t with R = 1 m, ω = 0.5 rad/s, z0 = 1 m, v_z = 0.2 m/s (the paper
//! never states η1d; its Figure 8 shows a 3-D path).

use super::Action;
use crate::control::trajectory::Trajectory;
use crate::control::V3;
use crate::params::{Param, ParamStore};
use serde::Deserialize;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlanFile {
    #[serde(default)]
    step: Vec<StepFile>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StepFile {
    time: f64,
    action: String,
    #[serde(default)]
    altitude: Option<f64>,
    #[serde(default)]
    position: Option<[f64; 3]>,
    #[serde(default)]
    yaw: Option<f64>,
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    value: Option<f64>,
}

/// Actions at times, sorted.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Plan {
    pub steps: Vec<(f64, Action)>,
    next: usize,
    /// Parameter changes at times, sorted: (time, parameter, value).
    pub params: Vec<(f64, Param, f64)>,
    next_param: usize,
}

impl Plan {
    pub fn parse(text: &str, origin: &str) -> anyhow::Result<Self> {
        let f: PlanFile = toml::from_str(text).map_err(|e| anyhow::anyhow!("plan {origin}: {e}"))?;
        let mut steps = Vec::new();
        let mut params = Vec::new();
        for (i, s) in f.step.iter().enumerate() {
            let field = |name: &str| format!("plan {origin}: step[{i}].{name}");
            if !(s.time.is_finite() && s.time >= 0.0) {
                anyhow::bail!("{} must be a non-negative number", field("time"));
            }
            if s.action == "param" {
                let name = s.name.as_deref().ok_or_else(|| anyhow::anyhow!("{} is required", field("name")))?;
                let param = Param::from_name(name)
                    .ok_or_else(|| anyhow::anyhow!("{}: unknown parameter {name}", field("name")))?;
                let value = s.value.ok_or_else(|| anyhow::anyhow!("{} is required", field("value")))?;
                ParamStore::check(param, value, None).map_err(|e| anyhow::anyhow!("{}: {e}", field("value")))?;
                params.push((s.time, param, value));
                continue;
            }
            let yaw = s.yaw.unwrap_or(0.0);
            let action = match s.action.as_str() {
                "arm" => Action::Arm,
                "disarm" => Action::Disarm,
                "land" => Action::Land,
                "takeoff" => Action::Takeoff {
                    altitude: s.altitude.ok_or_else(|| anyhow::anyhow!("{} is required", field("altitude")))?,
                },
                "goto" => Action::Goto {
                    position: V3::from(s.position.ok_or_else(|| anyhow::anyhow!("{} is required", field("position")))?),
                    yaw,
                },
                "helix" => Action::Follow { trajectory: Trajectory::default(), start_now: false },
                other => anyhow::bail!(
                    "{}: unknown action `{other}` (arm, disarm, takeoff, goto, helix, land, param)",
                    field("action")
                ),
            };
            if let Some(p) = s.position {
                if p.iter().any(|v| !v.is_finite()) {
                    anyhow::bail!("{} must be finite", field("position"));
                }
            }
            steps.push((s.time, action));
        }
        steps.sort_by(|a, b| a.0.total_cmp(&b.0));
        params.sort_by(|a, b| a.0.total_cmp(&b.0));
        Ok(Self { steps, next: 0, params, next_param: 0 })
    }

    pub fn load(path: &std::path::Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| anyhow::anyhow!("plan {}: {e}", path.display()))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// The actions due at or before `t` that have not been taken yet.
    pub fn due(&mut self, t: f64) -> Vec<Action> {
        let mut out = Vec::new();
        while self.next < self.steps.len() && self.steps[self.next].0 <= t + 1e-9 {
            out.push(self.steps[self.next].1);
            self.next += 1;
        }
        out
    }

    /// The parameter changes due at or before `t` that have not been made yet.
    pub fn due_params(&mut self, t: f64) -> Vec<(Param, f64)> {
        let mut out = Vec::new();
        while self.next_param < self.params.len() && self.params[self.next_param].0 <= t + 1e-9 {
            let (_, p, v) = self.params[self.next_param];
            out.push((p, v));
            self.next_param += 1;
        }
        out
    }

    /// Start again from the first step (the simulator restarted).
    pub fn rewind(&mut self) {
        self.next = 0;
        self.next_param = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn param_steps_are_checked_and_released_in_time() {
        let step = |name: &str, value: &str| {
            format!("[[step]]\ntime = 1.0\naction = \"param\"\nname = \"{name}\"\nvalue = {value}\n")
        };
        let mut p = Plan::parse(&step("SIM_I_SCALE_Y", "1.5"), "t").unwrap();
        assert!(p.due_params(0.5).is_empty());
        assert_eq!(p.due_params(1.0), vec![(Param::SIM_I_SCALE_Y, 1.5)]);
        assert!(p.due_params(2.0).is_empty());
        p.rewind();
        assert_eq!(p.due_params(2.0).len(), 1);
        assert!(Plan::parse(&step("SIM_I_SCALE_Y", "9.0"), "t").unwrap_err().to_string().contains("value"));
        assert!(Plan::parse(&step("NO_SUCH", "1.0"), "t").unwrap_err().to_string().contains("unknown parameter"));
    }

    #[test]
    fn parses_sorts_and_releases_steps_in_time() {
        let mut p = Plan::parse(
            "[[step]]\ntime = 2.0\naction = \"goto\"\nposition = [1.0, 2.0, 3.0]\n[[step]]\ntime = 0.0\naction = \"arm\"\n",
            "t",
        )
        .unwrap();
        assert_eq!(p.due(0.0), vec![Action::Arm]);
        assert!(p.due(1.0).is_empty());
        assert_eq!(p.due(2.0), vec![Action::Goto { position: V3::new(1.0, 2.0, 3.0), yaw: 0.0 }]);
    }

    #[test]
    fn errors_name_the_field() {
        let e = Plan::parse("[[step]]\ntime = 1.0\naction = \"takeoff\"\n", "p.toml").unwrap_err().to_string();
        assert!(e.contains("step[0].altitude"), "{e}");
        let e = Plan::parse("[[step]]\ntime = 1.0\naction = \"fly\"\n", "p.toml").unwrap_err().to_string();
        assert!(e.contains("unknown action"), "{e}");
        let e = Plan::parse("[[step]]\ntime = 1.0\naction = \"arm\"\nspeed = 3\n", "p.toml").unwrap_err().to_string();
        assert!(e.contains("speed"), "{e}");
    }
}
