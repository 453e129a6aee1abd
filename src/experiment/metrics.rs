//! Metrics of §IV: fitness (47) and the torque-effort candidates. The paper never defines its
//! "total effort of τ", so every plausible reading is computed; ∫τ² dt over [0, 7] s matches the
//! q/p ratios of Tables 3 and 5 best and is reported as the headline.

use crate::control::V3;
use serde::Serialize;

/// Streaming sums for the fitness of eq (47) on uniformly spaced samples in a window.
#[derive(Clone, Copy, Debug, Default)]
pub struct FitnessAccumulator {
    n: f64,
    sum_y: V3,
    sum_yd: V3,
    sum_yd2: V3,
    sum_err2: V3,
}

/// Fitness per axis (p, q, r) and their average, %.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Fitness {
    pub p: f64,
    pub q: f64,
    pub r: f64,
    pub average: f64,
}

impl Fitness {
    fn from_axes(v: [f64; 3]) -> Self {
        Self { p: v[0], q: v[1], r: v[2], average: (v[0] + v[1] + v[2]) / 3.0 }
    }
}

impl FitnessAccumulator {
    /// Adds one sample of the state `y` and the desired `y_d`.
    #[inline]
    pub fn add(&mut self, y: &V3, y_d: &V3) {
        self.n += 1.0;
        self.sum_y += y;
        self.sum_yd += y_d;
        self.sum_yd2 += y_d.component_mul(y_d);
        let e = y_d - y;
        self.sum_err2 += e.component_mul(&e);
    }

    /// Eq (47) exactly as printed: 100 (1 − ‖y_d − y‖ / ‖y_d − mean(y)‖), the mean of the state.
    pub fn paper(&self) -> Fitness {
        let mean = self.sum_y / self.n;
        // Σ (y_d − ȳ)² = Σ y_d² − 2 ȳ Σ y_d + n ȳ².
        let denom = self.sum_yd2 - 2.0 * mean.component_mul(&self.sum_yd) + mean.component_mul(&mean) * self.n;
        Fitness::from_axes(std::array::from_fn(|i| 100.0 * (1.0 - (self.sum_err2[i] / denom[i]).sqrt())))
    }

    /// The usual NRMSE fit, normalized with the mean of the desired signal.
    pub fn desired_mean(&self) -> Fitness {
        let mean = self.sum_yd / self.n;
        let denom = self.sum_yd2 - mean.component_mul(&self.sum_yd);
        Fitness::from_axes(std::array::from_fn(|i| 100.0 * (1.0 - (self.sum_err2[i] / denom[i]).sqrt())))
    }

    pub fn samples(&self) -> usize {
        self.n as usize
    }
}

/// Per-axis values (p, q, r) and their total.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct AxisTotals {
    pub p: f64,
    pub q: f64,
    pub r: f64,
    pub total: f64,
}

impl AxisTotals {
    pub fn new(v: &V3) -> Self {
        Self { p: v.x, q: v.y, r: v.z, total: v.sum() }
    }
}

/// All effort candidates (a)-(f) over one window, per axis and in total.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Effort {
    /// (a) ∫|τ| dt.
    pub integral_abs: AxisTotals,
    /// (b) ∫τ² dt, the headline (ODE accumulator in continuous mode).
    pub integral_sq: AxisTotals,
    /// (c) Σ_k τ(t_k)² over the step samples (= (b)/dt).
    pub sum_sq: AxisTotals,
    /// (d) Σ_k |τ(t_k)|.
    pub sum_abs: AxisTotals,
    /// (e) √(∫τ² dt) per axis; `total` is √ of the summed energy.
    pub l2: AxisTotals,
    /// (f) total variation Σ|τ_k − τ_{k−1}| (≈ ∫|τ̇| dt), sensitive to chattering.
    pub total_variation: AxisTotals,
}

/// Running sums from which [`Effort`] is formed for a window.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EffortSums {
    pub integral_abs: V3,
    pub integral_sq: V3,
    pub sum_sq: V3,
    pub sum_abs: V3,
    pub total_variation: V3,
}

impl EffortSums {
    /// Adds the sample τ(t_k) (and its change from the previous sample).
    #[inline]
    pub fn add_sample(&mut self, tau: &V3, previous: Option<&V3>) {
        self.sum_sq += tau.component_mul(tau);
        self.sum_abs += tau.abs();
        if let Some(p) = previous {
            self.total_variation += (tau - p).abs();
        }
    }

    /// The window between two snapshots `self` (end) and `start`.
    pub fn since(&self, start: &EffortSums) -> Effort {
        let sq = self.integral_sq - start.integral_sq;
        Effort {
            integral_abs: AxisTotals::new(&(self.integral_abs - start.integral_abs)),
            integral_sq: AxisTotals::new(&sq),
            sum_sq: AxisTotals::new(&(self.sum_sq - start.sum_sq)),
            sum_abs: AxisTotals::new(&(self.sum_abs - start.sum_abs)),
            l2: AxisTotals { p: sq.x.sqrt(), q: sq.y.sqrt(), r: sq.z.sqrt(), total: sq.sum().sqrt() },
            total_variation: AxisTotals::new(&(self.total_variation - start.total_variation)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fitness_matches_a_direct_calculation_on_hand_made_signals() {
        // y_d = sin t, y = 0.9 sin t + 0.05 on t = 0, 0.01, ..., 3.
        let mut acc = FitnessAccumulator::default();
        let (mut yd, mut y) = (Vec::new(), Vec::new());
        for k in 0..=300 {
            let t = k as f64 * 0.01;
            let (a, b) = (t.sin(), 0.9 * t.sin() + 0.05);
            yd.push(a);
            y.push(b);
            acc.add(&V3::new(b, b, a), &V3::new(a, 2.0 * a, a));
        }
        let n = y.len() as f64;
        let mean_y = y.iter().sum::<f64>() / n;
        let err: f64 = yd.iter().zip(&y).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
        let den: f64 = yd.iter().map(|a| (a - mean_y).powi(2)).sum::<f64>().sqrt();
        let expect = 100.0 * (1.0 - err / den);
        let f = acc.paper();
        assert!((f.p - expect).abs() < 1e-9, "{} vs {expect}", f.p);
        // Perfect tracking on r gives 100 %.
        assert!((f.r - 100.0).abs() < 1e-12);
        // The desired-mean variant differs from the paper's.
        let mean_d = yd.iter().sum::<f64>() / n;
        let den_d: f64 = yd.iter().map(|a| (a - mean_d).powi(2)).sum::<f64>().sqrt();
        assert!((acc.desired_mean().p - 100.0 * (1.0 - err / den_d)).abs() < 1e-9);
        assert!((f.average - (f.p + f.q + f.r) / 3.0).abs() < 1e-12);
    }

    #[test]
    fn effort_window_is_the_difference_of_snapshots() {
        let mut s = EffortSums::default();
        s.add_sample(&V3::new(1.0, -2.0, 0.5), None);
        let start = s;
        s.add_sample(&V3::new(3.0, -2.0, 0.0), Some(&V3::new(1.0, -2.0, 0.5)));
        s.integral_sq = V3::new(4.0, 9.0, 0.0);
        let e = s.since(&start);
        assert_eq!(e.sum_sq.p, 9.0);
        assert_eq!(e.total_variation.total, 2.5);
        assert_eq!(e.l2.q, 3.0);
        assert_eq!(e.integral_sq.total, 13.0);
    }
}
