//! The mission protocol against the pure core: uploads, downloads, every refusal with the
//! old plan intact, timeouts on the client's clock, a second client, clearing.

#![allow(deprecated)]

use super::*;
use crate::control::{Measurement, V3};
use crate::flight::plan::Plan as TimedPlan;
use crate::link::ground::outbox::{Dest, Incoming, LinkId, Route};
use crate::link::personality::Personality;
use crate::params::ParamStore;
use hil::geo::Home;
use mavlink::dialects::common::{
    MavCmd, MavFrame, MISSION_CLEAR_ALL_DATA, MISSION_ITEM_DATA, MISSION_REQUEST_DATA, MISSION_REQUEST_LIST_DATA,
    MISSION_SET_CURRENT_DATA,
};
use mavlink::MavHeader;

const MISSION: MavMissionType = MavMissionType::MAV_MISSION_TYPE_MISSION;
const FENCE: MavMissionType = MavMissionType::MAV_MISSION_TYPE_FENCE;
const RALLY: MavMissionType = MavMissionType::MAV_MISSION_TYPE_RALLY;
const REL: MavFrame = MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT;

fn route(port: u16) -> Route {
    Route { link: LinkId::Udp(1), peer: std::net::SocketAddr::from(([127, 0, 0, 1], port)) }
}

struct Rig {
    gs: GroundStation,
    pilot: Pilot,
}

impl Rig {
    fn new(personality: Personality) -> Self {
        let gs = GroundStation::new(personality, Home::default(), PathBuf::from("mission-tests.params"));
        let mut pilot = Pilot::new(ParamStore::default(), TimedPlan::default());
        pilot.step(0, &Measurement::default());
        Self { gs, pilot }
    }

    fn send_as(&mut self, port: u16, system: u8, msg: MavMessage) -> Outbox {
        let header = MavHeader { system_id: u32::from(system), component_id: 190, sequence: 0 };
        self.gs.handle(&mut self.pilot, Incoming::message(route(port), header, msg))
    }

    fn send(&mut self, msg: MavMessage) -> Outbox {
        self.send_as(14550, 255, msg)
    }

    fn count(&mut self, n: u16, kind: MavMissionType) -> Outbox {
        self.send(MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: n,
            target_system: 1,
            target_component: 1,
            mission_type: kind,
            opaque_id: 0,
        }))
    }

    fn item(&mut self, seq: u16, it: StoredItem, kind: MavMissionType) -> Outbox {
        self.send(MavMessage::MISSION_ITEM_INT(it.to_int(seq, kind, seq == 0, (1, 1))))
    }

    /// Uploads `items`, answering each request; returns the final outbox.
    fn upload(&mut self, items: &[StoredItem], kind: MavMissionType) -> Outbox {
        let mut out = self.count(items.len() as u16, kind);
        while let Some(seq) = requested(&out) {
            out = self.item(seq, items[usize::from(seq)], kind);
        }
        out
    }

    /// Downloads the plan of `kind` with MISSION_REQUEST_INT.
    fn download(&mut self, kind: MavMissionType) -> (Vec<StoredItem>, u32) {
        let out = self.send(MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: kind,
        }));
        let Some(MavMessage::MISSION_COUNT(c)) = first(&out, |m| matches!(m, MavMessage::MISSION_COUNT(_))) else {
            panic!("no count")
        };
        let mut items = Vec::new();
        for seq in 0..c.count {
            let out = self.send(MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq,
                target_system: 1,
                target_component: 1,
                mission_type: kind,
            }));
            let Some(MavMessage::MISSION_ITEM_INT(i)) = first(&out, |m| matches!(m, MavMessage::MISSION_ITEM_INT(_)))
            else {
                panic!("no item {seq}")
            };
            assert_eq!((i.seq, i.mission_type, i.target_system, i.target_component), (seq, kind, 255, 190));
            items.push(StoredItem::from_int(&i));
        }
        (items, c.opaque_id)
    }
}

fn first(out: &Outbox, pick: impl Fn(&MavMessage) -> bool) -> Option<MavMessage> {
    out.messages().find(|(_, m)| pick(m)).map(|(_, m)| m.clone())
}

fn requested(out: &Outbox) -> Option<u16> {
    match first(out, |m| matches!(m, MavMessage::MISSION_REQUEST_INT(_))) {
        Some(MavMessage::MISSION_REQUEST_INT(r)) => Some(r.seq),
        _ => None,
    }
}

fn mission_ack(out: &Outbox) -> Option<MISSION_ACK_DATA> {
    match first(out, |m| matches!(m, MavMessage::MISSION_ACK(_))) {
        Some(MavMessage::MISSION_ACK(a)) => Some(a),
        _ => None,
    }
}

fn status(out: &Outbox) -> String {
    out.log.join(" | ")
}

fn mission_current(out: &Outbox) -> Option<MISSION_CURRENT_DATA> {
    match first(out, |m| matches!(m, MavMessage::MISSION_CURRENT(_))) {
        Some(MavMessage::MISSION_CURRENT(c)) => Some(c),
        _ => None,
    }
}

/// A waypoint `north` m north of home at `z` m above it.
fn wp(north: f64, z: f32) -> StoredItem {
    let g = Home::default().plane().to_geodetic(north, 0.0, 0.0);
    StoredItem {
        frame: REL,
        command: MavCmd::MAV_CMD_NAV_WAYPOINT,
        autocontinue: 1,
        params: [0.0, 1.0, 0.0, f32::NAN],
        x: g.lat_e7(),
        y: g.lon_e7(),
        z,
    }
}

/// The plan downloaded equals `items` with id `id` (NaN parameters compared as text).
fn assert_same(got: &(Vec<StoredItem>, u32), items: &[StoredItem], id: u32) {
    assert_eq!(format!("{:?}", got), format!("{:?}", (items, id)));
}

fn with(it: StoredItem, f: impl FnOnce(&mut StoredItem)) -> StoredItem {
    let mut it = it;
    f(&mut it);
    it
}

#[test]
fn an_upload_is_stored_verbatim_acknowledged_with_its_id_and_downloads_back() {
    let mut rig = Rig::new(Personality::Px4);
    let items = vec![wp(0.0, 5.0), wp(10.0, 5.0), wp(20.0, 7.5)];
    let out = rig.upload(&items, MISSION);
    let ack = mission_ack(&out).expect("an ack");
    assert_eq!(ack.mavtype, MavMissionResult::MAV_MISSION_ACCEPTED);
    assert_eq!((ack.target_system, ack.target_component, ack.mission_type), (255, 190, MISSION));
    let current = mission_current(&out).expect("MISSION_CURRENT after an upload");
    assert_eq!((current.mission_id, current.total, current.seq), (ack.opaque_id, 3, 0));
    assert_eq!(current.mission_state, MissionState::MISSION_STATE_NOT_STARTED);
    let (back, id) = rig.download(MISSION);
    assert_eq!(id, ack.opaque_id);
    assert_eq!(format!("{back:?}"), format!("{items:?}"), "verbatim (NaN compared as text)");
    assert_eq!(rig.pilot.mission().0.items.len(), 3, "handed to the flight layer");
}

#[test]
fn legacy_items_upload_and_a_legacy_request_gets_a_legacy_item() {
    let mut rig = Rig::new(Personality::ArduPilot);
    let it = wp(10.0, 5.0);
    let out = rig.count(1, MISSION);
    assert_eq!(requested(&out), Some(0), "always asked with MISSION_REQUEST_INT");
    let legacy = it.to_float(0, MISSION, true, (1, 1));
    let out = rig.send(MavMessage::MISSION_ITEM(legacy.clone()));
    assert_eq!(mission_ack(&out).unwrap().mavtype, MavMissionResult::MAV_MISSION_ACCEPTED);
    let out = rig.send(MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
        seq: 0,
        target_system: 1,
        target_component: 1,
        mission_type: MISSION,
    }));
    let Some(MavMessage::MISSION_ITEM(back)) = first(&out, |m| matches!(m, MavMessage::MISSION_ITEM(_))) else {
        panic!("a MISSION_ITEM")
    };
    assert!((f64::from(back.x) - f64::from(legacy.x)).abs() < 1e-6 && back.z == 5.0);
    // A NaN latitude in a legacy item is its own refusal.
    rig.count(1, MISSION);
    let out = rig.send(MavMessage::MISSION_ITEM(MISSION_ITEM_DATA { x: f32::NAN, ..legacy }));
    assert_eq!(mission_ack(&out).unwrap().mavtype, MavMissionResult::MAV_MISSION_INVALID_PARAM5_X);
}

#[test]
fn every_refusal_has_its_result_and_leaves_the_old_plan_intact() {
    use MavMissionResult as R;
    let mut rig = Rig::new(Personality::Px4);
    let old = vec![wp(0.0, 5.0), wp(10.0, 5.0)];
    rig.upload(&old, MISSION);
    let (before, id) = rig.download(MISSION);
    let bad: Vec<(StoredItem, R)> = vec![
        (with(wp(5.0, 5.0), |i| i.frame = MavFrame::MAV_FRAME_LOCAL_NED), R::MAV_MISSION_UNSUPPORTED_FRAME),
        (with(wp(5.0, 5.0), |i| i.command = MavCmd::MAV_CMD_NAV_LOITER_TURNS), R::MAV_MISSION_UNSUPPORTED),
        (with(wp(5.0, 5.0), |i| i.x = 950_000_000), R::MAV_MISSION_INVALID_PARAM5_X),
        (with(wp(5.0, 5.0), |i| i.y = -1_850_000_000), R::MAV_MISSION_INVALID_PARAM6_Y),
        (with(wp(5.0, 5.0), |i| i.z = f32::NAN), R::MAV_MISSION_INVALID_PARAM7),
    ];
    for (item, result) in bad {
        let out = rig.upload(&[wp(1.0, 5.0), item, wp(2.0, 5.0)], MISSION);
        assert_eq!(mission_ack(&out).unwrap().mavtype, result, "{item:?}");
        assert!(status(&out).starts_with("Mission: item 1"), "{}", status(&out));
        assert_same(&rig.download(MISSION), &before, id);
    }
    let out = rig.count(2001, MISSION);
    assert_eq!(mission_ack(&out).unwrap().mavtype, R::MAV_MISSION_NO_SPACE);
    assert!(status(&out).contains("capacity 2000"));
    // Out of sequence: item 2 where 1 was asked.
    rig.count(3, MISSION);
    rig.item(0, wp(1.0, 5.0), MISSION);
    let out = rig.item(2, wp(2.0, 5.0), MISSION);
    assert_eq!(mission_ack(&out).unwrap().mavtype, R::MAV_MISSION_INVALID_SEQUENCE);
    // A jump past the end, a polygon short of vertices.
    let jump = StoredItem {
        frame: MavFrame::MAV_FRAME_MISSION,
        command: MavCmd::MAV_CMD_DO_JUMP,
        params: [7.0, 1.0, 0.0, 0.0],
        ..wp(0.0, 0.0)
    };
    assert_eq!(
        mission_ack(&rig.upload(&[wp(1.0, 5.0), jump], MISSION)).unwrap().mavtype,
        R::MAV_MISSION_INVALID_PARAM1
    );
    assert_same(&rig.download(MISSION), &before, id);
    let vertex = StoredItem {
        command: MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
        params: [4.0, 0.0, 0.0, 0.0],
        ..wp(0.0, 0.0)
    };
    let out = rig.upload(&[vertex, vertex, vertex], FENCE);
    assert_eq!(mission_ack(&out).unwrap().mavtype, R::MAV_MISSION_INVALID);
    assert!(rig.download(FENCE).0.is_empty());
}

#[test]
fn a_repeated_item_is_asked_again_and_a_lost_request_is_resent_on_the_wall_clock() {
    let mut rig = Rig::new(Personality::Px4);
    rig.count(3, MISSION);
    assert_eq!(requested(&rig.item(0, wp(0.0, 5.0), MISSION)), Some(1));
    assert_eq!(requested(&rig.item(0, wp(0.0, 5.0), MISSION)), Some(1), "a repeat asks for the next");
    assert!(rig.gs.tick(Duration::from_millis(200)).is_empty());
    assert_eq!(requested(&rig.gs.tick(Duration::from_millis(260))), Some(1), "asked again after 250 ms");
    assert!(rig.gs.tick(Duration::from_millis(300)).is_empty());
    assert_eq!(requested(&rig.gs.tick(Duration::from_millis(520))), Some(1));
}

#[test]
fn an_abandoned_upload_is_cancelled_after_five_seconds_and_the_plan_is_unchanged() {
    let mut rig = Rig::new(Personality::Px4);
    rig.upload(&[wp(0.0, 5.0)], MISSION);
    let (before, id) = rig.download(MISSION);
    rig.gs.tick(Duration::from_secs(10));
    rig.count(4, MISSION);
    rig.item(0, wp(1.0, 5.0), MISSION);
    rig.item(1, wp(2.0, 5.0), MISSION);
    assert!(mission_ack(&rig.gs.tick(Duration::from_millis(14_900))).is_none());
    let out = rig.gs.tick(Duration::from_millis(15_100));
    let ack = mission_ack(&out).expect("cancelled");
    assert_eq!(ack.mavtype, MavMissionResult::MAV_MISSION_OPERATION_CANCELLED);
    assert!(status(&out).contains("abandoned"));
    assert_same(&rig.download(MISSION), &before, id);
    assert!(!busy(&rig.gs));
}

#[test]
fn a_second_client_is_denied_while_the_first_uploads_on() {
    let mut rig = Rig::new(Personality::Px4);
    rig.count(2, MISSION);
    rig.item(0, wp(0.0, 5.0), MISSION);
    let other =
        MISSION_COUNT_DATA { count: 1, target_system: 1, target_component: 1, mission_type: MISSION, opaque_id: 0 };
    let out = rig.send_as(14551, 254, MavMessage::MISSION_COUNT(other));
    let ack = mission_ack(&out).unwrap();
    assert_eq!((ack.mavtype, ack.target_system), (MavMissionResult::MAV_MISSION_DENIED, 254));
    assert!(out.frames.iter().all(|o| o.dest != Dest::Reply(route(14550))), "nothing to the first client");
    let out = rig.item(1, wp(10.0, 5.0), MISSION);
    assert_eq!(mission_ack(&out).unwrap().mavtype, MavMissionResult::MAV_MISSION_ACCEPTED);
    assert_eq!(rig.download(MISSION).0.len(), 2);
    // Its last item again (our ACK lost): the same ACK again.
    assert_eq!(
        mission_ack(&rig.item(1, wp(10.0, 5.0), MISSION)).unwrap().mavtype,
        MavMissionResult::MAV_MISSION_ACCEPTED
    );
}

#[test]
fn fence_and_rally_reach_the_flight_layer_and_clear_all_clears_one_type_or_all() {
    let mut rig = Rig::new(Personality::Px4);
    let circle = StoredItem {
        command: MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
        params: [30.0, 0.0, 0.0, 0.0],
        ..wp(0.0, 0.0)
    };
    let rally = StoredItem { command: MavCmd::MAV_CMD_NAV_RALLY_POINT, ..wp(15.0, 10.0) };
    assert_eq!(mission_ack(&rig.upload(&[circle], FENCE)).unwrap().mavtype, MavMissionResult::MAV_MISSION_ACCEPTED);
    assert_eq!(mission_ack(&rig.upload(&[rally], RALLY)).unwrap().mavtype, MavMissionResult::MAV_MISSION_ACCEPTED);
    rig.upload(&[wp(0.0, 5.0)], MISSION);
    assert_eq!(rig.pilot.fence().0.zones.len(), 1);
    assert!(rig.pilot.fence().0.breach(V3::new(31.0, 0.0, 5.0), V3::zeros()).is_some());
    let clear = |kind| {
        MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: kind,
        })
    };
    let out = rig.send(clear(FENCE));
    assert_eq!(mission_ack(&out).unwrap().mavtype, MavMissionResult::MAV_MISSION_ACCEPTED);
    assert!(rig.pilot.fence().0.zones.is_empty() && rig.download(FENCE).0.is_empty());
    assert_eq!(rig.download(RALLY).0.len(), 1);
    rig.send(clear(MavMissionType::MAV_MISSION_TYPE_ALL));
    assert!(rig.download(RALLY).0.is_empty() && rig.download(MISSION).0.is_empty());
    let c = mission_current(&rig.send(clear(MISSION))).unwrap();
    assert_eq!((c.total, c.mission_state), (u16::MAX, MissionState::MISSION_STATE_NO_MISSION));
}

#[test]
fn set_current_answers_with_mission_current_and_refuses_a_missing_item() {
    let mut rig = Rig::new(Personality::Px4);
    rig.upload(&[wp(0.0, 5.0), wp(10.0, 5.0), wp(20.0, 5.0)], MISSION);
    let set =
        |seq| MavMessage::MISSION_SET_CURRENT(MISSION_SET_CURRENT_DATA { seq, target_system: 1, target_component: 1 });
    assert_eq!(mission_current(&rig.send(set(2))).unwrap().seq, 2);
    let out = rig.send(set(9));
    assert_eq!(mission_current(&out).unwrap().seq, 2, "unchanged");
    assert!(status(&out).contains("no such mission item"));
}

#[test]
fn accepted_plans_are_saved_as_wpl_files_beside_the_parameters() {
    let mut rig = Rig::new(Personality::Px4);
    rig.gs.missions.files = Some(PlanFiles { dir: PathBuf::from("/plans"), instance: 3 });
    let out = rig.upload(&[wp(0.0, 5.0)], MISSION);
    let [Effect::SavePlan { path, text }] = &out.effects[..] else { panic!("{:?}", out.effects) };
    assert_eq!(path, &PathBuf::from("/plans/mission-3.waypoints"));
    assert_eq!(Plan::from_wpl(text).unwrap().id(), rig.download(MISSION).1);
    // Refusals write nothing.
    rig.count(1, MISSION);
    let out = rig.item(0, with(wp(0.0, 5.0), |i| i.z = f32::NAN), MISSION);
    assert!(out.effects.is_empty());
}

#[test]
fn stored_files_load_back_and_a_bad_one_is_an_error_naming_it() {
    let dir = std::env::temp_dir().join(format!("plans-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let files = PlanFiles { dir: dir.clone(), instance: 0 };
    assert_eq!(files.load().unwrap(), Plans::default(), "no files: empty plans");
    let plan = Plan { items: vec![wp(0.0, 5.0), wp(9.0, 6.0)] };
    std::fs::write(files.path(MISSION), plan.to_wpl()).unwrap();
    assert_eq!(files.load().unwrap().mission.id(), plan.id());
    std::fs::write(files.path(RALLY), "QGC WPL 110\n0\t0\t3\t16\t0\t0\t0\t0\t47.3\t8.5\t10\t1\n").unwrap();
    let e = files.load().unwrap_err();
    assert!(e.contains("rally-0.waypoints") && e.contains("rally item 0"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_item_with_a_command_the_dialect_does_not_know_ends_the_upload_unsupported() {
    use crate::link::ground::outbox::Payload;
    let mut rig = Rig::new(Personality::Px4);
    rig.upload(&[wp(0.0, 5.0)], MISSION);
    let (before, id) = rig.download(MISSION);
    rig.count(2, MISSION);
    rig.item(0, wp(1.0, 5.0), MISSION);
    let header = MavHeader { system_id: 255, component_id: 190, sequence: 0 };
    let u = hil::datagram::UnknownCommand {
        header,
        command: 54321,
        target_system: 1,
        target_component: 1,
        item: Some((1, 0)),
    };
    let out =
        rig.gs.handle(&mut rig.pilot, Incoming { route: route(14550), header, payload: Payload::UnknownCommand(u) });
    assert_eq!(mission_ack(&out).unwrap().mavtype, MavMissionResult::MAV_MISSION_UNSUPPORTED);
    assert!(status(&out).contains("command 54321"));
    assert!(!busy(&rig.gs));
    assert_same(&rig.download(MISSION), &before, id);
}

#[test]
fn sys_status_shows_the_geofence_once_there_is_one_and_its_health() {
    use mavlink::dialects::common::{MavSysStatusSensor as S, SYS_STATUS_DATA};
    use mavlink::MessageData;
    let sys_status =
        |rig: &Rig| match crate::link::telemetry::builders::build(SYS_STATUS_DATA::ID, &rig.gs.view(&rig.pilot)) {
            Some(MavMessage::SYS_STATUS(s)) => s,
            other => panic!("{other:?}"),
        };
    let mut rig = Rig::new(Personality::Px4);
    assert!(!sys_status(&rig).onboard_control_sensors_present.contains(S::MAV_SYS_STATUS_GEOFENCE));
    let circle = StoredItem {
        command: MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
        params: [30.0, 0.0, 0.0, 0.0],
        ..wp(0.0, 0.0)
    };
    rig.upload(&[circle], FENCE);
    let s = sys_status(&rig);
    assert!(s.onboard_control_sensors_present.contains(S::MAV_SYS_STATUS_GEOFENCE));
    assert!(s.onboard_control_sensors_enabled.contains(S::MAV_SYS_STATUS_GEOFENCE));
    assert!(s.onboard_control_sensors_health.contains(S::MAV_SYS_STATUS_GEOFENCE));
}
