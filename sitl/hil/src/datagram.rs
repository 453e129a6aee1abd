//! One UDP datagram, one parse.
//!
//! The `mavlink` crate's readers treat a socket as a byte stream and keep a partial frame
//! across reads. On UDP that is a hazard: one stray fragment that claims a 255-byte payload
//! makes the reader wait for bytes that belong to the next datagrams, and a lockstep peer then
//! stalls until its resend timeout. Here every datagram is parsed on its own, so a truncated or
//! malformed datagram can never hold back the frames of the next one. Several frames in one
//! datagram are all read (the plant packs a whole step into one). MAVLink 1 and 2 are
//! accepted; everything is sent as MAVLink 2.
//!
//! A `COMMAND_LONG`/`COMMAND_INT` whose command id the dialect has no enum value for does not
//! decode; it is reported as an [`UnknownCommand`] so that the autopilot can still answer
//! `COMMAND_ACK(UNSUPPORTED)` instead of staying silent ([`encode_unknown_command_ack`]).
//! A `MISSION_ITEM_INT`/`MISSION_ITEM` with such a command is reported the same way, with its
//! sequence number and plan type, so that the upload can be refused (`MAV_MISSION_UNSUPPORTED`).

use crate::codec::{append_v2, checksum, for_each_raw_frame, RawFrame};
use mavlink::consts;
#[allow(deprecated)] // MISSION_ITEM: superseded, still sent by MAVProxy and QGC WPL tools.
use mavlink::dialects::common::{
    MavCmd, MavMessage, MavResult, COMMAND_ACK_DATA, COMMAND_INT_DATA, COMMAND_LONG_DATA, MISSION_ITEM_DATA,
    MISSION_ITEM_INT_DATA,
};
use mavlink::error::MessageReadError;
use mavlink::{MAVLinkMessageRaw, MavHeader, MavlinkReader, Message, MessageData};
use std::io::{self, Read};

/// A command the dialect does not know: it still deserves a `COMMAND_ACK(UNSUPPORTED)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UnknownCommand {
    pub header: MavHeader,
    pub command: u16,
    pub target_system: u8,
    pub target_component: u8,
    /// For a mission item: its (seq, mission_type).
    pub item: Option<(u16, u8)>,
}

/// The frames found in one datagram.
#[derive(Debug, Default)]
pub struct Datagram {
    pub frames: Vec<(MavHeader, MavMessage)>,
    pub unknown_commands: Vec<UnknownCommand>,
    /// CRC-valid frames whose content did not decode (e.g. an out-of-range enum value).
    pub rejected: usize,
}

impl Datagram {
    /// True when the datagram held nothing usable: to be counted and dropped.
    pub fn is_malformed(&self) -> bool {
        self.frames.is_empty() && self.unknown_commands.is_empty()
    }
}

/// Byte offsets of `command`, `target_system` and `target_component`, which COMMAND_INT and
/// COMMAND_LONG both place after their 28 bytes of parameters.
const COMMAND_OFFSET: usize = 28;
/// MISSION_ITEM_INT and MISSION_ITEM: `seq` after 28 bytes of parameters and position, then
/// `command`, the targets, frame, current, autocontinue and (extension) `mission_type`.
const ITEM_SEQ_OFFSET: usize = 28;
const ITEM_TYPE_OFFSET: usize = 37;

#[allow(deprecated)] // MISSION_ITEM's id
fn unknown_command(header: MavHeader, id: u32, payload: &[u8]) -> Option<UnknownCommand> {
    // MAVLink 2 strips trailing zero bytes: pad them back.
    let byte = |i: usize| payload.get(i).copied().unwrap_or(0);
    let word = |i: usize| u16::from_le_bytes([byte(i), byte(i + 1)]);
    let at = match id {
        COMMAND_INT_DATA::ID | COMMAND_LONG_DATA::ID => COMMAND_OFFSET,
        MISSION_ITEM_INT_DATA::ID | MISSION_ITEM_DATA::ID => ITEM_SEQ_OFFSET + 2,
        _ => return None,
    };
    let command = word(at);
    // A mission item may also fail on its frame: the core tells the two apart.
    let item = (at != COMMAND_OFFSET).then(|| (word(ITEM_SEQ_OFFSET), byte(ITEM_TYPE_OFFSET)));
    Some(UnknownCommand { header, command, target_system: byte(at + 2), target_component: byte(at + 3), item })
}

/// What [`for_each_frame`] saw.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Tally {
    /// Frames decoded and handed to the caller.
    pub messages: usize,
    /// CRC-valid frames that did not decode (unknown commands included).
    pub rejected: usize,
}

/// One CRC-valid frame, decoded.
#[derive(Debug)]
#[allow(clippy::large_enum_variant)] // made and consumed at once, never stored in bulk
pub enum Decoded {
    Message(MavHeader, MavMessage),
    /// A command the dialect does not know.
    UnknownCommand(UnknownCommand),
    /// A frame whose content does not decode (an out-of-range enum value, say).
    Rejected,
}

/// Decodes one CRC-valid frame.
pub fn decode(raw: &RawFrame) -> Decoded {
    let header = raw.header;
    match MavMessage::parse(raw.version, raw.message_id, raw.payload) {
        Ok(m) => Decoded::Message(header, m),
        Err(_) => match unknown_command(header, raw.message_id, raw.payload) {
            Some(u) => Decoded::UnknownCommand(u),
            None => Decoded::Rejected,
        },
    }
}

/// Calls `on_message` for every decoded frame of `bytes` and `on_unknown` for every command
/// the dialect does not know. Garbage and partial frames are skipped; nothing is kept for
/// the next datagram.
pub fn for_each_frame(
    bytes: &[u8],
    mut on_message: impl FnMut(MavHeader, MavMessage),
    mut on_unknown: impl FnMut(UnknownCommand),
) -> Tally {
    let mut tally = Tally::default();
    for_each_raw_frame(bytes, |raw| match decode(&raw) {
        Decoded::Message(h, m) => {
            tally.messages += 1;
            on_message(h, m);
        }
        Decoded::UnknownCommand(u) => {
            tally.rejected += 1;
            on_unknown(u);
        }
        Decoded::Rejected => tally.rejected += 1,
    });
    tally
}

/// The bytes a stream has delivered and the parser has not read yet; reading past them is
/// `WouldBlock`, so a partial frame waits in the parser for the next chunk.
#[derive(Debug, Default)]
struct Chunks {
    bytes: Vec<u8>,
    read: usize,
}

impl Read for Chunks {
    fn read(&mut self, out: &mut [u8]) -> io::Result<usize> {
        let left = &self.bytes[self.read..];
        if left.is_empty() {
            return Err(io::ErrorKind::WouldBlock.into());
        }
        let n = left.len().min(out.len());
        out[..n].copy_from_slice(&left[..n]);
        self.read += n;
        if self.read == self.bytes.len() {
            self.bytes.clear();
            self.read = 0;
        }
        Ok(n)
    }
}

/// The parser of a byte stream (a TCP link). Unlike a datagram, a stream may split a frame
/// across reads, so a partial frame is kept for the next [`StreamParser::push`]; garbage is
/// skipped and the parser resynchronizes on the next frame.
pub struct StreamParser {
    reader: MavlinkReader<Chunks>,
}

impl Default for StreamParser {
    fn default() -> Self {
        Self { reader: MavlinkReader::new(Chunks::default()) }
    }
}

impl StreamParser {
    /// Feeds `bytes` and calls `on_frame` for every frame completed by them.
    pub fn push(&mut self, bytes: &[u8], mut on_frame: impl FnMut(Decoded)) {
        self.push_raw(bytes, |raw| on_frame(raw.as_ref().map_or(Decoded::Rejected, decode)));
    }

    /// Feeds `bytes` and calls `on_frame` for every CRC-valid frame completed by them, not yet
    /// decoded (a caller checks its signature first), or with `None` for a frame the reader
    /// rejected.
    pub fn push_raw(&mut self, bytes: &[u8], mut on_frame: impl FnMut(Option<RawFrame<'_>>)) {
        self.reader.get_mut().bytes.extend_from_slice(bytes);
        loop {
            match self.reader.read_any_raw_message::<MavMessage>() {
                Ok(raw) => {
                    let header = MavHeader {
                        system_id: raw.system_id(),
                        component_id: raw.component_id(),
                        sequence: raw.sequence(),
                    };
                    let frame = match &raw {
                        MAVLinkMessageRaw::V1(v1) => v1.raw_bytes(),
                        MAVLinkMessageRaw::V2(v2) => v2.raw_bytes(),
                    };
                    on_frame(Some(RawFrame {
                        version: raw.version(),
                        header,
                        message_id: raw.message_id(),
                        payload: raw.payload(),
                        frame,
                    }));
                }
                Err(MessageReadError::Parse(_)) => on_frame(None),
                Err(MessageReadError::Io(_)) => return,
            }
        }
    }
}

/// Every complete, CRC-valid frame of `bytes`.
pub fn parse_datagram(bytes: &[u8]) -> Datagram {
    let mut out = Datagram::default();
    let mut unknown = Vec::new();
    let tally = for_each_frame(bytes, |h, m| out.frames.push((h, m)), |u| unknown.push(u));
    out.rejected = tally.rejected - unknown.len();
    out.unknown_commands = unknown;
    out
}

/// Encodes one MAVLink 2 frame into `buf` (cleared first).
pub fn encode_into(buf: &mut Vec<u8>, header: MavHeader, msg: &MavMessage) {
    buf.clear();
    append(buf, header, msg);
}

/// Appends one MAVLink 2 frame to `buf` (several frames make one datagram).
pub fn append(buf: &mut Vec<u8>, header: MavHeader, msg: &MavMessage) {
    append_v2(buf, header, msg);
}

/// Encodes one MAVLink 2 frame.
pub fn encode(header: MavHeader, msg: &MavMessage) -> Vec<u8> {
    let mut v = Vec::with_capacity(64);
    append(&mut v, header, msg);
    v
}

/// A MAVLink 2 `COMMAND_ACK` for a command id the dialect has no enum value for: the message
/// is serialized with a placeholder command, then its two command bytes are set and the
/// checksum recomputed with the message's CRC_EXTRA.
pub fn encode_unknown_command_ack(header: MavHeader, command: u16, result: MavResult, target: (u8, u8)) -> Vec<u8> {
    let ack = MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
        // Non-zero placeholder fields keep the payload from being truncated below `command`.
        command: MavCmd::MAV_CMD_NAV_WAYPOINT,
        result,
        progress: 0,
        result_param2: 0,
        target_system: target.0,
        target_component: target.1,
    });
    let mut frame = encode(MavHeader { system_id: header.system_id.min(u32::from(u8::MAX)), ..header }, &ack);
    let payload = consts::STX_SIZE + consts::v2::MIN_HEADER_SIZE;
    let crc_at = frame.len() - consts::CHECKSUM_SIZE;
    frame[payload..payload + 2].copy_from_slice(&command.to_le_bytes());
    let crc = checksum(&frame[consts::STX_SIZE..crc_at], COMMAND_ACK_DATA::EXTRA_CRC);
    frame[crc_at..].copy_from_slice(&crc.to_le_bytes());
    frame
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::HEARTBEAT_DATA;

    fn heartbeat() -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA::default())
    }

    #[test]
    fn a_valid_frame_round_trips_and_garbage_is_malformed() {
        let h = MavHeader { system_id: 1, component_id: 1, sequence: 7 };
        let bytes = encode(h, &heartbeat());
        let d = parse_datagram(&bytes);
        assert_eq!(d.frames.len(), 1);
        assert_eq!(d.frames[0].0.sequence, 7);
        assert!(parse_datagram(&[0xFD, 0xFF, 0, 0, 0]).is_malformed());
        assert!(parse_datagram(&bytes[..bytes.len() - 1]).is_malformed());
        assert!(parse_datagram(&[]).is_malformed());
    }

    #[test]
    fn mavlink_1_frames_and_several_frames_per_datagram_are_read() {
        let h = MavHeader { system_id: 1, component_id: 1, sequence: 0 };
        let mut v1 = Vec::new();
        mavlink::write_v1_msg(&mut v1, h, &heartbeat()).unwrap();
        assert_eq!(parse_datagram(&v1).frames.len(), 1);
        let mut both = v1.clone();
        append(&mut both, h, &heartbeat());
        append(&mut both, h, &heartbeat());
        assert_eq!(parse_datagram(&both).frames.len(), 3);
    }

    /// A real frame of `msg` with the u16 at `offset` of its payload patched to `id` and the
    /// CRC recomputed.
    fn patched(msg: &MavMessage, (encoded_len, extra_crc): (usize, u8), offset: usize, id: u16) -> Vec<u8> {
        let mut bytes = encode(MavHeader::default(), msg);
        let len = usize::from(bytes[consts::PAYLOAD_LEN_OFFSET]);
        let start = consts::STX_SIZE + consts::v2::MIN_HEADER_SIZE;
        let mut payload = bytes[start..start + len].to_vec();
        payload.resize(encoded_len, 0);
        payload[offset..offset + 2].copy_from_slice(&id.to_le_bytes());
        bytes.truncate(start);
        bytes[consts::PAYLOAD_LEN_OFFSET] = payload.len() as u8;
        bytes.extend_from_slice(&payload);
        let crc = checksum(&bytes[consts::STX_SIZE..], extra_crc);
        bytes.extend_from_slice(&crc.to_le_bytes());
        bytes
    }

    /// A real COMMAND_LONG with its command id patched to `id`.
    fn command_long_with_id(id: u16) -> Vec<u8> {
        let msg = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: 1.0,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        });
        patched(&msg, (COMMAND_LONG_DATA::ENCODED_LEN, COMMAND_LONG_DATA::EXTRA_CRC), COMMAND_OFFSET, id)
    }

    #[test]
    fn a_mission_item_with_an_unknown_command_is_reported_with_its_seq_and_type() {
        let msg = MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
            seq: 7,
            target_system: 1,
            target_component: 1,
            mission_type: mavlink::dialects::common::MavMissionType::MAV_MISSION_TYPE_FENCE,
            ..Default::default()
        });
        let spec = (MISSION_ITEM_INT_DATA::ENCODED_LEN, MISSION_ITEM_INT_DATA::EXTRA_CRC);
        let d = parse_datagram(&patched(&msg, spec, ITEM_SEQ_OFFSET + 2, 54321));
        let [u] = &d.unknown_commands[..] else { panic!("{d:?}") };
        assert_eq!((u.command, u.item, u.target_system), (54321, Some((7, 1)), 1));
    }

    #[test]
    fn an_unknown_command_id_is_reported_for_an_unsupported_ack() {
        let d = parse_datagram(&command_long_with_id(12345));
        assert_eq!(d.unknown_commands.len(), 1, "{d:?}");
        assert_eq!(d.unknown_commands[0].command, 12345);
        assert_eq!((d.unknown_commands[0].target_system, d.unknown_commands[0].target_component), (1, 1));
        assert!(!d.is_malformed());
        assert_eq!(d.rejected, 0);
    }

    #[test]
    fn the_ack_of_an_unknown_command_parses_as_a_real_command_ack() {
        let h = MavHeader { system_id: 1, component_id: 1, sequence: 3 };
        // A known id decodes normally...
        let d = parse_datagram(&encode_unknown_command_ack(h, 176, MavResult::MAV_RESULT_FAILED, (255, 190)));
        match &d.frames[..] {
            [(_, MavMessage::COMMAND_ACK(a))] => {
                assert_eq!(a.command, MavCmd::MAV_CMD_DO_SET_MODE);
                assert_eq!(a.result, MavResult::MAV_RESULT_FAILED);
                assert_eq!((a.target_system, a.target_component), (255, 190));
            }
            other => panic!("{other:?}"),
        }
        // ...and an unknown one is a CRC-valid COMMAND_ACK carrying that id.
        let bytes = encode_unknown_command_ack(h, 12345, MavResult::MAV_RESULT_UNSUPPORTED, (0, 0));
        let mut reader = MavlinkReader::new(&bytes[..]);
        let raw = reader.read_any_raw_message::<MavMessage>().expect("CRC-valid frame");
        assert_eq!(raw.message_id(), COMMAND_ACK_DATA::ID);
        assert_eq!(&raw.payload()[..3], &[0x39, 0x30, MavResult::MAV_RESULT_UNSUPPORTED as u8]);
    }

    #[test]
    fn a_stream_keeps_a_split_frame_for_the_next_chunk_and_skips_garbage() {
        let h = MavHeader { system_id: 1, component_id: 1, sequence: 0 };
        let mut stream = vec![0x55, 0xFD, 0x01];
        append(&mut stream, h, &heartbeat());
        append(&mut stream, h, &heartbeat());
        stream.extend_from_slice(&command_long_with_id(12345));
        let mut parser = StreamParser::default();
        let mut seen = Vec::new();
        for chunk in stream.chunks(7) {
            parser.push(chunk, |d| seen.push(matches!(d, Decoded::Message(..))));
        }
        assert_eq!(seen, vec![true, true, false]);
        // Nothing is left over: the next frame parses alone.
        let mut n = 0;
        parser.push(&encode(h, &heartbeat()), |_| n += 1);
        assert_eq!(n, 1);
    }

    #[test]
    fn a_stray_fragment_never_delays_the_next_datagram() {
        // The fragment claims a 255-byte payload; the next datagram must parse at once.
        let stray = [0xFD, 0xFF, 0, 0, 0, 1, 1, 0, 0, 0];
        assert!(parse_datagram(&stray).is_malformed());
        let good = encode(MavHeader::default(), &heartbeat());
        assert_eq!(parse_datagram(&good).frames.len(), 1);
        // Garbage before a frame inside one datagram is skipped.
        let mut mixed = vec![0x55, 0xFD, 0x02, 0x13];
        mixed.extend_from_slice(&good);
        assert_eq!(parse_datagram(&mixed).frames.len(), 1);
    }
}
