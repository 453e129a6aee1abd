//! Vertical integral action: an estimate of the hover-thrust error, the flying counterpart of
//! PX4's hover-thrust estimator (`MPC_USE_HTE`), off in the paper's study.
//!
//! The PD loop of eq (7) has no integral: any error in the outer loop's model of the vertical
//! axis (the mass m, the thrust curve, T_max, a sagging battery) is, at hover, a constant
//! acceleration bias that the PD loop can only balance with an altitude offset
//! e_z = bias / K_P,z. PX4 estimates the hover thrust with a one-state Kalman filter on the
//! accelerometer's vertical acceleration; our measurement carries no acceleration, and the
//! quantity such a filter converges to is the same bias, so it is estimated here by an
//! integrator on the altitude error, which is what PX4's vertical velocity loop does too
//! (`MPC_Z_VEL_I_ACC`):
//!
//! b̂' = −K_I (z − z_d),   U_z ← U_z + b̂,
//!
//! so that the loop z̈ = U_z − bias becomes e⃛ + K_D ë + K_P ė + K_I e = 0, stable for
//! K_I < K_P K_D (Routh-Hurwitz), with no steady altitude error. The estimate is the hover
//! thrust's error as an acceleration: the hover thrust is m (g + b̂).
//!
//! Anti-windup, as every adaptive estimate here: b̂ stays within ±k g (k = `MPC_HTE_RANGE`,
//! a hover thrust within (1 ± k) of the model's), it is frozen while not flying or landed with
//! the reference at or below the vehicle (no altitude to correct on the ground; a take-off
//! integrates, so a vehicle heavier than its model still lifts off) and reset to 0 when the motors stop (disarmed), so every
//! arming starts from the model.

/// The integrator's gain and bound.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HoverConfig {
    /// K_I, 1/s³ (the caller keeps it below K_P,z K_D,z).
    pub gain: f64,
    /// Largest |b̂|, m/s².
    pub limit: f64,
}

impl HoverConfig {
    /// The configuration with `gain` capped at half the Routh-Hurwitz limit K_P,z K_D,z of the
    /// vertical PD gains `kp`, `kd`, and the bound `range` g (`range` a fraction of the weight).
    pub fn new(gain: f64, kp: f64, kd: f64, range: f64, gravity: f64) -> Self {
        let stable = 0.5 * kp * kd;
        let finite = |x: f64| if x.is_finite() { x.max(0.0) } else { 0.0 };
        Self { gain: finite(gain).min(finite(stable)), limit: finite(range * gravity) }
    }
}

/// The estimate b̂ of the vertical acceleration bias, m/s².
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HoverIntegrator {
    bias: f64,
}

impl HoverIntegrator {
    /// b̂, m/s² (added to U_z).
    #[inline]
    pub fn bias(&self) -> f64 {
        self.bias
    }

    /// The motors stopped: back to the model's hover thrust.
    pub fn reset(&mut self) {
        self.bias = 0.0;
    }

    /// One sample of `ts` seconds with the altitude error `error` = z − z_d, m. `frozen` (landed,
    /// not flying) holds the estimate; a non-finite error or step holds it too.
    pub fn sample(&mut self, config: &HoverConfig, error: f64, ts: f64, frozen: bool) {
        if frozen || !error.is_finite() || !ts.is_finite() || ts <= 0.0 {
            return;
        }
        self.bias = (self.bias - config.gain * error * ts).clamp(-config.limit, config.limit);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CONFIG: HoverConfig = HoverConfig { gain: 0.5, limit: 4.9 };

    #[test]
    fn the_estimate_integrates_the_altitude_error() {
        let mut h = HoverIntegrator::default();
        // 1 m too low for 2 s at K_I = 0.5: b̂ = 0.5 · 1 · 2 = 1 m/s² more thrust.
        for _ in 0..2000 {
            h.sample(&CONFIG, -1.0, 1e-3, false);
        }
        assert!((h.bias() - 1.0).abs() < 1e-9, "{}", h.bias());
        h.reset();
        assert_eq!(h.bias(), 0.0);
    }

    #[test]
    fn the_estimate_is_bounded_and_frozen() {
        let mut h = HoverIntegrator::default();
        for _ in 0..100_000 {
            h.sample(&CONFIG, -10.0, 1e-3, false);
        }
        assert_eq!(h.bias(), CONFIG.limit);
        for _ in 0..100_000 {
            h.sample(&CONFIG, 10.0, 1e-3, false);
        }
        assert_eq!(h.bias(), -CONFIG.limit);
        let held = h.bias();
        h.sample(&CONFIG, -10.0, 1.0, true);
        h.sample(&CONFIG, f64::NAN, 1e-3, false);
        h.sample(&CONFIG, -1.0, f64::INFINITY, false);
        h.sample(&CONFIG, -1.0, -1.0, false);
        assert_eq!(h.bias(), held);
    }

    #[test]
    fn the_gain_is_kept_inside_the_stable_range() {
        // K_P K_D = 2: K_I capped at 1.
        let c = HoverConfig::new(5.0, 1.0, 2.0, 0.5, 9.8);
        assert_eq!(c, HoverConfig { gain: 1.0, limit: 4.9 });
        assert_eq!(HoverConfig::new(0.4, 10.0, 10.0, 0.5, 9.8).gain, 0.4);
        let bad = HoverConfig::new(f64::NAN, 1.0, 2.0, f64::NAN, 9.8);
        assert_eq!(bad, HoverConfig { gain: 0.0, limit: 0.0 });
    }
}
