//! Every option of the cascade, with the paper-faithful defaults: where the paper is silent or
//! ambiguous, the alternative readings stay selectable here.

use super::attitude::AttitudeGains;
use super::guard::GuardConfig;
use super::hover::HoverConfig;
use super::position::PositionGains;
use super::rate::{Asmc, Ecaa, NewScheme, Pid, RateController, RateKind};
use super::thrust::{DragVelocity, ThrustMode, VehicleModel};
use super::V3;

/// The whole controller configuration.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ControlConfig {
    /// m, g, k_t as the outer loop knows them.
    pub model: VehicleModel,
    /// K_P, K_D of eq (7).
    pub position: PositionGains,
    /// Velocity used in the drag compensation (default: actual).
    pub drag_velocity: DragVelocity,
    /// Thrust from eq (18) (default) or eq (15).
    pub thrust: ThrustMode,
    /// Lower clamp on u, N (`None`: the paper's unclamped thrust).
    pub min_thrust: Option<f64>,
    /// Largest tilt the outer loop may ask for, rad (`None`: the paper's unlimited loop). The
    /// horizontal part of A is scaled down to fit; a safety limit for flying, not in the paper.
    pub max_tilt: Option<f64>,
    /// K_η, T_f, feed-forward of the attitude → rate conversion.
    pub attitude: AttitudeGains,
    /// Largest |ν2d| per axis (p, q, r), rad/s, applied to ν2d before the rate law and to the
    /// yaw-rate feed-forward (`None`: the paper's unlimited loop). Flying: PX4's
    /// MC_ROLLRATE_MAX, MC_PITCHRATE_MAX, MC_YAWRATE_MAX. A non-finite ν2d becomes 0.
    pub rate_limit: Option<V3>,
    /// The guard that hands an adaptive rate law over to the PID law (`None`: off, as in the
    /// paper's study). The pilot runs it; see [`super::guard`].
    pub guard: Option<GuardConfig>,
    /// The vertical integral action on the altitude error (`None`: off, the paper's PD loop).
    /// The pilot runs it and adds its estimate to U_z; see [`super::hover`].
    pub hover: Option<HoverConfig>,
    /// Which rate law flies.
    pub rate_kind: RateKind,
    pub ecaa: Ecaa,
    pub new_scheme: NewScheme,
    pub asmc: Asmc,
    pub pid: Pid,
}

impl ControlConfig {
    /// The selected rate law with its gains.
    pub fn rate_controller(&self) -> RateController {
        self.rate_controller_of(self.rate_kind)
    }

    /// Any rate law with the gains of this configuration.
    pub fn rate_controller_of(&self, kind: RateKind) -> RateController {
        match kind {
            RateKind::Pid => RateController::Pid(self.pid),
            RateKind::Ecaa => RateController::Ecaa(self.ecaa),
            RateKind::NewScheme => RateController::NewScheme(self.new_scheme),
            RateKind::Asmc => RateController::Asmc(self.asmc),
        }
    }
}
