//! Glue between the parameter registry and the controller configuration: which parameter sets
//! which field of [`ControlConfig`].

use crate::control::guard::GuardConfig;
use crate::control::hover::HoverConfig;
use crate::control::mixer::Mixer;
use crate::control::rate::{AsmcBounds, AsmcLaw, Chi, Drho3, EstimateBounds, Interval, RateKind};
use crate::control::thrust::{DragVelocity, ThrustMode};
use crate::control::{ControlConfig, V3};
use crate::params::{Param, ParamStore};
use Param as P;

/// One gain per axis (p, q, r or x, y, z).
fn axes(s: &ParamStore, params: [Param; 3]) -> V3 {
    V3::new(s.get(params[0]), s.get(params[1]), s.get(params[2]))
}

/// A parameter whose value 0 means "off".
fn optional(v: f64) -> Option<f64> {
    (v > 0.0).then_some(v)
}

fn flag(s: &ParamStore, p: Param) -> bool {
    s.get(p) as i32 == 1
}

/// The controller configuration the parameters describe.
pub fn control_config(s: &ParamStore) -> ControlConfig {
    let mut c = ControlConfig {
        rate_kind: RateKind::from_index(s.get(P::RATE_CTRL) as i32).unwrap_or_default(),
        ..Default::default()
    };
    let inertia = axes(s, [P::AC_I_X, P::AC_I_Y, P::AC_I_Z]);
    let chi = optional(s.get(P::AC_CHI_EPS)).map_or(Chi::Sign, Chi::Sat);
    let (k1, k2) = (axes(s, [P::AC_K1_P, P::AC_K1_Q, P::AC_K1_R]), axes(s, [P::AC_K2_P, P::AC_K2_Q, P::AC_K2_R]));
    c.ecaa.k1 = k1;
    c.ecaa.k2 = k2;
    c.ecaa.gamma1 = axes(s, [P::ECAA_G1_P, P::ECAA_G1_Q, P::ECAA_G1_R]);
    c.ecaa.gamma2 = axes(s, [P::ECAA_G2_P, P::ECAA_G2_Q, P::ECAA_G2_R]);
    c.ecaa.gamma3 = axes(s, [P::ECAA_G3_P, P::ECAA_G3_Q, P::ECAA_G3_R]);
    c.ecaa.inertia_guess = inertia;
    c.ecaa.chi = chi;
    c.ecaa.w3_floor = optional(s.get(P::ECAA_W3_MIN));
    c.new_scheme.k1 = k1;
    c.new_scheme.k2 = k2;
    c.new_scheme.lambda1 = axes(s, [P::NEW_L1_P, P::NEW_L1_Q, P::NEW_L1_R]);
    c.new_scheme.lambda2 = axes(s, [P::NEW_L2_P, P::NEW_L2_Q, P::NEW_L2_R]);
    c.new_scheme.lambda3 = axes(s, [P::NEW_L3_P, P::NEW_L3_Q, P::NEW_L3_R]);
    c.new_scheme.inertia_guess = inertia;
    c.new_scheme.chi = chi;
    c.new_scheme.drho3 = match s.get(P::NEW_DRHO3) as i32 {
        1 => Drho3::ExactOwnAxis,
        2 => Drho3::Full,
        _ => Drho3::Paper,
    };
    c.new_scheme.w3_floor = optional(s.get(P::NEW_W3_MIN));
    c.asmc.c = axes(s, [P::ASMC_C_P, P::ASMC_C_Q, P::ASMC_C_R]);
    c.asmc.gamma = V3::repeat(s.get(P::ASMC_GAMMA));
    c.asmc.eps = V3::repeat(s.get(P::ASMC_EPS));
    c.asmc.mu = V3::repeat(s.get(P::ASMC_MU));
    c.asmc.gain0 = V3::repeat(s.get(P::ASMC_K0));
    c.asmc.law = if flag(s, P::ASMC_LAW) { AsmcLaw::Huang } else { AsmcLaw::Plestan };
    c.asmc.boundary_layer = optional(s.get(P::ASMC_PHI));
    c.asmc.inertia_nominal = inertia;
    c.pid.kp = axes(s, [P::PID_P_P, P::PID_P_Q, P::PID_P_R]);
    c.pid.ki = axes(s, [P::PID_I_P, P::PID_I_Q, P::PID_I_R]);
    c.pid.kd = axes(s, [P::PID_D_P, P::PID_D_Q, P::PID_D_R]);
    c.pid.derivative_filter = s.get(P::PID_D_TF);
    c.pid.integral_limit = s.get(P::PID_I_LIM);
    c.pid.inertia_nominal = inertia;
    c.position.kp = axes(s, [P::PD_KP_X, P::PD_KP_Y, P::PD_KP_Z]);
    c.position.kd = axes(s, [P::PD_KD_X, P::PD_KD_Y, P::PD_KD_Z]);
    c.attitude.k_eta = axes(s, [P::ATT_K_ROLL, P::ATT_K_PITCH, P::ATT_K_YAW]);
    c.attitude.filter_time = s.get(P::ATT_TF);
    c.attitude.feedforward = s.get(P::ATT_FF) != 0.0;
    c.attitude.feedforward_limit = match s.get(P::ATT_FF_MAX) {
        limit if limit > 0.0 => limit,
        _ => f64::INFINITY,
    };
    c.drag_velocity = if flag(s, P::CTRL_DRAG_VEL) { DragVelocity::Desired } else { DragVelocity::Actual };
    c.thrust = if flag(s, P::CTRL_THR_MODE) { ThrustMode::Norm } else { ThrustMode::Projection };
    c.min_thrust = (s.get(P::CTRL_THR_MIN) >= 0.0).then(|| s.get(P::CTRL_THR_MIN));
    c.model.mass = s.get(P::VEH_MASS);
    c.model.drag = s.get(P::VEH_DRAG);
    c.model.gravity = s.get(P::VEH_GRAVITY);
    c.max_tilt = Some(s.get(P::MPC_TILTMAX_AIR).to_radians());
    c.hover = flag(s, P::MPC_USE_HTE).then(|| {
        let (kp, kd) = (c.position.kp.z, c.position.kd.z);
        HoverConfig::new(s.get(P::MPC_HTE_GAIN), kp, kd, s.get(P::MPC_HTE_RANGE), c.model.gravity)
    });
    safety_limits(s, &mut c);
    c
}

/// The airframe's mixer as the parameters describe it.
pub fn mixer(s: &ParamStore) -> Mixer {
    Mixer {
        arm_length: s.get(P::MIX_ARM_LEN),
        max_thrust: s.get(P::MIX_THR_MAX),
        yaw_moment_ratio: s.get(P::MIX_YAW_KM),
        thrust_model_factor: s.get(P::THR_MDL_FAC),
    }
}

/// The flying safety limits of the rate loop: ν2d clamped to PX4's MC_*RATE_MAX, the
/// adaptive estimates projected onto their boxes (AC_BOUND_EN), the rate-law guard
/// (AC_GUARD_EN). README "Safety limits of the rate loop" justifies the boxes.
fn safety_limits(s: &ParamStore, c: &mut ControlConfig) {
    let rate_max = axes(s, [P::MC_ROLLRATE_MAX, P::MC_PITCHRATE_MAX, P::MC_YAWRATE_MAX]).map(f64::to_radians);
    c.rate_limit = Some(rate_max);
    if flag(s, P::AC_BOUND_EN) {
        let (inertia, range) = (axes(s, [P::AC_I_X, P::AC_I_Y, P::AC_I_Z]), s.get(P::AC_I_RANGE));
        // The largest angular acceleration the rotors give the guessed airframe, and any
        // airframe of the inertia range [I/k, k I].
        let authority = mixer(s).torque_authority().component_div(&inertia);
        let bounds = EstimateBounds {
            w1: Interval::symmetric(V3::repeat(s.get(P::AC_W1_MAX))),
            w2: Interval::symmetric(optional(s.get(P::AC_W2_MAX)).map_or(authority, V3::repeat)),
            w3: Interval::within_factor(inertia, range),
            nu_hat: Interval::symmetric(rate_max),
        };
        c.ecaa.bounds = Some(bounds);
        c.new_scheme.bounds = Some(bounds);
        let gain_max = optional(s.get(P::ASMC_K_MAX)).map_or(authority * range, V3::repeat);
        c.asmc.bounds = Some(AsmcBounds { gain_max, rates: bounds.nu_hat });
    }
    c.guard = flag(s, P::AC_GUARD_EN).then(|| GuardConfig {
        error_threshold: s.get(P::AC_GUARD_ERR),
        error_time: s.get(P::AC_GUARD_ERR_T),
        bound_time: s.get(P::AC_GUARD_BND_T),
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::paper_gains::{paper_config, GainAssignment, GainSet};
    use crate::params::file;

    /// `c` with every REAL32-backed number rounded to f32, as the parameters hold it.
    fn as_f32(c: &ControlConfig) -> ControlConfig {
        let r = |v: V3| v.map(|x| x as f32 as f64);
        let mut c = c.clone();
        for v in [
            &mut c.ecaa.k1,
            &mut c.ecaa.k2,
            &mut c.ecaa.gamma1,
            &mut c.ecaa.gamma2,
            &mut c.ecaa.gamma3,
            &mut c.ecaa.inertia_guess,
            &mut c.new_scheme.k1,
            &mut c.new_scheme.k2,
            &mut c.new_scheme.lambda1,
            &mut c.new_scheme.lambda2,
            &mut c.new_scheme.lambda3,
            &mut c.new_scheme.inertia_guess,
            &mut c.asmc.c,
            &mut c.asmc.gamma,
            &mut c.asmc.eps,
            &mut c.asmc.mu,
            &mut c.asmc.gain0,
            &mut c.asmc.inertia_nominal,
            &mut c.pid.kp,
            &mut c.pid.ki,
            &mut c.pid.kd,
            &mut c.pid.inertia_nominal,
            &mut c.position.kp,
            &mut c.position.kd,
            &mut c.attitude.k_eta,
        ] {
            *v = r(*v);
        }
        c.attitude.filter_time = c.attitude.filter_time as f32 as f64;
        c.pid.derivative_filter = c.pid.derivative_filter as f32 as f64;
        c.pid.integral_limit = c.pid.integral_limit as f32 as f64;
        c.model.mass = c.model.mass as f32 as f64;
        c.model.drag = c.model.drag as f32 as f64;
        c.model.gravity = c.model.gravity as f32 as f64;
        c
    }

    fn load(name: &str) -> ControlConfig {
        let mut s = ParamStore::default();
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("params").join(name);
        file::load(&mut s, &path).unwrap_or_else(|e| panic!("{e}"));
        control_config(&s)
    }

    #[test]
    fn shipped_paper_params_files_hold_the_papers_gains() {
        for (file, set, kind) in [
            ("paper_eq45_ecaa_scenario1.params", GainSet::Scenario1, RateKind::Ecaa),
            ("paper_eq46_new_scenario1.params", GainSet::Scenario1, RateKind::NewScheme),
            ("paper_eq48_ecaa_scenario2.params", GainSet::Scenario2, RateKind::Ecaa),
            ("paper_eq49_new_scenario2.params", GainSet::Scenario2, RateKind::NewScheme),
        ] {
            let mut expect = as_f32(&paper_config(set, GainAssignment::SentenceAttribution));
            expect.rate_kind = kind;
            let got = load(file);
            // Each file carries one scheme's set; the other scheme keeps the registry default.
            match kind {
                RateKind::Ecaa => expect.new_scheme = got.new_scheme,
                _ => expect.ecaa = got.ecaa,
            }
            // Flying limits, not part of the paper.
            expect.max_tilt = got.max_tilt;
            expect.rate_limit = got.rate_limit;
            expect.guard = got.guard;
            expect.ecaa.bounds = got.ecaa.bounds;
            expect.new_scheme.bounds = got.new_scheme.bounds;
            expect.asmc.bounds = got.asmc.bounds;
            assert_eq!(got, expect, "{file}");
        }
    }
}
