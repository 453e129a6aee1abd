//! Every option of the cascade, with the paper-faithful defaults: where the paper is silent or
//! ambiguous, the alternative readings stay selectable here.

use super::attitude::AttitudeGains;
use super::position::PositionGains;
use super::rate::{Asmc, Ecaa, NewScheme, Pid, RateController, RateKind};
use super::thrust::{DragVelocity, ThrustMode, VehicleModel};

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
