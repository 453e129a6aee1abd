//! The small services every ground station expects an answer from: messages the other
//! handlers of the core do not take end here. Each is answered at once, so that no client
//! waits for its timeout:
//!
//! * [`timesync`]: TIMESYNC requests are answered with simulated time;
//! * [`ftp`]: MAVLink FTP; this vehicle has no file system, so every request is refused with
//!   the protocol's NAK (clients then fall back, e.g. to PARAM_REQUEST_LIST);
//! * [`logs`]: the log protocol; there are no logs, so the list is empty and every log has
//!   no data;
//! * SETUP_SIGNING goes to [`super::signing`].
//!
//! Anything else (a GCS's own SYSTEM_TIME, its HEARTBEAT, LOG_REQUEST_END, LOG_ERASE) needs
//! no answer and is ignored.

pub mod ftp;
pub mod logs;
pub mod timesync;

#[cfg(test)]
mod tests;

use super::outbox::Outbox;
use super::{GroundStation, Sender};
use crate::pilot::Pilot;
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
        MavMessage::LOG_REQUEST_LIST(l) if gs.for_us(l.target_system, l.target_component) => logs::list(from, out),
        MavMessage::LOG_REQUEST_DATA(d) if gs.for_us(d.target_system, d.target_component) => {
            logs::data(from, d, out);
        }
        MavMessage::SETUP_SIGNING(s) if gs.for_us(s.target_system, s.target_component) => {
            super::signing::setup(from, s, out);
        }
        _ => {}
    }
}
