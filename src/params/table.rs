//! The parameter table. The order is the MAVLink `param_index` and must only ever be appended
//! to: ground stations cache parameters by index.
//!
//! Axis suffixes: `_P/_Q/_R` are the body-rate axes p, q, r; `_X/_Y/_Z` the position axes.
//!
//! Each line `NAME: type, default, min, max, "unit", "description";` becomes a variant
//! [`Param::NAME`] and an entry of [`DEFINITIONS`], so code names a parameter by a typed id and
//! a misspelt name does not compile.

use super::{ParamDef, ParamType};

macro_rules! parameters {
    ($( $(#[$attr:meta])* $name:ident : $kind:ident, $default:expr, $min:expr, $max:expr, $unit:expr, $description:expr; )*) => {
        /// Every parameter, named as a ground station sees it. The discriminant is its index.
        #[allow(non_camel_case_types)]
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        #[repr(u16)]
        pub enum Param {
            $( $(#[$attr])* $name, )*
        }

        impl Param {
            /// Every parameter, in index order.
            pub const ALL: &'static [Param] = &[ $( Param::$name, )* ];
        }

        /// Every parameter's definition, in index order (indexed by `Param as usize`).
        pub static DEFINITIONS: &[ParamDef] = &[
            $( ParamDef {
                name: stringify!($name),
                kind: ParamType::$kind,
                default: $default,
                min: $min,
                max: $max,
                unit: $unit,
                description: $description,
            }, )*
        ];
    };
}

// Defaults: the SITL set stable at a 1 kHz rate loop with the rotor plant (params/README.md);
// the paper's sets are in `params/paper_eq*.params`.
parameters! {
    // Rate-loop selection and shared adaptive gains (Theorems 3.1 and 3.2).
    RATE_CTRL: Int32, 1.0, 0.0, 3.0, "", "Rate controller: 0 PID, 1 ECAA (Thm 3.1), 2 new scheme (Thm 3.2), 3 ASMC";
    AC_K1_P: Real32, 25.0, 0.0, 1e5, "1/s", "K1 (eqs 23, 26, 33), roll-rate axis";
    AC_K1_Q: Real32, 25.0, 0.0, 1e5, "1/s", "K1 (eqs 23, 26, 33), pitch-rate axis";
    AC_K1_R: Real32, 10.0, 0.0, 1e5, "1/s", "K1 (eqs 23, 26, 33), yaw-rate axis";
    AC_K2_P: Real32, 0.01, 0.0, 100.0, "rad/s^2", "K2, robust term K2 chi (eqs 26, 33), roll-rate axis";
    AC_K2_Q: Real32, 0.01, 0.0, 100.0, "rad/s^2", "K2, robust term K2 chi (eqs 26, 33), pitch-rate axis";
    AC_K2_R: Real32, 0.01, 0.0, 100.0, "rad/s^2", "K2, robust term K2 chi (eqs 26, 33), yaw-rate axis";
    AC_CHI_EPS: Real32, 0.0, 0.0, 10.0, "rad/s", "chi boundary layer: 0 = sgn (paper), > 0 = sat(x/eps)";
    AC_I_X: Real32, 0.16, 1e-4, 100.0, "kg m^2", "Initial inertia guess Ix (w3 estimate at t = 0; nominal for ASMC/PID)";
    AC_I_Y: Real32, 0.16, 1e-4, 100.0, "kg m^2", "Initial inertia guess Iy";
    AC_I_Z: Real32, 0.32, 1e-4, 100.0, "kg m^2", "Initial inertia guess Iz";
    // ECAA adaptation gains Γ of eq (27). The paper prints the values of (45)/(48) under the
    // symbol Λ, but its sentences give them to ECAA's laws (26)-(27), and ECAA's gains are the
    // "higher" ones: the sentences are taken as right and the symbols as swapped.
    ECAA_G1_P: Real32, 0.1, 0.0, 1e6, "", "ECAA Gamma1 (w1 adaptation, eq 27), p";
    ECAA_G1_Q: Real32, 0.1, 0.0, 1e6, "", "ECAA Gamma1, q";
    ECAA_G1_R: Real32, 0.1, 0.0, 1e6, "", "ECAA Gamma1, r";
    ECAA_G2_P: Real32, 0.1, 0.0, 1e6, "", "ECAA Gamma2 (w2 adaptation, eq 27), p";
    ECAA_G2_Q: Real32, 0.1, 0.0, 1e6, "", "ECAA Gamma2, q";
    ECAA_G2_R: Real32, 0.1, 0.0, 1e6, "", "ECAA Gamma2, r";
    ECAA_G3_P: Real32, 0.05, 0.0, 1e6, "", "ECAA Gamma3 (inertia adaptation, eq 27), p";
    ECAA_G3_Q: Real32, 0.05, 0.0, 1e6, "", "ECAA Gamma3, q";
    ECAA_G3_R: Real32, 0.05, 0.0, 1e6, "", "ECAA Gamma3, r";
    ECAA_W3_MIN: Real32, 0.0, 0.0, 100.0, "kg m^2", "ECAA projection floor on the inertia estimate (0 = off, paper)";
    // New-scheme gains Λ of eq (35), printed as Γ in (46)/(49) (the swap above).
    NEW_L1_P: Real32, 0.1, 0.0, 1e6, "", "New scheme Lambda1 (rho1, eq 35), p";
    NEW_L1_Q: Real32, 0.1, 0.0, 1e6, "", "New scheme Lambda1, q";
    NEW_L1_R: Real32, 0.1, 0.0, 1e6, "", "New scheme Lambda1, r";
    NEW_L2_P: Real32, 0.05, 0.0, 1e6, "", "New scheme Lambda2 (rho2, eq 35), p";
    NEW_L2_Q: Real32, 0.05, 0.0, 1e6, "", "New scheme Lambda2, q";
    NEW_L2_R: Real32, 0.05, 0.0, 1e6, "", "New scheme Lambda2, r";
    NEW_L3_P: Real32, 1e-3, 0.0, 1e3, "", "New scheme Lambda3 (rho3, eq 35), p";
    NEW_L3_Q: Real32, 1e-3, 0.0, 1e3, "", "New scheme Lambda3, q";
    NEW_L3_R: Real32, 1e-3, 0.0, 1e3, "", "New scheme Lambda3, r";
    NEW_DRHO3: Int32, 0.0, 0.0, 2.0, "", "d(rho3)/d(nu) in eq 34: 0 paper (S frozen), 1 exact own-axis, 2 full Jacobian";
    NEW_W3_MIN: Real32, 0.0, 0.0, 100.0, "kg m^2", "New scheme floor on theta3 in the torque (0 = off, paper)";
    // ASMC baseline (the paper's reference for it is not available: a stand-in, see control/rate/asmc.rs).
    ASMC_C_P: Real32, 25.0, 0.0, 1e5, "1/s", "ASMC sliding gain c, p";
    ASMC_C_Q: Real32, 25.0, 0.0, 1e5, "1/s", "ASMC sliding gain c, q";
    ASMC_C_R: Real32, 10.0, 0.0, 1e5, "1/s", "ASMC sliding gain c, r";
    ASMC_GAMMA: Real32, 50.0, 0.0, 1e7, "", "ASMC switching-gain adaptation gamma (all axes)";
    ASMC_EPS: Real32, 0.01, 0.0, 10.0, "rad/s", "ASMC band epsilon of Plestan's law";
    ASMC_MU: Real32, 0.01, 0.0, 100.0, "rad/s^2", "ASMC floor mu of the switching gain";
    ASMC_K0: Real32, 0.1, 0.0, 100.0, "rad/s^2", "ASMC initial switching gain";
    ASMC_LAW: Int32, 0.0, 0.0, 1.0, "", "ASMC gain law: 0 Plestan 2010, 1 Huang 2008";
    ASMC_PHI: Real32, 0.05, 0.0, 10.0, "rad/s", "ASMC boundary layer: 0 = sgn, > 0 = sat(s/phi)";
    // PID baseline.
    PID_P_P: Real32, 25.0, 0.0, 1e5, "1/s", "PID rate loop proportional gain, p";
    PID_P_Q: Real32, 25.0, 0.0, 1e5, "1/s", "PID proportional gain, q";
    PID_P_R: Real32, 10.0, 0.0, 1e5, "1/s", "PID proportional gain, r";
    PID_I_P: Real32, 125.0, 0.0, 1e7, "1/s^2", "PID integral gain, p";
    PID_I_Q: Real32, 125.0, 0.0, 1e7, "1/s^2", "PID integral gain, q";
    PID_I_R: Real32, 50.0, 0.0, 1e7, "1/s^2", "PID integral gain, r";
    PID_D_P: Real32, 0.0, 0.0, 100.0, "", "PID derivative gain, p";
    PID_D_Q: Real32, 0.0, 0.0, 100.0, "", "PID derivative gain, q";
    PID_D_R: Real32, 0.0, 0.0, 100.0, "", "PID derivative gain, r";
    PID_D_TF: Real32, 0.002, 1e-5, 1.0, "s", "PID derivative filter time constant";
    PID_I_LIM: Real32, 0.5, 0.0, 100.0, "rad", "PID integrator limit (sampled mode)";
    // Outer loop: virtual PD (eq 7), thrust/attitude extraction (eqs 13-20), attitude -> rate.
    PD_KP_X: Real32, 1.0, 0.0, 1e3, "1/s^2", "Position PD K_P (eq 7), x";
    PD_KP_Y: Real32, 1.0, 0.0, 1e3, "1/s^2", "Position PD K_P, y";
    PD_KP_Z: Real32, 1.0, 0.0, 1e3, "1/s^2", "Position PD K_P, z";
    PD_KD_X: Real32, 2.0, 0.0, 1e3, "1/s", "Position PD K_D (eq 7), x";
    PD_KD_Y: Real32, 2.0, 0.0, 1e3, "1/s", "Position PD K_D, y";
    PD_KD_Z: Real32, 2.0, 0.0, 1e3, "1/s", "Position PD K_D, z";
    ATT_K_ROLL: Real32, 6.0, 0.0, 1e3, "1/s", "Attitude to rate gain K_eta, roll";
    ATT_K_PITCH: Real32, 6.0, 0.0, 1e3, "1/s", "Attitude to rate gain K_eta, pitch";
    ATT_K_YAW: Real32, 3.0, 0.0, 1e3, "1/s", "Attitude to rate gain K_eta, yaw";
    ATT_TF: Real32, 0.01, 1e-4, 1.0, "s", "Dirty-derivative time constant T_f of the attitude feed-forward";
    ATT_FF: Int32, 1.0, 0.0, 1.0, "", "Attitude-rate feed-forward: 1 on, 0 only the yaw rate";
    CTRL_DRAG_VEL: Int32, 0.0, 0.0, 1.0, "", "Drag compensation velocity: 0 actual (eqs 8-18), 1 desired (eqs 19-20)";
    CTRL_THR_MODE: Int32, 0.0, 0.0, 1.0, "", "Thrust: 0 projection on the body axis (eq 18), 1 norm (eq 15)";
    CTRL_THR_MIN: Real32, -1.0, -1.0, 1e3, "N", "Lower clamp on the total thrust (-1 = unclamped, paper)";
    VEH_MASS: Real32, 2.4, 0.01, 1e3, "kg", "Vehicle mass m known to the outer loop (Table 1)";
    VEH_DRAG: Real32, 0.95, 0.0, 1e3, "N s/m", "Translational drag k_t known to the outer loop (Table 1)";
    VEH_GRAVITY: Real32, 9.8, 1.0, 20.0, "m/s^2", "Gravity g (Table 1)";
    // Loop rates, actuator output and airframe (SITL).
    RATE_LOOP_HZ: Int32, 1000.0, 50.0, 100000.0, "Hz", "Rate-loop frequency = HIL lockstep rate asked of the simulator";
    POS_LOOP_HZ: Int32, 1000.0, 10.0, 100000.0, "Hz", "Position-loop frequency: it samples when 1/POS_LOOP_HZ of plant time has passed";
    HIL_ACT_MODE: Int32, 0.0, 0.0, 1.0, "", "HIL_ACTUATOR_CONTROLS content: 0 normalized motors (PX4), 1 wrench u, tau (ideal-wrench plant)";
    MIX_ARM_LEN: Real32, 0.25, 0.01, 10.0, "m", "Mixer: rotor arm length (quad-X)";
    MIX_THR_MAX: Real32, 11.76, 0.01, 1e3, "N", "Mixer: thrust of one rotor at full command";
    MIX_YAW_KM: Real32, 0.016, 1e-5, 1.0, "m", "Mixer: yaw torque per newton of rotor thrust";
    MPC_TKO_SPEED: Real32, 1.0, 0.1, 10.0, "m/s", "Take-off climb speed";
    MPC_LAND_SPEED: Real32, 0.7, 0.1, 10.0, "m/s", "Landing descent speed";
    MIS_TAKEOFF_ALT: Real32, 2.5, 0.1, 1000.0, "m", "Default take-off altitude";
    MPC_XY_CRUISE: Real32, 5.0, 0.1, 20.0, "m/s", "Cruise speed of automatic moves (goto, reposition, return)";
    MPC_ACC_HOR: Real32, 1.5, 0.1, 10.0, "m/s^2", "Acceleration of automatic moves";
    MPC_TILTMAX_AIR: Real32, 35.0, 5.0, 89.0, "deg", "Largest tilt the position loop may command";
    RTL_RETURN_ALT: Real32, 10.0, 0.0, 500.0, "m", "Return-to-launch altitude above home";
    COM_OF_LOSS_T: Real32, 1.0, 0.1, 60.0, "s", "Offboard set points older than this count as lost (then hold)";
    COM_OBL_LAND_T: Real32, 5.0, 0.0, 600.0, "s", "After losing offboard: hold this long, then land";
    COM_DISARM_LAND: Real32, 0.5, 0.0, 20.0, "s", "Disarm this long after touchdown";
    // Missions (PX4 names and defaults).
    NAV_ACC_RAD: Real32, 10.0, 0.05, 200.0, "m", "Horizontal acceptance radius of a waypoint without its own (item param2)";
    NAV_MC_ALT_RAD: Real32, 0.8, 0.05, 200.0, "m", "Vertical acceptance radius of a waypoint";
    MIS_YAW_TMT: Real32, -1.0, -1.0, 20.0, "s", "How long a waypoint waits for its heading (-1 = as long as it takes)";
    MIS_YAW_ERR: Real32, 12.0, 1.0, 90.0, "deg", "Heading error below which a waypoint's heading counts as reached";
    MPC_YAW_MODE: Int32, 0.0, 0.0, 4.0, "", "Heading on missions: 0 towards the waypoint, 1 towards home, 2 away from home, 3 along the track, 4 unchanged";
    MIS_DIST_1WP: Real32, 900.0, 0.0, 10000.0, "m", "A mission whose first waypoint is farther than this from the vehicle is refused (0 = no limit)";
    // Geofence (off until a fence is uploaded or a distance is set).
    GF_ACTION: Int32, 2.0, 0.0, 5.0, "", "Geofence breach: 0 none, 1 warning, 2 hold, 3 return, 4 terminate (flown as land), 5 land";
    GF_MAX_HOR_DIST: Real32, 0.0, 0.0, 100000.0, "m", "Largest horizontal distance from home (0 = no limit)";
    GF_MAX_VER_DIST: Real32, 0.0, 0.0, 10000.0, "m", "Largest height above home (0 = no limit)";
    // Manual control (MANUAL_CONTROL, RC_CHANNELS_OVERRIDE) in position mode.
    MPC_VEL_MANUAL: Real32, 10.0, 0.5, 20.0, "m/s", "Horizontal speed at full stick";
    MPC_Z_VEL_MAX_UP: Real32, 3.0, 0.5, 8.0, "m/s", "Climb rate at full stick";
    MPC_Z_VEL_MAX_DN: Real32, 1.5, 0.5, 4.0, "m/s", "Descent rate at full stick";
    MPC_MAN_Y_MAX: Real32, 150.0, 0.0, 400.0, "deg/s", "Yaw rate at full stick";
    COM_RC_LOSS_T: Real32, 0.5, 0.0, 35.0, "s", "Sticks older than this (wall time, scaled by the speed factor) count as lost: hold";
    COM_FAIL_ACT_T: Real32, 5.0, 0.0, 25.0, "s", "After losing the sticks: hold this long, then take NAV_RC_ACT";
    NAV_RC_ACT: Int32, 2.0, 0.0, 3.0, "", "Stick loss: 0 keep holding, 1 hold, 2 return, 3 land";
    // Input limits, failsafes and command authority.
    MPC_XY_VEL_MAX: Real32, 12.0, 0.5, 20.0, "m/s", "Largest horizontal speed of an offboard velocity set point (faster ones are clamped)";
    COM_OBL_RC_ACT: Int32, 0.0, 0.0, 7.0, "", "Offboard loss: 0 position, 1 altitude, 2 manual, 5 hold (all hold, then land after COM_OBL_LAND_T), 3 return, 4 land, 6 terminate, 7 disarm (both flown as land)";
    NAV_DLL_ACT: Int32, 0.0, 0.0, 6.0, "", "Ground-station link loss: 0 off, 1 hold, 2 return, 3 land, 5 terminate, 6 lockdown (both flown as land)";
    COM_DL_LOSS_T: Real32, 10.0, 5.0, 300.0, "s", "No ground-station HEARTBEAT for this long (wall time, scaled by the speed factor) is a link loss";
    SYSID_ENFORCE: Int32, 0.0, 0.0, 1.0, "", "1: only the listed ground stations (SYSID_MYGCS, _2, _3) may command the vehicle";
    SYSID_MYGCS: Int32, 255.0, 1.0, 255.0, "", "The ground station's system id allowed to command when SYSID_ENFORCE is 1";
    SYSID_MYGCS_2: Int32, 0.0, 0.0, 255.0, "", "A second allowed ground-station system id (0 = none)";
    SYSID_MYGCS_3: Int32, 0.0, 0.0, 255.0, "", "A third allowed ground-station system id (0 = none)";
    // Battery failsafe, PX4's names, defaults and ranges.
    COM_LOW_BAT_ACT: Int32, 0.0, 0.0, 3.0, "", "Battery failsafe: 0 warning, 1 return at critical, 2 land at critical, 3 return at critical and land at emergency";
    BAT_LOW_THR: Real32, 0.15, 0.12, 0.5, "", "Low battery level, fraction of the capacity left: warning";
    BAT_CRIT_THR: Real32, 0.07, 0.05, 0.25, "", "Critical battery level, fraction left: COM_LOW_BAT_ACT acts";
    BAT_EMERGEN_THR: Real32, 0.05, 0.03, 0.1, "", "Emergency battery level, fraction left: land (COM_LOW_BAT_ACT 2, 3)";
    // Rate limits, adaptive-law bounds and the rate-law guard.
    MC_ROLLRATE_MAX: Real32, 220.0, 10.0, 1800.0, "deg/s", "Largest roll-rate set point (p of nu2d, clamped before the rate law)";
    MC_PITCHRATE_MAX: Real32, 220.0, 10.0, 1800.0, "deg/s", "Largest pitch-rate set point (q of nu2d)";
    MC_YAWRATE_MAX: Real32, 200.0, 10.0, 1800.0, "deg/s", "Largest yaw-rate set point (r of nu2d and the yaw-rate feed-forward)";
    AC_BOUND_EN: Int32, 1.0, 0.0, 1.0, "", "Projection of the adaptive estimates (ECAA, new scheme, ASMC) onto their bounds: 1 on, 0 off (the paper's laws)";
    AC_W1_MAX: Real32, 2.0, 0.01, 100.0, "", "Bound on |w1 estimate| (any rigid body has |w1| <= 1)";
    AC_W2_MAX: Real32, 0.0, 0.0, 1e4, "rad/s^2", "Bound on |w2 estimate| (0 = the rotors' torque authority over the inertia guess AC_I, per axis)";
    AC_I_RANGE: Real32, 4.0, 1.0, 100.0, "", "Inertia estimate w3 bounded to [AC_I / k, k AC_I] for this k";
    ASMC_K_MAX: Real32, 0.0, 0.0, 1e4, "rad/s^2", "Bound on the ASMC switching gain (0 = the rotors' torque authority over the smallest inertia AC_I / AC_I_RANGE)";
    AC_GUARD_EN: Int32, 1.0, 0.0, 1.0, "", "Rate-law guard: 1 an adaptive law that misbehaves hands over to PID in flight, 0 off";
    AC_GUARD_ERR: Real32, 2.0, 0.1, 100.0, "rad/s", "Guard: rate-tracking error max|nu - nu2d| that counts as lost tracking";
    AC_GUARD_ERR_T: Real32, 2.0, 0.0, 60.0, "s", "Guard: how long the tracking error may stay above AC_GUARD_ERR";
    AC_GUARD_BND_T: Real32, 1.0, 0.0, 60.0, "s", "Guard: how long an adaptive estimate may stay at its bound";
    // Flight logs (ULog, src/ulog): PX4's SDLOG_MODE and SDLOG_DIRS_MAX, a rate per topic group.
    SDLOG_MODE: Int32, 0.0, -1.0, 4.0, "", "Flight log: -1 off, 0 from arming to disarm, 1 from boot until disarm, 2 from boot until shutdown, 3 as 0 (PX4's RC AUX1: no RC here), 4 from arming until shutdown";
    SDLOG_DIRS_MAX: Int32, 0.0, 0.0, 1000.0, "", "Keep at most this many date directories of flight logs, the oldest removed when a log starts (0 = unlimited)";
    SDLOG_RATE_INNER: Real32, 0.0, 0.0, 100000.0, "Hz", "Log rate of the rate-loop topics (attitude, rates, set points, torque, thrust, motors, adaptive_rate_control); 0 = every step";
    SDLOG_RATE_OUTER: Real32, 250.0, 0.0, 100000.0, "Hz", "Log rate of vehicle_local_position and the position and attitude set points; 0 = every step";
    SDLOG_RATE_STAT: Real32, 10.0, 0.0, 100000.0, "Hz", "Log rate of battery_status and vehicle_status (vehicle_status also on every change); 0 = every step";
    // Failure injection (PX4's gate) and the plant's own parameters (SIM_*, ArduPilot-style),
    // forwarded to the plant over the HIL link (`hil::sim_params`, `link::ground::plant`).
    SYS_FAILURE_EN: Int32, 0.0, 0.0, 1.0, "", "MAV_CMD_INJECT_FAILURE: 0 refused (DENIED), 1 relayed to the simulator";
    SIM_I_SCALE_X: Real32, 1.0, 0.25, 4.0, "", "Simulator: factor on the true inertia Ix (times the scenario's schedule)";
    SIM_I_SCALE_Y: Real32, 1.0, 0.25, 4.0, "", "Simulator: factor on the true inertia Iy";
    SIM_I_SCALE_Z: Real32, 1.0, 0.25, 4.0, "", "Simulator: factor on the true inertia Iz";
    SIM_W2_SCALE: Real32, 0.0, 0.0, 10.0, "", "Simulator: the paper's w2 shape (0.1 sin, 0.4 cos, 0.2 sin) times this, added to the scenario's";
    SIM_W2_FREQ: Real32, 1.0, 0.0, 100.0, "rad/s", "Simulator: angular frequency of that added w2";
    SIM_WIND_SPD: Real32, 0.0, 0.0, 30.0, "m/s", "Simulator: steady wind added to the scenario's";
    SIM_WIND_DIR: Real32, 0.0, 0.0, 360.0, "deg", "Simulator: direction the wind comes from (clockwise from north)";
    SIM_WIND_TURB: Real32, 0.0, 0.0, 10.0, "m/s", "Simulator: gusts of about this speed (deterministic, zero-mean)";
    SIM_MOT1_EFF: Real32, 1.0, 0.0, 1.0, "", "Simulator: thrust factor of motor 1 (front right)";
    SIM_MOT2_EFF: Real32, 1.0, 0.0, 1.0, "", "Simulator: thrust factor of motor 2 (rear left)";
    SIM_MOT3_EFF: Real32, 1.0, 0.0, 1.0, "", "Simulator: thrust factor of motor 3 (front left)";
    SIM_MOT4_EFF: Real32, 1.0, 0.0, 1.0, "", "Simulator: thrust factor of motor 4 (rear right)";
    SIM_MASS_SCALE: Real32, 1.0, 0.5, 2.0, "", "Simulator: factor on the true mass (a payload picked up or dropped)";
    // Thrust curve (PX4's THR_MDL_FAC) and vertical integral action (in place of PX4's HTE).
    THR_MDL_FAC: Real32, 0.0, 0.0, 1.0, "", "Rotor thrust curve: thrust/T_max = (1 - f) u + f u^2 of the command u, inverted by the mixer (0 = linear)";
    MPC_USE_HTE: Int32, 0.0, 0.0, 1.0, "", "Vertical integral action estimating the hover-thrust error: 1 on, 0 off (the paper's PD loop)";
    MPC_HTE_GAIN: Real32, 0.4, 0.0, 100.0, "1/s^3", "Integral gain K_I on the altitude error (capped at PD_KP_Z PD_KD_Z / 2)";
    MPC_HTE_RANGE: Real32, 0.5, 0.05, 1.0, "", "Hover-thrust estimate bounded to +- this fraction of the modelled weight";
    // Identity: PX4's MAV_SYS_ID; `autopilot sim --count` sets it to instance + 1 per vehicle.
    MAV_SYS_ID: Int32, 1.0, 1.0, 255.0, "", "MAVLink system id of this vehicle (read at start: a change applies at the next start)";
    // The attitude feed-forward's limit (a set-point step asks for a rate spike otherwise).
    ATT_FF_MAX: Real32, 2.0, 0.0, 100.0, "rad/s", "Largest roll/pitch rate feed-forward of the attitude loop (0 = unlimited, the paper's)";
    // State estimation (src/estimator): PX4 flies on its sensors; the paper assumes full state.
    EST_SOURCE: Int32, 0.0, 0.0, 1.0, "", "State source: 0 the sensor estimator (HIL_SENSOR + HIL_GPS, as PX4), 1 the simulator's ground truth (HIL_STATE_QUATERNION / ODOMETRY); refused while armed";
}
