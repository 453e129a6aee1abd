//! Glue between the parameter registry and the controller configuration: which parameter sets
//! which field of [`ControlConfig`].

use crate::control::rate::{AsmcLaw, Chi, Drho3, RateKind};
use crate::control::thrust::{DragVelocity, ThrustMode};
use crate::control::{ControlConfig, V3};
use crate::params::ParamStore;

fn axes(s: &ParamStore, prefix: &str, suffixes: [&str; 3]) -> V3 {
    V3::new(
        s.get(&format!("{prefix}{}", suffixes[0])),
        s.get(&format!("{prefix}{}", suffixes[1])),
        s.get(&format!("{prefix}{}", suffixes[2])),
    )
}

fn pqr(s: &ParamStore, prefix: &str) -> V3 {
    axes(s, prefix, ["_P", "_Q", "_R"])
}

fn xyz(s: &ParamStore, prefix: &str) -> V3 {
    axes(s, prefix, ["_X", "_Y", "_Z"])
}

fn optional(v: f64) -> Option<f64> {
    (v > 0.0).then_some(v)
}

/// The controller configuration the parameters describe.
pub fn control_config(s: &ParamStore) -> ControlConfig {
    let mut c = ControlConfig {
        rate_kind: RateKind::from_index(s.get("RATE_CTRL") as i32).unwrap_or_default(),
        ..Default::default()
    };
    let inertia = xyz(s, "AC_I");
    let chi = optional(s.get("AC_CHI_EPS")).map_or(Chi::Sign, Chi::Sat);
    let (k1, k2) = (pqr(s, "AC_K1"), pqr(s, "AC_K2"));
    c.ecaa.k1 = k1;
    c.ecaa.k2 = k2;
    c.ecaa.gamma1 = pqr(s, "ECAA_G1");
    c.ecaa.gamma2 = pqr(s, "ECAA_G2");
    c.ecaa.gamma3 = pqr(s, "ECAA_G3");
    c.ecaa.inertia_guess = inertia;
    c.ecaa.chi = chi;
    c.ecaa.w3_floor = optional(s.get("ECAA_W3_MIN"));
    c.new_scheme.k1 = k1;
    c.new_scheme.k2 = k2;
    c.new_scheme.lambda1 = pqr(s, "NEW_L1");
    c.new_scheme.lambda2 = pqr(s, "NEW_L2");
    c.new_scheme.lambda3 = pqr(s, "NEW_L3");
    c.new_scheme.inertia_guess = inertia;
    c.new_scheme.chi = chi;
    c.new_scheme.drho3 = match s.get("NEW_DRHO3") as i32 {
        1 => Drho3::ExactOwnAxis,
        2 => Drho3::Full,
        _ => Drho3::Paper,
    };
    c.new_scheme.w3_floor = optional(s.get("NEW_W3_MIN"));
    c.asmc.c = pqr(s, "ASMC_C");
    c.asmc.gamma = V3::repeat(s.get("ASMC_GAMMA"));
    c.asmc.eps = V3::repeat(s.get("ASMC_EPS"));
    c.asmc.mu = V3::repeat(s.get("ASMC_MU"));
    c.asmc.gain0 = V3::repeat(s.get("ASMC_K0"));
    c.asmc.law = if s.get("ASMC_LAW") as i32 == 1 { AsmcLaw::Huang } else { AsmcLaw::Plestan };
    c.asmc.boundary_layer = optional(s.get("ASMC_PHI"));
    c.asmc.inertia_nominal = inertia;
    c.pid.kp = pqr(s, "PID_P");
    c.pid.ki = pqr(s, "PID_I");
    c.pid.kd = pqr(s, "PID_D");
    c.pid.derivative_filter = s.get("PID_D_TF");
    c.pid.integral_limit = s.get("PID_I_LIM");
    c.pid.inertia_nominal = inertia;
    c.position.kp = xyz(s, "PD_KP");
    c.position.kd = xyz(s, "PD_KD");
    c.attitude.k_eta = V3::new(s.get("ATT_K_ROLL"), s.get("ATT_K_PITCH"), s.get("ATT_K_YAW"));
    c.attitude.filter_time = s.get("ATT_TF");
    c.attitude.feedforward = s.get("ATT_FF") != 0.0;
    c.drag_velocity = if s.get("CTRL_DRAG_VEL") as i32 == 1 { DragVelocity::Desired } else { DragVelocity::Actual };
    c.thrust = if s.get("CTRL_THR_MODE") as i32 == 1 { ThrustMode::Norm } else { ThrustMode::Projection };
    c.min_thrust = (s.get("CTRL_THR_MIN") >= 0.0).then(|| s.get("CTRL_THR_MIN"));
    c.model.mass = s.get("VEH_MASS");
    c.model.drag = s.get("VEH_DRAG");
    c.model.gravity = s.get("VEH_GRAVITY");
    c.max_tilt = Some(s.get("MPC_TILTMAX_AIR").to_radians());
    c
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
            expect.max_tilt = got.max_tilt; // a flying limit, not part of the paper
            assert_eq!(got, expect, "{file}");
        }
    }
}
