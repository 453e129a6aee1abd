//! The log protocol. This vehicle keeps no logs: LOG_REQUEST_LIST is answered with the one
//! LOG_ENTRY that says so (id 0, num_logs 0, last_log_num 0, as PX4 sends it; MAVSDK and
//! MAVProxy end their listing on it at once), and LOG_REQUEST_DATA of any log with a LOG_DATA
//! of 0 bytes at the asked offset (the end of the log). LOG_REQUEST_END and LOG_ERASE need no
//! answer.

use crate::link::ground::outbox::Outbox;
use crate::link::ground::Sender;
use mavlink::dialects::common::{MavMessage, LOG_DATA_DATA, LOG_ENTRY_DATA, LOG_REQUEST_DATA_DATA};

/// LOG_DATA.data's length.
const LOG_DATA_LEN: usize = 90;

/// The LOG_ENTRY of an empty log list.
pub fn no_logs() -> LOG_ENTRY_DATA {
    LOG_ENTRY_DATA { time_utc: 0, size: 0, id: 0, num_logs: 0, last_log_num: 0 }
}

/// LOG_REQUEST_LIST: the empty list, to the sender.
pub fn list(from: Sender, out: &mut Outbox) {
    out.reply(from.route, MavMessage::LOG_ENTRY(no_logs()));
}

/// LOG_REQUEST_DATA: no bytes at the asked offset, to the sender.
pub fn data(from: Sender, request: &LOG_REQUEST_DATA_DATA, out: &mut Outbox) {
    let reply = LOG_DATA_DATA { ofs: request.ofs, id: request.id, count: 0, data: [0; LOG_DATA_LEN] };
    out.reply(from.route, MavMessage::LOG_DATA(reply));
}
