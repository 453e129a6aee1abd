//! Total thrust and desired roll/pitch from the virtual control U, eqs (9)-(20).
//!
//! With A = U + g e3 + (k_t/m) v, eq (9) reads A = (u/m) b3. Projecting on the heading gives
//! (13)/(20) for θ, (16)/(17)/(19) for φ and (12)/(18) or (15) for u: with
//! b3 = (cφsθcψ + sφsψ, cφsθsψ − sφcψ, cφcθ), A1 cψ + A2 sψ = (u/m) cφ sθ, A3 = (u/m) cφ cθ and
//! A1 sψ − A2 cψ = (u/m) sφ.

use super::frames::Attitude;
use super::V3;

/// The outer loop's model of the vehicle: m and k_t are known (only the attitude parameters
/// are "unknown" in the paper).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehicleModel {
    pub mass: f64,
    pub gravity: f64,
    /// k_t, N·s/m.
    pub drag: f64,
}

impl Default for VehicleModel {
    fn default() -> Self {
        Self { mass: 2.4, gravity: 9.8, drag: 0.95 }
    }
}

/// Which velocity the drag compensation in A uses. The paper prints the desired velocities in
/// (19)-(20) but the actual η̇1 in (8)-(18); with the desired ones the loop is the PD loop with
/// K_D + k_t/m instead of K_D, still stable.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DragVelocity {
    /// The measured η̇1, consistent with (8)-(18): the translational loop is exactly η̈1 = U.
    #[default]
    Actual,
    /// The desired η̇1d, as (19)-(20) print it.
    Desired,
}

/// How the total thrust is computed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ThrustMode {
    /// u = m A·b3(η2) with the measured attitude, eq (18).
    #[default]
    Projection,
    /// u = m ‖A‖, eq (15).
    Norm,
}

/// Optional limits on the extraction (none in the paper).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ThrustLimits {
    /// Lower clamp on u, N.
    pub min_thrust: Option<f64>,
    /// Largest tilt, rad: the horizontal part of A is scaled down to fit.
    pub max_tilt: Option<f64>,
}

/// Output of the thrust/attitude extraction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThrustAttitude {
    /// u, N.
    pub thrust: f64,
    /// φd, rad (eq 19).
    pub roll: f64,
    /// θd, rad (eq 20).
    pub pitch: f64,
}

/// The desired heading ψd with its sine and cosine, which eqs (19)-(20) project A on. A caller
/// that evaluates the loop often at one ψd (constant in the paper's study) computes them once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Heading {
    /// ψd, rad.
    pub yaw: f64,
    pub sin: f64,
    pub cos: f64,
}

impl Heading {
    #[inline]
    pub fn new(yaw: f64) -> Self {
        let (sin, cos) = yaw.sin_cos();
        Self { yaw, sin, cos }
    }

    /// The heading of `yaw`: `self` when `yaw` is `self.yaw` bit for bit, else computed.
    #[inline]
    pub fn reuse_or_new(&self, yaw: f64) -> Self {
        if yaw.to_bits() == self.yaw.to_bits() {
            *self
        } else {
            Self::new(yaw)
        }
    }
}

/// Computes u, φd and θd.
///
/// `drag_velocity` is the velocity used in A (actual or desired), `heading` is ψd, `attitude`
/// the measured attitude (for eq 18). `min_thrust` clamps u from below (`None`: unclamped).
#[inline]
pub fn thrust_and_attitude(
    model: &VehicleModel,
    mode: ThrustMode,
    u_virtual: &V3,
    drag_velocity: &V3,
    heading: &Heading,
    attitude: &Attitude,
    limits: &ThrustLimits,
) -> ThrustAttitude {
    let ThrustLimits { min_thrust, max_tilt } = *limits;
    let mut a = u_virtual + drag_velocity * (model.drag / model.mass);
    a.z += model.gravity;
    if let Some(tilt) = max_tilt {
        let horizontal = (a.x * a.x + a.y * a.y).sqrt();
        let limit = a.z.max(0.1 * model.gravity) * tilt.tan();
        if horizontal > limit {
            a.x *= limit / horizontal;
            a.y *= limit / horizontal;
        }
        a.z = a.z.max(0.1 * model.gravity);
    }
    let norm = a.norm();
    let (s, c) = (heading.sin, heading.cos);
    let pitch = (a.x * c + a.y * s).atan2(a.z); // (20)
    let roll = if norm > 0.0 { ((a.x * s - a.y * c) / norm).clamp(-1.0, 1.0).asin() } else { 0.0 }; // (19)
    let mut thrust = match mode {
        ThrustMode::Projection => model.mass * a.dot(&attitude.body_z()), // (18)
        ThrustMode::Norm => model.mass * norm,                            // (15)
    };
    if let Some(lo) = min_thrust {
        thrust = thrust.max(lo);
    }
    ThrustAttitude { thrust, roll, pitch }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Forward check: the attitude and thrust found from A must reproduce A = (u/m) b3.
    #[test]
    fn extraction_inverts_eq_9() {
        let model = VehicleModel::default();
        for (u, yaw) in [(V3::new(1.0, -2.0, 0.5), 0.3), (V3::new(-3.0, 0.4, -2.0), -2.5), (V3::zeros(), 1.0)] {
            let v = V3::new(0.5, -0.2, 0.1);
            let ta = thrust_and_attitude(
                &model,
                ThrustMode::Norm,
                &u,
                &v,
                &Heading::new(yaw),
                &Attitude::new(&V3::zeros()),
                &ThrustLimits::default(),
            );
            let b3 = Attitude::new(&V3::new(ta.roll, ta.pitch, yaw)).body_z();
            let mut a = u + v * (model.drag / model.mass);
            a.z += model.gravity;
            assert!((b3 * ta.thrust / model.mass - a).norm() < 1e-12);
            // With the attitude tracked, the projection (18) equals the norm (15).
            let att = Attitude::new(&V3::new(ta.roll, ta.pitch, yaw));
            let proj = thrust_and_attitude(
                &model,
                ThrustMode::Projection,
                &u,
                &v,
                &Heading::new(yaw),
                &att,
                &ThrustLimits::default(),
            );
            assert!((proj.thrust - ta.thrust).abs() < 1e-12);
        }
    }

    #[test]
    fn hover_needs_m_g_and_level_attitude() {
        let model = VehicleModel::default();
        let ta = thrust_and_attitude(
            &model,
            ThrustMode::Projection,
            &V3::zeros(),
            &V3::zeros(),
            &Heading::new(0.0),
            &Attitude::new(&V3::zeros()),
            &ThrustLimits::default(),
        );
        assert!((ta.thrust - 2.4 * 9.8).abs() < 1e-12 && ta.roll == 0.0 && ta.pitch == 0.0);
    }

    #[test]
    fn the_tilt_limit_scales_the_horizontal_demand_only() {
        let model = VehicleModel::default();
        let limits = ThrustLimits { min_thrust: None, max_tilt: Some(35f64.to_radians()) };
        let u = V3::new(20.0, 0.0, 0.0); // would tilt 64 degrees
        let ta = thrust_and_attitude(
            &model,
            ThrustMode::Norm,
            &u,
            &V3::zeros(),
            &Heading::new(0.0),
            &Attitude::new(&V3::zeros()),
            &limits,
        );
        assert!((ta.pitch - 35f64.to_radians()).abs() < 1e-12, "{}", ta.pitch.to_degrees());
        assert!((ta.thrust * ta.pitch.cos() - model.mass * model.gravity).abs() < 1e-9, "vertical thrust kept");
    }
}
