//! Framing: every UDP datagram is parsed on its own, so a truncated or malformed datagram can
//! never hold back the frames of the next one (the stream parser of the `mavlink` crate would
//! wait for the rest of a stray fragment: rust-deps.md 1e). MAVLink 1 and 2 are accepted;
//! everything is sent as MAVLink 2.

use mavlink::dialects::common::MavMessage;
use mavlink::error::MessageReadError;
use mavlink::{MavHeader, MavlinkReader};

/// The frames found in one datagram.
#[derive(Debug, Default)]
pub struct Datagram {
    pub frames: Vec<(MavHeader, MavMessage)>,
    /// CRC-valid frames whose content did not decode (e.g. an out-of-range enum).
    pub rejected: usize,
}

impl Datagram {
    /// True when the datagram held nothing usable: to be counted and dropped.
    pub fn is_malformed(&self) -> bool {
        self.frames.is_empty()
    }
}

/// Parses every complete, CRC-valid frame in `bytes`; garbage and partial frames are skipped.
pub fn parse_datagram(bytes: &[u8]) -> Datagram {
    let mut out = Datagram::default();
    let mut reader = MavlinkReader::new(bytes);
    loop {
        match reader.read_any_message::<MavMessage>() {
            Ok(f) => out.frames.push(f),
            Err(MessageReadError::Parse(_)) => out.rejected += 1,
            Err(MessageReadError::Io(_)) => break,
        }
    }
    out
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
