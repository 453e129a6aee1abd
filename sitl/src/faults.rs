//! Fault injection: the scenario's `[[faults]]` list.
//!
//! ```toml
//! [[faults]]
//! kind = "motor"        # rotor `motor` (1-4, PX4 quad-X order) gives `efficiency` × its thrust
//! time = 5.0            # from t = 5 s on (rotor commands only; a wrench input is unaffected)
//! motor = 2
//! efficiency = 0.6
//!
//! [[faults]]
//! kind = "gps_loss"     # no HIL_GPS for t in [time, time + duration)
//! time = 8.0
//! duration = 3.0
//! ```
//!
//! Faults act on step boundaries: a fault with `time` T is in force for every step whose start
//! time t_k satisfies t_k ≥ T (within 1 ns, so that T = k·dt is not lost to rounding). Several
//! motor faults on one rotor multiply.

use plant::scenario::invalid;
use plant::ScenarioError;
use serde::{Deserialize, Serialize};

/// Tolerance on fault times, s.
const TIME_EPS: f64 = 1e-9;

/// One fault of the scenario.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Fault {
    /// A rotor loses thrust: its thrust set point is multiplied by `efficiency` from `time` on.
    Motor { time: f64, motor: u8, efficiency: f64 },
    /// No `HIL_GPS` messages during [time, time + duration).
    GpsLoss { time: f64, duration: f64 },
}

/// What the faults impose during one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaultEffects {
    /// Thrust multiplier per rotor.
    pub motor_efficiency: [f64; 4],
    /// True while HIL_GPS is suppressed.
    pub gps_lost: bool,
}

impl Default for FaultEffects {
    fn default() -> Self {
        Self { motor_efficiency: [1.0; 4], gps_lost: false }
    }
}

fn time_field(field: String, t: f64) -> Result<(), ScenarioError> {
    if t.is_finite() && t >= 0.0 {
        Ok(())
    } else {
        Err(invalid(field, format!("must be a finite, non-negative time in s, got {t}")))
    }
}

/// Checks every fault, naming the offending field (`faults[i].motor`, ...).
pub fn validate(faults: &[Fault]) -> Result<(), ScenarioError> {
    for (i, f) in faults.iter().enumerate() {
        let field = |name: &str| format!("faults[{i}].{name}");
        match *f {
            Fault::Motor { time, motor, efficiency } => {
                time_field(field("time"), time)?;
                if !(1..=4).contains(&motor) {
                    return Err(invalid(field("motor"), format!("must be 1, 2, 3 or 4, got {motor}")));
                }
                if !(efficiency.is_finite() && (0.0..=1.0).contains(&efficiency)) {
                    return Err(invalid(field("efficiency"), format!("must be in [0, 1], got {efficiency}")));
                }
            }
            Fault::GpsLoss { time, duration } => {
                time_field(field("time"), time)?;
                if !(duration.is_finite() && duration > 0.0) {
                    return Err(invalid(
                        field("duration"),
                        format!("must be a positive, finite time in s, got {duration}"),
                    ));
                }
            }
        }
    }
    Ok(())
}

/// The effects of `faults` during the step that starts at `t` (s).
pub fn effects_at(faults: &[Fault], t: f64) -> FaultEffects {
    let mut e = FaultEffects::default();
    for f in faults {
        match *f {
            Fault::Motor { time, motor, efficiency } if t >= time - TIME_EPS => {
                e.motor_efficiency[usize::from(motor - 1)] *= efficiency;
            }
            Fault::GpsLoss { time, duration } if t >= time - TIME_EPS && t < time + duration - TIME_EPS => {
                e.gps_lost = true;
            }
            _ => {}
        }
    }
    e
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn motor_fault_starts_on_its_step_boundary_and_stays() {
        let f = [Fault::Motor { time: 0.003, motor: 2, efficiency: 0.5 }];
        assert_eq!(effects_at(&f, 2.0 * 0.001).motor_efficiency, [1.0; 4]);
        assert_eq!(effects_at(&f, 3.0 * 0.001).motor_efficiency, [1.0, 0.5, 1.0, 1.0]);
        assert_eq!(effects_at(&f, 100.0).motor_efficiency, [1.0, 0.5, 1.0, 1.0]);
    }

    #[test]
    fn gps_loss_is_a_half_open_window() {
        let f = [Fault::GpsLoss { time: 1.0, duration: 0.5 }];
        assert!(!effects_at(&f, 0.999).gps_lost);
        assert!(effects_at(&f, 1.0).gps_lost);
        assert!(effects_at(&f, 1.499).gps_lost);
        assert!(!effects_at(&f, 1.5).gps_lost);
    }

    #[test]
    fn invalid_faults_name_the_field() {
        let msg = |f: Fault| validate(&[f]).unwrap_err().to_string();
        assert!(msg(Fault::Motor { time: 1.0, motor: 5, efficiency: 0.5 }).contains("faults[0].motor"));
        assert!(msg(Fault::Motor { time: 1.0, motor: 1, efficiency: 1.5 }).contains("faults[0].efficiency"));
        assert!(msg(Fault::Motor { time: f64::NAN, motor: 1, efficiency: 0.5 }).contains("faults[0].time"));
        assert!(msg(Fault::GpsLoss { time: 1.0, duration: 0.0 }).contains("faults[0].duration"));
    }
}
