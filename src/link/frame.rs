//! Framing: every UDP datagram is parsed on its own, so a truncated or malformed datagram can
//! never hold back the frames of the next one (the stream parser of the `mavlink` crate would
//! wait for the rest of a stray fragment: rust-deps.md 1e). MAVLink 1 and 2 are accepted;
//! everything is sent as MAVLink 2.

use mavlink::dialects::common::MavMessage;
use mavlink::error::MessageReadError;
use mavlink::{MavHeader, MavlinkReader};

/// A COMMAND_LONG / COMMAND_INT whose command id the dialect does not know: it still deserves
/// a COMMAND_ACK(UNSUPPORTED).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UnknownCommand {
    pub header: MavHeader,
    pub command: u16,
    pub target_system: u8,
    pub target_component: u8,
}

/// The frames found in one datagram.
#[derive(Debug, Default)]
pub struct Datagram {
    pub frames: Vec<(MavHeader, MavMessage)>,
    pub unknown_commands: Vec<UnknownCommand>,
    /// CRC-valid frames whose content did not decode (e.g. an out-of-range enum).
    pub rejected: usize,
}

impl Datagram {
    /// True when the datagram held nothing usable: to be counted and dropped.
    pub fn is_malformed(&self) -> bool {
        self.frames.is_empty() && self.unknown_commands.is_empty()
    }
}

/// COMMAND_INT (75) and COMMAND_LONG (76) both carry `command` at byte 28, then the targets.
fn unknown_command(header: MavHeader, id: u32, payload: &[u8]) -> Option<UnknownCommand> {
    if id != 75 && id != 76 {
        return None;
    }
    // MAVLink 2 strips trailing zero bytes: pad back.
    let byte = |i: usize| payload.get(i).copied().unwrap_or(0);
    Some(UnknownCommand {
        header,
        command: u16::from_le_bytes([byte(28), byte(29)]),
        target_system: byte(30),
        target_component: byte(31),
    })
}

/// Parses every complete, CRC-valid frame in `bytes`; garbage and partial frames are skipped.
pub fn parse_datagram(bytes: &[u8]) -> Datagram {
    use mavlink::Message;
    let mut out = Datagram::default();
    let mut reader = MavlinkReader::new(bytes);
    loop {
        match reader.read_any_raw_message::<MavMessage>() {
            Ok(raw) => {
                let header = MavHeader {
                    system_id: raw.system_id(),
                    component_id: raw.component_id(),
                    sequence: raw.sequence(),
                };
                match MavMessage::parse(raw.version(), raw.message_id(), raw.payload()) {
                    Ok(m) => out.frames.push((header, m)),
                    Err(_) => match unknown_command(header, raw.message_id(), raw.payload()) {
                        Some(u) => out.unknown_commands.push(u),
                        None => out.rejected += 1,
                    },
                }
            }
            Err(MessageReadError::Parse(_)) => out.rejected += 1,
            Err(MessageReadError::Io(_)) => break,
        }
    }
    out
}

/// X.25 CRC of MAVLink over `bytes`, then the message's CRC_EXTRA.
pub(crate) fn x25(bytes: &[u8], extra: u8) -> u16 {
    let mut crc: u16 = 0xFFFF;
    for &b in bytes.iter().chain(std::iter::once(&extra)) {
        let mut tmp = b ^ (crc as u8);
        tmp ^= tmp << 4;
        crc = (crc >> 8) ^ ((tmp as u16) << 8) ^ ((tmp as u16) << 3) ^ ((tmp as u16) >> 4);
    }
    crc
}

/// A COMMAND_ACK for a command id the dialect has no enum value for (the generated struct
/// cannot hold it): MAVLink 2 frame built field by field.
pub fn encode_raw_command_ack(
    header: MavHeader,
    command: u16,
    result: u8,
    target_system: u8,
    target_component: u8,
) -> Vec<u8> {
    let mut payload = Vec::with_capacity(10);
    payload.extend_from_slice(&command.to_le_bytes());
    payload.extend_from_slice(&[result, 0]);
    payload.extend_from_slice(&0i32.to_le_bytes());
    payload.extend_from_slice(&[target_system, target_component]);
    let id: u32 = 77;
    let mut f = vec![0xFD, payload.len() as u8, 0, 0, header.sequence, header.system_id as u8, header.component_id];
    f.extend_from_slice(&id.to_le_bytes()[..3]);
    f.extend_from_slice(&payload);
    let crc = x25(&f[1..], 143);
    f.extend_from_slice(&crc.to_le_bytes());
    f
}

/// Encodes one MAVLink 2 frame into `buf` (cleared first).
pub fn encode_into(buf: &mut Vec<u8>, header: MavHeader, msg: &MavMessage) {
    buf.clear();
    mavlink::write_v2_msg(buf, header, msg).expect("writing to a Vec cannot fail");
}

/// Encodes one MAVLink 2 frame.
pub fn encode(header: MavHeader, msg: &MavMessage) -> Vec<u8> {
    let mut v = Vec::with_capacity(64);
    encode_into(&mut v, header, msg);
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::{COMMAND_LONG_DATA, HEARTBEAT_DATA};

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
    fn an_unknown_command_id_is_reported_for_an_unsupported_ack() {
        // A real COMMAND_LONG with its command id patched to 12345 and the CRC recomputed
        // (X.25 over the frame after the magic byte, plus COMMAND_LONG's CRC_EXTRA 152).
        let msg = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: 1.0,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        });
        let mut bytes = encode(MavHeader::default(), &msg);
        let len = bytes[1] as usize;
        let mut payload = bytes[10..10 + len].to_vec();
        payload.resize(33, 0);
        payload[28..30].copy_from_slice(&12345u16.to_le_bytes());
        bytes.truncate(10);
        bytes[1] = payload.len() as u8;
        bytes.extend_from_slice(&payload);
        let crc = x25(&bytes[1..], 152);
        bytes.extend_from_slice(&crc.to_le_bytes());
        let d = parse_datagram(&bytes);
        assert_eq!(d.unknown_commands.len(), 1, "{d:?}");
        assert_eq!(d.unknown_commands[0].command, 12345);
    }

    #[test]
    fn a_hand_built_command_ack_parses_as_the_real_message() {
        let h = MavHeader { system_id: 1, component_id: 1, sequence: 3 };
        let d = parse_datagram(&encode_raw_command_ack(h, 176, 4, 255, 190));
        match &d.frames[..] {
            [(_, MavMessage::COMMAND_ACK(a))] => {
                assert_eq!(a.command, mavlink::dialects::common::MavCmd::MAV_CMD_DO_SET_MODE);
                assert_eq!(a.result, mavlink::dialects::common::MavResult::MAV_RESULT_FAILED);
                assert_eq!((a.target_system, a.target_component), (255, 190));
            }
            other => panic!("{other:?}"),
        }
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
