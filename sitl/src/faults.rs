//! Fault injection: the scenario's `[[faults]]` list, and the failures injected in flight
//! (`MAV_CMD_INJECT_FAILURE` relayed by the autopilot, [`Injected`]).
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
//!
//! Injected failures ([`Injected::apply`], the units and types of
//! [`hil::sim_params::supported_failure`]) act from the step boundary at which their request
//! arrives until a `FAILURE_TYPE_OK` of the same unit: a motor off (0 thrust) or degraded
//! ([`WRONG_MOTOR_EFFICIENCY`]), no HIL_GPS, the gyro or accelerometer of HIL_SENSOR stuck at
//! its last value or garbage (white noise of [`GARBAGE_GYRO_SIGMA`], [`GARBAGE_ACCEL_SIGMA`]).
//! They multiply with the scenario's faults and the `SIM_MOTn_EFF` parameters. The sensor
//! failures touch HIL_SENSOR only: ODOMETRY and HIL_STATE_QUATERNION stay the truth.

use hil::sim_params::{supported_failure, WRONG_MOTOR_EFFICIENCY};
use mavlink::dialects::common::{FailureType, FailureUnit};

use plant::scenario::invalid;
use plant::ScenarioError;
use serde::{Deserialize, Serialize};

/// σ of a garbage gyro, rad/s per axis.
pub const GARBAGE_GYRO_SIGMA: f64 = 1.0;
/// σ of a garbage accelerometer, m/s² per axis.
pub const GARBAGE_ACCEL_SIGMA: f64 = 10.0;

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

/// An injected motor failure.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MotorFailure {
    #[default]
    Ok,
    /// No thrust.
    Off,
    /// [`WRONG_MOTOR_EFFICIENCY`] of the commanded thrust.
    Wrong,
}

/// An injected sensor failure.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SensorFailure {
    #[default]
    Ok,
    /// The last value before the failure, repeated.
    Stuck,
    /// White noise instead of the measurement.
    Garbage,
}

/// The failures injected in flight.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Injected {
    pub motors: [MotorFailure; 4],
    pub gps_off: bool,
    pub gyro: SensorFailure,
    pub accel: SensorFailure,
}

impl Injected {
    /// Applies one request; false (nothing changed) for what the plant cannot do.
    pub fn apply(&mut self, unit: FailureUnit, kind: FailureType, instance: u8) -> bool {
        use FailureType as T;
        if !supported_failure(unit, kind, instance) {
            return false;
        }
        let sensor = match kind {
            T::FAILURE_TYPE_STUCK => SensorFailure::Stuck,
            T::FAILURE_TYPE_GARBAGE => SensorFailure::Garbage,
            _ => SensorFailure::Ok,
        };
        match unit {
            FailureUnit::FAILURE_UNIT_SYSTEM_MOTOR => {
                let m = match kind {
                    T::FAILURE_TYPE_OFF => MotorFailure::Off,
                    T::FAILURE_TYPE_WRONG => MotorFailure::Wrong,
                    _ => MotorFailure::Ok,
                };
                match instance {
                    0 => self.motors = [m; 4],
                    i => self.motors[usize::from(i - 1)] = m,
                }
            }
            FailureUnit::FAILURE_UNIT_SENSOR_GPS => self.gps_off = kind == T::FAILURE_TYPE_OFF,
            FailureUnit::FAILURE_UNIT_SENSOR_GYRO => self.gyro = sensor,
            FailureUnit::FAILURE_UNIT_SENSOR_ACCEL => self.accel = sensor,
            _ => return false,
        }
        true
    }

    /// Thrust multiplier per rotor.
    pub fn motor_efficiency(&self) -> [f64; 4] {
        self.motors.map(|m| match m {
            MotorFailure::Ok => 1.0,
            MotorFailure::Off => 0.0,
            MotorFailure::Wrong => WRONG_MOTOR_EFFICIENCY,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn injected_failures_apply_and_restore() {
        use FailureType as T;
        use FailureUnit as U;
        let mut f = Injected::default();
        assert!(f.apply(U::FAILURE_UNIT_SYSTEM_MOTOR, T::FAILURE_TYPE_OFF, 1));
        assert!(f.apply(U::FAILURE_UNIT_SYSTEM_MOTOR, T::FAILURE_TYPE_WRONG, 3));
        assert_eq!(f.motor_efficiency(), [0.0, 1.0, 0.5, 1.0]);
        assert!(f.apply(U::FAILURE_UNIT_SYSTEM_MOTOR, T::FAILURE_TYPE_OK, 1));
        assert_eq!(f.motor_efficiency(), [1.0, 1.0, 0.5, 1.0]);
        assert!(f.apply(U::FAILURE_UNIT_SYSTEM_MOTOR, T::FAILURE_TYPE_OFF, 0));
        assert_eq!(f.motor_efficiency(), [0.0; 4]);
        assert!(f.apply(U::FAILURE_UNIT_SENSOR_GPS, T::FAILURE_TYPE_OFF, 0));
        assert!(f.gps_off);
        assert!(f.apply(U::FAILURE_UNIT_SENSOR_GYRO, T::FAILURE_TYPE_STUCK, 0));
        assert!(f.apply(U::FAILURE_UNIT_SENSOR_ACCEL, T::FAILURE_TYPE_GARBAGE, 1));
        assert_eq!((f.gyro, f.accel), (SensorFailure::Stuck, SensorFailure::Garbage));
        let before = f;
        assert!(!f.apply(U::FAILURE_UNIT_SENSOR_BARO, T::FAILURE_TYPE_OFF, 0));
        assert!(!f.apply(U::FAILURE_UNIT_SYSTEM_MOTOR, T::FAILURE_TYPE_OFF, 5));
        assert!(!f.apply(U::FAILURE_UNIT_SENSOR_GYRO, T::FAILURE_TYPE_OFF, 0));
        assert_eq!(f, before, "an unsupported request changes nothing");
        assert!(f.apply(U::FAILURE_UNIT_SENSOR_GPS, T::FAILURE_TYPE_OK, 0));
        assert!(!f.gps_off);
    }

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
