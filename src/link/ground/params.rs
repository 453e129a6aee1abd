//! The parameter protocol: PARAM_REQUEST_LIST, PARAM_REQUEST_READ and PARAM_SET.
//!
//! * The index table is stable and `param_count` constant ([`crate::params::DEFINITIONS`]).
//! * Every PARAM_SET is answered with PARAM_VALUE holding the stored value: the new one, or
//!   the old one when the set is refused (plus a STATUSTEXT saying why). A set of an unknown
//!   name has no old value to echo; it gets the STATUSTEXT alone.
//! * Values are decoded by the message's `param_type`: REAL32 aimed at an integer parameter is
//!   cast (pymavlink sends REAL32 for everything); an integer type is decoded with the
//!   personality's encoding (PX4 bytewise, ArduPilot cast); anything else is the wrong type.

use super::outbox::Outbox;
use super::{refuse, GroundStation, Sender};
use crate::link::personality::Personality;
use crate::params::{Param, ParamStore, ParamType};
use crate::pilot::Pilot;
use mavlink::dialects::common::{MavMessage, MavParamType, PARAM_REQUEST_READ_DATA, PARAM_SET_DATA, PARAM_VALUE_DATA};

/// The `param_id` of a message as text.
pub fn id_of(c: &mavlink::types::CharArray<16>) -> String {
    c.to_str().unwrap_or("").trim_end_matches('\0').to_string()
}

/// PARAM_VALUE of `param` in the personality's encoding.
pub fn value(personality: Personality, store: &ParamStore, param: Param) -> MavMessage {
    let d = param.def();
    let v = store.get(param);
    let (param_value, param_type) = match d.kind {
        ParamType::Real32 => (v as f32, MavParamType::MAV_PARAM_TYPE_REAL32),
        ParamType::Int32 => (personality.encode_int(v as i32), MavParamType::MAV_PARAM_TYPE_INT32),
    };
    MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
        param_value,
        param_count: store.len() as u16,
        param_index: param.index() as u16,
        param_id: d.name.into(),
        param_type,
    })
}

/// PARAM_REQUEST_LIST: every parameter, in index order, to the asker.
pub fn request_list(gs: &GroundStation, pilot: &Pilot, from: Sender, out: &mut Outbox) {
    for &p in Param::ALL {
        out.reply(from.route, value(gs.personality, pilot.params(), p));
    }
}

/// PARAM_REQUEST_READ by index (≥ 0) or by name (index −1).
pub fn request_read(gs: &GroundStation, pilot: &Pilot, from: Sender, r: &PARAM_REQUEST_READ_DATA, out: &mut Outbox) {
    let name = id_of(&r.param_id);
    let param = if r.param_index >= 0 { Param::from_index(r.param_index as usize) } else { Param::from_name(&name) };
    match param {
        Some(p) => out.reply(from.route, value(gs.personality, pilot.params(), p)),
        None if r.param_index >= 0 => refuse(out, &format!("no parameter with index {}", r.param_index)),
        None => refuse(out, &format!("no parameter {name}")),
    }
}

/// The value a PARAM_SET carries for `param`, decoded by its `param_type`.
fn decode(personality: Personality, param: Param, s: &PARAM_SET_DATA) -> Result<f64, String> {
    use MavParamType as T;
    match (s.param_type, param.def().kind) {
        (T::MAV_PARAM_TYPE_REAL32, _) => Ok(f64::from(s.param_value)),
        (
            T::MAV_PARAM_TYPE_INT32
            | T::MAV_PARAM_TYPE_INT16
            | T::MAV_PARAM_TYPE_INT8
            | T::MAV_PARAM_TYPE_UINT8
            | T::MAV_PARAM_TYPE_UINT16
            | T::MAV_PARAM_TYPE_UINT32,
            ParamType::Int32,
        ) => Ok(personality.decode_int(s.param_value)),
        (t, kind) => Err(format!("{}: wrong type {t:?}, the parameter is {kind:?}", param.name())),
    }
}

/// PARAM_SET: checked, applied to the running controllers, echoed.
pub fn set(gs: &GroundStation, pilot: &mut Pilot, from: Sender, s: &PARAM_SET_DATA, out: &mut Outbox) {
    let name = id_of(&s.param_id);
    let Some(param) = Param::from_name(&name) else {
        refuse(out, &format!("PARAM_SET: unknown parameter {name}"));
        return;
    };
    if let Err(why) = decode(gs.personality, param, s).and_then(|v| pilot.set_param(param, v)) {
        refuse(out, &format!("PARAM_SET {why}"));
    }
    out.reply(from.route, value(gs.personality, pilot.params(), param));
}
