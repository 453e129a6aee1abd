//! Unit tests of the flight state machine.

use super::*;

fn at(z: f64) -> Measurement {
    Measurement { position: V3::new(0.0, 0.0, z), ..Default::default() }
}

fn track(c: Command) -> Reference {
    match c {
        Command::Track(r) => r,
        other => panic!("expected a reference, got {other:?}"),
    }
}

#[test]
fn takeoff_climbs_at_the_takeoff_speed_then_holds_and_retries_are_idempotent() {
    let mut f = Flight::new(FlightLimits::default());
    let m = at(0.0);
    assert!(f.apply(&Action::Takeoff { altitude: 5.0 }, 0.0, &m).is_err());
    f.apply(&Action::Arm, 0.0, &m).unwrap();
    f.apply(&Action::Takeoff { altitude: 5.0 }, 1.0, &m).unwrap();
    f.apply(&Action::Takeoff { altitude: 5.0 }, 1.4, &at(0.3)).unwrap();
    let r = track(f.update(3.0, &m));
    assert!((r.position.z - 2.0).abs() < 1e-12 && r.velocity.z == 1.0);
    assert_eq!(track(f.update(7.0, &at(5.0))).position.z, 5.0);
    assert!(matches!(f.phase, Phase::Hold { .. }));
    assert_eq!(f.mode(), Mode::Hold);
}

#[test]
fn landing_disarms_after_touchdown_and_refusals_fit_the_state() {
    let mut f = Flight::new(FlightLimits::default());
    assert!(f.apply(&Action::Land, 0.0, &at(0.0)).is_err());
    f.apply(&Action::Arm, 0.0, &at(0.0)).unwrap();
    assert!(f.apply(&Action::Reposition { position: V3::new(1.0, 0.0, 2.0), yaw: None }, 0.0, &at(0.0)).is_err());
    f.apply(&Action::Takeoff { altitude: 2.0 }, 0.0, &at(0.0)).unwrap();
    f.apply(&Action::Land, 5.0, &at(2.0)).unwrap();
    assert!(matches!(f.update(5.2, &at(2.0)), Command::Track(_)));
    // Touchdown at 9 s: still armed until COM_DISARM_LAND (0.5 s) has passed on the ground.
    assert!(matches!(f.update(9.0, &at(0.0)), Command::Track(_)));
    assert!(matches!(f.update(9.4, &at(0.0)), Command::Track(_)));
    assert!(f.armed());
    assert!(matches!(f.update(9.5, &at(0.0)), Command::Off));
    assert!(!f.armed());
}

#[test]
fn return_to_launch_climbs_returns_and_lands() {
    let mut f = Flight::new(FlightLimits { rtl_altitude: 10.0, ..Default::default() });
    let m = Measurement { position: V3::new(20.0, 0.0, 5.0), ..Default::default() };
    f.apply(&Action::Arm, 0.0, &m).unwrap();
    f.phase = Phase::Hold { target: m.position, yaw: 0.0 };
    f.apply(&Action::ReturnToLaunch, 0.0, &m).unwrap();
    let mut t = 0.0;
    while t < 60.0 && !matches!(f.phase, Phase::Land { .. }) {
        f.update(t, &m);
        t += 0.1;
    }
    assert!(matches!(f.phase, Phase::Land { x, y, .. } if x.abs() < 1e-9 && y.abs() < 1e-9), "{:?}", f.phase);
    assert_eq!(f.mode(), Mode::Land);
}

#[test]
fn offboard_needs_a_set_point_and_falls_back_to_hold_then_land() {
    let mut f = Flight::new(FlightLimits::default());
    let m = at(5.0);
    f.apply(&Action::Arm, 0.0, &m).unwrap();
    f.phase = Phase::Hold { target: m.position, yaw: 0.0 };
    assert!(f.apply(&Action::Offboard { guided: false }, 1.0, &m).is_err());
    let sp = Setpoint::Position {
        position: None,
        velocity: Some(V3::new(2.0, 0.0, 0.0)),
        yaw: Some(0.0),
        yaw_rate: None,
    };
    f.apply(&Action::Setpoint(sp), 1.0, &m).unwrap();
    f.apply(&Action::Offboard { guided: false }, 1.0, &m).unwrap();
    assert_eq!(track(f.update(1.1, &m)).velocity, V3::new(2.0, 0.0, 0.0));
    // The stream stops: hold after the timeout, land after the hold time.
    assert_eq!(track(f.update(2.5, &m)).velocity, V3::zeros());
    assert_eq!(f.mode(), Mode::Offboard);
    f.update(8.5, &m);
    assert_eq!(f.mode(), Mode::Land);
}
