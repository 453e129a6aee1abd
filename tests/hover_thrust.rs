//! The vertical axis against model errors, flown in process (pilot and plant, 1 kHz lockstep):
//! a vehicle 20 % heavier than the outer loop's model hangs below its altitude under the
//! paper's PD loop and holds it with the vertical integral action (MPC_USE_HTE); a plant whose
//! thrust is quadratic in the command hovers when THR_MDL_FAC matches it.

mod inprocess;

use autopilot::flight::Action;
use autopilot::params::Param;
use inprocess::{Flight, Sample};
use plant::Scenario;

const ALTITUDE: f64 = 5.0;

/// Arms, takes off to [`ALTITUDE`] and flies `seconds`; the samples of the flight.
fn climb_and_hold(f: &mut Flight, seconds: f64) -> Vec<Sample> {
    f.apply(Action::Arm);
    f.apply(Action::Takeoff { altitude: ALTITUDE });
    f.run(seconds, |_| {})
}

/// The mean altitude error (z − z_d) and its largest deviation from that mean over the last
/// `window` seconds.
fn settled_error(samples: &[Sample], window: f64) -> (f64, f64) {
    let t_end = samples.last().expect("samples").t;
    let tail: Vec<f64> =
        samples.iter().filter(|s| s.t >= t_end - window).map(|s| s.measurement.position.z - ALTITUDE).collect();
    let mean = tail.iter().sum::<f64>() / tail.len() as f64;
    (mean, tail.iter().map(|e| (e - mean).abs()).fold(0.0, f64::max))
}

fn heavier_vehicle(hte: bool) -> (f64, f64, Option<f64>) {
    let mut f = Flight::new(&[(Param::MPC_USE_HTE, f64::from(u8::from(hte)))]);
    f.plant.set_mass_scale(1.2);
    let samples = climb_and_hold(&mut f, 40.0);
    let (mean, spread) = settled_error(&samples, 5.0);
    (mean, spread, f.pilot.hover_bias())
}

#[test]
fn a_mass_error_leaves_an_altitude_offset_only_without_the_integral_action() {
    // The PD loop balances the 20 % missing thrust, 0.2 g, with K_P,z e_z: e_z = −1.96 m at
    // the default PD_KP_Z = 1.
    let (off, off_spread, off_bias) = heavier_vehicle(false);
    let g = 9.8;
    assert!((off + 0.2 * g).abs() < 0.05, "HTE off: altitude error {off:.4} m (expected -1.96 m)");
    assert!(off_spread < 0.01, "HTE off: settled ({off_spread})");
    assert_eq!(off_bias, None);
    let (on, on_spread, on_bias) = heavier_vehicle(true);
    eprintln!("altitude error with +20 % mass: HTE off {off:.4} m, HTE on {on:.5} m (estimate {on_bias:?} m/s^2)");
    assert!(on.abs() < 0.01 && on_spread < 0.01, "HTE on: altitude error {on:.5} m, spread {on_spread}");
    // The estimate is the missing 0.2 g.
    let bias = on_bias.expect("HTE on");
    assert!((bias - 0.2 * g).abs() < 0.02, "estimate {bias} m/s^2");
}

#[test]
fn the_integral_action_changes_nothing_for_an_exact_model_and_restarts_on_arming() {
    let mut f = Flight::new(&[(Param::MPC_USE_HTE, 1.0)]);
    // Frozen on the ground while armed and idle.
    f.apply(Action::Arm);
    f.run(1.0, |_| {});
    assert_eq!(f.pilot.hover_bias(), Some(0.0));
    f.apply(Action::Takeoff { altitude: ALTITUDE });
    let samples = f.run(30.0, |_| {});
    let (mean, _) = settled_error(&samples, 5.0);
    let bias = f.pilot.hover_bias().expect("HTE on");
    assert!(mean.abs() < 0.01 && bias.abs() < 0.05, "exact model: error {mean} m, estimate {bias} m/s^2");
    // Land; the disarm on touchdown resets the estimate.
    f.plant.set_mass_scale(1.2);
    f.run(20.0, |_| {});
    f.apply(Action::Land);
    f.run(20.0, |_| {});
    assert!(!f.pilot.armed(), "landed and disarmed");
    assert_eq!(f.pilot.hover_bias(), Some(0.0));
}

#[test]
fn a_quadratic_thrust_curve_hovers_with_the_matching_thrust_model_factor() {
    let mut scenario = Scenario::sitl_default();
    scenario.actuator.rotors.thrust_model_factor = 1.0;
    // The mixer inverting the curve: the vehicle holds its altitude as on the linear plant.
    let mut f = Flight::on(&scenario, &[(Param::THR_MDL_FAC, 1.0)]);
    let samples = climb_and_hold(&mut f, 20.0);
    let (matched, spread) = settled_error(&samples, 5.0);
    // The rotors at hover carry a quarter of the weight each, half their full thrust, from a
    // command of √0.5 = 0.71.
    let motors = f.plant.state().rotor_thrust / scenario.actuator.rotors.max_thrust;
    assert!(matched.abs() < 0.01 && spread < 0.01, "THR_MDL_FAC 1: error {matched} m, spread {spread}");
    assert!(motors.iter().all(|t| (t - 0.5).abs() < 0.01), "rotor thrust fractions {motors}");
    // A linear mixer on the same plant commands 0.5 for half thrust and gets a quarter: the PD
    // loop climbs only as far as its error buys the missing thrust. Hover needs the command
    // √0.5, asked for by U_z = (√2 − 1) g = 4.06 m/s², an error of −4.06 m at PD_KP_Z = 1.
    let mut f = Flight::on(&scenario, &[]);
    let samples = climb_and_hold(&mut f, 40.0);
    let (linear, _) = settled_error(&samples, 5.0);
    eprintln!("quadratic plant: THR_MDL_FAC 1 error {matched:.5} m; THR_MDL_FAC 0 error {linear:.4} m");
    assert!((linear + (2f64.sqrt() - 1.0) * 9.8).abs() < 0.05, "THR_MDL_FAC 0: error {linear} m");
}
