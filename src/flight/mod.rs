//! The vehicle's brain: what to fly now, decided from simulated time, the measured state and
//! events. It hands the cascade a [`Reference`] (or nothing: motors off).
//!
//! This is the core state machine: disarmed on the ground, take off, hold, go to a point, follow
//! a trajectory, land. Ground-station commands and timed plans both drive it through
//! [`Flight::apply`].

pub mod plan;

use crate::control::trajectory::{Reference, Trajectory};
use crate::control::{Measurement, V3};

/// Something the vehicle is told to do. Positions in the paper frame (North-West-Up), m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Action {
    Arm,
    Disarm,
    /// Climb vertically to this height above the current point, then hold.
    Takeoff {
        altitude: f64,
    },
    /// Hold this point (a step in the set point, as a position-step test needs).
    Goto {
        position: V3,
        yaw: f64,
    },
    /// Follow a trajectory; its time starts when the action is applied.
    Follow {
        trajectory: Trajectory,
        start_now: bool,
    },
    /// Descend at the landing speed and disarm on touchdown.
    Land,
}

/// The flight phase.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Phase {
    Disarmed,
    /// Armed on the ground, waiting for a take-off.
    Idle,
    /// Climbing to a hover point at the take-off speed.
    Takeoff {
        target: V3,
        yaw: f64,
    },
    Hold {
        target: V3,
        yaw: f64,
    },
    Follow {
        trajectory: Trajectory,
        t0: f64,
    },
    Land {
        x: f64,
        y: f64,
        yaw: f64,
    },
}

/// Limits of the automatic phases (PX4 names in the parameter registry).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlightLimits {
    /// Take-off climb speed, m/s (MPC_TKO_SPEED).
    pub takeoff_speed: f64,
    /// Landing descent speed, m/s (MPC_LAND_SPEED).
    pub land_speed: f64,
}

impl Default for FlightLimits {
    fn default() -> Self {
        Self { takeoff_speed: 1.0, land_speed: 0.7 }
    }
}

/// What the flight layer asks of the controllers at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlightOutput {
    pub armed: bool,
    /// `None` while disarmed or idle on the ground: motors stopped.
    pub reference: Option<Reference>,
}

/// The state machine.
#[derive(Clone, Debug)]
pub struct Flight {
    pub phase: Phase,
    pub limits: FlightLimits,
    /// Time the current climb or descent started, and its start height.
    ramp: (f64, f64),
}

impl Flight {
    pub fn new(limits: FlightLimits) -> Self {
        Self { phase: Phase::Disarmed, limits, ramp: (0.0, 0.0) }
    }

    pub fn armed(&self) -> bool {
        !matches!(self.phase, Phase::Disarmed)
    }

    /// Applies an action at time `t` with the vehicle at `m`. Returns an error text when the
    /// action does not fit the current phase (the caller refuses it with that reason).
    pub fn apply(&mut self, action: &Action, t: f64, m: &Measurement) -> Result<(), &'static str> {
        let here = m.position;
        let yaw = m.euler.z;
        match (*action, self.phase) {
            (Action::Arm, Phase::Disarmed) => self.phase = Phase::Idle,
            (Action::Arm, _) => {}
            (Action::Disarm, _) => self.phase = Phase::Disarmed,
            (Action::Takeoff { .. }, Phase::Disarmed) => return Err("not armed"),
            (Action::Takeoff { altitude }, _) => {
                if !(altitude.is_finite() && altitude > 0.0) {
                    return Err("take-off altitude must be positive");
                }
                self.ramp = (t, here.z);
                self.phase = Phase::Takeoff { target: V3::new(here.x, here.y, here.z + altitude), yaw };
            }
            (Action::Goto { .. } | Action::Follow { .. }, Phase::Disarmed) => return Err("not armed"),
            // Armed on the ground: take off first. (Armed in the air, as the paper's runs start:
            // go.)
            (Action::Goto { .. } | Action::Follow { .. }, Phase::Idle) if here.z < 0.5 => {
                return Err("on the ground: take off first")
            }
            (Action::Goto { position, yaw }, _) => self.phase = Phase::Hold { target: position, yaw },
            (Action::Follow { trajectory, start_now }, _) => {
                self.phase = Phase::Follow { trajectory, t0: if start_now { t } else { 0.0 } }
            }
            (Action::Land, Phase::Disarmed | Phase::Idle) => return Err("not flying"),
            (Action::Land, _) => {
                self.ramp = (t, here.z);
                self.phase = Phase::Land { x: here.x, y: here.y, yaw };
            }
        }
        Ok(())
    }

    /// The reference at time `t`, advancing automatic phases.
    pub fn update(&mut self, t: f64, m: &Measurement, landed: bool) -> FlightOutput {
        let reference = match self.phase {
            Phase::Disarmed | Phase::Idle => None,
            Phase::Takeoff { target, yaw } => {
                let (t0, z0) = self.ramp;
                let z = z0 + self.limits.takeoff_speed * (t - t0);
                if z >= target.z {
                    self.phase = Phase::Hold { target, yaw };
                    Some(Reference::hold(target, yaw))
                } else {
                    let mut r = Reference::hold(V3::new(target.x, target.y, z), yaw);
                    r.velocity.z = self.limits.takeoff_speed;
                    Some(r)
                }
            }
            Phase::Hold { target, yaw } => Some(Reference::hold(target, yaw)),
            Phase::Follow { trajectory, t0 } => Some(trajectory.at(t - t0)),
            Phase::Land { x, y, yaw } => {
                if landed && t - self.ramp.0 > 0.5 {
                    self.phase = Phase::Disarmed;
                    None
                } else {
                    let (t0, z0) = self.ramp;
                    let mut r = Reference::hold(V3::new(x, y, z0 - self.limits.land_speed * (t - t0)), yaw);
                    r.velocity.z = -self.limits.land_speed;
                    Some(r)
                }
            }
        };
        let _ = m;
        FlightOutput { armed: self.armed(), reference }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn takeoff_climbs_at_the_takeoff_speed_then_holds() {
        let mut f = Flight::new(FlightLimits::default());
        let m = Measurement::default();
        assert!(f.apply(&Action::Takeoff { altitude: 5.0 }, 0.0, &m).is_err());
        f.apply(&Action::Arm, 0.0, &m).unwrap();
        f.apply(&Action::Takeoff { altitude: 5.0 }, 1.0, &m).unwrap();
        let r = f.update(3.0, &m, true).reference.unwrap();
        assert!((r.position.z - 2.0).abs() < 1e-12 && r.velocity.z == 1.0);
        let r = f.update(7.0, &m, false).reference.unwrap();
        assert_eq!(r.position.z, 5.0);
        assert!(matches!(f.phase, Phase::Hold { .. }));
    }

    #[test]
    fn landing_disarms_after_touchdown() {
        let mut f = Flight::new(FlightLimits::default());
        let m = Measurement { position: V3::new(0.0, 0.0, 2.0), ..Default::default() };
        f.apply(&Action::Arm, 0.0, &m).unwrap();
        f.apply(&Action::Takeoff { altitude: 2.0 }, 0.0, &m).unwrap();
        f.apply(&Action::Land, 5.0, &m).unwrap();
        assert!(f.update(5.2, &m, false).armed);
        assert!(!f.update(9.0, &m, true).armed);
    }
}
