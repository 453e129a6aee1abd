//! The rotors' thrust curve, PX4's `THR_MDL_FAC`: thrust fraction t = (1 − f)·u + f·u² of the
//! normalized command u ∈ [0, 1], with f ∈ [0, 1] (0: thrust linear in the command, our plant;
//! 1: thrust ∝ u², rotor speed ∝ u as most third-party plants model it).
//!
//! PX4 applies the inverse in its output stage (`FunctionMotors::updateValues` in
//! `src/lib/mixer_module/functions/FunctionMotors.hpp`): with a = f, b = 1 − f it solves
//! a u² + b u − t = 0 as u = −b/(2a) + √(b²/(4a²) + t/a). The same root is computed here in
//! the rationalized form u = 2t / (b + √(b² + 4 a t)), which does not cancel for small f.

/// f within [0, 1]; a non-finite factor counts as 0 (the linear curve).
#[inline]
fn factor_in_range(factor: f64) -> f64 {
    if factor.is_finite() {
        factor.clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// The thrust fraction t = (1 − f)·u + f·u² of the command `command` (clamped to [0, 1]).
#[inline]
pub fn thrust_of_command(command: f64, factor: f64) -> f64 {
    let f = factor_in_range(factor);
    let u = if command.is_finite() { command.clamp(0.0, 1.0) } else { 0.0 };
    if f == 0.0 {
        u
    } else {
        (1.0 - f) * u + f * u * u
    }
}

/// The command u ∈ [0, 1] whose thrust fraction is `thrust` (clamped to [0, 1]): the inverse of
/// [`thrust_of_command`]. f = 0 returns t unchanged and f = 1 returns √t exactly.
#[inline]
pub fn command_of_thrust(thrust: f64, factor: f64) -> f64 {
    let f = factor_in_range(factor);
    let t = if thrust.is_finite() { thrust.clamp(0.0, 1.0) } else { 0.0 };
    if f == 0.0 {
        t
    } else if f == 1.0 {
        t.sqrt()
    } else {
        let b = 1.0 - f;
        (2.0 * t / (b + (b * b + 4.0 * f * t).sqrt())).clamp(0.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// PX4's printed root, computed independently of [`command_of_thrust`].
    fn px4_root(t: f64, a: f64) -> f64 {
        let b = 1.0 - a;
        -b / (2.0 * a) + (b * b / (4.0 * a * a) + t / a).sqrt()
    }

    #[test]
    fn the_inverse_returns_the_thrust_through_the_forward_model() {
        for f in [0.0, 1e-9, 0.05, 0.3, 0.5, 0.72, 0.999, 1.0] {
            for k in 0..=100 {
                let t = f64::from(k) / 100.0;
                let u = command_of_thrust(t, f);
                assert!((0.0..=1.0).contains(&u), "f {f} t {t}: u {u}");
                let back = thrust_of_command(u, f);
                assert!((back - t).abs() < 1e-12, "f {f} t {t}: u {u} gives {back}");
            }
        }
    }

    #[test]
    fn the_ends_of_the_factor_range_are_exact() {
        for t in [0.0, 0.01, 0.25, 0.5, 0.8, 1.0] {
            assert_eq!(command_of_thrust(t, 0.0), t);
            assert_eq!(command_of_thrust(t, 1.0), t.sqrt());
            assert_eq!(thrust_of_command(t, 0.0), t);
            assert_eq!(thrust_of_command(t, 1.0), t * t);
        }
        // Hover at a quarter of full thrust on a quadratic curve is half command.
        assert_eq!(command_of_thrust(0.25, 1.0), 0.5);
    }

    #[test]
    fn the_root_is_px4s() {
        for f in [0.1, 0.3, 0.5, 0.72, 0.9] {
            for t in [0.05, 0.2, 0.5, 0.9, 1.0] {
                let (ours, px4) = (command_of_thrust(t, f), px4_root(t, f));
                assert!((ours - px4).abs() < 1e-12, "f {f} t {t}: {ours} vs {px4}");
            }
        }
    }

    #[test]
    fn out_of_range_and_non_finite_inputs_stay_in_range() {
        assert_eq!(command_of_thrust(-0.5, 0.5), 0.0);
        assert_eq!(command_of_thrust(1.5, 0.5), 1.0);
        assert_eq!(command_of_thrust(f64::NAN, 0.5), 0.0);
        assert_eq!(command_of_thrust(0.36, f64::NAN), 0.36);
        assert!((command_of_thrust(0.36, 2.0) - 0.6).abs() < 1e-15, "factor clamped to 1");
        assert_eq!(command_of_thrust(0.36, -1.0), 0.36);
        assert_eq!(thrust_of_command(f64::INFINITY, 0.5), 0.0);
        assert_eq!(thrust_of_command(2.0, 0.5), 1.0);
    }

    #[test]
    fn the_command_rises_with_the_thrust() {
        for f in [0.0, 0.4, 1.0] {
            let u: Vec<f64> = (0..=50).map(|k| command_of_thrust(f64::from(k) / 50.0, f)).collect();
            assert!(u.windows(2).all(|w| w[1] > w[0]), "f {f}");
        }
    }
}
