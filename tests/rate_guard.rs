//! The guard on the adaptive rate laws, each trigger forced in flight: a non-finite
//! value, an estimate at its bound for AC_GUARD_BND_T, a rate-tracking error above
//! AC_GUARD_ERR for AC_GUARD_ERR_T. Each hands the rate loop over to the PID law bumplessly,
//! says which trigger fired in a STATUSTEXT, and the vehicle flies on.

mod inprocess;

use autopilot::control::guard::Trip;
use autopilot::control::rate::{Estimate, RateKind};
use autopilot::control::V3;
use autopilot::flight::Action;
use autopilot::params::Param;
use inprocess::{worst, Flight, Sample, TS};

const LAWS: [RateKind; 3] = [RateKind::Ecaa, RateKind::NewScheme, RateKind::Asmc];

/// The torque may step by at most this at the switch and on the sample after it, N·m: a
/// hundredth of the smallest (yaw) torque authority, 0.38 N·m. A restart of the PID law
/// without the hand-over would drop the torque it carries at once: the switches happen while
/// the law holds at least [`CARRIED`] against a weak motor.
const BUMPLESS: f64 = 4e-3;
/// The torque the law carries at a switch, at least, N·m.
const CARRIED: f64 = 0.05;

fn torque(s: &Sample) -> V3 {
    s.output.expect("the rate loop runs").torque
}

/// Runs until the guard trips (at most `limit` s): the samples up to two after the trip and
/// the index of the trip's sample.
fn until_trip(f: &mut Flight, limit: f64, mut each: impl FnMut(&mut Flight)) -> (Vec<Sample>, usize) {
    let mut samples = Vec::new();
    for _ in 0..(limit / TS) as usize {
        each(f);
        samples.push(f.step());
        if f.pilot.rate_guard_trip().is_some() {
            let k = samples.len() - 1;
            samples.push(f.step());
            samples.push(f.step());
            return (samples, k);
        }
    }
    panic!("no trip within {limit} s");
}

/// The hand-over at sample `k` is bumpless, announced once, and the PID law flies.
fn assert_handover(f: &Flight, law: RateKind, samples: &[Sample], k: usize, notice: &str) {
    let carried = torque(&samples[k - 1]).amax();
    assert!(carried >= CARRIED, "{law:?}: only {carried} N m carried: the check would prove nothing");
    let steps = [torque(&samples[k]) - torque(&samples[k - 1]), torque(&samples[k + 1]) - torque(&samples[k])];
    println!(
        "{law:?}: {notice:?}: torque steps at the switch {:.2e}, after {:.2e} N m",
        steps[0].amax(),
        steps[1].amax()
    );
    assert!(steps.iter().all(|d| d.amax() <= BUMPLESS), "{law:?}: torque steps {steps:?}");
    assert_eq!(f.pilot.rate_law(), RateKind::Pid);
    let guard: Vec<&String> = f.notices.iter().filter(|n| n.starts_with("Rate guard")).collect();
    assert_eq!(guard, vec![notice], "{law:?}");
}

/// After the hand-over the PID law brings the hover back.
fn assert_flies_on(f: &mut Flight) {
    let after = f.run(5.0, |_| {});
    let rate = worst(&after, 3.0, |s| s.rates.amax());
    assert!(rate < 0.05, "rates {rate} rad/s under PID");
    assert_eq!(f.pilot.rate_law(), RateKind::Pid, "the PID law stays until RATE_CTRL is written");
}

fn hover(law: RateKind, changes: &[(Param, f64)]) -> Flight {
    let mut params = vec![(Param::RATE_CTRL, law.index() as f64)];
    params.extend_from_slice(changes);
    let mut f = Flight::new(&params);
    f.take_off(5.0);
    assert_eq!(f.pilot.rate_law(), law);
    f
}

/// A hover with the front-right motor giving 80 % of its thrust, settled: the law holds a
/// steady roll, pitch and yaw torque against it.
fn hover_on_a_weak_motor(law: RateKind, changes: &[(Param, f64)]) -> Flight {
    let mut f = hover(law, changes);
    f.plant.set_motor_efficiency(plant::Vector4::new(0.8, 1.0, 1.0, 1.0));
    f.run(5.0, |_| {});
    f
}

fn name(law: RateKind) -> &'static str {
    match law {
        RateKind::Ecaa => "ECAA",
        RateKind::NewScheme => "new scheme",
        _ => "ASMC",
    }
}

#[test]
fn a_non_finite_value_hands_over_at_once() {
    for law in LAWS {
        let mut f = hover_on_a_weak_motor(law, &[]);
        let mut samples = f.run(0.5, |_| {});
        let mut m = f.truth();
        m.rates.y = f64::NAN;
        samples.push(f.step_with(m));
        let k = samples.len() - 1;
        samples.extend(f.run(0.1, |_| {}));
        assert_eq!(f.pilot.rate_guard_trip(), Some(Trip::NonFinite));
        // The hand-over carries the last finite torque over exactly.
        assert!((torque(&samples[k]) - torque(&samples[k - 1])).amax() < 1e-12);
        assert_handover(&f, law, &samples, k, &format!("Rate guard: {} non-finite -> PID", name(law)));
        assert_flies_on(&mut f);
    }
}

#[test]
fn an_estimate_at_its_bound_too_long_hands_over() {
    for law in LAWS {
        let mut f = hover_on_a_weak_motor(law, &[]);
        // A box that leaves no room: ŵ3 (θ̂3) held at the guess, K̂ below its start.
        let (param, value, estimate) = match law {
            RateKind::Asmc => (Param::ASMC_K_MAX, 0.05, Estimate::Gain),
            _ => (Param::AC_I_RANGE, 1.0, Estimate::W3),
        };
        f.pilot.set_param(param, value).unwrap();
        let t0 = f.time();
        let (samples, k) = until_trip(&mut f, 5.0, |_| {});
        let Some(Trip::AtBound { at, seconds }) = f.pilot.rate_guard_trip() else {
            panic!("{:?}", f.pilot.rate_guard_trip())
        };
        assert_eq!(at.estimate, estimate);
        let bound_time = f.pilot.params().get(Param::AC_GUARD_BND_T);
        assert!(seconds >= bound_time && (samples[k].t - t0 - bound_time).abs() < 2.0 * TS, "{seconds} s");
        let axis = ["p", "q", "r"][at.axis];
        let text = format!("Rate guard: {} {} {axis} at bound {seconds:.1}s -> PID", name(law), estimate.name());
        assert_handover(&f, law, &samples, k, &text);
        assert_flies_on(&mut f);
    }
}

#[test]
fn a_rate_tracking_error_held_too_long_hands_over() {
    for law in LAWS {
        // A yaw loop made sluggish (its proportional gain 0.5 1/s, no switching gain for the
        // ASMC) misses a 1 rad/s yaw-rate set point by more than AC_GUARD_ERR = 0.3 rad/s for
        // over AC_GUARD_ERR_T = 1 s, with the yaw torque well inside the rotors' authority.
        let sluggish: &[(Param, f64)] = match law {
            RateKind::Asmc => {
                &[(Param::ASMC_C_R, 0.5), (Param::ASMC_K0, 0.0), (Param::ASMC_MU, 0.0), (Param::ASMC_GAMMA, 0.0)]
            }
            _ => &[(Param::AC_K1_R, 0.5)],
        };
        let mut changes = vec![(Param::AC_GUARD_ERR, 0.3), (Param::AC_GUARD_ERR_T, 1.0)];
        changes.extend_from_slice(sluggish);
        let mut f = hover(law, &changes);
        let here = f.plant.state().position;
        let sp = Action::Setpoint(autopilot::flight::Setpoint::Position {
            position: Some(here),
            velocity: None,
            yaw: None,
            yaw_rate: Some(1.0),
        });
        f.apply(sp);
        f.apply(Action::Offboard { guided: false });
        let t0 = f.time();
        let (samples, k) = until_trip(&mut f, 5.0, |f| f.apply(sp));
        let Some(Trip::TrackingError { axis: 2, error, seconds }) = f.pilot.rate_guard_trip() else {
            panic!("{:?}", f.pilot.rate_guard_trip())
        };
        assert!(error > 0.3 && (1.0..1.0 + 2.0 * TS).contains(&seconds), "{error} rad/s for {seconds} s");
        assert!(samples[k].t - t0 < 1.5, "tripped {} s after the set point", samples[k].t - t0);
        let text = format!("Rate guard: {} r err {error:.2} for {seconds:.1}s -> PID", name(law));
        assert_handover(&f, law, &samples, k, &text);
        // The PID law then flies the set point.
        let after = f.run(3.0, |f| f.apply(sp));
        let miss = worst(&after, 2.0, |s| s.rates.z - 1.0);
        assert!(miss < 0.05, "yaw rate off its set point by {miss} rad/s under PID");
    }
}

#[test]
fn rate_ctrl_or_a_new_flight_brings_the_adaptive_law_back() {
    let mut f = hover_on_a_weak_motor(RateKind::Ecaa, &[]);
    let mut m = f.truth();
    m.rates.z = f64::INFINITY;
    f.step_with(m);
    assert_eq!(f.pilot.rate_law(), RateKind::Pid);
    // Another parameter keeps the PID law flying; a write of RATE_CTRL (its value unchanged)
    // is the operator's choice: the adaptive law takes over again, bumplessly, and the guard
    // watches it afresh.
    f.pilot.set_param(Param::AC_K1_P, 25.0).unwrap();
    assert_eq!(f.pilot.rate_law(), RateKind::Pid);
    let before = f.run(0.5, |_| {});
    f.pilot.set_param(Param::RATE_CTRL, RateKind::Ecaa.index() as f64).unwrap();
    assert_eq!((f.pilot.rate_law(), f.pilot.rate_guard_trip()), (RateKind::Ecaa, None));
    let after = f.run(0.5, |_| {});
    let carried = torque(before.last().unwrap()).amax();
    let step = (torque(&after[0]) - torque(before.last().unwrap())).amax();
    assert!(carried >= CARRIED && step <= BUMPLESS, "torque step {step} N m at the switch back from {carried}");
    // A new trip is announced again.
    let mut m = f.truth();
    m.rates.z = f64::NAN;
    f.step_with(m);
    assert_eq!(f.notices.iter().filter(|n| n.starts_with("Rate guard")).count(), 2);
    // Landing disarms; the next flight starts with the configured law.
    f.apply(Action::Land);
    f.run(15.0, |_| {});
    assert!(!f.pilot.armed());
    assert_eq!((f.pilot.rate_law(), f.pilot.rate_guard_trip()), (RateKind::Ecaa, None));
}

#[test]
fn with_ac_guard_en_0_nothing_hands_over_and_the_projection_still_heals() {
    for law in LAWS {
        let mut f = hover(law, &[(Param::AC_GUARD_EN, 0.0)]);
        let mut m = f.truth();
        m.rates = V3::new(f64::NAN, 1e6, f64::INFINITY);
        f.step_with(m);
        let after = f.run(10.0, |_| {});
        assert_eq!((f.pilot.rate_law(), f.pilot.rate_guard_trip()), (law, None));
        assert!(f.notices.iter().all(|n| !n.starts_with("Rate guard")));
        let (rate, tau) = (worst(&after, 5.0, |s| s.rates.amax()), worst(&after, 5.0, |s| torque(s).amax()));
        println!("{law:?} without the guard: from 5 s on |rate| {rate:.2e} rad/s, |tau| {tau:.2e} N m");
        assert!(after.iter().all(|s| torque(s).iter().all(|x| x.is_finite())), "{law:?}: a non-finite torque");
        assert!(rate < 0.1 && (f.plant.state().position.z - 5.0).abs() < 1.0, "{law:?}: |rate| {rate}");
    }
}

#[test]
fn the_pid_law_and_the_ground_are_not_watched() {
    // The PID law has no estimates to guard; on the ground nothing flies.
    let mut f = hover(RateKind::Pid, &[]);
    let mut m = f.truth();
    m.rates.x = f64::NAN;
    f.step_with(m);
    assert_eq!(f.pilot.rate_guard_trip(), None);
    let mut g = Flight::new(&[]);
    g.apply(Action::Arm);
    let mut m = g.truth();
    m.rates.x = f64::NAN;
    g.step_with(m);
    g.run(0.1, |_| {});
    assert_eq!((g.pilot.rate_guard_trip(), g.pilot.rate_law()), (None, RateKind::Ecaa));
}
