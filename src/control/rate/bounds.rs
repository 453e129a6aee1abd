//! Projection of the adaptive estimates onto a box (a safety limit for flying, not in the
//! paper; off in the paper's study).
//!
//! Every adaptive law here has the form θ̂̇ = Γ y (ECAA's eq 27, the new scheme's eq 34 through
//! θ̂ = ŵ − ρ, the ASMC's gain law). The projection onto a closed convex set Θ that contains
//! the true parameter,
//!
//! ```text
//! continuous:  θ̂̇ = Proj(θ̂, Γ y) = 0 on the component that is at a face of Θ and points out,
//!              Γ y otherwise;
//! sampled:     θ̂[k+1] = clamp(θ̂[k] + Ts Γ y, Θ),
//! ```
//!
//! leaves the law unchanged inside Θ (bit for bit: a clamp of a value inside the box returns it)
//! and keeps the Lyapunov argument: with Θ a box and Γ diagonal, the clamp is also the
//! projection in the Γ⁻¹-weighted norm of V (eqs 28, 36), so it never increases
//! (θ̂ − θ)ᵀ Γ⁻¹ (θ̂ − θ), and V̇ ≤ (the paper's bound) still holds. Outside Θ it stops the
//! run-away that an absurd set point or measurement drives (in the hostile-input campaign
//! ŵ3 reached 1e74 after one yaw-rate set point of 3.4e38 rad/s).
//!
//! A non-finite estimate (an infinite or NaN input reached the law) is put back to its nominal
//! value, so the law can fly on once the input is finite again; the rate-law guard
//! (`control::guard`) sees the non-finite torque of that sample and hands over to the PID law.

use super::{RateInput, V3};

/// A box per axis, `lo ≤ hi`, with the value a non-finite estimate restarts from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    pub lo: V3,
    pub hi: V3,
    /// Where a non-finite estimate is put back to (inside the box).
    pub nominal: V3,
}

/// How close to a face counts as "at the bound", as a fraction of the box's width: the new
/// scheme's θ̂ = ŵ − ρ(ν) moves a little with ν between the projection and the next sample.
pub const AT_BOUND_FRACTION: f64 = 1e-3;

impl Interval {
    /// [−max, max] per axis, nominal 0.
    pub fn symmetric(max: V3) -> Self {
        Self { lo: -max, hi: max, nominal: V3::zeros() }
    }

    /// [nominal / k, nominal · k] per axis (k ≥ 1): a positive quantity known within a factor k.
    pub fn within_factor(nominal: V3, k: f64) -> Self {
        Self { lo: nominal / k, hi: nominal * k, nominal }
    }

    /// The projection of `v` onto the box (the sampled form); a non-finite entry goes to its
    /// nominal value. A value inside is returned unchanged, bit for bit.
    #[inline]
    pub fn clamp(&self, v: &V3) -> V3 {
        V3::from_fn(|i, _| {
            let x = v[i];
            if !x.is_finite() {
                self.nominal[i]
            } else if x < self.lo[i] {
                self.lo[i]
            } else if x > self.hi[i] {
                self.hi[i]
            } else {
                x
            }
        })
    }

    /// True when every entry of `v` is inside the box.
    pub fn contains(&self, v: &V3) -> bool {
        (0..3).all(|i| v[i] >= self.lo[i] && v[i] <= self.hi[i])
    }

    /// The continuous projection Proj(v, rate): the outward component of `rate` is removed at
    /// and beyond a face; elsewhere `rate` is returned unchanged.
    #[inline]
    pub fn project_rate(&self, v: &V3, rate: &V3) -> V3 {
        V3::from_fn(|i, _| {
            let (x, d) = (v[i], rate[i]);
            if (x >= self.hi[i] && d > 0.0) || (x <= self.lo[i] && d < 0.0) {
                0.0
            } else {
                d
            }
        })
    }

    /// The first axis whose entry is at (within [`AT_BOUND_FRACTION`] of the width) or beyond a
    /// face.
    pub fn axis_at_bound(&self, v: &V3) -> Option<usize> {
        (0..3).find(|&i| {
            let tol = AT_BOUND_FRACTION * (self.hi[i] - self.lo[i]);
            v[i] >= self.hi[i] - tol || v[i] <= self.lo[i] + tol
        })
    }
}

/// The boxes of the three estimates of ECAA and the new scheme, and of their reference model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimateBounds {
    /// θ̂1 → w1 = ((Iy−Iz)/Ix, …): |w1| ≤ 1 for every rigid body (a principal moment is at
    /// most the sum of the other two).
    pub w1: Interval,
    /// θ̂2 → l, rad/s²: the largest disturbance acceleration the rotors can counter (their
    /// torque authority over the inertia guess).
    pub w2: Interval,
    /// θ̂3 → I_M, kg·m²: the inertia within a factor of the guess.
    pub w3: Interval,
    /// ν̂ of eq (23), rad/s, and the set point ν2d the law takes ([`limit_command`]): the
    /// reference model of a clamped ν2d stays in the clamp's box; a measured ν2(0) outside it
    /// (the model starts at ν̂ = ν) is brought in.
    pub nu_hat: Interval,
}

/// `input` with ν2d clamped to `rates` (the reference model's box) when given: the cascade's
/// clamp repeated inside the law, so that whatever reaches it the error e = ν − ν2d that
/// drives (27) and (34) stays physical. Inside the box the input is unchanged.
#[inline]
pub fn limit_command(rates: Option<&Interval>, input: &RateInput) -> RateInput {
    match rates {
        Some(b) => RateInput { command: b.clamp(&input.command), ..*input },
        None => *input,
    }
}

/// Which estimate is at its bound.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Estimate {
    /// θ̂1 (ŵ1).
    W1,
    /// θ̂2 (ŵ2).
    W2,
    /// θ̂3 (ŵ3), the inertia estimate.
    W3,
    /// K̂, the ASMC switching gain.
    Gain,
}

impl Estimate {
    /// The short ASCII name (STATUSTEXT).
    pub fn name(self) -> &'static str {
        match self {
            Estimate::W1 => "w1",
            Estimate::W2 => "w2",
            Estimate::W3 => "w3",
            Estimate::Gain => "K",
        }
    }
}

/// An estimate at its bound: which one, on which axis (0 p, 1 q, 2 r).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AtBound {
    pub estimate: Estimate,
    pub axis: usize,
}

impl EstimateBounds {
    /// The first of θ̂1, θ̂2, θ̂3 at its bound.
    pub fn at_bound(&self, w1: &V3, w2: &V3, w3: &V3) -> Option<AtBound> {
        [(Estimate::W1, &self.w1, w1), (Estimate::W2, &self.w2, w2), (Estimate::W3, &self.w3, w3)]
            .into_iter()
            .find_map(|(estimate, b, v)| b.axis_at_bound(v).map(|axis| AtBound { estimate, axis }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bounds() -> Interval {
        Interval { lo: V3::new(-1.0, 0.1, -2.0), hi: V3::new(1.0, 0.5, 3.0), nominal: V3::new(0.0, 0.2, 0.0) }
    }

    #[test]
    fn the_clamp_keeps_inside_values_bit_for_bit_and_brings_wild_ones_in() {
        let b = bounds();
        let inside = V3::new(0.123_456_789_012_345_6, 0.333_333_333_333_333_3, -1.999_999_999_999);
        assert_eq!(b.clamp(&inside), inside);
        let wild = V3::new(3.4e38, f64::NEG_INFINITY, f64::NAN);
        assert_eq!(b.clamp(&wild), V3::new(1.0, 0.2, 0.0));
        assert_eq!(b.clamp(&V3::new(-1e300, 1e300, -2.5)), V3::new(-1.0, 0.5, -2.0));
        assert!(b.contains(&b.clamp(&V3::new(1e9, -1e9, 1e9))));
    }

    #[test]
    fn the_continuous_projection_removes_only_the_outward_rate_at_a_face() {
        let b = bounds();
        let rate = V3::new(5.0, -5.0, 5.0);
        // Inside: unchanged.
        assert_eq!(b.project_rate(&V3::new(0.0, 0.3, 0.0), &rate), rate);
        // At the upper face of x, the lower face of y, the upper face of z (outward: removed).
        assert_eq!(b.project_rate(&V3::new(1.0, 0.1, 3.0), &rate), V3::new(0.0, 0.0, 0.0));
        // At a face but pointing in: kept.
        assert_eq!(b.project_rate(&V3::new(1.0, 0.1, 3.0), &-rate), -rate);
    }

    #[test]
    fn at_bound_reports_the_first_estimate_and_axis_at_a_face() {
        let e = EstimateBounds {
            w1: Interval::symmetric(V3::repeat(2.0)),
            w2: Interval::symmetric(V3::repeat(1.0)),
            w3: Interval::within_factor(V3::new(0.16, 0.16, 0.32), 4.0),
            nu_hat: Interval::symmetric(V3::repeat(4.0)),
        };
        let w3 = V3::new(0.16, 0.16, 0.32);
        assert_eq!(e.at_bound(&V3::zeros(), &V3::zeros(), &w3), None);
        let hit = e.at_bound(&V3::zeros(), &V3::new(0.0, 0.0, -1.0), &w3);
        assert_eq!(hit, Some(AtBound { estimate: Estimate::W2, axis: 2 }));
        let hit = e.at_bound(&V3::zeros(), &V3::zeros(), &V3::new(0.16, 0.04, 0.32));
        assert_eq!(hit, Some(AtBound { estimate: Estimate::W3, axis: 1 }));
    }
}
