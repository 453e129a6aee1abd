//! The lockstep protocol end to end: the server runs in a thread on an ephemeral 127.0.0.1
//! port, a fake autopilot drives it.

mod common;

use common::{FakeAutopilot, ARMED, LOCKSTEP};
use mavlink::dialects::common::MavMessage;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use plant::rotors::ActuatorModel;
use plant::PlantState;
use sitl::link::{Counters, LinkConfig, LockstepServer};
use sitl::pacing::Speed;
use sitl::sim::Simulation;
use sitl::Scenario;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

const DT_US: u64 = 1000;
/// Motor command that holds the default 2.4 kg vehicle: m g / (4 T_max).
const HOVER: f32 = 0.5;
/// Long enough that a loaded CI machine never triggers a resend by accident.
const PATIENT: Duration = Duration::from_secs(3);

struct Running {
    addr: SocketAddr,
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<(Counters, PlantState, u64)>>,
}

impl Running {
    fn start(scenario: &Scenario, timeout: Duration) -> Self {
        Self::start_with(scenario, timeout, sitl::link::PEER_TIMEOUT)
    }

    fn start_with(scenario: &Scenario, timeout: Duration, peer_timeout: Duration) -> Self {
        Self::start_cfg(scenario, LinkConfig { timeout, peer_timeout, ..Self::cfg() })
    }

    fn cfg() -> LinkConfig {
        LinkConfig { speed: Speed::Max, split: true, ..LinkConfig::default() }
    }

    fn start_cfg(scenario: &Scenario, cfg: LinkConfig) -> Self {
        let sim = Simulation::new(scenario, scenario.plant.initial_state_or_zero(), 1000).unwrap();
        let mut server = LockstepServer::bind("127.0.0.1:0".parse().unwrap(), sim, cfg).unwrap();
        let addr = server.local_addr().unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let handle = std::thread::spawn(move || {
            let c = server.run(&flag).unwrap();
            (c, *server.simulation().state(), server.simulation().time_usec())
        });
        Self { addr, stop, handle: Some(handle) }
    }

    /// Stops the server: counters, final state and final time_usec.
    fn finish(mut self) -> (Counters, PlantState, u64) {
        self.stop.store(true, Ordering::Relaxed);
        self.handle.take().unwrap().join().unwrap()
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

fn quiet(mut s: Scenario) -> Scenario {
    s.sensors.noise = false;
    s
}

/// Ideal actuator, no ground, no disturbance, no inertia switch, at 10 m up, at rest.
fn free_flight() -> Scenario {
    let mut s = quiet(Scenario::sitl_default());
    s.plant.actuator.model = ActuatorModel::Ideal;
    s.plant.ground = false;
    s.plant.initial.position = Some([0.0, 0.0, 10.0]);
    s
}

fn hover_thrust(s: &Scenario) -> f32 {
    (s.plant.vehicle.mass * s.plant.vehicle.gravity) as f32
}

fn euler_of(q: [f32; 4]) -> (f64, f64, f64) {
    let q = q.map(f64::from);
    UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3])).euler_angles()
}

#[test]
fn time_advances_by_exactly_dt_per_answered_step_and_messages_come_in_order() {
    let run = Running::start(&quiet(Scenario::sitl_default()), PATIENT);
    let mut ap = FakeAutopilot::new(run.addr);
    ap.heartbeat(false);
    for k in 0..300u64 {
        let step = ap.recv_step();
        assert_eq!(step.time_usec(), k * DT_US);
        assert_eq!(step.state.as_ref().unwrap().time_usec, k * DT_US);
        assert_eq!(step.odometry.as_ref().unwrap().time_usec, k * DT_US);
        assert_eq!(step.sensor.id, 0);
        // HIL_GPS and BATTERY_STATUS at 10 Hz.
        let gps_due = k % 100 == 0;
        assert_eq!(step.gps.is_some(), gps_due, "step {k}");
        assert_eq!(step.battery.is_some(), gps_due, "step {k}");
        let expect: &[u32] = if gps_due { &[113, 115, 331, 147, 350, 107] } else { &[115, 331, 350, 107] };
        assert_eq!(step.order, expect);
        ap.answer_motors(step.time_usec(), [HOVER; 4], false);
    }
    let last = ap.recv_step();
    assert_eq!(last.time_usec(), 300 * DT_US);
    let (c, _, t) = run.finish();
    assert_eq!((c.steps, c.resends, c.stale, c.garbage, c.other), (300, 0, 0, 0, 1));
    assert_eq!(t, 300 * DT_US);
}

#[test]
fn a_dropped_answer_is_resent_byte_for_byte_and_time_does_not_advance() {
    // Noise on: a resend must not draw new noise.
    let run = Running::start(&Scenario::sitl_default(), Duration::from_millis(30));
    let mut ap = FakeAutopilot::new(run.addr);
    ap.heartbeat(false);
    for _ in 0..5 {
        let s = ap.recv_step();
        ap.answer_motors(s.time_usec(), [HOVER; 4], false);
    }
    let first = ap.recv_step();
    assert_eq!(first.time_usec(), 5 * DT_US);
    // No answer: the same datagrams again, twice.
    for _ in 0..2 {
        let again = ap.recv_step();
        assert_eq!(again.datagrams, first.datagrams);
    }
    ap.answer_motors(first.time_usec(), [HOVER; 4], false);
    // A resend may still be in flight; skip copies of step 5.
    let mut next = ap.recv_step();
    while next.time_usec() == 5 * DT_US {
        next = ap.recv_step();
    }
    assert_eq!(next.time_usec(), 6 * DT_US);
    let (c, _, t) = run.finish();
    assert!(c.resends >= 2, "{c}");
    assert_eq!((c.steps, t), (6, 6 * DT_US));
}

#[test]
fn with_a_reply_window_a_missing_answer_is_missed_and_a_late_one_dropped() {
    let window = Duration::from_millis(20);
    let cfg = LinkConfig { reply_window: Some(window), ..Running::cfg() };
    let run = Running::start_cfg(&quiet(Scenario::sitl_default()), cfg);
    let mut ap = FakeAutopilot::new(run.addr);
    ap.heartbeat(false);
    let s = ap.recv_step();
    ap.answer_motors(s.time_usec(), [HOVER; 4], false);
    // No answer to step 1: after the window the plant integrates it (motors off) and goes on,
    // never resending.
    let one = ap.recv_step();
    assert_eq!(one.time_usec(), DT_US);
    let sent = Instant::now();
    let two = ap.recv_step();
    assert!(sent.elapsed() >= window - Duration::from_millis(2), "{:?}", sent.elapsed());
    assert_eq!(two.time_usec(), 2 * DT_US, "the plant moved on");
    // The answer to step 1 now is late: dropped, and step 2 still waits for its own.
    ap.answer_motors(DT_US, [HOVER; 4], false);
    ap.answer_motors(2 * DT_US, [HOVER; 4], false);
    assert_eq!(ap.recv_step().time_usec(), 3 * DT_US);
    let (c, _, t) = run.finish();
    // Steps 0 and 2 were answered; every other step integrated is a miss (the plant goes on
    // missing once the fake autopilot stops answering).
    assert_eq!((c.late, c.resends, c.stale), (1, 0, 0), "{c}");
    assert!(t >= 3 * DT_US);
    assert_eq!(c.steps, t / DT_US, "{c}");
    assert_eq!(c.missed, c.steps - 2, "{c}");
}

#[test]
fn stale_answers_are_ignored() {
    let run = Running::start(&quiet(Scenario::sitl_default()), PATIENT);
    let mut ap = FakeAutopilot::new(run.addr);
    ap.heartbeat(false);
    for _ in 0..3 {
        let s = ap.recv_step();
        ap.answer_motors(s.time_usec(), [HOVER; 4], false);
    }
    let s = ap.recv_step();
    let t = s.time_usec();
    ap.answer_motors(t - DT_US, [HOVER; 4], false);
    ap.answer_motors(t + DT_US, [HOVER; 4], false);
    ap.answer_motors(t + 1, [HOVER; 4], false);
    ap.set_timeout(Duration::from_millis(200));
    assert!(ap.try_recv_step().is_none(), "a stale answer advanced the plant");
    ap.set_timeout(Duration::from_secs(5));
    ap.answer_motors(t, [HOVER; 4], false);
    assert_eq!(ap.recv_step().time_usec(), t + DT_US);
    let (c, _, _) = run.finish();
    assert_eq!((c.steps, c.stale, c.resends, c.garbage), (4, 3, 0, 0));
}

/// Deterministic junk (xorshift), rich in MAVLink start bytes.
fn junk(i: u64) -> Vec<u8> {
    let mut x = 0x9E37_79B9_7F4A_7C15u64 ^ i.wrapping_mul(0xD1B5_4A32_D192_ED03);
    let mut next = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x
    };
    let len = (next() % 300) as usize + 1;
    (0..len)
        .map(|_| match next() % 8 {
            0 => 0xFD,
            1 => 0xFE,
            _ => next() as u8,
        })
        .collect()
}

#[test]
fn a_thousand_garbage_datagrams_change_only_the_garbage_counter() {
    let run = Running::start(&quiet(Scenario::sitl_default()), PATIENT);
    let mut ap = FakeAutopilot::new(run.addr);
    ap.heartbeat(false);
    let mut sent = 0u64;
    for k in 0..100u64 {
        let s = ap.recv_step();
        assert_eq!(s.time_usec(), k * DT_US);
        let good = ap.encode(&FakeAutopilot::controls(s.time_usec(), LOCKSTEP, ARMED, [HOVER; 4]), false);
        let mut bad_crc = good.clone();
        *bad_crc.last_mut().unwrap() ^= 0x55;
        let kinds: [Vec<u8>; 10] = [
            junk(sent),
            good[..good.len() - 1].to_vec(), // truncated: no CRC byte
            good[..good.len() / 2].to_vec(),
            vec![0xFD, 0xFF, 0, 0, 0, 0, 0, 0, 0, 0], // header of a 255-byte frame that never comes
            bad_crc,
            vec![],
            vec![0xFE],
            junk(sent + 1),
            good[1..].to_vec(), // no start byte
            junk(sent + 2),
        ];
        for d in &kinds {
            ap.send_raw(d);
        }
        sent += kinds.len() as u64;
        ap.send_raw(&good);
    }
    assert_eq!(ap.recv_step().time_usec(), 100 * DT_US);
    let (c, _, _) = run.finish();
    assert_eq!(sent, 1000);
    assert_eq!(c, Counters { steps: 100, garbage: 1000, other: 1, ..Counters::default() });
}

#[test]
fn mavlink_1_and_2_frames_are_both_accepted() {
    let run = Running::start(&quiet(Scenario::sitl_default()), PATIENT);
    let mut ap = FakeAutopilot::new(run.addr);
    ap.heartbeat(true);
    for k in 0..20u64 {
        let s = ap.recv_step();
        assert_eq!(s.time_usec(), k * DT_US);
        ap.answer_motors(s.time_usec(), [HOVER; 4], k % 2 == 0);
    }
    ap.recv_step();
    let (c, _, _) = run.finish();
    assert_eq!((c.steps, c.garbage, c.stale), (20, 0, 0));
}

#[test]
fn wrench_mode_with_the_ideal_actuator_hovers_in_place() {
    let s = free_flight();
    let run = Running::start(&s, PATIENT);
    let mut ap = FakeAutopilot::new(run.addr);
    ap.heartbeat(false);
    for _ in 0..1000 {
        let step = ap.recv_step();
        ap.answer_wrench(step.time_usec(), hover_thrust(&s), [0.0; 3]);
    }
    let last = ap.recv_step();
    let (c, x, _) = run.finish();
    assert_eq!(c.steps, 1000);
    assert!((x.position - Vector3::new(0.0, 0.0, 10.0)).norm() < 1e-4, "{:?}", x.position);
    assert!(x.euler.norm() < 1e-12 && x.rates.norm() < 1e-12);
    let od = last.odometry.as_ref().unwrap();
    assert!((od.z + 10.0).abs() < 1e-4 && od.x.abs() < 1e-6 && od.y.abs() < 1e-6);
}

/// Applies a constant FRD torque for 100 steps at hover thrust; returns the final messages
/// and the plant state.
fn torque_response(torque_frd: [f32; 3]) -> (common::Step, PlantState) {
    let s = free_flight();
    let run = Running::start(&s, PATIENT);
    let mut ap = FakeAutopilot::new(run.addr);
    ap.heartbeat(false);
    for _ in 0..100 {
        let step = ap.recv_step();
        ap.answer_wrench(step.time_usec(), hover_thrust(&s), torque_frd);
    }
    let step = ap.recv_step();
    let (_, x, _) = run.finish();
    (step, x)
}

#[test]
fn positive_frd_torques_turn_the_vehicle_the_ned_positive_way() {
    // Pitch up: NED pitch increases, pitchspeed > 0; in the paper's FLU the angle is negative.
    let (step, x) = torque_response([0.0, 0.5, 0.0]);
    let (roll, pitch, yaw) = euler_of(step.state.as_ref().unwrap().attitude_quaternion);
    assert!(pitch > 0.01, "pitch {pitch}");
    assert!(roll.abs() < 1e-6 && yaw.abs() < 1e-6);
    assert!(step.odometry.as_ref().unwrap().pitchspeed > 0.0 && step.sensor.ygyro > 0.0);
    assert!(x.euler.y < 0.0);
    // Nose up = the body's forward axis points up: negative NED z.
    let q = step.odometry.as_ref().unwrap().q.map(f64::from);
    let nose = UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3])) * Vector3::x();
    assert!(nose.z < 0.0);

    // Roll right (right wing down): positive NED roll.
    let (step, _) = torque_response([0.5, 0.0, 0.0]);
    let (roll, _, _) = euler_of(step.state.as_ref().unwrap().attitude_quaternion);
    assert!(roll > 0.01 && step.sensor.xgyro > 0.0);

    // Yaw clockwise seen from above: positive NED yaw.
    let (step, x) = torque_response([0.0, 0.0, 0.5]);
    let (_, _, yaw) = euler_of(step.state.as_ref().unwrap().attitude_quaternion);
    assert!(yaw > 0.001 && step.sensor.zgyro > 0.0 && x.euler.z < 0.0);
}

#[test]
fn at_rest_on_the_ground_the_accelerometer_reads_minus_g_in_frd() {
    // Noise on: average it out.
    let s = Scenario::sitl_default();
    let run = Running::start(&s, PATIENT);
    let mut ap = FakeAutopilot::new(run.addr);
    ap.heartbeat(false);
    let (mut sum, n) = (Vector3::zeros(), 400);
    let mut gps = None;
    for _ in 0..n {
        let step = ap.recv_step();
        let m = &step.sensor;
        sum += Vector3::new(m.xacc, m.yacc, m.zacc).cast::<f64>();
        gps = gps.or(step.gps.clone());
        // Disarmed (mode 0): motors off whatever the controls say.
        ap.send(&FakeAutopilot::controls(step.time_usec(), LOCKSTEP, 0, [1.0; 4]), false);
    }
    let mean = sum / f64::from(n);
    assert!((mean - Vector3::new(0.0, 0.0, -9.8)).norm() < 0.02, "{mean:?}");
    let gps = gps.unwrap();
    assert_eq!((gps.lat, gps.lon, gps.alt, gps.fix_type), (473_977_420, 85_455_940, 488_000, 3));
    let (_, x, _) = run.finish();
    assert_eq!(x.position, Vector3::zeros());
}

#[test]
fn the_attitude_quaternion_is_that_of_the_flipped_euler_angles() {
    let mut s = free_flight();
    s.plant.initial.attitude = Some([0.1, 0.2, 0.3]);
    let run = Running::start(&s, PATIENT);
    let mut ap = FakeAutopilot::new(run.addr);
    ap.heartbeat(false);
    let step = ap.recv_step();
    let expect = UnitQuaternion::from_euler_angles(0.1, -0.2, -0.3);
    let expect = [expect.w, expect.i, expect.j, expect.k];
    for q in [step.state.as_ref().unwrap().attitude_quaternion, step.odometry.as_ref().unwrap().q] {
        for (got, want) in q.iter().zip(&expect) {
            assert!((f64::from(*got) - want).abs() < 1e-6, "{q:?} vs {expect:?}");
        }
    }
    let (roll, pitch, yaw) = euler_of(step.state.as_ref().unwrap().attitude_quaternion);
    assert!((roll - 0.1).abs() < 1e-6 && (pitch + 0.2).abs() < 1e-6 && (yaw + 0.3).abs() < 1e-6);
    drop(run);
}

#[test]
fn another_address_cannot_take_the_link_from_a_live_peer() {
    let run = Running::start(&quiet(Scenario::sitl_default()), PATIENT);
    let mut a = FakeAutopilot::new(run.addr);
    a.heartbeat(false);
    let mut impostor = FakeAutopilot::new(run.addr);
    impostor.set_timeout(Duration::from_millis(200));
    for k in 0..50u64 {
        let s = a.recv_step();
        assert_eq!(s.time_usec(), k * DT_US);
        // The impostor heartbeats and answers every step first, with the rotors stopped.
        impostor.heartbeat(false);
        impostor.send(&FakeAutopilot::controls(s.time_usec(), common::LOCKSTEP, ARMED, [0.0; 4]), false);
        a.answer_motors(s.time_usec(), [HOVER; 4], false);
    }
    assert!(impostor.try_recv_step().is_none(), "the impostor is sent nothing");
    let (c, state, t) = run.finish();
    assert_eq!((c.steps, c.intruder, c.takeovers, c.stale), (50, 100, 0, 0));
    assert_eq!(t, 50 * DT_US);
    // The rotors got the peer's hover command: spun up from rest through the 20 ms lag.
    assert!(state.rotor_thrust.iter().all(|&f| f > 5.0), "{:?}", state.rotor_thrust);
}

#[test]
fn a_heartbeat_from_a_new_address_takes_over_once_the_peer_is_dead() {
    let peer_timeout = Duration::from_millis(300);
    let run = Running::start_with(&quiet(Scenario::sitl_default()), PATIENT, peer_timeout);
    let mut a = FakeAutopilot::new(run.addr);
    a.heartbeat(false);
    for _ in 0..3 {
        let s = a.recv_step();
        a.answer_motors(s.time_usec(), [HOVER; 4], false);
    }
    let pending = a.recv_step();
    // A restarted autopilot on another port, while the old one still counts as alive: ignored.
    let mut b = FakeAutopilot::new(run.addr);
    b.set_timeout(Duration::from_millis(100));
    b.heartbeat(false);
    assert!(b.try_recv_step().is_none(), "no takeover while the peer is alive");
    // The old autopilot goes silent; after the peer timeout b's next heartbeat takes over and
    // gets the pending step at once.
    std::thread::sleep(peer_timeout + Duration::from_millis(100));
    b.set_timeout(Duration::from_secs(5));
    b.heartbeat(false);
    let s = b.recv_step();
    assert_eq!(s.datagrams, pending.datagrams);
    // The old address is no longer the peer: its answer is ignored.
    a.answer_motors(s.time_usec(), [HOVER; 4], false);
    b.answer_motors(s.time_usec(), [HOVER; 4], false);
    assert_eq!(b.recv_step().time_usec(), 4 * DT_US);
    let (c, _, _) = run.finish();
    assert_eq!((c.steps, c.intruder, c.takeovers), (4, 2, 1));
}

#[test]
fn messages_other_than_controls_are_counted_and_ignored() {
    let run = Running::start(&quiet(Scenario::sitl_default()), PATIENT);
    let mut ap = FakeAutopilot::new(run.addr);
    ap.heartbeat(false);
    let s = ap.recv_step();
    ap.heartbeat(false);
    ap.send(&MavMessage::HEARTBEAT(Default::default()), true);
    ap.answer_motors(s.time_usec(), [HOVER; 4], false);
    assert_eq!(ap.recv_step().time_usec(), DT_US);
    let (c, _, _) = run.finish();
    assert_eq!((c.steps, c.other), (1, 3));
}

/// A PARAM_SET and an injected failure in the datagram of a step's answer: applied before that
/// step is integrated, answered in the next step; the same requests in a duplicated (stale)
/// answer are dropped with it.
#[test]
fn requests_in_an_answer_act_at_that_step_and_are_answered_in_the_next() {
    use mavlink::dialects::common::{MavCmd, MavParamType, MavResult, COMMAND_LONG_DATA, PARAM_SET_DATA};
    let run = Running::start(&quiet(Scenario::sitl_default()), PATIENT);
    let mut ap = FakeAutopilot::new(run.addr);
    ap.heartbeat(false);
    let first = ap.recv_step();
    let (inertia, _) = hil::sim_params::parse_truth(first.truth.as_ref().unwrap()).unwrap();
    assert_eq!(inertia[1], 0.16f32 as f64);
    let set = MavMessage::PARAM_SET(PARAM_SET_DATA {
        param_value: 1.5,
        target_system: 1,
        target_component: hil::ports::SIM_COMPONENT_ID,
        param_id: "SIM_I_SCALE_Y".into(),
        param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
    });
    let bad = MavMessage::PARAM_SET(PARAM_SET_DATA {
        param_value: 99.0,
        target_system: 1,
        target_component: hil::ports::SIM_COMPONENT_ID,
        param_id: "SIM_MASS_SCALE".into(),
        param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
    });
    let inject = |unit: f32, instance: f32| {
        MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: unit,
            param2: 1.0,
            param3: instance,
            command: MavCmd::MAV_CMD_INJECT_FAILURE,
            target_system: 1,
            target_component: hil::ports::SIM_COMPONENT_ID,
            ..Default::default()
        })
    };
    // Motor 1 off, the baro off (unsupported).
    let requests = [set, bad, inject(101.0, 1.0), inject(3.0, 0.0)];
    ap.answer_with(first.time_usec(), [HOVER; 4], &requests);
    // The same datagram again, as a network duplicate: stale, its requests dropped.
    ap.answer_with(first.time_usec(), [HOVER; 4], &requests[..1]);
    let second = ap.recv_step();
    let (inertia, _) = hil::sim_params::parse_truth(second.truth.as_ref().unwrap()).unwrap();
    assert_eq!(inertia[1], 0.24f32 as f64, "the new inertia is in force from the step of the request");
    let acks: Vec<_> = second
        .replies
        .iter()
        .filter_map(|m| match m {
            MavMessage::COMMAND_ACK(a) => Some(a.result),
            _ => None,
        })
        .collect();
    assert_eq!(acks, vec![MavResult::MAV_RESULT_ACCEPTED, MavResult::MAV_RESULT_UNSUPPORTED]);
    let values: Vec<_> = second
        .replies
        .iter()
        .filter_map(|m| match m {
            MavMessage::PARAM_VALUE(v) => Some((v.param_id.to_str().unwrap().to_string(), v.param_value)),
            _ => None,
        })
        .collect();
    assert_eq!(values, vec![("SIM_I_SCALE_Y".to_string(), 1.5), ("SIM_MASS_SCALE".to_string(), 1.0)]);
    ap.answer_motors(second.time_usec(), [HOVER; 4], false);
    let third = ap.recv_step();
    assert!(third.replies.is_empty(), "the duplicate's request was dropped");
    let (c, _, _) = run.finish();
    assert_eq!(c.stale, 1);
}
