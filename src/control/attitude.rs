//! Desired attitude η2d → desired body rate ν2d (our choice; the paper is silent here).
//!
//! ν2d = J2(η2)⁻¹ (η̇2d + K_η (η2d − η2)), with the yaw error wrapped. If the rate loop were
//! perfect the attitude error would obey ė_η = −K_η e_η. The roll/pitch rates η̇2d come from a
//! dirty derivative: ξ̇ = (η2d − ξ)/T_f, η̇2d ≈ (η2d − ξ)/T_f; ψ̇d is analytic.
//!
//! A step of η2d (a position step through the PD loop tilts the set point at once) makes
//! that derivative a spike of Δη/T_f: 0.07 rad over 10 ms asks for 7 rad/s, more than a
//! low-authority airframe has. The roll/pitch feed-forward is therefore limited in norm to
//! [`AttitudeGains::feedforward_limit`] (`ATT_FF_MAX`); the feedback term K_η e is not, so a
//! step is still followed, at the pace of K_η. The paper's study keeps it unlimited.

use super::frames::{wrap_pi, Attitude};
use super::V3;

/// Gains of the attitude → rate conversion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttitudeGains {
    /// K_η, rad/s per rad (default 20 on every axis).
    pub k_eta: V3,
    /// T_f, s, of the dirty derivative (default 0.01).
    pub filter_time: f64,
    /// Use η̇2d as feed-forward (false: only ψ̇d).
    pub feedforward: bool,
    /// Largest norm of the roll/pitch feed-forward (φ̇d, θ̇d), rad/s (∞: unlimited).
    pub feedforward_limit: f64,
}

impl Default for AttitudeGains {
    fn default() -> Self {
        Self { k_eta: V3::repeat(20.0), filter_time: 0.01, feedforward: true, feedforward_limit: f64::INFINITY }
    }
}

/// The desired body rate and the filter's state derivative.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RateCommand {
    /// ν2d, rad/s.
    pub rates: V3,
    /// dξ/dt of the dirty-derivative filter (z unused).
    pub filter_rate: V3,
}

/// ν2d for desired attitude `desired` = (φd, θd, ψd), desired yaw rate `yaw_rate`, measured
/// attitude `euler` (with its trig `att`) and filter state `xi` (φ, θ; z unused).
#[inline]
pub fn rate_command(
    gains: &AttitudeGains,
    desired: &V3,
    yaw_rate: f64,
    euler: &V3,
    att: &Attitude,
    xi: &V3,
) -> RateCommand {
    let mut filter_rate = (desired - xi) / gains.filter_time;
    filter_rate.z = 0.0;
    let mut euler_rate_ff = if gains.feedforward { limited(filter_rate, gains.feedforward_limit) } else { V3::zeros() };
    euler_rate_ff.z = yaw_rate;
    let mut error = desired - euler;
    error.z = wrap_pi(error.z);
    let rates = att.body_rates_from_euler_rates(&(euler_rate_ff + gains.k_eta.component_mul(&error)));
    RateCommand { rates, filter_rate }
}

/// `v` (z = 0) scaled down to norm `limit` if longer.
#[inline]
fn limited(v: V3, limit: f64) -> V3 {
    if limit == f64::INFINITY {
        return v; // no norm exceeds it: spare the square root
    }
    let norm = v.norm();
    if norm > limit {
        v * (limit / norm)
    } else {
        v
    }
}

/// Exact zero-order-hold update of the dirty-derivative filter over one sample `ts`:
/// `ξ[k+1] = η2d + e^{−Ts/T_f} (ξ[k] − η2d)`.
#[inline]
pub fn filter_sample(gains: &AttitudeGains, desired: &V3, xi: &V3, ts: f64) -> V3 {
    let decay = (-ts / gains.filter_time).exp();
    let mut next = desired + (xi - desired) * decay;
    next.z = 0.0;
    next
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn perfect_rate_tracking_gives_first_order_attitude_error() {
        // η̇2 = J2 ν2d must equal η̇2d + K_η e (checked through J2 = inverse of J2⁻¹).
        let g = AttitudeGains::default();
        let euler = V3::new(0.2, -0.3, 3.0);
        let desired = V3::new(0.25, -0.2, -3.1); // yaw error wraps to about +0.18 rad
        let att = Attitude::new(&euler);
        let xi = V3::new(0.24, -0.21, 0.0);
        let cmd = rate_command(&g, &desired, 0.1, &euler, &att, &xi);
        let (sf, cf, tt, ct) = (euler.x.sin(), euler.x.cos(), euler.y.tan(), euler.y.cos());
        let nu = cmd.rates;
        let euler_rate =
            V3::new(nu.x + sf * tt * nu.y + cf * tt * nu.z, cf * nu.y - sf * nu.z, (sf * nu.y + cf * nu.z) / ct);
        let ff = (desired - xi) / g.filter_time;
        let err_yaw = wrap_pi(desired.z - euler.z);
        let expect =
            V3::new(ff.x + 20.0 * (desired.x - euler.x), ff.y + 20.0 * (desired.y - euler.y), 0.1 + 20.0 * err_yaw);
        assert!((euler_rate - expect).norm() < 1e-10, "{euler_rate} vs {expect}");
    }

    #[test]
    fn a_set_point_step_feeds_forward_at_most_the_limit() {
        let level = V3::zeros();
        let att = Attitude::new(&level);
        let step = V3::new(0.0, 0.07, 0.0);
        let free = rate_command(&AttitudeGains::default(), &step, 0.0, &level, &att, &level);
        assert!((free.rates.y - (7.0 + 20.0 * 0.07)).abs() < 1e-9, "unlimited: Δθ/T_f + K_η Δθ = {}", free.rates.y);
        let g = AttitudeGains { feedforward_limit: 1.0, ..Default::default() };
        let cmd = rate_command(&g, &step, 0.0, &level, &att, &level);
        assert!((cmd.rates.y - (1.0 + 20.0 * 0.07)).abs() < 1e-9, "limited: {}", cmd.rates.y);
        assert_eq!(cmd.filter_rate, free.filter_rate, "the filter itself is unchanged");
    }
}
