//! Plant profiles: the defaults a scenario file is read over (`sitl --profile NAME`).
//!
//! * `paper` (the default): the paper's vehicle, 2.4 kg, I = (0.16, 0.16, 0.32) kg·m², rotors
//!   linear in the command, 1 kHz lockstep, the truth (HIL_STATE_QUATERNION + ODOMETRY) every
//!   step. Without `--scenario` the plant is [`Scenario::sitl_default`]; a `--scenario` file
//!   is read alone, its missing keys at the paper's scenario 1 (as before profiles existed).
//! * `generic`: a plant the way third-party PX4-interface simulators build one, the
//!   `sitl/scenarios/generic.toml` shipped inside the binary: a 1.0 kg small quad with thrust
//!   quadratic in the command, 250 Hz lockstep, only HIL_SENSOR and HIL_GPS. A `--scenario`
//!   file is read over it, key by key.
//!
//! Explicit flags (`--rate`, `--seed`, `--battery-*`, `--state-messages`, `--state-rates-flu`)
//! override both.

use crate::scenario::Scenario;
use plant::ScenarioError;
use std::path::Path;

/// The generic profile's scenario text, `sitl/scenarios/generic.toml`.
pub const GENERIC_TOML: &str = include_str!("../scenarios/generic.toml");

/// A set of plant defaults.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Profile {
    /// The paper's 2.4 kg vehicle, 1 kHz, truth messages every step.
    #[default]
    Paper,
    /// A 1.0 kg small quad, quadratic thrust, 250 Hz, only HIL_SENSOR and HIL_GPS, and a
    /// [`GENERIC_REPLY_WINDOW_MS`] reply window instead of strict lockstep.
    Generic,
}

/// The generic profile's reply window, wall ms: like third-party plants that do not wait, it
/// applies zero input to a step not answered within this time and moves on.
pub const GENERIC_REPLY_WINDOW_MS: u64 = 10;

impl Profile {
    /// The profile's scenario when no file is given.
    pub fn scenario(self) -> Scenario {
        match self {
            Self::Paper => Scenario::sitl_default(),
            Self::Generic => {
                Scenario::from_toml_str(GENERIC_TOML, "generic.toml").expect("the shipped generic.toml is valid")
            }
        }
    }

    /// The wall time the plant waits for an answer before it applies zero input and moves on
    /// (None: strict lockstep, it waits for ever).
    pub fn reply_window_ms(self) -> Option<u64> {
        match self {
            Self::Paper => None,
            Self::Generic => Some(GENERIC_REPLY_WINDOW_MS),
        }
    }

    /// The scenario file `path` over the profile's defaults.
    pub fn load(self, path: &Path) -> Result<Scenario, ScenarioError> {
        match self {
            Self::Paper => Scenario::load(path),
            Self::Generic => Scenario::load_over(GENERIC_TOML, path),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use plant::rotors::ActuatorModel;

    #[test]
    fn the_generic_profile_is_a_small_quad_with_quadratic_thrust_at_250_hz() {
        let s = Profile::Generic.scenario();
        let (v, r) = (&s.plant.vehicle, &s.plant.actuator.rotors);
        assert_eq!((v.mass, v.inertia), (1.0, [0.0087, 0.0087, 0.016]));
        assert_eq!(s.plant.actuator.model, ActuatorModel::Rotors);
        assert_eq!((r.arm_length, r.thrust_model_factor), (0.17, 1.0));
        let thrust_to_weight = 4.0 * r.max_thrust / (v.mass * v.gravity);
        assert!((thrust_to_weight - 2.0).abs() < 1e-9, "{thrust_to_weight}");
        assert!(s.plant.ground && s.plant.inertia_schedule.is_empty() && s.plant.disturbance.scale == 0.0);
        assert_eq!((s.lockstep.rate_hz, s.lockstep.state_messages, s.lockstep.state_rates_flu), (250, false, false));
        assert_eq!(Profile::Paper.scenario(), Scenario::sitl_default());
    }

    #[test]
    fn a_file_overrides_the_generic_profile_key_by_key() {
        let path = std::env::temp_dir().join(format!("sitl-profile-{}.toml", std::process::id()));
        std::fs::write(&path, "[vehicle]\nmass = 1.2\n[lockstep]\nstate_messages = true\n").unwrap();
        let s = Profile::Generic.load(&path).unwrap();
        let p = Profile::Paper.load(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        assert_eq!((s.plant.vehicle.mass, s.plant.vehicle.inertia), (1.2, [0.0087, 0.0087, 0.016]));
        assert_eq!((s.lockstep.rate_hz, s.lockstep.state_messages), (250, true));
        assert_eq!(s.plant.actuator.rotors.max_thrust, 4.9);
        // The paper profile reads the file alone: the paper's inertia and ideal actuator.
        assert_eq!((p.plant.vehicle.mass, p.plant.vehicle.inertia), (1.2, [0.16, 0.16, 0.32]));
        assert_eq!(p.plant.actuator.model, ActuatorModel::Ideal);
    }
}
