//! MAVLink framing of whole datagrams, with a fast checksum.
//!
//! The messages themselves are (de)serialized by the `mavlink` crate (`Message::ser`,
//! `Message::parse`, its ids and CRC_EXTRA bytes). Only the frame around them is done here,
//! because the crate's checksum is a byte-at-a-time table walk: measured in the lockstep loop
//! it was half of all the work of a step (a step is about 400 bytes of frames, checksummed
//! once when encoded and once when parsed). The checksum below is the same CRC-16/MCRF4XX
//! (MAVLink's "X.25" without the final xor), computed sixteen bytes at a time by the `crc`
//! crate. The tests check every frame against the crate's own encoder and reader.
//!
//! Parsing differs from the crate's stream reader in one way, on purpose: a candidate frame
//! that claims more bytes than the datagram holds is skipped like any other invalid
//! candidate, instead of waiting for bytes that can only come from the next datagram.

use mavlink::consts::{self, v2};
use mavlink::dialects::common::MavMessage;
use mavlink::{MavHeader, MavlinkVersion, Message, MAV_STX, MAV_STX_V2};

static CRC: crc::Crc<u16, crc::Table<16>> = crc::Crc::<u16, crc::Table<16>>::new(&crc::CRC_16_MCRF4XX);

/// The MAVLink checksum of `bytes` (header and payload, without the start byte) and the
/// message's CRC_EXTRA.
pub fn checksum(bytes: &[u8], extra_crc: u8) -> u16 {
    let mut d = CRC.digest();
    d.update(bytes);
    d.update(&[extra_crc]);
    d.finalize()
}

/// Appends one MAVLink 2 frame of `msg` to `buf` (unsigned; a system id above 255 uses the
/// 32-bit system id extension, as the crate does).
pub fn append_v2(buf: &mut Vec<u8>, header: MavHeader, msg: &MavMessage) {
    let sysid32 = header.system_id > u32::from(u8::MAX);
    let header_len = v2::MIN_HEADER_SIZE + if sysid32 { v2::SYSID32_EXTRA_HEADER_SIZE } else { 0 };
    let start = buf.len();
    let payload_at = start + consts::STX_SIZE + header_len;
    buf.resize(payload_at + consts::MAX_PAYLOAD_LEN, 0);
    let len = msg.ser(MavlinkVersion::V2, &mut buf[payload_at..]);
    buf.truncate(payload_at + len);
    let id = msg.message_id().to_le_bytes();
    let h = &mut buf[start..payload_at];
    h[0] = MAV_STX_V2;
    h[1] = len as u8;
    h[2] = if sysid32 { v2::IFLAG_SYSID32 } else { 0 };
    h[3] = 0;
    h[4] = header.sequence;
    if sysid32 {
        h[5..9].copy_from_slice(&header.system_id.to_le_bytes());
        h[9] = header.component_id;
        h[10..13].copy_from_slice(&id[..3]);
    } else {
        h[5] = header.system_id as u8;
        h[6] = header.component_id;
        h[7..10].copy_from_slice(&id[..3]);
    }
    let crc = checksum(&buf[start + consts::STX_SIZE..], MavMessage::extra_crc(msg.message_id()));
    buf.extend_from_slice(&crc.to_le_bytes());
}

/// One CRC-valid frame found in a datagram.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RawFrame<'a> {
    pub version: MavlinkVersion,
    pub header: MavHeader,
    pub message_id: u32,
    pub payload: &'a [u8],
    /// The whole frame as received, from the start byte to the end of the signature (if the
    /// MAVLink 2 `IFLAG_SIGNED` flag says there is one): what a signature check reads.
    pub frame: &'a [u8],
}

/// What the bytes at a start byte hold.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Candidate<'a> {
    /// A complete, CRC-valid frame of this many bytes.
    Frame(usize, RawFrame<'a>),
    /// Not a frame (a bad checksum, unknown flags, no start byte).
    Invalid,
    /// The start of a frame whose end is past the bytes given: a stream waits for more, a
    /// datagram skips it.
    Incomplete,
}

/// What the candidate frame starting at `bytes[0]` is.
pub fn candidate(bytes: &[u8]) -> Candidate<'_> {
    match candidate_frame(bytes) {
        Ok(Some((len, frame))) => Candidate::Frame(len, frame),
        Ok(None) => Candidate::Invalid,
        Err(Truncated) => Candidate::Incomplete,
    }
}

/// A candidate that runs past the bytes given.
struct Truncated;

/// Where a candidate frame starting at a start byte ends, and its fields, if it is complete
/// and its checksum is right (`Err` when it is cut short).
fn candidate_frame(bytes: &[u8]) -> Result<Option<(usize, RawFrame<'_>)>, Truncated> {
    let b = |i: usize| bytes.get(i).copied().ok_or(Truncated);
    Ok(match b(0)? {
        MAV_STX_V2 => {
            let len = usize::from(b(consts::PAYLOAD_LEN_OFFSET)?);
            let flags = b(v2::INCOMPAT_FLAGS_OFFSET)?;
            if flags & !v2::SUPPORTED_IFLAGS != 0 {
                return Ok(None);
            }
            let sysid32 = flags & v2::IFLAG_SYSID32 != 0;
            let header_len = v2::MIN_HEADER_SIZE + if sysid32 { v2::SYSID32_EXTRA_HEADER_SIZE } else { 0 };
            let signature = if flags & v2::IFLAG_SIGNED != 0 { v2::SIGNATURE_SIZE } else { 0 };
            let payload_at = consts::STX_SIZE + header_len;
            let crc_at = payload_at + len;
            let frame_len = crc_at + consts::CHECKSUM_SIZE + signature;
            let frame = bytes.get(..frame_len).ok_or(Truncated)?;
            let (system_id, component_id, id_at) = if sysid32 {
                (u32::from_le_bytes([frame[5], frame[6], frame[7], frame[8]]), frame[9], 10)
            } else {
                (u32::from(frame[5]), frame[6], 7)
            };
            let message_id = u32::from_le_bytes([frame[id_at], frame[id_at + 1], frame[id_at + 2], 0]);
            let crc = u16::from_le_bytes([frame[crc_at], frame[crc_at + 1]]);
            if checksum(&frame[consts::STX_SIZE..crc_at], MavMessage::extra_crc(message_id)) != crc {
                return Ok(None);
            }
            let header = MavHeader { system_id, component_id, sequence: frame[4] };
            Some((
                frame_len,
                RawFrame {
                    version: MavlinkVersion::V2,
                    header,
                    message_id,
                    payload: &frame[payload_at..crc_at],
                    frame,
                },
            ))
        }
        MAV_STX => {
            let len = usize::from(b(consts::PAYLOAD_LEN_OFFSET)?);
            let payload_at = consts::STX_SIZE + consts::v1::HEADER_SIZE;
            let crc_at = payload_at + len;
            let frame = bytes.get(..crc_at + consts::CHECKSUM_SIZE).ok_or(Truncated)?;
            let message_id = u32::from(frame[5]);
            let crc = u16::from_le_bytes([frame[crc_at], frame[crc_at + 1]]);
            if checksum(&frame[consts::STX_SIZE..crc_at], MavMessage::extra_crc(message_id)) != crc {
                return Ok(None);
            }
            let header = MavHeader { system_id: u32::from(frame[3]), component_id: frame[4], sequence: frame[2] };
            Some((
                frame.len(),
                RawFrame {
                    version: MavlinkVersion::V1,
                    header,
                    message_id,
                    payload: &frame[payload_at..crc_at],
                    frame,
                },
            ))
        }
        _ => None,
    })
}

/// Calls `f` for every CRC-valid frame of one datagram, in order. Bytes that do not start a
/// valid frame are skipped one at a time, so a frame hidden after garbage is still found.
pub fn for_each_raw_frame<'a>(bytes: &'a [u8], mut f: impl FnMut(RawFrame<'a>)) {
    let mut at = 0;
    while at < bytes.len() {
        let Some(offset) = bytes[at..].iter().position(|&c| c == MAV_STX_V2 || c == MAV_STX) else { return };
        at += offset;
        match candidate(&bytes[at..]) {
            Candidate::Frame(len, frame) => {
                f(frame);
                at += len;
            }
            Candidate::Invalid | Candidate::Incomplete => at += 1,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::{
        HEARTBEAT_DATA, HIL_ACTUATOR_CONTROLS_DATA, HIL_SENSOR_DATA, ODOMETRY_DATA, STATUSTEXT_DATA,
    };
    use mavlink::MavlinkReader;
    use proptest::prelude::*;

    fn messages(x: f32, k: u8) -> Vec<MavMessage> {
        vec![
            MavMessage::HEARTBEAT(HEARTBEAT_DATA { custom_mode: u32::from(k), ..Default::default() }),
            MavMessage::HIL_SENSOR(HIL_SENSOR_DATA {
                time_usec: u64::from(k) * 1000,
                xacc: x,
                zgyro: -x,
                id: k,
                ..Default::default()
            }),
            MavMessage::ODOMETRY(ODOMETRY_DATA { x, pose_covariance: [f32::NAN; 21], ..Default::default() }),
            MavMessage::HIL_ACTUATOR_CONTROLS(HIL_ACTUATOR_CONTROLS_DATA { controls: [x; 16], ..Default::default() }),
            MavMessage::STATUSTEXT(STATUSTEXT_DATA { text: "hello".into(), ..Default::default() }),
        ]
    }

    #[test]
    fn the_checksum_is_mavlinks() {
        for data in [&b""[..], b"123456789", &[0xFD; 300]] {
            for extra in [0u8, 50, 255] {
                assert_eq!(checksum(data, extra), mavlink::calculate_crc(data, extra));
            }
        }
    }

    proptest! {
        #[test]
        fn frames_are_byte_for_byte_the_crates_and_read_back(
            x in proptest::num::f32::ANY, k in any::<u8>(), seq in any::<u8>(), sysid in prop_oneof![Just(1u32), any::<u8>().prop_map(u32::from), 256u32..70000],
        ) {
            let header = MavHeader { system_id: sysid, component_id: 1, sequence: seq };
            let mut ours = Vec::new();
            let mut theirs = Vec::new();
            let msgs = messages(x, k);
            for m in &msgs {
                append_v2(&mut ours, header, m);
                mavlink::write_v2_msg(&mut theirs, header, m).unwrap();
            }
            prop_assert_eq!(&ours, &theirs);
            let mut found = Vec::new();
            for_each_raw_frame(&ours, |f| found.push((f.header, MavMessage::parse(f.version, f.message_id, f.payload).unwrap())));
            prop_assert_eq!(found.len(), msgs.len());
            for ((h, m), want) in found.iter().zip(&msgs) {
                prop_assert_eq!(*h, header);
                prop_assert_eq!(format!("{m:?}"), format!("{want:?}"));
            }
        }

        #[test]
        fn in_garbage_it_finds_every_frame_the_crates_reader_finds(
            garbage in proptest::collection::vec(prop_oneof![Just(MAV_STX_V2), Just(MAV_STX), any::<u8>()], 0..200),
            cut in 0usize..200, x in -1e3f32..1e3,
        ) {
            let header = MavHeader { system_id: 1, component_id: 1, sequence: 3 };
            let mut bytes = garbage.clone();
            for m in messages(x, 7) {
                append_v2(&mut bytes, header, &m);
                mavlink::write_v1_msg(&mut bytes, header, &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default())).unwrap();
                bytes.extend_from_slice(&garbage[..cut.min(garbage.len())]);
            }
            let mut ours = Vec::new();
            for_each_raw_frame(&bytes, |f| ours.push(f.payload.to_vec()));
            let mut reader = MavlinkReader::new(&bytes[..]);
            let mut theirs = Vec::new();
            loop {
                match reader.read_any_raw_message::<MavMessage>() {
                    Ok(raw) => theirs.push(raw.payload().to_vec()),
                    Err(mavlink::error::MessageReadError::Parse(_)) => {}
                    Err(mavlink::error::MessageReadError::Io(_)) => break,
                }
            }
            // The crate gives up at a candidate that runs past the end; we never find less.
            // (Garbage can hold a frame whose checksum matches by chance: both find it.)
            prop_assert!(ours.len() >= theirs.len());
            prop_assert_eq!(&ours[..theirs.len()], &theirs[..]);
        }

        #[test]
        fn every_frame_is_found_between_bytes_that_start_none(
            garbage in proptest::collection::vec(any::<u8>().prop_filter("no start byte", |b| *b != MAV_STX && *b != MAV_STX_V2), 0..100),
            x in -1e3f32..1e3,
        ) {
            let header = MavHeader { system_id: 1, component_id: 1, sequence: 3 };
            let mut bytes = garbage.clone();
            for m in messages(x, 7) {
                append_v2(&mut bytes, header, &m);
                bytes.extend_from_slice(&garbage);
            }
            let mut n = 0;
            for_each_raw_frame(&bytes, |_| n += 1);
            prop_assert_eq!(n, 5);
        }
    }

    #[test]
    fn a_candidate_running_past_the_datagram_is_skipped_not_waited_for() {
        let header = MavHeader { system_id: 1, component_id: 1, sequence: 0 };
        let mut bytes = vec![MAV_STX_V2, 0xFF, 0, 0, 0, 1, 1, 0, 0, 0];
        append_v2(&mut bytes, header, &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()));
        let mut n = 0;
        for_each_raw_frame(&bytes, |_| n += 1);
        assert_eq!(n, 1);
    }
}
