//! Unit tests of the flight state machine.

use super::*;
use sticks::Sticks;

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
    f.update(4.9, &at(2.0));
    f.apply(&Action::Land, 5.0, &at(2.0)).unwrap();
    assert!(matches!(f.update(5.2, &at(2.0)), Command::Track(_)));
    // Touchdown at 9 s, thrust cut: landed after LAND_DETECT_TIME (0.3 s), then still armed
    // until COM_DISARM_LAND (0.5 s) has passed on the ground.
    f.set_thrust_ratio(0.1);
    assert!(matches!(f.update(9.0, &at(0.0)), Command::Track(_)));
    assert!(matches!(f.update(9.3, &at(0.0)), Command::Track(_)));
    assert!(f.landed());
    assert!(matches!(f.update(9.4, &at(0.0)), Command::Track(_)));
    assert!(matches!(f.update(9.8, &at(0.0)), Command::Track(_)));
    assert!(f.armed());
    assert!(matches!(f.update(9.9, &at(0.0)), Command::Off));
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
    let sp =
        Setpoint::Position { position: None, velocity: Some(V3::new(2.0, 0.0, 0.0)), yaw: Some(0.0), yaw_rate: None };
    f.apply(&Action::Setpoint(sp), 1.0, &m).unwrap();
    f.apply(&Action::Offboard { guided: false }, 1.0, &m).unwrap();
    assert_eq!(track(f.update(1.1, &m)).velocity, V3::new(2.0, 0.0, 0.0));
    // The stream stops: offboard is left for a hold after the timeout (announced), and the
    // hold lands after COM_OBL_LAND_T.
    assert_eq!(track(f.update(2.5, &m)).velocity, V3::zeros());
    assert_eq!(f.mode(), Mode::Hold);
    assert_eq!(f.failsafe(), Some(super::failsafe::Failsafe::Offboard));
    assert!(f
        .take_events()
        .iter()
        .any(|e| matches!(e, Event::Notice { text, .. } if text == "Offboard lost: holding")));
    f.update(7.4, &m);
    assert_eq!(f.mode(), Mode::Hold);
    f.update(7.6, &m);
    assert_eq!(f.mode(), Mode::Land);
}

// ---------------------------------------------------------------------------------------------
// Missions, geofence, rally, sticks: flown with perfect tracking (the vehicle is where the
// reference is), 50 Hz.
// ---------------------------------------------------------------------------------------------

use super::mission::{Item, Mission, State, Target};

const DT: f64 = 0.02;

/// Steps `f` from `t` for `seconds`, the vehicle following the reference exactly; returns
/// the time reached and every event.
fn fly(f: &mut Flight, t: &mut f64, m: &mut Measurement, seconds: f64) -> Vec<Event> {
    let mut events = Vec::new();
    let end = *t + seconds;
    while *t < end {
        match f.update(*t, m) {
            Command::Track(r) => {
                m.position = r.position;
                m.velocity = r.velocity;
                m.euler.z = r.yaw;
                // In the air the thrust carries the weight; on the ground the loop, pushed
                // down by the descending reference, cuts it (what the land detector feels).
                f.set_thrust_ratio(1.0);
                if m.position.z <= 0.0 {
                    // The ground.
                    m.position.z = 0.0;
                    m.velocity = V3::zeros();
                    f.set_thrust_ratio(0.1);
                }
            }
            Command::Off | Command::Attitude { .. } => m.velocity = V3::zeros(),
        }
        events.extend(f.take_events());
        *t += DT;
    }
    events
}

fn reached(events: &[Event]) -> Vec<usize> {
    events.iter().filter_map(|e| if let Event::Reached(s) = e { Some(*s) } else { None }).collect()
}

fn wp(x: f64, y: f64, z: f64) -> Item {
    Item::Waypoint { at: Target::at(V3::new(x, y, z)), hold: 0.0, acceptance: Some(0.5), yaw: None }
}

#[test]
fn a_mission_started_on_the_ground_takes_off_flies_jumps_and_returns() {
    let mut f = Flight::new(FlightLimits { rtl_altitude: 8.0, ..Default::default() });
    let items = vec![
        wp(10.0, 0.0, 5.0),
        Item::ChangeSpeed(2.0),
        wp(10.0, 10.0, 5.0),
        Item::Jump { target: 0, repeat: 1 },
        Item::Skip { command: 2000 },
        Item::Delay { time: 2.0 },
        Item::ReturnToLaunch,
    ];
    f.set_mission(Mission { items, first: 0 }, 0.0, &at(0.0));
    let (mut t, mut m) = (0.0, at(0.0));
    f.apply(&Action::Arm, t, &m).unwrap();
    f.apply(&Action::Mission, t, &m).unwrap();
    assert_eq!(f.mode(), Mode::Mission);
    assert!(matches!(f.phase, Phase::Mission { leg: Leg::Climb { target, item: false, .. } } if target.z == 5.0));
    let events = fly(&mut f, &mut t, &mut m, 120.0);
    // The jump flies 0 and 2 twice, then passes through 3 (jumps done), 4 (skipped), 5, 6.
    assert_eq!(reached(&events), vec![0, 1, 2, 0, 1, 2, 3, 4, 5, 6]);
    assert!(events.iter().any(|e| matches!(e, Event::Notice { text, .. } if text.contains("2000"))));
    assert_eq!(f.limits.cruise_speed, 2.0);
    assert_eq!(f.mission().1.state, State::Complete);
    assert!(!f.armed(), "returned, landed and disarmed: {:?}", f.phase);
    assert!(m.position.x.hypot(m.position.y) < 1e-6);
}

#[test]
fn pausing_holds_resuming_goes_on_and_a_new_current_item_is_flown_to() {
    let mut f = Flight::new(FlightLimits::default());
    f.set_mission(
        Mission { items: vec![wp(0.0, 0.0, 5.0), wp(40.0, 0.0, 5.0), wp(0.0, 40.0, 5.0)], first: 0 },
        0.0,
        &at(0.0),
    );
    let (mut t, mut m) = (0.0, at(0.0));
    f.apply(&Action::Arm, t, &m).unwrap();
    f.apply(&Action::Mission, t, &m).unwrap();
    fly(&mut f, &mut t, &mut m, 10.0);
    assert_eq!(f.mission().1.current, 1);
    f.apply(&Action::PauseContinue(false), t, &m).unwrap();
    assert_eq!((f.mode(), f.mission().1.state), (Mode::Hold, State::Paused));
    // Paused at cruise speed (5 m/s): it brakes at MPC_ACC_HOR (1.5 m/s²), 8.3 m, in 3.3 s.
    let (paused_at, speed) = (m.position, m.velocity.norm());
    assert!((speed - 5.0).abs() < 1e-6, "{speed}");
    fly(&mut f, &mut t, &mut m, 1.0);
    assert!(m.velocity.norm() < speed - 1.4 && m.velocity.norm() > speed - 1.6, "braking: {}", m.velocity);
    fly(&mut f, &mut t, &mut m, 2.5);
    let held = m.position;
    assert!(((held - paused_at).norm() - 25.0 / 3.0).abs() < 0.2, "stops v²/2a on: {held} {paused_at}");
    assert!(matches!(f.phase, Phase::Hold { .. }));
    fly(&mut f, &mut t, &mut m, 5.0);
    assert!((m.position - held).norm() < 1e-9, "and stays");
    f.apply(&Action::PauseContinue(true), t, &m).unwrap();
    assert_eq!((f.mode(), f.mission().1.state), (Mode::Mission, State::Active));
    f.apply(&Action::SetCurrent(2), t, &m).unwrap();
    let events = fly(&mut f, &mut t, &mut m, 60.0);
    assert_eq!(reached(&events), vec![2], "item 1 skipped by the new current item");
    assert!((m.position - V3::new(0.0, 40.0, 5.0)).norm() < 1e-6);
    assert_eq!(f.mission().1.state, State::Complete);
    assert_eq!(f.mode(), Mode::Hold, "holds at the end");
    assert!(f.apply(&Action::SetCurrent(9), t, &m).is_err());
}

#[test]
fn ardupilot_auto_waits_for_mission_start_and_never_flies_item_zero() {
    let mut f = Flight::new(FlightLimits::default());
    f.conventions = Conventions { mission_waits_for_start: true, sticks_in_hold: true };
    f.set_mission(Mission { items: vec![wp(99.0, 0.0, 0.0), wp(5.0, 0.0, 4.0)], first: 1 }, 0.0, &at(0.0));
    let (mut t, mut m) = (0.0, at(0.0));
    f.apply(&Action::Arm, t, &m).unwrap();
    f.apply(&Action::Mission, t, &m).unwrap();
    assert_eq!((f.phase, f.mode()), (Phase::Idle, Mode::Mission));
    f.apply(&Action::MissionStart { first: None }, t, &m).unwrap();
    let events = fly(&mut f, &mut t, &mut m, 30.0);
    assert_eq!(reached(&events), vec![1]);
    assert!((m.position - V3::new(5.0, 0.0, 4.0)).norm() < 1e-6);
}

#[test]
fn a_mission_without_items_or_with_a_far_first_waypoint_is_refused() {
    let mut f = Flight::new(FlightLimits { first_waypoint_distance: 100.0, ..Default::default() });
    let m = at(0.0);
    f.apply(&Action::Arm, 0.0, &m).unwrap();
    assert_eq!(f.apply(&Action::Mission, 0.0, &m), Err("no mission"));
    f.set_mission(Mission { items: vec![wp(500.0, 0.0, 5.0)], first: 0 }, 0.0, &m);
    assert_eq!(f.apply(&Action::Mission, 0.0, &m), Err("first waypoint farther than MIS_DIST_1WP"));
    assert_eq!(f.phase, Phase::Idle);
}

#[test]
fn a_geofence_breach_holds_once_and_return_to_launch_goes_to_the_nearest_rally_point() {
    let mut f = Flight::new(FlightLimits::default());
    f.fence.max_horizontal = 15.0;
    let (mut t, mut m) = (0.0, at(5.0));
    f.apply(&Action::Arm, t, &m).unwrap();
    f.phase = Phase::Hold { target: m.position, yaw: 0.0 };
    f.apply(&Action::Reposition { position: V3::new(30.0, 0.0, 5.0), yaw: None }, t, &m).unwrap();
    let events = fly(&mut f, &mut t, &mut m, 20.0);
    let notices: Vec<_> = events.iter().filter(|e| matches!(e, Event::Notice { .. })).collect();
    assert_eq!(notices.len(), 1, "{notices:?}");
    assert!(
        matches!(notices[0], Event::Notice { text, warning: true } if text.contains("Geofence") && text.contains("holding"))
    );
    assert!(matches!(f.phase, Phase::Hold { .. }) && f.fence_breached());
    assert!(m.position.x > 15.0 && m.position.x < 15.2, "stops at the fence: {}", m.position);
    // Back inside re-arms the fence; a return flies to the nearest rally point.
    f.fence.max_horizontal = 0.0;
    f.rally = vec![V3::new(20.0, 5.0, 0.0), V3::new(-50.0, 0.0, 0.0)];
    f.apply(&Action::ReturnToLaunch, t, &m).unwrap();
    fly(&mut f, &mut t, &mut m, 60.0);
    assert!(!f.armed());
    assert!((m.position.x - 20.0).abs() < 1e-6 && (m.position.y - 5.0).abs() < 1e-6, "{}", m.position);
}

#[test]
fn sticks_fly_position_mode_centred_sticks_hold_and_a_lost_stream_returns() {
    let mut f = Flight::new(FlightLimits { speed_factor: 2.0, ..Default::default() });
    let (mut t, mut m) = (0.0, at(5.0));
    f.apply(&Action::Arm, t, &m).unwrap();
    f.phase = Phase::Hold { target: m.position, yaw: 0.0 };
    f.apply(&Action::PositionHold, t, &m).unwrap();
    assert_eq!(f.mode(), Mode::Position);
    let push = Sticks { forward: 0.55, ..Default::default() };
    // 0.55 of travel past the 0.1 dead zone is half speed: 5 m/s north for 2 s.
    for _ in 0..100 {
        f.apply(&Action::Sticks(push), t, &m).unwrap();
        fly(&mut f, &mut t, &mut m, DT);
    }
    assert!((m.position.x - 10.0).abs() < 0.11, "{}", m.position);
    let stop = m.position;
    for _ in 0..100 {
        f.apply(&Action::Sticks(Sticks::default()), t, &m).unwrap();
        fly(&mut f, &mut t, &mut m, DT);
    }
    assert!((m.position - stop).norm() < 1e-9, "centred sticks hold");
    // The stream stops: hold for COM_RC_LOSS_T (0.5 s × speed factor 2) + COM_FAIL_ACT_T,
    // then return (NAV_RC_ACT 2).
    let events = fly(&mut f, &mut t, &mut m, 1.1);
    assert!(events.iter().any(|e| matches!(e, Event::Notice { text, .. } if text.contains("lost: holding"))));
    assert!(matches!(f.phase, Phase::Hold { .. }));
    let events = fly(&mut f, &mut t, &mut m, 5.0);
    assert!(events.iter().any(|e| matches!(e, Event::Notice { text, .. } if text.contains("returning"))));
    assert_eq!(f.mode(), Mode::ReturnToLaunch);
    // PX4's AUTO.LOITER ignores sticks.
    let mut g = Flight::new(FlightLimits::default());
    g.apply(&Action::Arm, 0.0, &at(5.0)).unwrap();
    g.phase = Phase::Hold { target: V3::new(0.0, 0.0, 5.0), yaw: 0.0 };
    g.apply(&Action::Sticks(push), 0.0, &at(5.0)).unwrap();
    assert_eq!(track(g.update(0.02, &at(5.0))).position, V3::new(0.0, 0.0, 5.0));
}
