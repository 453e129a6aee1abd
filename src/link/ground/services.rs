//! The small services every ground station expects an answer from: messages the other
//! handlers of the core do not take end here. Each is answered at once, so that no client
//! waits for its timeout:
//!
//! * [`timesync`]: TIMESYNC requests are answered with simulated time;
//! * [`ftp`]: MAVLink FTP; this vehicle has no file system, so every request is refused with
//!   the protocol's NAK (clients then fall back, e.g. to PARAM_REQUEST_LIST);
//! * [`logs`]: the log protocol, handed to the I/O thread, which owns the log files
//!   ([`log_list`] decides the answers);
//! * SETUP_SIGNING goes to [`super::signing`].
//!
//! Anything else (a GCS's own SYSTEM_TIME, its HEARTBEAT) needs no answer and is ignored.

pub mod ftp;
pub mod log_list;
pub mod logs;
pub mod timesync;

#[cfg(test)]
mod tests;

use super::outbox::Outbox;
use super::{GroundStation, Sender};
use crate::pilot::Pilot;
use logs::LogOp;
use mavlink::dialects::common::MavMessage;

/// Handles a message no other part of the core took.
pub fn handle(gs: &mut GroundStation, pilot: &mut Pilot, from: Sender, message: &MavMessage, out: &mut Outbox) {
    match message {
        MavMessage::TIMESYNC(t) if gs.for_us(t.target_system, t.target_component) => {
            timesync::handle(&gs.view(pilot), from, t, out);
        }
        MavMessage::FILE_TRANSFER_PROTOCOL(f) if gs.for_us(f.target_system, f.target_component) => {
            ftp::handle(from, f, out);
        }
        MavMessage::LOG_REQUEST_LIST(l) if gs.for_us(l.target_system, l.target_component) => {
            logs::request(from, LogOp::List { start: l.start, end: l.end }, out);
        }
        MavMessage::LOG_REQUEST_DATA(d) if gs.for_us(d.target_system, d.target_component) => {
            logs::request(from, LogOp::Data { id: d.id, ofs: d.ofs, count: d.count }, out);
        }
        MavMessage::LOG_REQUEST_END(e) if gs.for_us(e.target_system, e.target_component) => {
            logs::request(from, LogOp::End, out);
        }
        MavMessage::LOG_ERASE(e) if gs.for_us(e.target_system, e.target_component) => logs::erase(pilot, from, out),
        MavMessage::SETUP_SIGNING(s) if gs.for_us(s.target_system, s.target_component) => {
            super::signing::setup(from, s, out);
        }
        _ => {}
    }
}
