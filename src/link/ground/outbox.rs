//! What goes in and out of the ground-station core.

use super::services::logs::LogRequest;
use super::signing::SecretKey;
use crate::params::ParamStore;
use hil::datagram::UnknownCommand;
use mavlink::dialects::common::{MavCmd, MavMessage, MavResult, MavSeverity, STATUSTEXT_DATA};
use mavlink::MavHeader;
use std::net::SocketAddr;
use std::path::PathBuf;

/// The longest STATUSTEXT text (the rest is cut).
pub const STATUSTEXT_LEN: usize = 50;

/// Which link a frame came in on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LinkId {
    /// One of the UDP channels, by index.
    Udp(u8),
    /// The TCP server link.
    Tcp,
}

/// Who sent a frame: the link and the peer on it. The core only copies it into replies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Route {
    pub link: LinkId,
    /// The peer's address (for TCP, the connection's remote address).
    pub peer: SocketAddr,
}

/// What a frame carried.
#[derive(Debug, Clone)]
pub enum Payload {
    Message(Box<MavMessage>),
    /// A COMMAND_LONG / COMMAND_INT with a command id the dialect does not know.
    UnknownCommand(UnknownCommand),
}

/// A frame from a ground station.
#[derive(Debug, Clone)]
pub struct Incoming {
    pub route: Route,
    pub header: MavHeader,
    pub payload: Payload,
}

impl Incoming {
    /// A decoded message from `route`.
    pub fn message(route: Route, header: MavHeader, message: MavMessage) -> Self {
        Self { route, header, payload: Payload::Message(Box::new(message)) }
    }
}

/// Where an outgoing frame goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dest {
    /// Back to the peer that asked.
    Reply(Route),
    /// To every link: the default remotes and every peer that has talked to us.
    All,
}

/// An outgoing frame, encoded (with the link's sequence number) by the shell.
#[derive(Debug, Clone)]
pub enum Frame {
    Message(Box<MavMessage>),
    /// The COMMAND_ACK of a command id the dialect has no enum value for.
    UnknownCommandAck {
        command: u16,
        result: MavResult,
        target: (u8, u8),
    },
}

/// One frame and where it goes.
#[derive(Debug, Clone)]
pub struct Outgoing {
    pub dest: Dest,
    pub frame: Frame,
}

/// How to acknowledge a command whose work the shell finishes (file I/O).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PendingAck {
    pub route: Route,
    pub command: MavCmd,
    /// The sender's (system, component), the ack's target.
    pub target: (u8, u8),
}

/// Work for the shell: everything that touches files. The shell acknowledges the command
/// when it is done (ACCEPTED, or FAILED plus a STATUSTEXT).
#[derive(Debug, Clone)]
pub enum Effect {
    /// Write `params` to `path` atomically.
    SaveParams { params: Box<ParamStore>, path: PathBuf, ack: PendingAck },
    /// Read `path` onto a copy of the parameters and hand the result back to the core
    /// (`GroundStation::params_loaded`), which applies and acknowledges it.
    LoadParams { params: Box<ParamStore>, path: PathBuf, ack: PendingAck },
    /// Write a plan file atomically (the upload was acknowledged already; a failure is
    /// reported with a STATUSTEXT, [`crate::link::ground::GroundStation::plan_saved`]).
    SavePlan { path: PathBuf, text: String },
    /// Store the MAVLink 2 signing key (remove the key file for `None`: signing off)
    /// atomically, then sign and check with it; the result goes back to
    /// [`crate::link::ground::signing::key_stored`].
    SetupSigning { key: Option<SecretKey>, timestamp: u64, route: Route },
    /// A log protocol request: the shell lists, reads or erases the log files and answers the
    /// client itself (LOG_ENTRY, LOG_DATA, STATUSTEXT; nothing comes back to the core).
    Logs(LogRequest),
}

/// Everything one call of the core produced.
#[derive(Debug, Default)]
pub struct Outbox {
    pub frames: Vec<Outgoing>,
    pub effects: Vec<Effect>,
    /// Lines for the operator's log (refusals and events, as the STATUSTEXTs say them).
    pub log: Vec<String>,
    /// Refusals of one client's request, not yet addressed: the core sends each as a
    /// STATUSTEXT to the client that asked, rate-limited
    /// ([`crate::link::ground::GroundStation::handle`]); left over, they go to everyone.
    pub refusals: Vec<String>,
}

impl Outbox {
    /// Sends `msg` back to `route`.
    pub fn reply(&mut self, route: Route, msg: MavMessage) {
        self.frames.push(Outgoing { dest: Dest::Reply(route), frame: Frame::Message(Box::new(msg)) });
    }

    /// Sends `msg` to everyone.
    pub fn broadcast(&mut self, msg: MavMessage) {
        self.frames.push(Outgoing { dest: Dest::All, frame: Frame::Message(Box::new(msg)) });
    }

    /// A STATUSTEXT to everyone, and the same line in the log.
    pub fn status(&mut self, severity: MavSeverity, text: &str) {
        self.broadcast(status_text(severity, text));
        self.log.push(text.to_string());
    }

    /// A refusal of the current request: a warning STATUSTEXT for the client that sent it,
    /// and the same line in the log.
    pub fn refusal(&mut self, text: &str) {
        self.refusals.push(text.to_string());
        self.log.push(text.to_string());
    }

    /// Sends the refusals not yet addressed to everyone.
    pub fn broadcast_refusals(&mut self) {
        for text in std::mem::take(&mut self.refusals) {
            self.broadcast(status_text(MavSeverity::MAV_SEVERITY_WARNING, &text));
        }
    }

    /// Appends everything of `other`.
    pub fn extend(&mut self, other: Outbox) {
        self.frames.extend(other.frames);
        self.effects.extend(other.effects);
        self.log.extend(other.log);
        self.refusals.extend(other.refusals);
    }

    /// Every message frame with its destination, in order (not the raw acks of unknown
    /// command ids).
    pub fn messages(&self) -> impl Iterator<Item = (Dest, &MavMessage)> {
        self.frames.iter().filter_map(|o| match &o.frame {
            Frame::Message(m) => Some((o.dest, m.as_ref())),
            Frame::UnknownCommandAck { .. } => None,
        })
    }

    pub fn is_empty(&self) -> bool {
        self.frames.is_empty() && self.effects.is_empty() && self.log.is_empty() && self.refusals.is_empty()
    }
}

/// A STATUSTEXT (text cut to [`STATUSTEXT_LEN`] bytes on a character boundary).
pub fn status_text(severity: MavSeverity, text: &str) -> MavMessage {
    let mut bytes = [0u8; STATUSTEXT_LEN];
    let mut end = text.len().min(STATUSTEXT_LEN);
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    bytes[..end].copy_from_slice(&text.as_bytes()[..end]);
    MavMessage::STATUSTEXT(STATUSTEXT_DATA { severity, text: bytes.into(), id: 0, chunk_seq: 0 })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_texts_are_cut_to_fifty_bytes_on_a_character_boundary() {
        let long = "é".repeat(40);
        let MavMessage::STATUSTEXT(t) = status_text(MavSeverity::MAV_SEVERITY_INFO, &long) else { unreachable!() };
        let text = t.text.to_str().unwrap();
        assert_eq!(text.trim_end_matches('\0').len(), 50);
        let MavMessage::STATUSTEXT(t) = status_text(MavSeverity::MAV_SEVERITY_INFO, "hello") else { unreachable!() };
        assert_eq!(t.text.to_str().unwrap().trim_end_matches('\0'), "hello");
    }
}
