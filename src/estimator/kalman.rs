//! A linear Kalman filter of one axis: position, velocity and accelerometer bias, predicted with
//! the measured acceleration (the IMU's specific force rotated to NED, gravity removed) and
//! corrected by scalar position and velocity measurements (GPS, barometer).
//!
//! Model, with u the measured acceleration and b its bias:
//! p' = v, v' = u − b, b' = white noise (a random walk).

use nalgebra::{Matrix3, Vector3};

/// Noise densities of the model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisNoise {
    /// Acceleration noise, m/s² (the accelerometer's and the attitude error's).
    pub accel: f64,
    /// Bias random walk, m/s² per √s.
    pub bias_walk: f64,
    /// Largest bias estimate, m/s².
    pub max_bias: f64,
}

/// The filter of one axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisFilter {
    noise: AxisNoise,
    /// (position, velocity, bias).
    x: Vector3<f64>,
    p: Matrix3<f64>,
}

impl AxisFilter {
    /// At `position` and `velocity` with standard deviations `sigma_p`, `sigma_v`, bias 0 ± `sigma_b`.
    pub fn new(noise: AxisNoise, position: f64, velocity: f64, sigmas: [f64; 3]) -> Self {
        Self {
            noise,
            x: Vector3::new(position, velocity, 0.0),
            p: Matrix3::from_diagonal(&Vector3::from(sigmas.map(|s| s * s))),
        }
    }

    pub fn position(&self) -> f64 {
        self.x[0]
    }

    pub fn velocity(&self) -> f64 {
        self.x[1]
    }

    pub fn bias(&self) -> f64 {
        self.x[2]
    }

    /// Standard deviation of the position estimate, m.
    pub fn position_sigma(&self) -> f64 {
        self.p[(0, 0)].sqrt()
    }

    /// Advances by `dt` s with the measured acceleration `u`.
    pub fn predict(&mut self, u: f64, dt: f64) {
        let h = dt * dt / 2.0;
        let f = Matrix3::new(1.0, dt, -h, 0.0, 1.0, -dt, 0.0, 0.0, 1.0);
        self.x = f * self.x + Vector3::new(h * u, dt * u, 0.0);
        let (qa, qb) = (self.noise.accel.powi(2), self.noise.bias_walk.powi(2));
        // Acceleration noise enters as the input (G = [dt²/2, dt, 0]); the bias walks.
        let g = Vector3::new(h, dt, 0.0);
        let mut q = g * g.transpose() * qa;
        q[(2, 2)] += qb * dt;
        self.p = f * self.p * f.transpose() + q;
    }

    /// Corrects with a measurement `z` of state `index` (0 position, 1 velocity) of standard
    /// deviation `sigma`. Returns the innovation.
    pub fn correct(&mut self, index: usize, z: f64, sigma: f64) -> f64 {
        let innovation = z - self.x[index];
        let s = self.p[(index, index)] + sigma * sigma;
        let k = self.p.column(index) / s;
        self.x += k * innovation;
        self.p -= k * self.p.row(index);
        // Keep P symmetric against rounding.
        self.p = (self.p + self.p.transpose()) * 0.5;
        self.x[2] = self.x[2].clamp(-self.noise.max_bias, self.noise.max_bias);
        innovation
    }

    /// Moves the state to `position` and `velocity` (a reset after a loss), keeping the bias.
    pub fn reset_to(&mut self, position: f64, velocity: f64, sigmas: [f64; 2]) {
        self.x[0] = position;
        self.x[1] = velocity;
        self.p.fill_row(0, 0.0);
        self.p.fill_column(0, 0.0);
        self.p.fill_row(1, 0.0);
        self.p.fill_column(1, 0.0);
        self.p[(0, 0)] = sigmas[0].powi(2);
        self.p[(1, 1)] = sigmas[1].powi(2);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::SmallRng;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    const NOISE: AxisNoise = AxisNoise { accel: 0.1, bias_walk: 0.01, max_bias: 1.0 };

    #[test]
    fn tracks_a_constant_acceleration_and_learns_the_bias() {
        let mut rng = SmallRng::seed_from_u64(5);
        let accel_noise = Normal::new(0.0, 0.05).unwrap();
        let (a, bias) = (0.5, 0.2);
        let mut f = AxisFilter::new(NOISE, 0.0, 0.0, [1.0, 1.0, 0.5]);
        let dt = 1e-3;
        for k in 1..=20_000 {
            let t = f64::from(k) * dt;
            f.predict(a + bias + accel_noise.sample(&mut rng), dt);
            if k % 100 == 0 {
                f.correct(0, 0.5 * a * t * t, 0.1);
                f.correct(1, a * t, 0.05);
            }
        }
        let t = 20.0;
        assert!((f.position() - 0.5 * a * t * t).abs() < 0.05, "{}", f.position());
        assert!((f.velocity() - a * t).abs() < 0.02, "{}", f.velocity());
        assert!((f.bias() - bias).abs() < 0.02, "bias {}", f.bias());
    }

    #[test]
    fn dead_reckons_with_the_learnt_bias_and_grows_its_uncertainty() {
        let mut f = AxisFilter::new(NOISE, 0.0, 0.0, [1.0, 1.0, 0.5]);
        for k in 1..=10_000 {
            f.predict(0.3, 1e-3);
            if k % 100 == 0 {
                f.correct(0, 0.0, 0.1);
                f.correct(1, 0.0, 0.05);
            }
        }
        let (p0, s0) = (f.position(), f.position_sigma());
        for _ in 0..5_000 {
            f.predict(0.3, 1e-3);
        }
        // At rest with a 0.3 m/s² bias: 5 s of dead reckoning drift little.
        assert!((f.position() - p0).abs() < 0.5, "drift {}", f.position() - p0);
        assert!(f.position_sigma() > 2.0 * s0);
    }
}
