//! Who may command the vehicle: with SYSID_ENFORCE = 1 (ArduPilot's parameter; off by
//! default) only the ground stations listed in SYSID_MYGCS, SYSID_MYGCS_2 and SYSID_MYGCS_3
//! may change anything. Everyone may still read (parameters, plans, telemetry, PING,
//! TIMESYNC). A request from anyone else gets the protocol's own refusal at once, never
//! silence: COMMAND_ACK DENIED, PARAM_VALUE with the unchanged value, MISSION_ACK DENIED, and
//! a STATUSTEXT (the only answer to set points, sticks and mode messages, which have no ack).

use super::commands::{self, Command};
use super::outbox::Outbox;
use super::{mission, params, refuse, GroundStation, Sender};
use crate::params::{Param, ParamStore};
use crate::pilot::Pilot;
use mavlink::dialects::common::{MavMessage, MavMissionResult, MavMissionType, MavResult};

/// True when `system` may command the vehicle under `params`.
pub fn allowed(params: &ParamStore, system: u32) -> bool {
    if params.get(Param::SYSID_ENFORCE) < 0.5 {
        return true;
    }
    let listed = [Param::SYSID_MYGCS, Param::SYSID_MYGCS_2, Param::SYSID_MYGCS_3];
    listed.iter().any(|&p| params.get(p) as i64 == i64::from(system))
}

/// Refuses `message` when it would change something and its sender may not command; true
/// when it was refused (and must not be handled).
pub fn refused(gs: &GroundStation, pilot: &Pilot, from: Sender, message: &MavMessage, out: &mut Outbox) -> bool {
    if allowed(pilot.params(), from.header.system_id) {
        return false;
    }
    use MavMessage as M;
    let why = format!("system {} may not command (SYSID_ENFORCE)", from.header.system_id);
    let mission_denied = |kind: MavMissionType, out: &mut Outbox| {
        mission::refuse(out, from, kind, MavMissionResult::MAV_MISSION_DENIED, &why);
    };
    match message {
        M::COMMAND_LONG(c) if gs.for_us(c.target_system, c.target_component) => {
            commands::ack(out, from.route, Command::from_long(c).id, MavResult::MAV_RESULT_DENIED, from.target());
        }
        M::COMMAND_INT(c) if gs.for_us(c.target_system, c.target_component) => {
            commands::ack(out, from.route, Command::from_int(c).id, MavResult::MAV_RESULT_DENIED, from.target());
        }
        M::PARAM_SET(p) if gs.for_us(p.target_system, p.target_component) => {
            if let Some(param) = Param::from_name(&params::id_of(&p.param_id)) {
                out.reply(from.route, params::value(gs.personality, pilot.params(), param));
            }
        }
        M::MISSION_COUNT(m) if gs.for_us(m.target_system, m.target_component) => {
            mission_denied(m.mission_type, out);
            return true;
        }
        M::MISSION_CLEAR_ALL(m) if gs.for_us(m.target_system, m.target_component) => {
            mission_denied(m.mission_type, out);
            return true;
        }
        M::MISSION_ITEM_INT(m) if gs.for_us(m.target_system, m.target_component) => {
            mission_denied(m.mission_type, out);
            return true;
        }
        M::MISSION_ITEM(m) if gs.for_us(m.target_system, m.target_component) => {
            mission_denied(m.mission_type, out);
            return true;
        }
        M::MISSION_SET_CURRENT(m) if gs.for_us(m.target_system, m.target_component) => {
            mission_denied(MavMissionType::MAV_MISSION_TYPE_MISSION, out);
            return true;
        }
        M::LOG_ERASE(e) if gs.for_us(e.target_system, e.target_component) => {}
        M::SET_MODE(_)
        | M::SET_POSITION_TARGET_LOCAL_NED(_)
        | M::SET_POSITION_TARGET_GLOBAL_INT(_)
        | M::SET_ATTITUDE_TARGET(_)
        | M::MANUAL_CONTROL(_)
        | M::RC_CHANNELS_OVERRIDE(_)
        | M::SETUP_SIGNING(_) => {}
        _ => return false,
    }
    refuse(out, &why);
    true
}
