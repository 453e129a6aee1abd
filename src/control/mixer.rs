//! Wrench (u, τ) → normalized quad-X rotor commands, PX4 order (1 front-right, 2 rear-left,
//! 3 front-left, 4 rear-right), body Forward-Left-Up.
//!
//! Inverse of the allocation (u, τx, τy, τz) = B T with B rows (1), (y_i d), (−x_i d), (s_i κ).
//! Saturation: roll/pitch are kept first (collective thrust shifted, then roll/pitch scaled if
//! they alone exceed the range), yaw gets what headroom remains, as PX4's mixer prioritizes.
//!
//! The allocation works in rotor thrust; each rotor's thrust fraction T_i / T_max becomes its
//! command through the inverse thrust curve ([`super::thrust_curve`], PX4's `THR_MDL_FAC`).

use super::rate::Saturation;
use super::thrust_curve::{command_of_thrust, thrust_of_command};
use super::V3;
use nalgebra::Vector4;

/// The autopilot's model of the airframe.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mixer {
    pub arm_length: f64,
    /// T_max per rotor, N (normalized command 1).
    pub max_thrust: f64,
    /// κ, m.
    pub yaw_moment_ratio: f64,
    /// f of the thrust curve T/T_max = (1 − f) u + f u² (PX4's `THR_MDL_FAC`; 0: linear).
    pub thrust_model_factor: f64,
}

impl Default for Mixer {
    fn default() -> Self {
        Self { arm_length: 0.25, max_thrust: 11.76, yaw_moment_ratio: 0.016, thrust_model_factor: 0.0 }
    }
}

/// (sign x, sign y) and yaw reaction sign of each rotor.
const ROTORS: [(f64, f64, f64); 4] = [(1.0, -1.0, -1.0), (-1.0, 1.0, -1.0), (1.0, 1.0, 1.0), (-1.0, -1.0, 1.0)];

impl Mixer {
    /// The torque about each body axis, N·m, that the rotors give with every rotor at half
    /// thrust swinging by ±T_max/2 (the hover split of a vehicle built to hover at half
    /// throttle): 2 d T_max for roll and pitch (d = L/√2, the arm's lever in quad-X), 2 κ T_max
    /// for yaw. A bound on what the rate loop can ask for and get.
    pub fn torque_authority(&self) -> V3 {
        let d = self.arm_length * std::f64::consts::FRAC_1_SQRT_2;
        let t = self.max_thrust;
        V3::new(2.0 * d * t, 2.0 * d * t, 2.0 * self.yaw_moment_ratio * t)
    }

    /// The body torque, N·m, of rotor commands `commands` (the allocation B T).
    pub fn torque_of(&self, commands: &Vector4<f64>) -> V3 {
        let d = self.arm_length * std::f64::consts::FRAC_1_SQRT_2;
        let km = self.yaw_moment_ratio;
        ROTORS
            .iter()
            .zip(commands.iter())
            .map(|(&(sx, sy, sz), &c)| {
                V3::new(sy * d, -sx * d, sz * km) * (thrust_of_command(c, self.thrust_model_factor) * self.max_thrust)
            })
            .sum()
    }

    /// Which axes of the torque request `torque` the commands `commands` cut, and which way
    /// (a shortfall above a millionth of the axis' authority counts).
    pub fn saturation(&self, torque: &V3, commands: &Vector4<f64>) -> Saturation {
        let applied = self.torque_of(commands);
        let tol = self.torque_authority() * 1e-6;
        Saturation(std::array::from_fn(|i| {
            let short = torque[i] - applied[i];
            if short.abs() <= tol[i] || !short.is_finite() {
                0
            } else if torque[i] > 0.0 {
                1
            } else {
                -1
            }
        }))
    }

    /// Rotor commands in [0, 1]. A non-finite thrust or torque component counts as 0.
    pub fn mix(&self, thrust: f64, torque: &V3) -> Vector4<f64> {
        let finite = |x: f64| if x.is_finite() { x } else { 0.0 };
        let (thrust, torque) = (finite(thrust), torque.map(finite));
        let d = self.arm_length * std::f64::consts::FRAC_1_SQRT_2;
        let t_max = self.max_thrust;
        let collective = (thrust / 4.0).clamp(0.0, t_max);
        // Roll/pitch share of each rotor: T_i = τx y_i/(4d) − τy x_i/(4d).
        let mut rp: [f64; 4] = ROTORS.map(|(sx, sy, _)| (torque.x * sy - torque.y * sx) / (4.0 * d));
        let yaw: [f64; 4] = ROTORS.map(|(_, _, s)| torque.z * s / (4.0 * self.yaw_moment_ratio));
        let span = |v: &[f64; 4]| v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| (l.min(x), h.max(x)));
        let (lo, hi) = span(&rp);
        if hi - lo > t_max {
            // Roll/pitch alone exceed the range: scale them down to fit exactly.
            let k = t_max / (hi - lo);
            rp.iter_mut().for_each(|v| *v *= k);
        }
        let (lo, hi) = span(&rp);
        // Shift the collective so that roll/pitch fit (centre it if rounding left no room).
        let (base_lo, base_hi) = (-lo, t_max - hi);
        let base = if base_lo <= base_hi { collective.clamp(base_lo, base_hi) } else { 0.5 * (base_lo + base_hi) };
        // Scale yaw to the headroom left on every rotor.
        let mut yaw_scale: f64 = 1.0;
        for i in 0..4 {
            let t = base + rp[i];
            if yaw[i] > 0.0 {
                yaw_scale = yaw_scale.min((t_max - t).max(0.0) / yaw[i]);
            } else if yaw[i] < 0.0 {
                yaw_scale = yaw_scale.min(t.max(0.0) / -yaw[i]);
            }
        }
        Vector4::from_fn(|i, _| {
            let fraction = ((base + rp[i] + yaw[i] * yaw_scale) / t_max).clamp(0.0, 1.0);
            command_of_thrust(fraction, self.thrust_model_factor)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wrench(m: &Mixer, c: &Vector4<f64>) -> (f64, V3) {
        let d = m.arm_length * std::f64::consts::FRAC_1_SQRT_2;
        let f = m.thrust_model_factor;
        let t = c.map(|u| ((1.0 - f) * u + f * u * u) * m.max_thrust);
        let u = t.sum();
        let tau = V3::new(
            (0..4).map(|i| ROTORS[i].1 * d * t[i]).sum(),
            (0..4).map(|i| -ROTORS[i].0 * d * t[i]).sum(),
            (0..4).map(|i| ROTORS[i].2 * m.yaw_moment_ratio * t[i]).sum(),
        );
        (u, tau)
    }

    #[test]
    fn unsaturated_mix_is_exact() {
        let m = Mixer::default();
        let tau = V3::new(0.3, -0.5, 0.05);
        let c = m.mix(25.0, &tau);
        let (u, t) = wrench(&m, &c);
        assert!((u - 25.0).abs() < 1e-9 && (t - tau).norm() < 1e-9, "{u} {t}");
    }

    #[test]
    fn a_quadratic_thrust_curve_is_inverted_exactly() {
        let tau = V3::new(0.3, -0.5, 0.05);
        for f in [0.3, 0.72, 1.0] {
            let m = Mixer { thrust_model_factor: f, ..Mixer::default() };
            let c = m.mix(25.0, &tau);
            let (u, t) = wrench(&m, &c);
            assert!((u - 25.0).abs() < 1e-9 && (t - tau).norm() < 1e-9, "f {f}: {u} {t}");
            assert_eq!(m.saturation(&tau, &c), Saturation::NONE, "f {f}");
        }
        // Hover at a quarter of full thrust per rotor: half command on the quadratic curve.
        let m = Mixer { thrust_model_factor: 1.0, ..Mixer::default() };
        let c = m.mix(m.max_thrust, &V3::zeros());
        assert!(c.iter().all(|&x| (x - 0.5).abs() < 1e-15), "{c}");
    }

    proptest::proptest! {
        #[test]
        fn any_finite_wrench_gives_commands_in_range(u in -50.0..100.0f64, tx in -20.0..20.0f64, ty in -20.0..20.0f64, tz in -5.0..5.0f64) {
            let c = Mixer::default().mix(u, &V3::new(tx, ty, tz));
            proptest::prop_assert!(c.iter().all(|&x| (0.0..=1.0).contains(&x)));
        }
    }

    #[test]
    fn full_hover_thrust_with_a_pitch_request_does_not_panic() {
        // Regression: rounding once made the collective's clamp bounds cross.
        let m = Mixer::default();
        let c = m.mix(4.0 * 5.880000114440918, &V3::new(0.0, 2.07888, 0.0));
        assert!(c.iter().all(|&x| (0.0..=1.0).contains(&x)));
    }

    #[test]
    fn the_saturation_report_names_the_cut_axes_and_their_sign() {
        let m = Mixer::default();
        let small = V3::new(0.3, -0.5, 0.05);
        assert_eq!(m.saturation(&small, &m.mix(25.0, &small)), Saturation::NONE);
        assert_eq!(m.torque_of(&m.mix(25.0, &small)), wrench(&m, &m.mix(25.0, &small)).1);
        // At hover a yaw request beyond the authority is cut, roll and pitch are not.
        let yaw = V3::new(0.3, -0.5, -2.0);
        assert_eq!(m.saturation(&yaw, &m.mix(23.52, &yaw)), Saturation([0, 0, -1]));
        let roll = V3::new(30.0, 0.0, 0.0);
        assert_eq!(m.saturation(&roll, &m.mix(23.52, &roll)).0[0], 1);
        // NaN is flown as zero and reported as delivered, not as a cut.
        let nan = V3::new(f64::NAN, 0.0, 0.0);
        let c = m.mix(f64::NAN, &nan);
        assert!(c.iter().all(|x| x.is_finite()));
        assert_eq!(m.saturation(&nan, &c), Saturation::NONE);
    }

    #[test]
    fn saturation_keeps_roll_pitch_and_gives_up_yaw() {
        let m = Mixer::default();
        let tau = V3::new(1.0, 0.0, 0.5);
        let c = m.mix(44.0, &tau);
        assert!(c.iter().all(|&x| (0.0..=1.0).contains(&x)));
        let (_, t) = wrench(&m, &c);
        assert!((t.x - 1.0).abs() < 1e-9, "roll kept: {t}");
        assert!(t.z < 0.5);
    }
}
