//! The ground-station core: one incoming frame in, an [`Outbox`] out. No sockets, no clocks,
//! no files: the shell ([`crate::link::io`]) moves the bytes and performs the [`Effect`]s.
//!
//! * [`params`]: the parameter protocol (list, read, set with the old value echoed on refusal);
//! * [`commands`]: COMMAND_LONG / COMMAND_INT, one function per MAV_CMD returning its MAV_RESULT;
//! * [`modes`]: DO_SET_MODE and SET_MODE, decoded by the personality;
//! * [`setpoints`]: the offboard set-point messages;
//! * [`services`]: TIMESYNC, MAVLink FTP (refused: no files) and the log protocol (handed to
//!   the shell, which owns the log files);
//! * [`signing`]: MAVLink 2 signing (the key, the check of every frame, SETUP_SIGNING);
//! * [`mission`], [`sticks`]: the mission protocol and manual control;
//! * [`authority`]: SYSID_ENFORCE, who may command (checked before any handler);
//! * [`plant`]: the simulator's `SIM_*` parameters and MAV_CMD_INJECT_FAILURE, relayed over the
//!   HIL link (the acknowledgement waits for the plant's, within a bounded number of steps);
//! * [`refusals`]: where a refusal's STATUSTEXT goes (the client that asked, rate-limited);
//! * telemetry builders live in [`crate::link::telemetry`].
//!
//! Rules every handler keeps, because clients wait seconds for their timeouts otherwise:
//!
//! * every request gets its answer or the protocol's own refusal at once (COMMAND_ACK
//!   DENIED/FAILED/UNSUPPORTED, PARAM_VALUE with the old value), plus a STATUSTEXT saying why
//!   ([`refuse`]) for the client that sent it;
//! * frames addressed to another system or component are ignored (target 0 means everyone;
//!   this vehicle is system 1, component 1);
//! * arming and mode changes are followed by a HEARTBEAT, so clients that decide their next
//!   step from the last heartbeat (MAVSDK) see the new state.

// Clients still send superseded messages, commands and frames (SET_MODE, PING, the *_INT
// frames, REQUEST_AUTOPILOT_CAPABILITIES): they must be understood.
#![allow(deprecated)]

pub mod authority;
pub mod commands;
pub mod mission;
pub mod modes;
pub mod outbox;
pub mod params;
pub mod plant;
pub mod refusals;
pub mod services;
pub mod setpoints;
pub mod signing;
pub mod sticks;

#[cfg(test)]
mod tests;

pub use outbox::{Dest, Effect, Frame, Incoming, LinkId, Outbox, Outgoing, Payload, PendingAck, Route};

use super::personality::Personality;
use super::telemetry::builders::{self, View};
use super::telemetry::Telemetry;
use crate::flight::{Action, Setpoint};
use crate::params::ParamStore;
use crate::pilot::Pilot;
use commands::Command;
use hil::geo::{Home, LocalTangentPlane};
use mavlink::dialects::common::{
    MavAutopilot, MavMessage, MavResult, MavType, HEARTBEAT_DATA, HIL_SENSOR_DATA, MISSION_CURRENT_DATA, PING_DATA,
};
use mavlink::{MavHeader, MessageData};
use std::path::PathBuf;

/// This vehicle's MAVLink component: the autopilot.
pub const COMPONENT_ID: u8 = 1;

/// The Unix time at simulated time 0 until the shell sets the wall clock's
/// ([`GroundStation::unix_start_usec`]): 2024-01-01T00:00:00Z, µs.
pub const DEFAULT_UNIX_START_USEC: u64 = 1_704_067_200_000_000;

/// The GCS side of the vehicle.
pub struct GroundStation {
    pub personality: Personality,
    pub telemetry: Telemetry,
    pub home: Home,
    plane: LocalTangentPlane,
    /// Where MAV_CMD_PREFLIGHT_STORAGE writes and reads the parameters.
    pub params_file: PathBuf,
    pub system_id: u8,
    /// The Unix time (µs) at simulated time 0, set once by the shell from the wall clock:
    /// SYSTEM_TIME sends it plus simulated time. [`DEFAULT_UNIX_START_USEC`] until then.
    pub unix_start_usec: u64,
    /// The plant's last HIL_SENSOR (set by the shell after each step), for the raw sensor
    /// messages (HIGHRES_IMU, SCALED_PRESSURE, ALTITUDE).
    pub sensors: Option<HIL_SENSOR_DATA>,
    /// The mission, geofence and rally plans and their transfers.
    pub missions: mission::Missions,
    /// Wall-clock time since the start, set by the shell ([`Self::tick`]): the mission
    /// protocol's retries and timeouts run on the client's clock.
    pub clock: std::time::Duration,
    /// Scratch for [`Self::telemetry_due`].
    due: Vec<u32>,
    /// Refusal texts per client, rate-limited.
    pub refusal_texts: refusals::RefusalTexts,
    /// The relay of the simulator's parameters and failures.
    pub plant: plant::PlantBridge,
    /// False while the plant's GPS is silent (set by the shell after each step): GPS_RAW_INT
    /// then reports no fix.
    pub gps_fix: bool,
}

/// The sender of a request: where to answer and whom to address.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sender {
    pub route: Route,
    pub header: MavHeader,
}

impl Sender {
    /// (system, component) of the sender, the target of our answers.
    pub fn target(&self) -> (u8, u8) {
        (self.header.system_id as u8, self.header.component_id)
    }
}

impl GroundStation {
    pub fn new(personality: Personality, home: Home, params_file: PathBuf) -> Self {
        Self {
            personality,
            telemetry: Telemetry::default(),
            home,
            plane: home.plane(),
            params_file,
            system_id: 1,
            unix_start_usec: DEFAULT_UNIX_START_USEC,
            sensors: None,
            missions: mission::Missions::default(),
            clock: std::time::Duration::ZERO,
            due: Vec::new(),
            refusal_texts: refusals::RefusalTexts::default(),
            plant: plant::PlantBridge::default(),
            gps_fix: true,
        }
    }

    /// True when a frame addressed to (`system`, `component`) is for this vehicle.
    pub fn for_us(&self, system: u8, component: u8) -> bool {
        (system == 0 || system == self.system_id) && (component == 0 || component == COMPONENT_ID)
    }

    /// What the telemetry builders read.
    pub fn view<'a>(&'a self, pilot: &'a Pilot) -> View<'a> {
        View {
            pilot,
            home: &self.home,
            plane: &self.plane,
            personality: self.personality,
            sensors: self.sensors.as_ref(),
            unix_start_usec: self.unix_start_usec,
            gps_fix: self.gps_fix,
        }
    }

    /// Moves the geodetic origin of the local frame (HOME_POSITION, GPS_GLOBAL_ORIGIN and every
    /// global set point are read against it): the estimator's origin, set by the plant's first
    /// fix.
    pub fn set_origin(&mut self, home: Home) {
        self.home = home;
        self.plane = home.plane();
    }

    /// The local tangent plane around home.
    pub fn plane(&self) -> &LocalTangentPlane {
        &self.plane
    }

    /// Handles one frame from a ground station.
    pub fn handle(&mut self, pilot: &mut Pilot, incoming: Incoming) -> Outbox {
        let mut out = Outbox::default();
        let sender = Sender { route: incoming.route, header: incoming.header };
        let message = match incoming.payload {
            Payload::Message(m) => m,
            Payload::UnknownCommand(u) => {
                if !self.for_us(u.target_system, u.target_component) {
                    return out;
                }
                match u.item {
                    Some((seq, kind)) => mission::undecodable_item(self, sender, seq, kind, u.command, &mut out),
                    None => commands::unknown(&mut out, sender, u.command),
                }
                self.refusal_texts.deliver(&mut out, sender.route, self.clock);
                return out;
            }
        };
        if authority::refused(self, pilot, sender, &message, &mut out) {
            self.refusal_texts.deliver(&mut out, sender.route, self.clock);
            return out;
        }
        match *message {
            MavMessage::PARAM_REQUEST_LIST(p) if self.for_us(p.target_system, p.target_component) => {
                params::request_list(self, pilot, sender, &mut out);
            }
            MavMessage::PARAM_REQUEST_READ(p) if self.for_us(p.target_system, p.target_component) => {
                params::request_read(self, pilot, sender, &p, &mut out);
            }
            MavMessage::PARAM_SET(p) if self.for_us(p.target_system, p.target_component) => {
                params::set(self, pilot, sender, &p, &mut out);
            }
            MavMessage::COMMAND_LONG(c) if self.for_us(c.target_system, c.target_component) => {
                commands::handle(self, pilot, sender, Command::from_long(&c), &mut out);
            }
            MavMessage::COMMAND_INT(c) if self.for_us(c.target_system, c.target_component) => {
                commands::handle(self, pilot, sender, Command::from_int(&c), &mut out);
            }
            MavMessage::SET_MODE(m) if m.target_system == 0 || m.target_system == self.system_id => {
                modes::set_mode_message(self, pilot, sender, m.custom_mode, &mut out);
            }
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(s) if self.for_us(s.target_system, s.target_component) => {
                let sp = setpoints::local(&s, pilot);
                self.setpoint(pilot, sp, false, &mut out);
            }
            MavMessage::SET_POSITION_TARGET_GLOBAL_INT(s) if self.for_us(s.target_system, s.target_component) => {
                let sp = setpoints::global(&s, &self.home, &self.plane, &pilot.home());
                self.setpoint(pilot, sp, true, &mut out);
            }
            MavMessage::SET_ATTITUDE_TARGET(s) if self.for_us(s.target_system, s.target_component) => {
                let sp = setpoints::attitude(&s, pilot);
                self.setpoint(pilot, sp, false, &mut out);
            }
            // A ground station's heartbeat keeps the data link alive (NAV_DLL_ACT).
            MavMessage::HEARTBEAT(h)
                if is_ground_station(&h) && authority::allowed(pilot.params(), sender.header.system_id) =>
            {
                pilot.ground_station_heartbeat();
            }
            // A PING to everyone is a request; one with a target is somebody's reply.
            MavMessage::PING(p)
                if p.target_system == 0 && (p.target_component == 0 || p.target_component == COMPONENT_ID) =>
            {
                let (target_system, target_component) = sender.target();
                let reply = PING_DATA { time_usec: p.time_usec, seq: p.seq, target_system, target_component };
                out.reply(sender.route, MavMessage::PING(reply));
            }
            ref other => {
                let taken = mission::handle(self, pilot, sender, other, &mut out)
                    || sticks::handle(self, pilot, sender, other, &mut out);
                if !taken {
                    services::handle(self, pilot, sender, other, &mut out);
                }
            }
        }
        if pilot.has_events() {
            mission::events(self, pilot, &mut out);
        }
        self.refusal_texts.deliver(&mut out, sender.route, self.clock);
        out
    }

    /// The wall clock moved on (`since_start`): mission transfer retries and timeouts.
    pub fn tick(&mut self, since_start: std::time::Duration) -> Outbox {
        self.clock = since_start;
        let mut out = Outbox::default();
        if mission::busy(self) {
            mission::tick(self, &mut out);
        }
        if self.plant.busy() {
            self.plant.tick(since_start, &mut out);
        }
        out.broadcast_refusals();
        out
    }

    /// Before answering a lockstep step: the plant's `replies` in, the requests for the
    /// step's answer appended to `requests` ([`plant`]).
    pub fn plant_step(
        &mut self,
        pilot: &Pilot,
        replies: Vec<crate::link::sim::PlantReply>,
        requests: &mut Vec<MavMessage>,
        out: &mut Outbox,
    ) {
        self.plant.step(pilot.params(), replies, requests, out);
    }

    /// After a lockstep step: what the flight layer reported (mission progress, failsafes).
    pub fn after_step(&mut self, pilot: &mut Pilot, out: &mut Outbox) {
        if pilot.has_events() {
            mission::events(self, pilot, out);
        }
    }

    /// A set point for the flight layer (refused with a STATUSTEXT when it does not decode).
    fn setpoint(&mut self, pilot: &mut Pilot, sp: Result<Setpoint, String>, global: bool, out: &mut Outbox) {
        let sp = match sp {
            Ok(sp) => sp,
            Err(why) => return refuse(out, &why),
        };
        // Outside offboard a set point is kept for the next switch (MAVSDK sends one with the
        // mode change); the flight layer refuses only what is out of its bounds.
        let accepted = match pilot.apply(&Action::Setpoint(sp)) {
            Ok(()) => true,
            Err(why) => return refuse(out, why),
        };
        let holding = pilot.mode() == crate::flight::Mode::Hold && pilot.flying();
        if accepted && global && holding && self.personality.global_setpoint_enters_guided() {
            let before = (pilot.armed(), pilot.mode());
            if pilot.apply(&Action::Offboard { guided: true }).is_ok() && pilot.apply(&Action::Setpoint(sp)).is_ok() {
                self.heartbeat_if_changed(pilot, before, out);
            }
        }
    }

    /// Broadcasts a HEARTBEAT when arming or the mode changed since `before`.
    fn heartbeat_if_changed(&self, pilot: &Pilot, before: (bool, crate::flight::Mode), out: &mut Outbox) {
        if (pilot.armed(), pilot.mode()) != before {
            out.broadcast(self.heartbeat(pilot));
        }
    }

    /// Applies `action`: ACCEPTED, or DENIED with a STATUSTEXT when it does not fit.
    fn run(&self, pilot: &mut Pilot, action: &Action, out: &mut Outbox) -> MavResult {
        let before = (pilot.armed(), pilot.mode());
        match pilot.apply(action) {
            Ok(()) => {
                self.heartbeat_if_changed(pilot, before, out);
                MavResult::MAV_RESULT_ACCEPTED
            }
            Err(why) => {
                refuse(out, &format!("{action:?}: {why}"));
                MavResult::MAV_RESULT_DENIED
            }
        }
    }

    /// The HEARTBEAT now.
    pub fn heartbeat(&self, pilot: &Pilot) -> MavMessage {
        builders::heartbeat(pilot, self.personality)
    }

    /// Appends to `out` the telemetry due at simulated time `time_usec`.
    pub fn telemetry_due(&mut self, pilot: &Pilot, time_usec: u64, out: &mut Outbox) {
        let mut due = std::mem::take(&mut self.due);
        due.clear();
        self.telemetry.due(time_usec, &mut due);
        let view = self.view(pilot);
        for &id in &due {
            if id == MISSION_CURRENT_DATA::ID {
                out.broadcast(mission::current(self, pilot));
            } else if let Some(m) = builders::build(id, &view) {
                out.broadcast(m);
            }
        }
        self.due = due;
    }

    /// The result of an [`Effect::LoadParams`]: the loaded parameters are applied one by one
    /// (each checked as a PARAM_SET would be) and the command acknowledged.
    pub fn params_loaded(&mut self, pilot: &mut Pilot, loaded: Result<ParamStore, String>, ack: PendingAck) -> Outbox {
        let mut out = Outbox::default();
        let result = match loaded {
            Ok(store) => {
                let mut refused = 0;
                for (p, v) in store.iter() {
                    if v != pilot.params().get(p) && pilot.set_param(p, v).is_err() {
                        refused += 1;
                    }
                }
                if refused > 0 {
                    refuse(&mut out, &format!("loading parameters: {refused} refused (armed?)"));
                }
                MavResult::MAV_RESULT_ACCEPTED
            }
            Err(e) => {
                refuse(&mut out, &format!("loading parameters: {e}"));
                MavResult::MAV_RESULT_FAILED
            }
        };
        commands::ack(&mut out, ack.route, ack.command, result, ack.target);
        self.refusal_texts.deliver(&mut out, ack.route, self.clock);
        out
    }

    /// The result of an [`Effect::SavePlan`]: only a failure is reported (the upload was
    /// acknowledged when it completed).
    pub fn plan_saved(&mut self, saved: Result<(), String>) -> Outbox {
        let mut out = Outbox::default();
        if let Err(e) = saved {
            refuse(&mut out, &format!("saving the plan: {e}"));
        }
        out.broadcast_refusals();
        out
    }

    /// The result of an [`Effect::SaveParams`].
    pub fn params_saved(&mut self, saved: Result<(), String>, ack: PendingAck) -> Outbox {
        let mut out = Outbox::default();
        let result = match saved {
            Ok(()) => MavResult::MAV_RESULT_ACCEPTED,
            Err(e) => {
                refuse(&mut out, &format!("saving parameters: {e}"));
                MavResult::MAV_RESULT_FAILED
            }
        };
        commands::ack(&mut out, ack.route, ack.command, result, ack.target);
        self.refusal_texts.deliver(&mut out, ack.route, self.clock);
        out
    }
}

/// True for a HEARTBEAT of a ground station or an API (MAVSDK, MAVProxy and QGC say GCS; a
/// script without a vehicle says no autopilot).
fn is_ground_station(h: &HEARTBEAT_DATA) -> bool {
    h.mavtype == MavType::MAV_TYPE_GCS || h.autopilot == MavAutopilot::MAV_AUTOPILOT_INVALID
}

/// A refusal's STATUSTEXT (the protocol's own error goes out beside it), for the client whose
/// request it refuses ([`refusals`]).
pub fn refuse(out: &mut Outbox, why: &str) {
    out.refusal(why);
}
