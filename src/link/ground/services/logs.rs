//! The log protocol, the core's side: LOG_REQUEST_LIST, LOG_REQUEST_DATA, LOG_REQUEST_END and
//! LOG_ERASE addressed to us become an [`Effect::Logs`] for the I/O thread, which owns the log
//! files and answers the client itself ([`crate::link::io::logs`]): a download is thousands of
//! LOG_DATA messages, which must not pass through the lockstep thread. What the answers are is
//! decided by the pure [`super::log_list`].
//!
//! LOG_ERASE is refused while armed (a STATUSTEXT: the protocol has no ack): the flight's log
//! is being written. PX4 erases even then; ArduPilot refuses every log transfer while armed.
//! Under SYSID_ENFORCE an erase from a foreign ground station is refused too
//! ([`crate::link::ground::authority`]); listing and download are reading, open to all.

use crate::link::ground::outbox::{Effect, Outbox, Route};
use crate::link::ground::{refuse, Sender};
use crate::pilot::Pilot;

/// Why an erase is refused while armed.
pub const ERASE_ARMED: &str = "Log erase refused: disarm first";

/// One log request for the I/O thread.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LogOp {
    /// LOG_REQUEST_LIST: ids `start..=end` (0xFFFF: to the last).
    List { start: u16, end: u16 },
    /// LOG_REQUEST_DATA: `count` bytes (0xFFFFFFFF: to the end) of log `id` from `ofs`.
    Data { id: u16, ofs: u32, count: u32 },
    /// LOG_REQUEST_END: stop sending.
    End,
    /// LOG_ERASE: delete every log.
    Erase,
}

/// A log request and where its answers go.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LogRequest {
    pub route: Route,
    pub op: LogOp,
}

/// Hands `op` from `from` to the I/O thread.
pub fn request(from: Sender, op: LogOp, out: &mut Outbox) {
    out.effects.push(Effect::Logs(LogRequest { route: from.route, op }));
}

/// LOG_ERASE: handed on while disarmed, refused while armed.
pub fn erase(pilot: &Pilot, from: Sender, out: &mut Outbox) {
    if pilot.armed() {
        return refuse(out, ERASE_ARMED);
    }
    request(from, LogOp::Erase, out);
}
