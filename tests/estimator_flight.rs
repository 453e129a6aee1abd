//! Closed-loop flights through the sensor estimator: the pilot flies on
//! [`autopilot::estimator::fusion::SensorFusion`] fed by the plant process's own simulation
//! (`sitl::sim::Simulation`: the SITL's default scenario, noisy sensors, 10 Hz GPS, 1 kHz
//! lockstep), messages in the order the plant sends them. The truth (HIL_STATE_QUATERNION /
//! ODOMETRY, still sent) measures the estimate's errors.
//!
//! `cargo test --release --test estimator_flight -- --nocapture` prints the error figures.

use autopilot::control::{Measurement, V3};
use autopilot::estimator::{Estimators, StateEstimator};
use autopilot::flight::{Action, Event, Phase};
use autopilot::params::ParamStore;
use autopilot::pilot::Pilot;
use hil::Actuation;
use mavlink::dialects::common::{FailureType, FailureUnit, MavMessage};
use sitl::scenario::Scenario;
use sitl::sim::Simulation;
use std::f64::consts::PI;

struct Rig {
    sim: Simulation,
    pilot: Pilot,
    est: Estimators,
    notices: Vec<String>,
}

/// Estimate minus truth of one step.
#[derive(Clone, Copy, Debug)]
struct Error {
    attitude_deg: f64,
    rate: f64,
    position: f64,
    velocity: f64,
    /// The true state.
    truth: Measurement,
}

fn wrap(a: f64) -> f64 {
    (a + PI).rem_euclid(2.0 * PI) - PI
}

impl Rig {
    fn new() -> Self {
        let scenario = Scenario::sitl_default();
        let initial = scenario.plant.initial_state_or_zero();
        let sim = Simulation::new(&scenario, initial, 1000).unwrap();
        Self {
            sim,
            pilot: Pilot::new(ParamStore::default(), Default::default()),
            est: Estimators::new(None),
            notices: Vec::new(),
        }
    }

    fn step(&mut self) -> Option<Error> {
        let m = self.sim.messages();
        let t = m.sensor.time_usec;
        if let Some(g) = m.gps {
            self.est.observe(MavMessage::HIL_GPS(g));
        }
        // The default scenario sends the truth every step (the reference the errors are taken against).
        self.est.observe(MavMessage::HIL_STATE_QUATERNION(m.state.expect("the paper profile sends its state")));
        self.est.observe(MavMessage::ODOMETRY(m.odometry.expect("the paper profile sends odometry")));
        self.est.observe(MavMessage::HIL_SENSOR(m.sensor));
        let estimate = self.est.sensors.estimate(t);
        let truth = self.est.truth.estimate(t).unwrap();
        let act = match estimate {
            Some(e) => {
                self.pilot.set_position_valid(self.est.sensors.position_valid(t));
                self.pilot.step(t, &e)
            }
            None => Actuation::Off,
        };
        for e in self.pilot.take_events() {
            if let Event::Notice { text, .. } = e {
                self.notices.push(text);
            }
        }
        self.sim.advance(sitl::link::plant_input(act));
        estimate.map(|e| {
            let d = e.euler - truth.euler;
            Error {
                attitude_deg: V3::new(d.x, d.y, wrap(d.z)).norm().to_degrees(),
                rate: (e.rates - truth.rates).norm(),
                position: (e.position - truth.position).norm(),
                velocity: (e.velocity - truth.velocity).norm(),
                truth,
            }
        })
    }

    fn run(&mut self, seconds: f64) -> Vec<Error> {
        (0..(seconds * 1000.0).round() as usize).filter_map(|_| self.step()).collect()
    }

    fn apply(&mut self, a: Action) {
        self.pilot.apply(&a).unwrap_or_else(|e| panic!("{a:?}: {e}"));
    }
}

/// RMS and max of one error over `samples`.
fn stats(samples: &[Error], x: impl Fn(&Error) -> f64) -> (f64, f64) {
    let n = samples.len().max(1) as f64;
    let rms = (samples.iter().map(|s| x(s).powi(2)).sum::<f64>() / n).sqrt();
    (rms, samples.iter().map(x).fold(0.0, f64::max))
}

/// Prints and checks the errors of a flight segment: (rms, max) bounds per quantity.
fn check(name: &str, samples: &[Error], bounds: [(f64, f64); 4]) {
    let figures = [
        ("attitude deg", stats(samples, |s| s.attitude_deg)),
        ("rate rad/s", stats(samples, |s| s.rate)),
        ("position m", stats(samples, |s| s.position)),
        ("velocity m/s", stats(samples, |s| s.velocity)),
    ];
    for ((what, (rms, max)), (rms_bound, max_bound)) in figures.iter().zip(bounds) {
        println!("{name}: {what}: rms {rms:.4}, max {max:.4}");
        assert!(
            *rms < rms_bound && *max < max_bound,
            "{name}: {what}: rms {rms} (< {rms_bound}), max {max} (< {max_bound})"
        );
    }
}

fn take_off(rig: &mut Rig) -> Vec<Error> {
    // Until the first fix there is nothing to fly on.
    assert!(rig.run(0.05).is_empty() || rig.est.sensors.estimate(50_000).is_some());
    rig.run(1.0);
    assert!(rig.est.sensors.origin().is_some(), "the first fix set the origin");
    rig.apply(Action::Arm);
    rig.apply(Action::Takeoff { altitude: 5.0 });
    rig.run(12.0)
}

#[test]
fn hover_and_goto_on_the_sensor_estimate() {
    let mut rig = Rig::new();
    let climb = take_off(&mut rig);
    check("take-off", &climb, [(1.0, 2.5), (0.012, 0.035), (0.1, 0.25), (0.1, 0.3)]);
    let peak = climb.iter().map(|s| s.truth.position.z).fold(0.0, f64::max);
    // The climb's overshoot is the controllers' (the estimate is within centimetres of it).
    println!("take-off: true peak height {peak:.3} m");
    let hover = rig.run(10.0);
    check("hover", &hover, [(0.6, 1.0), (0.012, 0.03), (0.06, 0.1), (0.03, 0.05)]);
    let hover_error = stats(&hover, |s| (s.truth.position - V3::new(0.0, 0.0, 5.0)).norm());
    println!("hover: true distance from the set point: rms {:.4}, max {:.4}", hover_error.0, hover_error.1);
    assert!(hover_error.1 < 0.15, "hover error {hover_error:?}");
    // 10 m north-west with a quarter turn.
    let target = V3::new(6.0, 8.0, 5.0);
    rig.apply(Action::Reposition { position: target, yaw: Some(PI / 2.0) });
    let goto = rig.run(15.0);
    check("goto", &goto, [(1.0, 2.5), (0.012, 0.035), (0.1, 0.2), (0.15, 0.35)]);
    let last = goto.last().unwrap();
    assert!((last.truth.position - target).norm() < 0.35, "arrived at {}", last.truth.position);
    assert!(wrap(last.truth.euler.z - PI / 2.0).abs() < 0.05, "yaw {}", last.truth.euler.z);
    rig.apply(Action::Land);
    rig.run(15.0);
    assert!(!rig.pilot.armed(), "landed and disarmed: {:?}", rig.pilot.phase());
    let z = rig.sim.state().position.z;
    assert!(z < 0.1, "on the ground at {z}");
}

#[test]
fn gps_loss_dead_reckons_then_lands() {
    let mut rig = Rig::new();
    let _ = take_off(&mut rig);
    let here = rig.sim.state().position;
    assert!(rig.sim.inject(FailureUnit::FAILURE_UNIT_SENSOR_GPS, FailureType::FAILURE_TYPE_OFF, 0));
    // Dead reckoning: the hold goes on, on the IMU alone, for the no-aid time out.
    let reckoning = rig.run(4.5);
    assert!(matches!(rig.pilot.phase(), Phase::Hold { .. }), "{:?}", rig.pilot.phase());
    assert!(rig.pilot.failsafe().is_none());
    let drift = stats(&reckoning, |s| s.position).1;
    println!("dead reckoning 4.5 s: estimate error max {drift:.3} m");
    assert!(drift < 0.5, "dead reckoning drifted {drift} m");
    // Then the position is invalid: the failsafe lands in place.
    rig.run(1.0);
    assert!(rig.notices.iter().any(|n| n.contains("Position estimate lost")), "{:?}", rig.notices);
    assert!(matches!(rig.pilot.phase(), Phase::Land { .. }), "{:?}", rig.pilot.phase());
    assert_eq!(rig.pilot.failsafe(), Some(autopilot::flight::failsafe::Failsafe::Position));
    // Only landing is allowed while it lasts.
    assert!(rig.pilot.apply(&Action::Reposition { position: V3::new(5.0, 0.0, 5.0), yaw: None }).is_err());
    rig.run(15.0);
    let s = rig.sim.state().position;
    assert!(s.z < 0.1 && !rig.pilot.armed(), "landed: z {} {:?}", s.z, rig.pilot.phase());
    let moved = (s.xy() - here.xy()).norm();
    println!("landed {moved:.3} m from where the GPS was lost");
    assert!(moved < 3.0, "landed {moved} m away");
}
