//! The MAVLink mission protocol for the mission, geofence and rally plans.
//!
//! * Upload: MISSION_COUNT → the vehicle asks MISSION_REQUEST_INT for each item in turn →
//!   MISSION_ITEM_INT (or the legacy MISSION_ITEM) → MISSION_ACK with the plan's opaque id.
//!   A lost request is asked again after [`RETRY_INTERVAL`] of the client's (wall-clock)
//!   silence, and the upload is abandoned after [`TRANSFER_TIMEOUT`] (MISSION_ACK
//!   OPERATION_CANCELLED). A repeated earlier item is answered by asking for the next one;
//!   an item that skips ahead ends the upload (INVALID_SEQUENCE).
//! * Download: MISSION_REQUEST_LIST → MISSION_COUNT → MISSION_REQUEST_INT (or the legacy
//!   MISSION_REQUEST) → the item → the client's MISSION_ACK. Items come back exactly as they
//!   were uploaded.
//! * MISSION_CLEAR_ALL (one type or all), MISSION_SET_CURRENT, MISSION_CURRENT (streamed and
//!   sent on every change, with the plans' opaque ids) and MISSION_ITEM_REACHED.
//!
//! A refusal is a MISSION_ACK with the specific MAV_MISSION_RESULT plus a STATUSTEXT, and
//! the stored plan stays as it was: an upload is collected aside and replaces the plan only
//! when complete and checked ([`check`]). An upload from a second client while one is under
//! way is DENIED; the first goes on. A new mission replaces the one being flown atomically.
//! Accepted plans are saved by the shell, atomically, as QGC WPL 110 files ([`store`]).

#![allow(deprecated)]

pub mod check;
pub mod convert;
pub mod store;

use super::outbox::{Effect, Outbox};
use super::{GroundStation, Sender};
use crate::flight::mission::{Event, State};
use crate::flight::Mode;
use crate::pilot::Pilot;
use convert::Geo;
use mavlink::dialects::common::MavCmd;
use mavlink::dialects::common::{
    MavMessage, MavMissionResult, MavMissionType, MavSeverity, MissionState, MISSION_ACK_DATA, MISSION_COUNT_DATA,
    MISSION_CURRENT_DATA, MISSION_ITEM_REACHED_DATA, MISSION_REQUEST_INT_DATA,
};
use num_traits::FromPrimitive;
use std::path::PathBuf;
use std::time::Duration;
use store::{Plan, Plans, StoredItem};

/// The vehicle asks again for an item it has not received after this long.
pub const RETRY_INTERVAL: Duration = Duration::from_millis(250);
/// An upload with no item for this long is abandoned.
pub const TRANSFER_TIMEOUT: Duration = Duration::from_secs(5);
/// The three plan types, in MAV_MISSION_TYPE order.
pub const TYPES: [MavMissionType; 3] = [
    MavMissionType::MAV_MISSION_TYPE_MISSION,
    MavMissionType::MAV_MISSION_TYPE_FENCE,
    MavMissionType::MAV_MISSION_TYPE_RALLY,
];

/// Where the plans persist: `<dir>/{mission,fence,rally}-<instance>.waypoints`.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanFiles {
    pub dir: PathBuf,
    pub instance: u16,
}

/// The plan kind's name in file names: `mission`, `fence` or `rally`.
pub fn kind_name(kind: MavMissionType) -> &'static str {
    match kind {
        MavMissionType::MAV_MISSION_TYPE_FENCE => "fence",
        MavMissionType::MAV_MISSION_TYPE_RALLY => "rally",
        _ => "mission",
    }
}

impl PlanFiles {
    pub fn path(&self, kind: MavMissionType) -> PathBuf {
        let name = kind_name(kind);
        self.dir.join(format!("{name}-{}.waypoints", self.instance))
    }

    /// Reads every plan file there is (a missing file is an empty plan) and checks it as an
    /// upload would be; errors name the file and the line.
    pub fn load(&self) -> Result<Plans, String> {
        let mut plans = Plans::default();
        for kind in TYPES {
            let path = self.path(kind);
            let text = match std::fs::read_to_string(&path) {
                Ok(t) => t,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
                Err(e) => return Err(format!("{}: {e}", path.display())),
            };
            let plan = Plan::from_wpl(&text).map_err(|e| format!("{}: {e}", path.display()))?;
            let n = plan.items.len();
            for (seq, it) in plan.items.iter().enumerate() {
                check::item(kind, it, seq, n).map_err(|(_, why)| format!("{}: {why}", path.display()))?;
            }
            check::plan(kind, &plan.items).map_err(|(_, why)| format!("{}: {why}", path.display()))?;
            if let Some(p) = plans.get_mut(kind) {
                *p = plan;
            }
        }
        Ok(plans)
    }
}

/// An upload under way.
#[derive(Clone, Debug)]
struct Upload {
    kind: MavMissionType,
    count: usize,
    items: Vec<StoredItem>,
    from: Sender,
    /// Wall-clock times of the last item and of the last request.
    heard: Duration,
    asked: Duration,
}

/// The plans and the transfer state.
#[derive(Clone, Debug, Default)]
pub struct Missions {
    pub plans: Plans,
    upload: Option<Upload>,
    /// The last completed upload (sender, type, count, id): a resent last item gets its
    /// ACK again (the first may have been lost).
    completed: Option<(Sender, MavMissionType, usize, u32)>,
    /// Where accepted plans are saved (`None`: kept in memory only).
    pub files: Option<PlanFiles>,
}

/// The same client: link, peer and MAVLink ids.
fn same_client(a: &Sender, b: &Sender) -> bool {
    a.route == b.route && a.target() == b.target()
}

fn ack(out: &mut Outbox, to: Sender, kind: MavMissionType, result: MavMissionResult, opaque_id: u32) {
    let (target_system, target_component) = to.target();
    let msg = MISSION_ACK_DATA { target_system, target_component, mavtype: result, mission_type: kind, opaque_id };
    out.reply(to.route, MavMessage::MISSION_ACK(msg));
}

/// A refusal: the MISSION_ACK with its result, and a STATUSTEXT saying why.
pub fn refuse(out: &mut Outbox, to: Sender, kind: MavMissionType, result: MavMissionResult, why: &str) {
    ack(out, to, kind, result, 0);
    super::refuse(out, &format!("Mission: {why}"));
}

fn request(out: &mut Outbox, to: Sender, kind: MavMissionType, seq: usize) {
    let (target_system, target_component) = to.target();
    let msg = MISSION_REQUEST_INT_DATA { seq: seq as u16, target_system, target_component, mission_type: kind };
    out.reply(to.route, MavMessage::MISSION_REQUEST_INT(msg));
}

fn known(kind: MavMissionType) -> bool {
    TYPES.contains(&kind)
}

/// The mission messages addressed to this vehicle; false for any other message.
pub fn handle(gs: &mut GroundStation, pilot: &mut Pilot, from: Sender, message: &MavMessage, out: &mut Outbox) -> bool {
    use MavMessage as M;
    let for_us = |s: u8, c: u8| gs.for_us(s, c);
    match message {
        M::MISSION_COUNT(m) if for_us(m.target_system, m.target_component) => count(gs, pilot, from, m, out),
        M::MISSION_ITEM_INT(m) if for_us(m.target_system, m.target_component) => {
            item(gs, pilot, from, (m.seq, m.mission_type), Ok(StoredItem::from_int(m)), out);
        }
        M::MISSION_ITEM(m) if for_us(m.target_system, m.target_component) => {
            item(gs, pilot, from, (m.seq, m.mission_type), StoredItem::from_float(m), out);
        }
        M::MISSION_REQUEST_LIST(m) if for_us(m.target_system, m.target_component) => {
            request_list(gs, from, m.mission_type, out);
        }
        M::MISSION_REQUEST_INT(m) if for_us(m.target_system, m.target_component) => {
            request_item(gs, pilot, from, (m.seq, m.mission_type), false, out);
        }
        M::MISSION_REQUEST(m) if for_us(m.target_system, m.target_component) => {
            request_item(gs, pilot, from, (m.seq, m.mission_type), true, out);
        }
        M::MISSION_ACK(m) if for_us(m.target_system, m.target_component) => client_ack(gs, from, m),
        M::MISSION_CLEAR_ALL(m) if for_us(m.target_system, m.target_component) => {
            clear_all(gs, pilot, from, m.mission_type, out);
        }
        M::MISSION_SET_CURRENT(m) if for_us(m.target_system, m.target_component) => set_current(gs, pilot, m.seq, out),
        _ => return false,
    }
    true
}

/// MISSION_COUNT: starts an upload (a count of 0 clears the plan).
pub fn count(gs: &mut GroundStation, pilot: &mut Pilot, from: Sender, m: &MISSION_COUNT_DATA, out: &mut Outbox) {
    let kind = m.mission_type;
    if !known(kind) {
        return refuse(out, from, kind, MavMissionResult::MAV_MISSION_UNSUPPORTED, "unknown plan type");
    }
    if let Some(up) = &gs.missions.upload {
        if !same_client(&up.from, &from) {
            let why = "upload refused: another client is uploading";
            return refuse(out, from, kind, MavMissionResult::MAV_MISSION_DENIED, why);
        }
    }
    let count = usize::from(m.count);
    let capacity = check::capacity(kind);
    if count > capacity {
        let why = format!("{count} items refused: capacity {capacity}");
        return refuse(out, from, kind, MavMissionResult::MAV_MISSION_NO_SPACE, &why);
    }
    gs.missions.upload = None;
    if count == 0 {
        return accept(gs, pilot, from, kind, Vec::new(), out);
    }
    let now = gs.clock;
    gs.missions.upload = Some(Upload { kind, count, items: Vec::with_capacity(count), from, heard: now, asked: now });
    request(out, from, kind, 0);
}

/// MISSION_ITEM_INT or MISSION_ITEM (`item` is the latter's conversion, which fails on a
/// coordinate that is not a number).
pub fn item(
    gs: &mut GroundStation,
    pilot: &mut Pilot,
    from: Sender,
    (seq, kind): (u16, MavMissionType),
    item: Result<StoredItem, (bool, f32)>,
    out: &mut Outbox,
) {
    let seq = usize::from(seq);
    let Some(mut up) = gs.missions.upload.take_if(|u| same_client(&u.from, &from)) else {
        // The last item again: the client did not hear our ACK.
        if let Some((by, k, n, id)) = gs.missions.completed {
            if same_client(&by, &from) && k == kind && seq + 1 == n {
                return ack(out, from, kind, MavMissionResult::MAV_MISSION_ACCEPTED, id);
            }
        }
        return refuse(out, from, kind, MavMissionResult::MAV_MISSION_ERROR, "item without an upload");
    };
    // From here on the upload is out of `gs`: every refusal below leaves it ended.
    let next = up.items.len();
    if kind != up.kind {
        return refuse(out, from, up.kind, MavMissionResult::MAV_MISSION_INVALID, "item of another plan type");
    }
    if seq < next {
        // A repeat: ask for the one we need.
        up.asked = gs.clock;
        gs.missions.upload = Some(up);
        return request(out, from, kind, next);
    }
    if seq > next {
        let why = format!("item {seq} out of sequence (expected {next})");
        return refuse(out, from, kind, MavMissionResult::MAV_MISSION_INVALID_SEQUENCE, &why);
    }
    let it = match item {
        Ok(it) => it,
        Err((true, v)) => {
            return refuse(
                out,
                from,
                kind,
                MavMissionResult::MAV_MISSION_INVALID_PARAM5_X,
                &format!("item {seq}: x = {v}"),
            )
        }
        Err((false, v)) => {
            return refuse(
                out,
                from,
                kind,
                MavMissionResult::MAV_MISSION_INVALID_PARAM6_Y,
                &format!("item {seq}: y = {v}"),
            )
        }
    };
    if let Err((result, why)) = check::item(kind, &it, seq, up.count) {
        return refuse(out, from, kind, result, &why);
    }
    up.items.push(it);
    if up.items.len() < up.count {
        (up.heard, up.asked) = (gs.clock, gs.clock);
        gs.missions.upload = Some(up);
        return request(out, from, kind, seq + 1);
    }
    if let Err((result, why)) = check::plan(kind, &up.items) {
        return refuse(out, from, kind, result, &why);
    }
    accept(gs, pilot, from, kind, up.items, out);
}

/// A mission item that did not decode: a command id (or a frame) the dialect does not know.
/// It ends the upload it belongs to, with the plan unchanged.
pub fn undecodable_item(gs: &mut GroundStation, from: Sender, seq: u16, kind: u8, command: u16, out: &mut Outbox) {
    let kind = MavMissionType::from_u8(kind).unwrap_or(MavMissionType::MAV_MISSION_TYPE_MISSION);
    if gs.missions.upload.as_ref().is_some_and(|u| same_client(&u.from, &from)) {
        gs.missions.upload = None;
    }
    let (result, why) = match MavCmd::from_u16(command) {
        None => (MavMissionResult::MAV_MISSION_UNSUPPORTED, format!("item {seq}: command {command} not supported")),
        Some(_) => (MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME, format!("item {seq}: frame not supported")),
    };
    refuse(out, from, kind, result, &why);
}

/// A complete, checked plan: stored, flown, saved, acknowledged.
fn accept(
    gs: &mut GroundStation,
    pilot: &mut Pilot,
    from: Sender,
    kind: MavMissionType,
    items: Vec<StoredItem>,
    out: &mut Outbox,
) {
    let n = items.len();
    let id = replace(gs, pilot, kind, Plan { items }, out);
    gs.missions.completed = Some((from, kind, n, id));
    ack(out, from, kind, MavMissionResult::MAV_MISSION_ACCEPTED, id);
    out.broadcast(current(gs, pilot));
}

/// Replaces a plan, hands it to the flight layer and has it saved. Returns its id.
fn replace(gs: &mut GroundStation, pilot: &mut Pilot, kind: MavMissionType, plan: Plan, out: &mut Outbox) -> u32 {
    let id = plan.id();
    if let Some(path) = gs.missions.files.as_ref().map(|f| f.path(kind)) {
        out.effects.push(Effect::SavePlan { path, text: plan.to_wpl() });
    }
    if let Some(p) = gs.missions.plans.get_mut(kind) {
        *p = plan;
    }
    install(gs, pilot, kind);
    id
}

/// Hands the stored plan of `kind` to the flight layer.
pub fn install(gs: &GroundStation, pilot: &mut Pilot, kind: MavMissionType) {
    let geo = Geo { home: &gs.home, plane: gs.plane() };
    let plans = &gs.missions.plans;
    match kind {
        MavMissionType::MAV_MISSION_TYPE_FENCE => pilot.set_fence_zones(convert::fence(&plans.fence.items, &geo)),
        MavMissionType::MAV_MISSION_TYPE_RALLY => pilot.set_rally(convert::rally(&plans.rally.items, &geo)),
        _ => pilot.set_mission(convert::mission(&plans.mission.items, &geo, gs.personality.first_mission_item())),
    }
}

/// The plans read at start: stored, handed to the flight layer, saved to `files` from now on.
pub fn install_all(gs: &mut GroundStation, pilot: &mut Pilot, plans: Plans, files: PlanFiles) {
    gs.missions.plans = plans;
    gs.missions.files = Some(files);
    for kind in TYPES {
        install(gs, pilot, kind);
    }
    // Nothing to report yet: no ground station has asked.
    drop(pilot.take_events());
}

/// MISSION_REQUEST_LIST: the count of the stored plan.
pub fn request_list(gs: &GroundStation, from: Sender, kind: MavMissionType, out: &mut Outbox) {
    let Some(plan) = gs.missions.plans.get(kind) else {
        return refuse(out, from, kind, MavMissionResult::MAV_MISSION_UNSUPPORTED, "unknown plan type");
    };
    let (target_system, target_component) = from.target();
    let msg = MISSION_COUNT_DATA {
        count: plan.items.len() as u16,
        target_system,
        target_component,
        mission_type: kind,
        opaque_id: plan.id(),
    };
    out.reply(from.route, MavMessage::MISSION_COUNT(msg));
}

/// MISSION_REQUEST_INT (`legacy`: MISSION_REQUEST, answered with MISSION_ITEM).
pub fn request_item(
    gs: &GroundStation,
    pilot: &Pilot,
    from: Sender,
    (seq, kind): (u16, MavMissionType),
    legacy: bool,
    out: &mut Outbox,
) {
    let Some(plan) = gs.missions.plans.get(kind) else {
        return refuse(out, from, kind, MavMissionResult::MAV_MISSION_UNSUPPORTED, "unknown plan type");
    };
    let Some(it) = plan.items.get(usize::from(seq)) else {
        let why = format!("no item {seq} (plan of {})", plan.items.len());
        return refuse(out, from, kind, MavMissionResult::MAV_MISSION_INVALID_SEQUENCE, &why);
    };
    let current = kind == MavMissionType::MAV_MISSION_TYPE_MISSION && pilot.mission().1.current == usize::from(seq);
    let msg = if legacy {
        MavMessage::MISSION_ITEM(it.to_float(seq, kind, current, from.target()))
    } else {
        MavMessage::MISSION_ITEM_INT(it.to_int(seq, kind, current, from.target()))
    };
    out.reply(from.route, msg);
}

/// MISSION_ACK from a client: an error from the uploader ends its upload.
pub fn client_ack(gs: &mut GroundStation, from: Sender, m: &MISSION_ACK_DATA) {
    if gs.missions.upload.as_ref().is_some_and(|u| same_client(&u.from, &from) && u.kind == m.mission_type) {
        gs.missions.upload = None;
    }
}

/// MISSION_CLEAR_ALL: one type, or all of them (MAV_MISSION_TYPE_ALL).
pub fn clear_all(gs: &mut GroundStation, pilot: &mut Pilot, from: Sender, kind: MavMissionType, out: &mut Outbox) {
    let kinds: Vec<MavMissionType> = match kind {
        MavMissionType::MAV_MISSION_TYPE_ALL => TYPES.to_vec(),
        k if known(k) => vec![k],
        _ => return refuse(out, from, kind, MavMissionResult::MAV_MISSION_UNSUPPORTED, "unknown plan type"),
    };
    let mut id = 0;
    for k in kinds {
        id = replace(gs, pilot, k, Plan::default(), out);
    }
    ack(out, from, kind, MavMissionResult::MAV_MISSION_ACCEPTED, id);
    out.broadcast(current(gs, pilot));
}

/// MISSION_SET_CURRENT: answered with MISSION_CURRENT (unchanged, plus a STATUSTEXT, when
/// the item does not exist).
pub fn set_current(gs: &GroundStation, pilot: &mut Pilot, seq: u16, out: &mut Outbox) {
    if let Err(why) = pilot.apply(&crate::flight::Action::SetCurrent(usize::from(seq))) {
        super::refuse(out, &format!("Mission: set current {seq}: {why}"));
    }
    out.broadcast(current(gs, pilot));
}

/// Retries and timeouts of an upload, on the wall clock `gs.clock`.
pub fn tick(gs: &mut GroundStation, out: &mut Outbox) {
    let now = gs.clock;
    let Some(up) = gs.missions.upload.as_mut() else { return };
    if now.saturating_sub(up.heard) >= TRANSFER_TIMEOUT {
        let (from, kind) = (up.from, up.kind);
        gs.missions.upload = None;
        let why = "upload abandoned by the client (timeout); plan unchanged";
        return refuse(out, from, kind, MavMissionResult::MAV_MISSION_OPERATION_CANCELLED, why);
    }
    if now.saturating_sub(up.asked) >= RETRY_INTERVAL {
        up.asked = now;
        request(out, up.from, up.kind, up.items.len());
    }
}

/// True while an upload waits for the client (the shell's loop keeps ticking).
pub fn busy(gs: &GroundStation) -> bool {
    gs.missions.upload.is_some()
}

/// MISSION_CURRENT now.
pub fn current(gs: &GroundStation, pilot: &Pilot) -> MavMessage {
    let (_, progress) = pilot.mission();
    let plans = &gs.missions.plans;
    let n = plans.mission.items.len();
    let mission_state = if n == 0 {
        MissionState::MISSION_STATE_NO_MISSION
    } else {
        match progress.state {
            State::NotStarted => MissionState::MISSION_STATE_NOT_STARTED,
            State::Active => MissionState::MISSION_STATE_ACTIVE,
            State::Paused => MissionState::MISSION_STATE_PAUSED,
            State::Complete => MissionState::MISSION_STATE_COMPLETE,
        }
    };
    MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
        seq: progress.current.min(usize::from(u16::MAX)) as u16,
        total: if n == 0 { u16::MAX } else { n as u16 },
        mission_state,
        mission_mode: u8::from(pilot.mode() == Mode::Mission),
        mission_id: plans.mission.id(),
        fence_id: plans.fence.id(),
        rally_points_id: plans.rally.id(),
    })
}

/// What the flight layer reported: MISSION_CURRENT on a change (once), MISSION_ITEM_REACHED
/// per item, STATUSTEXTs.
pub fn events(gs: &GroundStation, pilot: &mut Pilot, out: &mut Outbox) {
    let mut changed = false;
    for e in pilot.take_events() {
        match e {
            Event::Current(_) | Event::State(_) => changed = true,
            Event::Reached(seq) => {
                let seq = seq.min(usize::from(u16::MAX)) as u16;
                out.broadcast(MavMessage::MISSION_ITEM_REACHED(MISSION_ITEM_REACHED_DATA { seq }));
            }
            Event::Notice { text, warning } => {
                let severity = if warning { MavSeverity::MAV_SEVERITY_WARNING } else { MavSeverity::MAV_SEVERITY_INFO };
                out.status(severity, &text);
            }
        }
    }
    if changed {
        out.broadcast(current(gs, pilot));
    }
}

#[cfg(test)]
mod tests;
