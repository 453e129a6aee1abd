//! Classical fixed-step fourth-order Runge-Kutta. Fixed steps rather than an adaptive RK45: the
//! sgn and sat terms of the controllers would make an adaptive step control chatter.

/// A state that RK4 can advance: it only needs `x + h * dx`.
pub trait OdeState: Copy {
    /// Returns `self + h * derivative`.
    fn axpy(&self, h: f64, derivative: &Self) -> Self;
}

/// One RK4 step of `dx/dt = f(t, x)` from `t` to `t + dt`.
///
/// The derivative function is evaluated at `t`, `t + dt/2` (twice) and `t + dt`; anything that
/// must stay constant over the step (zero-order-held inputs, a regime flag) is captured by `f`.
#[inline]
pub fn rk4_step<S: OdeState>(x: &S, t: f64, dt: f64, mut f: impl FnMut(f64, &S) -> S) -> S {
    let k1 = f(t, x);
    rk4_step_from(x, t, dt, &k1, f)
}

/// [`rk4_step`] with the first stage k1 = f(t, x) already evaluated by the caller (who needed
/// the outputs at t anyway).
#[inline]
pub fn rk4_step_from<S: OdeState>(x: &S, t: f64, dt: f64, k1: &S, mut f: impl FnMut(f64, &S) -> S) -> S {
    let half = 0.5 * dt;
    let k2 = f(t + half, &x.axpy(half, k1));
    let k3 = f(t + half, &x.axpy(half, &k2));
    let k4 = f(t + dt, &x.axpy(dt, &k3));
    // x + dt/6 (k1 + 2 k2 + 2 k3 + k4), accumulated without allocating a sum state.
    x.axpy(dt / 6.0, k1).axpy(dt / 3.0, &k2).axpy(dt / 3.0, &k3).axpy(dt / 6.0, &k4)
}

/// [`rk4_step_from`] with a derivative function that writes f(t, x) into its third argument
/// instead of returning it: for a state of a few hundred bytes (the in-process harness's joint
/// plant + controller state), returning each stage by value costs a copy per stage. The same
/// arithmetic in the same order as [`rk4_step_from`], so the same result bit for bit.
#[inline]
pub fn rk4_step_from_into<S: OdeState + Default>(
    x: &S,
    t: f64,
    dt: f64,
    k1: &S,
    mut f: impl FnMut(f64, &S, &mut S),
) -> S {
    let half = 0.5 * dt;
    let (mut k2, mut k3, mut k4) = (S::default(), S::default(), S::default());
    f(t + half, &x.axpy(half, k1), &mut k2);
    f(t + half, &x.axpy(half, &k2), &mut k3);
    f(t + dt, &x.axpy(dt, &k3), &mut k4);
    x.axpy(dt / 6.0, k1).axpy(dt / 3.0, &k2).axpy(dt / 3.0, &k3).axpy(dt / 6.0, &k4)
}

impl OdeState for f64 {
    #[inline]
    fn axpy(&self, h: f64, d: &Self) -> Self {
        self + h * d
    }
}

impl<const N: usize> OdeState for [f64; N] {
    #[inline]
    fn axpy(&self, h: f64, d: &Self) -> Self {
        std::array::from_fn(|i| self[i] + h * d[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Error of integrating dx/dt = x cos t (exact: exp(sin t)) to t = 2 with `n` steps.
    fn error_with_steps(n: usize) -> f64 {
        let dt = 2.0 / n as f64;
        let mut x = 1.0_f64;
        for k in 0..n {
            x = rk4_step(&x, k as f64 * dt, dt, |t, x| x * t.cos());
        }
        (x - 2.0_f64.sin().exp()).abs()
    }

    #[test]
    fn rk4_is_fourth_order() {
        let e1 = error_with_steps(50);
        let e2 = error_with_steps(100);
        let order = (e1 / e2).log2();
        assert!((order - 4.0).abs() < 0.15, "observed order {order}");
    }

    #[test]
    fn the_in_place_step_is_the_returning_step_bit_for_bit() {
        let f = |t: f64, x: &[f64; 2]| [x[1] * t.cos(), -x[0] + 0.3 * t];
        let x = [0.7, -1.3];
        let (t, dt) = (0.4, 0.01);
        let k1 = f(t, &x);
        let returned = rk4_step_from(&x, t, dt, &k1, f);
        let in_place = rk4_step_from_into(&x, t, dt, &k1, |t, x, d| *d = f(t, x));
        assert_eq!(returned.map(f64::to_bits), in_place.map(f64::to_bits));
    }

    #[test]
    fn rk4_integrates_a_cubic_exactly() {
        // dx/dt = 3 t^2 has x = t^3; RK4 (Simpson's rule in t) is exact for it.
        let x = rk4_step(&0.0, 1.0, 0.5, |t, _| 3.0 * t * t);
        assert!((x - (1.5_f64.powi(3) - 1.0)).abs() < 1e-14);
    }
}
