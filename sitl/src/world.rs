//! The plant's `SIM_*` parameters ([`hil::sim_params`]): the paper's uncertainties and the
//! weather, changed while flying, as deltas over the scenario file.
//!
//! | parameter | effect |
//! |---|---|
//! | `SIM_I_SCALE_X/Y/Z` | factor on the scheduled inertia per axis (the scenario's `inertia_schedule` keeps switching underneath) |
//! | `SIM_W2_SCALE`, `SIM_W2_FREQ` | a disturbance of the paper's shape (0.1 sin, 0.4 cos, 0.2 sin) × scale at ω rad/s, added to the scenario's w2; ω changes keep it continuous |
//! | `SIM_WIND_SPD`, `SIM_WIND_DIR` | a steady wind added to the scenario's, coming *from* DIR (degrees from north, clockwise, as ArduPilot's `SIM_WIND_DIR`) |
//! | `SIM_WIND_TURB` | gusts: a deterministic sum of sines ([`gust`]) with peaks of about this speed, sampled at each step |
//! | `SIM_MOTn_EFF` | thrust factor of rotor n, times the scenario's motor faults and the injected failures |
//! | `SIM_MASS_SCALE` | factor on the mass (a payload picked up or dropped); the drag coefficient stays |
//!
//! Everything is a pure function of the values and simulated time, applied at step
//! boundaries, so a flight with the same parameter changes at the same steps is bit-identical.

use hil::sim_params::{SimParam, SIM_PARAMS};
use nalgebra::Vector3;
use plant::disturbance::{CompiledDisturbance, Disturbance};

/// The current values of the plant's parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct World {
    values: [f64; SIM_PARAMS.len()],
}

impl Default for World {
    fn default() -> Self {
        Self { values: SIM_PARAMS.map(|d| d.default) }
    }
}

/// Gust components: (weight, ω rad/s, phase rad) per axis, incommensurate frequencies, the
/// weights summing to 1 (the vertical axis at a third).
const GUST: [[(f64, f64, f64); 3]; 3] = [
    [(0.6, 0.31, 0.0), (0.3, 1.13, 1.0), (0.1, 3.7, 2.0)],
    [(0.6, 0.43, 0.7), (0.3, 1.61, 2.9), (0.1, 4.3, 0.4)],
    [(0.2, 0.53, 1.9), (0.1, 1.97, 0.3), (0.033, 5.1, 1.2)],
];

/// The gust velocity at `t` for turbulence `speed` (m/s, NWU): zero-mean, smooth, |g_i| ≤ speed.
pub fn gust(speed: f64, t: f64) -> Vector3<f64> {
    Vector3::from_fn(|i, _| speed * GUST[i].iter().map(|&(w, omega, phase)| w * (omega * t + phase).sin()).sum::<f64>())
}

impl World {
    pub fn get(&self, p: SimParam) -> f64 {
        self.values[p as usize]
    }

    /// Sets `p` to `v` if its range takes it: `Ok(new)`, or `Err(old)`.
    pub fn set(&mut self, p: SimParam, v: f64) -> Result<f64, f64> {
        if p.def().accepts(v) {
            self.values[p as usize] = v;
            Ok(v)
        } else {
            Err(self.get(p))
        }
    }

    pub fn inertia_scale(&self) -> Vector3<f64> {
        Vector3::new(
            self.get(SimParam::InertiaScaleX),
            self.get(SimParam::InertiaScaleY),
            self.get(SimParam::InertiaScaleZ),
        )
    }

    /// The extra disturbance, `None` at scale 0; `offset` keeps its phase continuous.
    pub fn extra_disturbance(&self, offset: f64) -> Option<CompiledDisturbance> {
        let scale = self.get(SimParam::W2Scale);
        (scale != 0.0).then(|| {
            Disturbance { scale, frequency: self.get(SimParam::W2Freq), ..Disturbance::default() }
                .compile_with_offset(offset)
        })
    }

    /// The steady wind as the air's velocity, NWU, m/s.
    pub fn steady_wind(&self) -> Vector3<f64> {
        let (speed, from) = (self.get(SimParam::WindSpeed), self.get(SimParam::WindDirection).to_radians());
        // Coming from `from` (clockwise from north): blowing towards from + 180°. North-East
        // (−s cos, −s sin) is North-West (−s cos, +s sin).
        Vector3::new(-speed * from.cos(), speed * from.sin(), 0.0)
    }

    /// The wind this world adds at `t`: steady plus gusts.
    pub fn wind_at(&self, t: f64) -> Vector3<f64> {
        let turbulence = self.get(SimParam::WindTurbulence);
        let steady = self.steady_wind();
        if turbulence == 0.0 {
            steady
        } else {
            steady + gust(turbulence, t)
        }
    }

    /// True when the wind changes with time (gusts).
    pub fn gusty(&self) -> bool {
        self.get(SimParam::WindTurbulence) != 0.0
    }

    pub fn motor_efficiency(&self) -> [f64; 4] {
        [SimParam::Motor1Efficiency, SimParam::Motor2Efficiency, SimParam::Motor3Efficiency, SimParam::Motor4Efficiency]
            .map(|p| self.get(p))
    }

    pub fn mass_scale(&self) -> f64 {
        self.get(SimParam::MassScale)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn the_defaults_change_nothing() {
        let w = World::default();
        assert_eq!(w.inertia_scale(), Vector3::repeat(1.0));
        assert_eq!(w.extra_disturbance(0.0), None);
        assert_eq!(w.wind_at(3.0), Vector3::zeros());
        assert_eq!((w.motor_efficiency(), w.mass_scale()), ([1.0; 4], 1.0));
    }

    #[test]
    fn out_of_range_values_keep_the_old_one() {
        let mut w = World::default();
        assert_eq!(w.set(SimParam::InertiaScaleY, 1.5), Ok(1.5));
        assert_eq!(w.set(SimParam::InertiaScaleY, 9.0), Err(1.5));
        assert_eq!(w.set(SimParam::InertiaScaleY, f64::NAN), Err(1.5));
        assert_eq!(w.set(SimParam::Motor2Efficiency, -0.1), Err(1.0));
        assert_eq!(w.inertia_scale(), Vector3::new(1.0, 1.5, 1.0));
    }

    #[test]
    fn wind_comes_from_its_direction_and_gusts_stay_bounded() {
        let mut w = World::default();
        w.set(SimParam::WindSpeed, 5.0).unwrap();
        // From the north: blowing south (−x in NWU).
        assert_relative_eq!(w.steady_wind(), Vector3::new(-5.0, 0.0, 0.0), epsilon = 1e-12);
        // From the east (90°): blowing west (+y in NWU).
        w.set(SimParam::WindDirection, 90.0).unwrap();
        assert_relative_eq!(w.steady_wind(), Vector3::new(0.0, 5.0, 0.0), epsilon = 1e-12);
        w.set(SimParam::WindTurbulence, 2.0).unwrap();
        let samples: Vec<_> = (0..20_000).map(|k| gust(2.0, f64::from(k) * 0.01)).collect();
        assert!(samples.iter().all(|g| g.amax() <= 2.0));
        let peak = samples.iter().map(|g| g.x.abs()).fold(0.0, f64::max);
        assert!(peak > 1.0, "gusts reach about their speed: {peak}");
        let mean = samples.iter().sum::<Vector3<f64>>() / samples.len() as f64;
        assert!(mean.amax() < 0.2, "zero-mean: {mean:?}");
    }

    #[test]
    fn the_extra_disturbance_is_the_papers_shape_scaled() {
        let mut w = World::default();
        w.set(SimParam::W2Scale, 1.5).unwrap();
        let d = w.extra_disturbance(0.0).unwrap();
        assert_relative_eq!(d.at(0.0), Vector3::new(0.0, 0.6, 0.0), epsilon = 1e-15);
        assert_relative_eq!(
            d.at(1.0),
            Vector3::new(0.15 * 1f64.sin(), 0.6 * 1f64.cos(), 0.3 * 1f64.sin()),
            epsilon = 1e-15
        );
    }
}
