//! The `sitl` process's scenario file: the plant's sections (see `plant::scenario`) plus four
//! of its own, side by side in one TOML file.
//!
//! ```toml
//! # ... the plant's keys: name, seed, dt, [vehicle], [initial], [[inertia_schedule]],
//! # [disturbance], wind, [actuator], ground ...
//! [home]                         # geodetic origin for GPS and baro (PX4's default home)
//! lat = 47.397742
//! lon = 8.545594
//! alt = 488.0
//! [sensors]                      # see `sensors::SensorConfig`
//! noise = true
//! gps_rate_hz = 10
//! [[faults]]                     # see `faults::Fault`
//! kind = "motor"
//! time = 5.0
//! motor = 1
//! efficiency = 0.5
//! [battery]                      # see `plant::battery::BatteryParams`
//! capacity_mah = 5000
//! cells = 4
//! start_charge = 1.0
//! [lockstep]                     # see `Lockstep`; these are the defaults
//! rate_hz = 1000
//! state_messages = true
//! state_rates_flu = false
//! ```
//!
//! The file is read once as a TOML table; `home`, `sensors`, `faults`, `battery` and
//! `lockstep` are taken out and parsed here, the rest goes to [`plant::Scenario`], which
//! refuses unknown keys. Errors name the offending field. [`Scenario::from_toml_over`] reads a
//! file over a base (a profile, `crate::profile`): tables merge key by key, any other value of
//! the file replaces the base's.

use crate::faults::{self, Fault};
use crate::sensors::SensorConfig;
use hil::geo::Home;
use plant::battery::BatteryParams;
use plant::scenario::{finite, invalid};
use plant::ScenarioError;
use serde::de::DeserializeOwned;
use serde::Deserialize;
use std::path::Path;

/// A scenario of the plant process.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Scenario {
    /// Vehicle, initial state, schedule, disturbance, actuator, ground, seed.
    pub plant: plant::Scenario,
    /// Geodetic origin of the local frame (GPS and barometer).
    pub home: Home,
    /// Sensor noise and rates.
    pub sensors: SensorConfig,
    /// Injected faults, applied on step boundaries.
    pub faults: Vec<Fault>,
    /// The flight battery.
    pub battery: BatteryParams,
    /// Lockstep rate and which truth messages go out each step.
    pub lockstep: Lockstep,
}

/// The `[lockstep]` section: the default step rate and the message set.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Lockstep {
    /// Steps per second of simulated time when `--rate` is not given; 1e6 / rate must be whole
    /// microseconds.
    pub rate_hz: u32,
    /// Send the truth, HIL_STATE_QUATERNION and ODOMETRY, every step (off: only HIL_SENSOR and
    /// HIL_GPS, as most PX4-interface plants).
    pub state_messages: bool,
    /// Body rates of HIL_STATE_QUATERNION in FLU, i.e. q and r negated against the gyro (the
    /// frame bug of some plants; ODOMETRY stays FRD).
    pub state_rates_flu: bool,
}

impl Default for Lockstep {
    fn default() -> Self {
        Self { rate_hz: 1000, state_messages: true, state_rates_flu: false }
    }
}

/// The keys this module reads; every other key belongs to the plant.
const OWN_KEYS: [&str; 5] = ["home", "sensors", "faults", "battery", "lockstep"];

/// `over` merged into `base`: tables key by key, any other value replaces the base's.
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (key, value) in over {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

fn section<T: DeserializeOwned + Default>(
    table: &mut toml::Table,
    key: &str,
    origin: &str,
) -> Result<T, ScenarioError> {
    match table.remove(key) {
        None => Ok(T::default()),
        Some(v) => v.try_into().map_err(|e: toml::de::Error| ScenarioError::Parse {
            path: origin.into(),
            message: format!("[{key}]: {e}"),
        }),
    }
}

impl Scenario {
    /// Parses and validates TOML text; `origin` names the source in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ScenarioError> {
        Self::from_toml_over("", text, origin)
    }

    /// Parses and validates TOML `text` over the TOML `base` (tables merged key by key);
    /// `origin` names the file in errors.
    pub fn from_toml_over(base: &str, text: &str, origin: &str) -> Result<Self, ScenarioError> {
        let parse = |e: toml::de::Error| ScenarioError::Parse { path: origin.into(), message: e.to_string() };
        let mut table: toml::Table = toml::from_str(base).map_err(parse)?;
        merge(&mut table, toml::from_str(text).map_err(parse)?);
        let home = section(&mut table, OWN_KEYS[0], origin)?;
        let sensors = section(&mut table, OWN_KEYS[1], origin)?;
        let faults = section(&mut table, OWN_KEYS[2], origin)?;
        let battery = section(&mut table, OWN_KEYS[3], origin)?;
        let lockstep = section(&mut table, OWN_KEYS[4], origin)?;
        let plant: plant::Scenario = toml::Value::Table(table).try_into().map_err(parse)?;
        plant.validate()?;
        let s = Self { plant, home, sensors, faults, battery, lockstep };
        s.validate_own()?;
        Ok(s)
    }

    /// Reads, parses and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        Self::load_over("", path)
    }

    /// Reads a scenario file over the TOML `base` ([`Scenario::from_toml_over`]).
    pub fn load_over(base: &str, path: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| ScenarioError::Io { path: path.display().to_string(), source })?;
        Self::from_toml_over(base, &text, &path.display().to_string())
    }

    /// The scenario when no file is given: the plant's ground start (`plant::Scenario::sitl_default`),
    /// PX4's default home, sensor noise on, no faults.
    pub fn sitl_default() -> Self {
        Self { plant: plant::Scenario::sitl_default(), ..Self::default() }
    }

    /// Checks every section, the plant's included.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.plant.validate()?;
        self.validate_own()
    }

    fn validate_own(&self) -> Result<(), ScenarioError> {
        let h = &self.home;
        if finite("home.lat", h.lat)?.abs() > 90.0 {
            return Err(invalid("home.lat", format!("must be in [-90, 90] degrees, got {}", h.lat)));
        }
        if finite("home.lon", h.lon)?.abs() > 180.0 {
            return Err(invalid("home.lon", format!("must be in [-180, 180] degrees, got {}", h.lon)));
        }
        finite("home.alt", h.alt)?;
        let s = &self.sensors;
        for (name, v) in [
            ("sensors.accel_sigma", s.accel_sigma),
            ("sensors.gyro_sigma", s.gyro_sigma),
            ("sensors.mag_sigma", s.mag_sigma),
            ("sensors.baro_sigma_hpa", s.baro_sigma_hpa),
        ] {
            if finite(name, v)? < 0.0 {
                return Err(invalid(name, format!("must not be negative, got {v}")));
            }
        }
        if !(1.0..=50.0).contains(&finite("sensors.gps_rate_hz", s.gps_rate_hz)?) {
            return Err(invalid("sensors.gps_rate_hz", format!("must be in [1, 50] Hz, got {}", s.gps_rate_hz)));
        }
        faults::validate(&self.faults)?;
        if self.lockstep.rate_hz == 0 || 1_000_000 % self.lockstep.rate_hz != 0 {
            return Err(invalid(
                "lockstep.rate_hz",
                format!("1e6 / {} must be whole microseconds", self.lockstep.rate_hz),
            ));
        }
        self.battery.check().map_err(|(field, reason)| invalid(format!("battery.{field}"), reason))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> String {
        Scenario::from_toml_str(text, "test").unwrap_err().to_string()
    }

    #[test]
    fn an_empty_file_is_the_papers_scenario_one_at_px4s_home() {
        let s = Scenario::from_toml_str("", "test").unwrap();
        assert_eq!(s, Scenario::default());
        assert_eq!(s.plant, plant::Scenario::default());
    }

    #[test]
    fn plant_keys_and_own_sections_share_one_file() {
        let s = Scenario::from_toml_str(
            "seed = 7\nground = true\n[vehicle]\nmass = 2.0\n[home]\nlat = 10.0\n[sensors]\nnoise = false\ngps_rate_hz = 5\n\
             [[faults]]\nkind = \"motor\"\ntime = 1.0\nmotor = 3\nefficiency = 0.25\n\
             [[faults]]\nkind = \"gps_loss\"\ntime = 2.0\nduration = 1.0\n",
            "test",
        )
        .unwrap();
        assert_eq!((s.plant.seed, s.plant.ground, s.plant.vehicle.mass), (7, true, 2.0));
        assert_eq!((s.home.lat, s.home.lon, s.home.alt), (10.0, 8.545594, 488.0));
        assert!(!s.sensors.noise && s.sensors.gps_rate_hz == 5.0 && s.sensors.accel_sigma == 0.05);
        assert_eq!(s.battery, BatteryParams::default());
        assert_eq!(
            s.faults,
            vec![Fault::Motor { time: 1.0, motor: 3, efficiency: 0.25 }, Fault::GpsLoss { time: 2.0, duration: 1.0 },]
        );
    }

    #[test]
    fn bad_values_and_unknown_keys_name_their_field() {
        assert!(err("bogus = 1").contains("bogus"));
        assert!(err("[vehicle]\nmas = 2.0").contains("mas"));
        assert!(err("[vehicle]\nmass = nan").contains("vehicle.mass"));
        assert!(err("[home]\nlat = 91.0").contains("home.lat"));
        assert!(err("[home]\nlon = nan").contains("home.lon"));
        assert!(err("[home]\nlatitude = 1.0").contains("latitude"));
        assert!(err("[sensors]\ngyro_sigma = -1.0").contains("sensors.gyro_sigma"));
        assert!(err("[sensors]\ngps_rate_hz = 100").contains("sensors.gps_rate_hz"));
        assert!(err("[sensors]\nnoize = true").contains("noize"));
        assert!(
            err("[[faults]]\nkind = \"motor\"\ntime = 1.0\nmotor = 0\nefficiency = 0.5").contains("faults[0].motor")
        );
        assert!(err("[[faults]]\nkind = \"gps_loss\"\ntime = 1.0\nduration = 1.0\nmotor = 1").contains("motor"));
        assert!(err("[[faults]]\nkind = \"battery\"\ntime = 1.0").contains("battery"));
        assert!(err("[battery]\ncapacity_mah = 0").contains("battery.capacity_mah"));
        assert!(err("[battery]\ncells = 20").contains("battery.cells"));
        assert!(err("[battery]\nstart_charge = nan").contains("battery.start_charge"));
        assert!(err("[battery]\nvolts = 3").contains("volts"));
        assert!(err("[lockstep]\nrate_hz = 3").contains("lockstep.rate_hz"));
        assert!(err("[lockstep]\nstate = false").contains("state"));
    }

    #[test]
    fn a_file_over_a_base_overrides_key_by_key() {
        let base = "seed = 3\n[vehicle]\nmass = 1.0\ninertia = [0.01, 0.01, 0.02]\n[lockstep]\nrate_hz = 250\nstate_messages = false\n";
        let s = Scenario::from_toml_over(base, "[vehicle]\nmass = 1.5\n[lockstep]\nstate_messages = true\n", "test")
            .unwrap();
        assert_eq!((s.plant.seed, s.plant.vehicle.mass, s.plant.vehicle.inertia), (3, 1.5, [0.01, 0.01, 0.02]));
        assert_eq!(s.lockstep, Lockstep { rate_hz: 250, state_messages: true, state_rates_flu: false });
        assert_eq!(Scenario::from_toml_str("", "test").unwrap().lockstep, Lockstep::default());
    }
}
