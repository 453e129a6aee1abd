//! Limits, refusals per client, command authority and the client-loss failsafes, through the
//! core as a ground station drives it.

use super::*;
use crate::flight::failsafe::Failsafe;
use mavlink::dialects::common::{MavState, HEARTBEAT_DATA, MANUAL_CONTROL_DATA};

const CHANGE_SPEED: MavCmd = MavCmd::MAV_CMD_DO_CHANGE_SPEED;
const REPOSITION: MavCmd = MavCmd::MAV_CMD_DO_REPOSITION;
const TAKEOFF: MavCmd = MavCmd::MAV_CMD_NAV_TAKEOFF;
const ARM: MavCmd = MavCmd::MAV_CMD_COMPONENT_ARM_DISARM;

fn gcs_heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        mavtype: mavlink::dialects::common::MavType::MAV_TYPE_GCS,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        ..Default::default()
    })
}

fn from_system(system: u32) -> MavHeader {
    MavHeader { system_id: system, component_id: 190, sequence: 1 }
}

impl Rig {
    fn send_as(&mut self, system: u32, msg: MavMessage) -> Outbox {
        self.next_request();
        self.gs.handle(&mut self.pilot, Incoming::message(route(), from_system(system), msg))
    }

    fn set_param(&mut self, param: Param, value: f64) {
        self.pilot.set_param(param, value).unwrap();
    }

    /// Steps the pilot for `seconds` at RATE_LOOP_HZ (1 kHz), standing at `z`; the events
    /// become outboxes the way the runtime drains them.
    fn fly_for(&mut self, seconds: f64, z: f64) -> Vec<String> {
        let t0 = (self.pilot.time() * 1e6).round() as u64;
        let mut texts_seen = Vec::new();
        for k in 1..=(seconds * 1000.0).round() as u64 {
            self.pilot.step(t0 + k * 1000, &at(z));
            let mut out = Outbox::default();
            self.gs.after_step(&mut self.pilot, &mut out);
            texts_seen.extend(texts(&out));
        }
        texts_seen
    }
}

#[test]
fn absurd_speeds_positions_and_altitudes_are_denied_and_change_nothing() {
    for personality in BOTH {
        let mut rig = Rig::flying(personality);
        let before = rig.state();
        let out = rig.long(CHANGE_SPEED, [1.0, 1e38, -1.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(ack(&out, CHANGE_SPEED), MavResult::MAV_RESULT_DENIED);
        assert!(refusal(&out).contains("out of range"));
        let out = rig.long(CHANGE_SPEED, [1.0, 20.0, -1.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(ack(&out, CHANGE_SPEED), MavResult::MAV_RESULT_ACCEPTED, "the parameter's maximum is fine");
        for (lat, lon, alt) in [(1e38, 1e38, 10.0), (214.7, 8.5, 10.0), (47.3978, 8.5456, 1e38), (48.0, 8.5456, 500.0)]
        {
            let out = rig.long(REPOSITION, [-1.0, 0.0, 0.0, f32::NAN, lat, lon, alt]);
            assert_eq!(ack(&out, REPOSITION), MavResult::MAV_RESULT_DENIED, "{lat} {lon} {alt}");
            assert!(!refusal(&out).is_empty());
            assert_eq!(rig.state(), before);
        }
        let out = rig.long(REPOSITION, [1e38, 0.0, 0.0, f32::NAN, f32::NAN, f32::NAN, f32::NAN]);
        assert_eq!(ack(&out, REPOSITION), MavResult::MAV_RESULT_DENIED, "a speed of 1e38");
        assert_eq!(rig.state(), before);
    }
    let mut rig = Rig::armed(Personality::Px4);
    let out = rig.long(TAKEOFF, [0.0, 0.0, 0.0, f32::NAN, f32::NAN, f32::NAN, 1e38]);
    assert_eq!(ack(&out, TAKEOFF), MavResult::MAV_RESULT_DENIED);
    assert_eq!(rig.pilot.phase(), Phase::Idle);
}

#[test]
fn absurd_offboard_set_points_are_refused_or_clamped() {
    let mut rig = Rig::flying(Personality::Px4);
    let before = rig.state();
    let out = rig.send(local_msg(MavFrame::MAV_FRAME_LOCAL_NED, POSITION_YAW, [1e38, 0.0, -5.0], (1, 1)));
    assert!(refusal(&out).contains("from home"));
    assert_eq!(rig.state(), before);
    // A velocity of 1e38 is flown at MPC_XY_VEL_MAX / MPC_Z_VEL_MAX_UP.
    const VELOCITY: u16 = 0x0DC7;
    let fast = MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
        vx: 1e38,
        vy: 1e38,
        vz: -1e38,
        coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
        type_mask: PositionTargetTypemask::from_bits_retain(VELOCITY),
        target_system: 1,
        target_component: 1,
        ..Default::default()
    });
    assert!(texts(&rig.send(fast)).is_empty());
    let out = rig.long(MavCmd::MAV_CMD_DO_SET_MODE, mode_params(6.0, 0.0));
    assert_eq!(ack(&out, MavCmd::MAV_CMD_DO_SET_MODE), MavResult::MAV_RESULT_ACCEPTED);
    let Phase::Offboard { setpoint: Some(Setpoint::Position { velocity: Some(v), .. }), .. } = rig.pilot.phase() else {
        panic!("{:?}", rig.pilot.phase())
    };
    assert!((v.xy().norm() - 12.0).abs() < 1e-6 && v.z == 3.0, "{v}");
}

#[test]
fn refusal_texts_go_only_to_the_client_that_asked_and_a_flood_is_thinned() {
    let mut rig = Rig::flying(Personality::Px4);
    let flooder = other_route();
    let mut texts_sent = 0;
    let mut acks_sent = 0;
    for _ in 0..100 {
        // A hundred bad commands within 10 ms.
        rig.gs.clock += std::time::Duration::from_micros(100);
        let msg = long_msg(CHANGE_SPEED, [1.0, 1e38, -1.0, 0.0, 0.0, 0.0, 0.0], (1, 1));
        let out = rig.gs.handle(&mut rig.pilot, Incoming::message(flooder, header(), msg));
        for (dest, m) in out.messages() {
            assert_eq!(dest, Dest::Reply(flooder), "nothing goes to anyone else: {m:?}");
            match m {
                MavMessage::STATUSTEXT(_) => texts_sent += 1,
                MavMessage::COMMAND_ACK(a) => {
                    assert_eq!(a.result, MavResult::MAV_RESULT_DENIED);
                    acks_sent += 1;
                }
                other => panic!("{other:?}"),
            }
        }
    }
    assert_eq!(acks_sent, 100, "every request keeps its ack");
    // The burst, and what 10 ms at TEXTS_PER_SECOND adds (nothing whole).
    assert_eq!(texts_sent, super::super::refusals::BURST as usize);
    assert_eq!(rig.gs.refusal_texts.suppressed, 70);
}

#[test]
fn with_sysid_enforce_only_listed_ground_stations_command_and_others_get_refusals() {
    for personality in BOTH {
        let mut rig = Rig::flying(personality);
        rig.set_param(Param::SYSID_ENFORCE, 1.0);
        rig.set_param(Param::SYSID_MYGCS_2, 245.0);
        let before = rig.state();
        // sysid 123 tries the in-air force disarm of the reproduction.
        let out = rig.send_as(123, long_msg(ARM, p12(0.0, 21196.0), (1, 1)));
        let denied = acks(&out);
        assert_eq!(denied.len(), 1);
        assert_eq!((denied[0].command, denied[0].result), (ARM, MavResult::MAV_RESULT_DENIED));
        assert_eq!((denied[0].target_system, denied[0].target_component), (123, 190));
        assert!(refusal(&out).contains("123"));
        assert_eq!(rig.state(), before);
        let out = rig.send_as(123, param_set_msg("MPC_XY_CRUISE", 3.0, MavParamType::MAV_PARAM_TYPE_REAL32));
        let echoed: Vec<_> = messages(&out)
            .into_iter()
            .filter_map(|(_, m)| if let MavMessage::PARAM_VALUE(v) = m { Some(v.param_value) } else { None })
            .collect();
        assert_eq!(echoed, vec![5.0], "the old value is echoed");
        assert_eq!(rig.value(Param::MPC_XY_CRUISE), 5.0);
        let out = rig.send_as(123, local_msg(MavFrame::MAV_FRAME_LOCAL_NED, POSITION_YAW, [1.0, 0.0, -3.0], (1, 1)));
        assert!(refusal(&out).contains("SYSID_ENFORCE"));
        // Reading stays open.
        let out = rig.send_as(123, param_read_msg("MPC_XY_CRUISE", -1));
        assert!(texts(&out).is_empty() && !out.frames.is_empty());
        // The listed ones command.
        for system in [255, 245] {
            let out = rig.send_as(system, long_msg(CHANGE_SPEED, [1.0, 4.0, -1.0, 0.0, 0.0, 0.0, 0.0], (1, 1)));
            assert_eq!(acks(&out)[0].result, MavResult::MAV_RESULT_ACCEPTED, "system {system}");
        }
    }
}

#[test]
fn losing_the_ground_station_link_takes_nav_dll_act_once_and_says_so() {
    let mut rig = Rig::flying(Personality::Px4);
    // Off by default (PX4): a loss is only announced.
    assert!(texts(&rig.send(gcs_heartbeat())).is_empty());
    let seen = rig.fly_for(11.0, 2.5);
    assert!(seen.iter().any(|t| t.contains("Data link lost: warning only")), "{seen:?}");
    assert_eq!(rig.pilot.mode(), Mode::Hold);
    assert!(rig.fly_for(1.0, 2.5).is_empty(), "announced once");
    rig.send(gcs_heartbeat());
    assert!(rig.fly_for(0.1, 2.5).iter().any(|t| t.contains("regained")));

    // NAV_DLL_ACT 2: return; the timeout scales with the speed factor.
    rig.set_param(Param::NAV_DLL_ACT, 2.0);
    rig.pilot.set_speed_factor(3.0);
    rig.send(gcs_heartbeat());
    assert!(rig.fly_for(25.0, 2.5).is_empty(), "10 s of wall time is 30 s simulated at 3x");
    let seen = rig.fly_for(6.0, 2.5);
    assert!(seen.iter().any(|t| t.contains("Data link lost: returning")), "{seen:?}");
    assert_eq!(rig.pilot.mode(), Mode::ReturnToLaunch);
    assert_eq!(rig.pilot.failsafe(), Some(Failsafe::DataLink));
    let hb = rig.gs.heartbeat(&rig.pilot);
    let MavMessage::HEARTBEAT(h) = hb else { unreachable!() };
    assert_eq!(h.system_status, MavState::MAV_STATE_CRITICAL);
    // The ground station is back and takes over.
    rig.send(gcs_heartbeat());
    let out = rig.long(MavCmd::MAV_CMD_NAV_LOITER_UNLIM, NAN7);
    assert_eq!(ack(&out, MavCmd::MAV_CMD_NAV_LOITER_UNLIM), MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(rig.pilot.failsafe(), None);
}

#[test]
fn a_stopped_offboard_stream_leaves_offboard_says_so_and_lands_later() {
    let mut rig = Rig::flying(Personality::Px4);
    rig.send(local_msg(MavFrame::MAV_FRAME_LOCAL_NED, POSITION_YAW, [0.0, 0.0, -2.5], (1, 1)));
    let out = rig.long(MavCmd::MAV_CMD_DO_SET_MODE, mode_params(6.0, 0.0));
    assert_eq!(ack(&out, MavCmd::MAV_CMD_DO_SET_MODE), MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(rig.pilot.mode(), Mode::Offboard);
    let seen = rig.fly_for(1.5, 2.5);
    assert!(seen.iter().any(|t| t.contains("Offboard lost: holding")), "{seen:?}");
    assert_eq!(rig.pilot.mode(), Mode::Hold, "no longer shown as offboard");
    assert_eq!(rig.pilot.failsafe(), Some(Failsafe::Offboard));
    // COM_OBL_LAND_T (5 s) later it lands.
    let seen = rig.fly_for(5.0, 2.5);
    assert!(seen.iter().any(|t| t.contains("landing")), "{seen:?}");
    assert_eq!(rig.pilot.mode(), Mode::Land);
}

#[test]
fn sticks_from_a_system_that_may_not_command_do_not_move_the_vehicle() {
    let mut rig = Rig::flying(Personality::ArduPilot);
    rig.set_param(Param::SYSID_ENFORCE, 1.0);
    let sticks = MavMessage::MANUAL_CONTROL(MANUAL_CONTROL_DATA { x: 1000, target: 1, ..Default::default() });
    let out = rig.send_as(9, sticks);
    assert!(refusal(&out).contains("SYSID_ENFORCE"));
    let before = rig.pilot.phase();
    rig.fly_for(1.0, 2.5);
    assert_eq!(rig.pilot.phase(), before);
}
