//! The parameter table. Order is the MAVLink `param_index` and must only ever be appended to.
//!
//! Axis suffixes: `_P/_Q/_R` are the body-rate axes p, q, r; `_X/_Y/_Z` the position axes.

use super::{ParamDef, ParamType::Int32 as I, ParamType::Real32 as F};

const fn p(
    name: &'static str,
    kind: super::ParamType,
    default: f64,
    min: f64,
    max: f64,
    unit: &'static str,
    description: &'static str,
) -> ParamDef {
    ParamDef { name, kind, default, min, max, unit, description }
}

/// Every parameter, in index order. Defaults: the paper's scenario 1 (gains 45/46).
pub static DEFINITIONS: &[ParamDef] = &[
    // Rate-loop selection and shared adaptive gains (Theorems 3.1 and 3.2).
    p("RATE_CTRL", I, 1.0, 0.0, 3.0, "", "Rate controller: 0 PID, 1 ECAA (Thm 3.1), 2 new scheme (Thm 3.2), 3 ASMC"),
    p("AC_K1_P", F, 900.0, 0.0, 1e5, "1/s", "K1 (eqs 23, 26, 33), roll-rate axis"),
    p("AC_K1_Q", F, 1200.0, 0.0, 1e5, "1/s", "K1 (eqs 23, 26, 33), pitch-rate axis"),
    p("AC_K1_R", F, 1500.0, 0.0, 1e5, "1/s", "K1 (eqs 23, 26, 33), yaw-rate axis"),
    p("AC_K2_P", F, 0.1333e-3, 0.0, 100.0, "rad/s^2", "K2, robust term K2 chi (eqs 26, 33), roll-rate axis"),
    p("AC_K2_Q", F, 0.4e-3, 0.0, 100.0, "rad/s^2", "K2, robust term K2 chi (eqs 26, 33), pitch-rate axis"),
    p("AC_K2_R", F, 0.02e-3, 0.0, 100.0, "rad/s^2", "K2, robust term K2 chi (eqs 26, 33), yaw-rate axis"),
    p("AC_CHI_EPS", F, 0.0, 0.0, 10.0, "rad/s", "chi boundary layer: 0 = sgn (paper), > 0 = sat(x/eps)"),
    p(
        "AC_I_X",
        F,
        0.16,
        1e-4,
        100.0,
        "kg m^2",
        "Initial inertia guess Ix (w3 estimate at t = 0; nominal for ASMC/PID)",
    ),
    p("AC_I_Y", F, 0.16, 1e-4, 100.0, "kg m^2", "Initial inertia guess Iy"),
    p("AC_I_Z", F, 0.32, 1e-4, 100.0, "kg m^2", "Initial inertia guess Iz"),
    // ECAA adaptation gains, eq (27) (printed as Lambda in eq 45: control.md 5).
    p("ECAA_G1_P", F, 100.0, 0.0, 1e6, "", "ECAA Gamma1 (w1 adaptation, eq 27), p"),
    p("ECAA_G1_Q", F, 100.0, 0.0, 1e6, "", "ECAA Gamma1, q"),
    p("ECAA_G1_R", F, 100.0, 0.0, 1e6, "", "ECAA Gamma1, r"),
    p("ECAA_G2_P", F, 10.0, 0.0, 1e6, "", "ECAA Gamma2 (w2 adaptation, eq 27), p"),
    p("ECAA_G2_Q", F, 10.0, 0.0, 1e6, "", "ECAA Gamma2, q"),
    p("ECAA_G2_R", F, 10.0, 0.0, 1e6, "", "ECAA Gamma2, r"),
    p("ECAA_G3_P", F, 100.0, 0.0, 1e6, "", "ECAA Gamma3 (inertia adaptation, eq 27), p"),
    p("ECAA_G3_Q", F, 100.0, 0.0, 1e6, "", "ECAA Gamma3, q"),
    p("ECAA_G3_R", F, 100.0, 0.0, 1e6, "", "ECAA Gamma3, r"),
    p("ECAA_W3_MIN", F, 0.0, 0.0, 100.0, "kg m^2", "ECAA projection floor on the inertia estimate (0 = off, paper)"),
    // New-scheme gains, eq (35) (printed as Gamma in eq 46: control.md 5).
    p("NEW_L1_P", F, 5.0, 0.0, 1e6, "", "New scheme Lambda1 (rho1, eq 35), p"),
    p("NEW_L1_Q", F, 5.0, 0.0, 1e6, "", "New scheme Lambda1, q"),
    p("NEW_L1_R", F, 5.0, 0.0, 1e6, "", "New scheme Lambda1, r"),
    p("NEW_L2_P", F, 0.1, 0.0, 1e6, "", "New scheme Lambda2 (rho2, eq 35), p"),
    p("NEW_L2_Q", F, 0.1, 0.0, 1e6, "", "New scheme Lambda2, q"),
    p("NEW_L2_R", F, 0.1, 0.0, 1e6, "", "New scheme Lambda2, r"),
    p("NEW_L3_P", F, 1e-3, 0.0, 1e3, "", "New scheme Lambda3 (rho3, eq 35), p"),
    p("NEW_L3_Q", F, 1e-3, 0.0, 1e3, "", "New scheme Lambda3, q"),
    p("NEW_L3_R", F, 1e-3, 0.0, 1e3, "", "New scheme Lambda3, r"),
    p(
        "NEW_DRHO3",
        I,
        0.0,
        0.0,
        2.0,
        "",
        "d(rho3)/d(nu) in eq 34: 0 paper (S frozen), 1 exact own-axis, 2 full Jacobian",
    ),
    p("NEW_W3_MIN", F, 0.0, 0.0, 100.0, "kg m^2", "New scheme floor on theta3 in the torque (0 = off, paper)"),
    // ASMC baseline (control.md 6).
    p("ASMC_C_P", F, 900.0, 0.0, 1e5, "1/s", "ASMC sliding gain c, p"),
    p("ASMC_C_Q", F, 1200.0, 0.0, 1e5, "1/s", "ASMC sliding gain c, q"),
    p("ASMC_C_R", F, 1500.0, 0.0, 1e5, "1/s", "ASMC sliding gain c, r"),
    p("ASMC_GAMMA", F, 2000.0, 0.0, 1e7, "", "ASMC switching-gain adaptation gamma (all axes)"),
    p("ASMC_EPS", F, 2e-4, 0.0, 10.0, "rad/s", "ASMC band epsilon of Plestan's law"),
    p("ASMC_MU", F, 0.01, 0.0, 100.0, "rad/s^2", "ASMC floor mu of the switching gain"),
    p("ASMC_K0", F, 0.1, 0.0, 100.0, "rad/s^2", "ASMC initial switching gain"),
    p("ASMC_LAW", I, 0.0, 0.0, 1.0, "", "ASMC gain law: 0 Plestan 2010, 1 Huang 2008"),
    p("ASMC_PHI", F, 0.0, 0.0, 10.0, "rad/s", "ASMC boundary layer: 0 = sgn, > 0 = sat(s/phi)"),
    // PID baseline.
    p("PID_P_P", F, 900.0, 0.0, 1e5, "1/s", "PID rate loop proportional gain, p"),
    p("PID_P_Q", F, 1200.0, 0.0, 1e5, "1/s", "PID proportional gain, q"),
    p("PID_P_R", F, 1500.0, 0.0, 1e5, "1/s", "PID proportional gain, r"),
    p("PID_I_P", F, 18000.0, 0.0, 1e7, "1/s^2", "PID integral gain, p"),
    p("PID_I_Q", F, 24000.0, 0.0, 1e7, "1/s^2", "PID integral gain, q"),
    p("PID_I_R", F, 30000.0, 0.0, 1e7, "1/s^2", "PID integral gain, r"),
    p("PID_D_P", F, 0.0, 0.0, 100.0, "", "PID derivative gain, p"),
    p("PID_D_Q", F, 0.0, 0.0, 100.0, "", "PID derivative gain, q"),
    p("PID_D_R", F, 0.0, 0.0, 100.0, "", "PID derivative gain, r"),
    p("PID_D_TF", F, 0.002, 1e-5, 1.0, "s", "PID derivative filter time constant"),
    p("PID_I_LIM", F, 0.5, 0.0, 100.0, "rad", "PID integrator limit (sampled mode)"),
    // Outer loop: virtual PD (eq 7), thrust/attitude extraction (eqs 13-20), attitude -> rate.
    p("PD_KP_X", F, 10.0, 0.0, 1e3, "1/s^2", "Position PD K_P (eq 7), x"),
    p("PD_KP_Y", F, 10.0, 0.0, 1e3, "1/s^2", "Position PD K_P, y"),
    p("PD_KP_Z", F, 10.0, 0.0, 1e3, "1/s^2", "Position PD K_P, z"),
    p("PD_KD_X", F, 10.0, 0.0, 1e3, "1/s", "Position PD K_D (eq 7), x"),
    p("PD_KD_Y", F, 10.0, 0.0, 1e3, "1/s", "Position PD K_D, y"),
    p("PD_KD_Z", F, 10.0, 0.0, 1e3, "1/s", "Position PD K_D, z"),
    p("ATT_K_ROLL", F, 20.0, 0.0, 1e3, "1/s", "Attitude to rate gain K_eta, roll"),
    p("ATT_K_PITCH", F, 20.0, 0.0, 1e3, "1/s", "Attitude to rate gain K_eta, pitch"),
    p("ATT_K_YAW", F, 20.0, 0.0, 1e3, "1/s", "Attitude to rate gain K_eta, yaw"),
    p("ATT_TF", F, 0.01, 1e-4, 1.0, "s", "Dirty-derivative time constant T_f of the attitude feed-forward"),
    p("ATT_FF", I, 1.0, 0.0, 1.0, "", "Attitude-rate feed-forward: 1 on, 0 only the yaw rate"),
    p("CTRL_DRAG_VEL", I, 0.0, 0.0, 1.0, "", "Drag compensation velocity: 0 actual (eqs 8-18), 1 desired (eqs 19-20)"),
    p("CTRL_THR_MODE", I, 0.0, 0.0, 1.0, "", "Thrust: 0 projection on the body axis (eq 18), 1 norm (eq 15)"),
    p("CTRL_THR_MIN", F, -1.0, -1.0, 1e3, "N", "Lower clamp on the total thrust (-1 = unclamped, paper)"),
    p("VEH_MASS", F, 2.4, 0.01, 1e3, "kg", "Vehicle mass m known to the outer loop (Table 1)"),
    p("VEH_DRAG", F, 0.95, 0.0, 1e3, "N s/m", "Translational drag k_t known to the outer loop (Table 1)"),
    p("VEH_GRAVITY", F, 9.8, 1.0, 20.0, "m/s^2", "Gravity g (Table 1)"),
];
