//! Issue 9's yaw-rate reproductions, flown in process: the pilot with the default (flying)
//! parameters against the plant crate, step for step as `autopilot sim --takeoff 5` flies it.
//! Before the fix one offboard yaw-rate set point of 3.4e38 rad/s left the yaw torque at
//! −2.3e111 N·m for good, 100 rad/s did not recover within 10 s, and 1 rad/s for 3 s left ±π
//! yaw swings and ±4,100 N·m commands. Here every adaptive law (ECAA, the new scheme, the
//! ASMC) is back to a quiet hover within seconds of the end of the wild input ([`RECOVERY`] s,
//! [`SPIN_RECOVERY`] s after a spin at MC_YAWRATE_MAX), for wild set points, a wild ν2d handed
//! to the rate law past the cascade's clamp, and a wild gyro sample.

mod inprocess;

use autopilot::control::rate::{RateInput, RateKind};
use autopilot::control::V3;
use autopilot::flight::Action;
use autopilot::params::Param;
use inprocess::{worst, CascadeLoop, Flight, Sample};

const LAWS: [RateKind; 3] = [RateKind::Ecaa, RateKind::NewScheme, RateKind::Asmc];

/// Seconds after the wild input within which the hover is quiet again.
const RECOVERY: f64 = 3.0;
/// The same after a yaw spin at MC_YAWRATE_MAX (200 deg/s): the rotors' yaw authority,
/// 2 κ T_max / I_z = 1.18 rad/s², needs 3 s to stop it, whatever the law.
const SPIN_RECOVERY: f64 = 5.0;
/// Quiet: every body rate below this, rad/s.
const RATE_QUIET: f64 = 0.05;
/// Quiet: every torque command below this, N·m (the yaw authority is 0.38 N·m, roll's 4.2).
const TORQUE_QUIET: f64 = 0.05;
/// No command on the way may exceed this, N·m (the unbounded laws, run away, reached ±4,100 N·m and 2.3e111 N·m).
const TORQUE_SANE: f64 = 50.0;
/// The same when ν2d may reach 1800 deg/s: the proportional demand K1 e I_z of a 31 rad/s yaw
/// error alone is 100 N·m.
const TORQUE_SANE_RAISED: f64 = 150.0;

fn torque(s: &Sample) -> f64 {
    s.output.map_or(0.0, |o| if o.torque.iter().all(|x| x.is_finite()) { o.torque.amax() } else { f64::INFINITY })
}

/// Every torque on the way is below `sane`, and from `within` s on rates and torques are quiet.
fn assert_recovers(what: &str, after: &[Sample], within: f64, sane: f64) {
    let (rate, tau) = (worst(after, within, |s| s.rates.amax()), worst(after, within, torque));
    let on_the_way = worst(after, 0.0, torque);
    println!("{what}: from {within} s on, max |rate| {rate:.2e} rad/s, max |tau| {tau:.2e} N m; on the way {on_the_way:.2e} N m");
    assert!(rate < RATE_QUIET && tau < TORQUE_QUIET, "{what}: |rate| {rate} rad/s, |tau| {tau} N m");
    assert!(on_the_way < sane, "{what}: a torque of {on_the_way} N m");
}

/// Takes off with `law` and `changes`, streams the yaw rate `rate` for `seconds`, then 0 for
/// ten seconds, and checks the recovery within `within` s and that no ν2d exceeded
/// MC_YAWRATE_MAX.
fn yaw_rate_reproduction(law: RateKind, changes: &[(Param, f64)], rate: f64, seconds: f64, within: f64) -> Flight {
    let mut params = vec![(Param::RATE_CTRL, law.index() as f64)];
    params.extend_from_slice(changes);
    let mut f = Flight::new(&params);
    f.take_off(5.0);
    let limit = f.pilot.params().get(Param::MC_YAWRATE_MAX).to_radians();
    let start = f.time();
    let after = f.offboard_yaw_rate(rate, seconds, 10.0);
    let what = format!("{law:?}, yaw rate {rate:e} rad/s for {seconds} s");
    let sane = if limit > 10.0 { TORQUE_SANE_RAISED } else { TORQUE_SANE };
    assert_recovers(&what, &after, within, sane);
    assert!((f.time() - start - seconds - 10.0).abs() < 1e-9);
    let worst_command = worst(&after, 0.0, |s| s.output.map_or(0.0, |o| o.rate_command.z));
    assert!(worst_command <= limit, "{what}: r_d {worst_command} rad/s beyond MC_YAWRATE_MAX");
    f
}

#[test]
fn a_yaw_rate_set_point_of_3_4e38_is_flown_at_mc_yawrate_max_and_every_law_recovers() {
    for law in LAWS {
        let f = yaw_rate_reproduction(law, &[], 3.4e38, 1.0, RECOVERY);
        // The law recovered by itself: the guard had no need to hand over.
        assert_eq!(f.pilot.rate_law(), law);
        assert!(f.notices.iter().all(|n| !n.contains("Rate guard")), "{:?}", f.notices);
    }
}

#[test]
fn a_yaw_rate_set_point_of_100_rad_s_recovers_within_seconds() {
    for law in LAWS {
        let f = yaw_rate_reproduction(law, &[], 100.0, 3.0, SPIN_RECOVERY);
        assert_eq!(f.pilot.rate_law(), law);
    }
}

#[test]
fn one_rad_s_for_three_seconds_leaves_no_yaw_swing() {
    for law in LAWS {
        let f = yaw_rate_reproduction(law, &[], 1.0, 3.0, RECOVERY);
        assert_eq!(f.pilot.rate_law(), law);
    }
}

#[test]
fn a_wild_yaw_rate_reaching_the_rate_law_through_a_raised_limit_recovers() {
    // MC_YAWRATE_MAX at its largest, 1800 deg/s: ν2d of 31 rad/s reaches the adaptive law,
    // 26 times what the rotors can reach in a second.
    for law in LAWS {
        yaw_rate_reproduction(law, &[(Param::MC_YAWRATE_MAX, 1800.0)], 3.4e38, 1.0, RECOVERY);
    }
}

#[test]
fn a_wild_gyro_sample_in_flight_recovers_within_seconds() {
    for law in LAWS {
        for wild in [V3::new(1e6, -1e6, 1e6), V3::new(0.0, 0.0, -3.4e38)] {
            let mut f = Flight::new(&[(Param::RATE_CTRL, law.index() as f64)]);
            f.take_off(5.0);
            let mut m = f.truth();
            m.rates = wild;
            let mut after = vec![f.step_with(m)];
            after.extend(f.run(10.0, |_| {}));
            assert_recovers(&format!("{law:?}, one gyro sample {wild:?}"), &after[1..], RECOVERY, TORQUE_SANE);
            println!("  flying {:?}, notices {:?}", f.pilot.rate_law(), f.notices);
        }
    }
}

#[test]
fn a_wild_rate_set_point_handed_to_the_rate_law_past_the_clamp_recovers() {
    // The cascade clamps ν2d, so this input can only come from a bug: the rate law alone (its
    // projection) and the guard must still bring the hover back.
    for law in LAWS {
        for wild in [V3::new(0.0, 0.0, 3.4e38), V3::new(3.4e38, -3.4e38, 3.4e38), V3::repeat(100.0)] {
            let mut c = CascadeLoop::hover(law);
            c.run(2.0);
            let input = RateInput { rates: c.plant.state().rates, command: wild };
            c.step(Some(input));
            let after = c.run(10.0);
            assert_recovers(&format!("{law:?}, rate law given ν2d = {wild:?}"), &after, RECOVERY, TORQUE_SANE);
            println!("  flying {:?}, notices {:?}", c.cascade.rate.kind(), c.notices);
        }
    }
}

/// A flight of take-off, moves, turns and full-stick yaw reversals: returns every sample.
fn ordinary_flight(law: RateKind, changes: &[(Param, f64)]) -> (Flight, Vec<Sample>) {
    let mut params = vec![(Param::RATE_CTRL, law.index() as f64)];
    params.extend_from_slice(changes);
    let mut f = Flight::new(&params);
    f.apply(Action::Arm);
    f.apply(Action::Takeoff { altitude: 5.0 });
    let mut all = f.run(12.0, |_| {});
    let legs = [
        (12.0, Action::Reposition { position: V3::new(30.0, 0.0, 5.0), yaw: None }),
        (6.0, Action::Goto { position: V3::new(30.0, 0.0, 5.0), yaw: 3.1 }),
        (12.0, Action::Reposition { position: V3::new(0.0, 20.0, 10.0), yaw: Some(-1.5) }),
        (6.0, Action::Goto { position: V3::new(5.0, 20.0, 8.0), yaw: 0.0 }),
    ];
    for (seconds, a) in legs {
        f.apply(a);
        all.extend(f.run(seconds, |_| {}));
    }
    // Full stick yaw one way, then the other (MPC_MAN_Y_MAX, 150 deg/s).
    let stick = 150f64.to_radians();
    all.extend(f.offboard_yaw_rate(stick, 3.0, 0.0));
    all.extend(f.offboard_yaw_rate(-stick, 3.0, 3.0));
    (f, all)
}

#[test]
fn an_ordinary_flight_never_meets_a_bound_or_the_guard() {
    for law in LAWS {
        let (f, on) = ordinary_flight(law, &[]);
        assert!(f.notices.iter().all(|n| !n.contains("Rate guard")), "{law:?}: {:?}", f.notices);
        assert_eq!(f.pilot.rate_law(), law);
        // The projection never acted: the flight is bit for bit the one without it.
        let (_, off) = ordinary_flight(law, &[(Param::AC_BOUND_EN, 0.0), (Param::AC_GUARD_EN, 0.0)]);
        assert_eq!(on.len(), off.len());
        let same = on.iter().zip(&off).all(|(a, b)| a.rates == b.rates && a.output == b.output);
        assert!(same, "{law:?}: the bounds changed an ordinary flight");
    }
}
