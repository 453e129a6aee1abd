//! MAVLink frames out of a byte stream (the HIL link over TCP).
//!
//! A stream may cut a frame anywhere, so the bytes of an unfinished frame are kept for the
//! next read. The frames are found exactly as in a datagram ([`crate::codec`]: the same start
//! bytes, MAVLink 1 and 2, the same checksum), with one rule more so that garbage can never
//! stall the link: a candidate frame that runs past the bytes received so far is waited for
//! only while nothing after it is a complete, CRC-valid frame. A stray start byte claiming a
//! 255-byte payload would otherwise hold back every real frame behind it until 280 bytes had
//! arrived, and a lockstep peer, which sends nothing more before its answer, would wait for
//! ever. A complete frame found behind the unfinished candidate proves the candidate garbage
//! (a real frame's payload would have to hold a whole CRC-valid frame); the bytes before it
//! are skipped and counted.
//!
//! [`Deframer`] is pure: bytes in, frames out, no I/O.

use crate::codec::{candidate, Candidate, RawFrame};
use mavlink::consts;
use mavlink::{MAV_STX, MAV_STX_V2};

/// The longest MAVLink frame: a MAVLink 2 frame with the 32-bit system id extension, a
/// 255-byte payload and a signature. An unfinished candidate never needs more bytes than this.
pub const MAX_FRAME_LEN: usize = consts::STX_SIZE
    + consts::v2::MIN_HEADER_SIZE
    + consts::v2::SYSID32_EXTRA_HEADER_SIZE
    + consts::MAX_PAYLOAD_LEN
    + consts::CHECKSUM_SIZE
    + consts::v2::SIGNATURE_SIZE;

/// What a [`Deframer`] has seen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StreamTally {
    /// Complete, CRC-valid frames handed out.
    pub frames: u64,
    /// Bytes that belonged to no valid frame: skipped.
    pub garbage_bytes: u64,
    /// Runs of such bytes (each a resynchronization to the next frame).
    pub resyncs: u64,
}

/// Reassembles MAVLink frames from the chunks of a byte stream (module docs).
#[derive(Debug, Default)]
pub struct Deframer {
    /// Bytes received and not yet handed out or skipped: at most an unfinished frame.
    buf: Vec<u8>,
    /// Whether the last bytes looked at were skipped (a run of garbage continues).
    in_garbage: bool,
    tally: StreamTally,
}

/// True for a byte that may start a frame.
fn is_start(b: u8) -> bool {
    b == MAV_STX_V2 || b == MAV_STX
}

/// Where, after `from`, a complete CRC-valid frame starts in `bytes`, if one does.
fn next_complete_frame(bytes: &[u8], from: usize) -> Option<usize> {
    (from..bytes.len()).find(|&i| is_start(bytes[i]) && matches!(candidate(&bytes[i..]), Candidate::Frame(..)))
}

impl Deframer {
    /// A deframer with nothing buffered.
    pub fn new() -> Self {
        Self::default()
    }

    /// What it has seen so far.
    pub fn tally(&self) -> StreamTally {
        self.tally
    }

    /// Bytes waiting for the rest of their frame.
    pub fn buffered(&self) -> usize {
        self.buf.len()
    }

    /// Forgets the unfinished frame (a new connection starts a new stream).
    pub fn reset(&mut self) {
        self.buf.clear();
        self.in_garbage = false;
    }

    /// Counts `n` skipped bytes (a new run unless the last bytes were skipped too).
    fn skip(tally: &mut StreamTally, in_garbage: &mut bool, n: usize) {
        if n == 0 {
            return;
        }
        tally.garbage_bytes += n as u64;
        if !*in_garbage {
            tally.resyncs += 1;
            *in_garbage = true;
        }
    }

    /// Feeds the next chunk of the stream and calls `on_frame` for every frame it completes,
    /// in order.
    pub fn push(&mut self, bytes: &[u8], mut on_frame: impl FnMut(RawFrame<'_>)) {
        self.buf.extend_from_slice(bytes);
        let Self { buf, in_garbage, tally } = self;
        let mut at = 0;
        while at < buf.len() {
            let Some(offset) = buf[at..].iter().position(|&b| is_start(b)) else {
                Self::skip(tally, in_garbage, buf.len() - at);
                at = buf.len();
                break;
            };
            Self::skip(tally, in_garbage, offset);
            at += offset;
            match candidate(&buf[at..]) {
                Candidate::Frame(len, frame) => {
                    *in_garbage = false;
                    tally.frames += 1;
                    on_frame(frame);
                    at += len;
                }
                Candidate::Invalid => {
                    Self::skip(tally, in_garbage, 1);
                    at += 1;
                }
                Candidate::Incomplete => match next_complete_frame(buf, at + 1) {
                    Some(next) => {
                        Self::skip(tally, in_garbage, next - at);
                        at = next;
                    }
                    None => break,
                },
            }
        }
        buf.drain(..at);
        debug_assert!(buf.len() < MAX_FRAME_LEN, "an unfinished frame is shorter than the longest frame");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::datagram::append;
    use mavlink::dialects::common::{MavMessage, HEARTBEAT_DATA, HIL_SENSOR_DATA, ODOMETRY_DATA};
    use mavlink::MavHeader;

    /// A stream of three steps of MAVLink 2 and MAVLink 1 frames, their sequence numbers in
    /// order, and where each step ends.
    fn steps() -> (Vec<u8>, Vec<u8>, Vec<usize>) {
        let mut bytes = Vec::new();
        let mut seqs = Vec::new();
        let mut ends = Vec::new();
        for k in 0..3u8 {
            let h = |sequence| MavHeader { system_id: 1, component_id: 51, sequence };
            append(
                &mut bytes,
                h(3 * k),
                &MavMessage::ODOMETRY(ODOMETRY_DATA { x: f32::from(k), ..Default::default() }),
            );
            let sensor = HIL_SENSOR_DATA { time_usec: u64::from(k) * 1000, ..Default::default() };
            append(&mut bytes, h(3 * k + 1), &MavMessage::HIL_SENSOR(sensor));
            mavlink::write_v1_msg(&mut bytes, h(3 * k + 2), &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default())).unwrap();
            seqs.extend([3 * k, 3 * k + 1, 3 * k + 2]);
            ends.push(bytes.len());
        }
        (bytes, seqs, ends)
    }

    fn stream() -> (Vec<u8>, Vec<u8>) {
        let (bytes, seqs, _) = steps();
        (bytes, seqs)
    }

    /// The sequence numbers of the frames `chunks` make, fed in order.
    fn deframe<'a>(d: &mut Deframer, chunks: impl IntoIterator<Item = &'a [u8]>) -> Vec<u8> {
        let mut seqs = Vec::new();
        for c in chunks {
            d.push(c, |f| seqs.push(f.header.sequence));
        }
        seqs
    }

    #[test]
    fn a_stream_cut_at_every_byte_boundary_gives_every_frame_once() {
        let (bytes, want) = stream();
        for cut in 0..=bytes.len() {
            let mut d = Deframer::new();
            let (a, b) = bytes.split_at(cut);
            assert_eq!(deframe(&mut d, [a, b]), want, "cut at {cut}");
            assert_eq!((d.buffered(), d.tally().garbage_bytes), (0, 0), "cut at {cut}");
        }
        // And one byte at a time.
        let mut d = Deframer::new();
        assert_eq!(deframe(&mut d, bytes.chunks(1)), want);
        assert_eq!(d.tally(), StreamTally { frames: want.len() as u64, garbage_bytes: 0, resyncs: 0 });
    }

    #[test]
    fn garbage_between_frames_is_skipped_and_counted() {
        let (bytes, want, ends) = steps();
        // Plain garbage, a false MAVLink 2 start claiming 255 bytes, a false MAVLink 1 start.
        let garbage: [&[u8]; 3] = [&[0x00, 0x55, 0x13], &[MAV_STX_V2, 0xFF, 0x00], &[MAV_STX, 0x40]];
        let mut mixed = Vec::new();
        let mut start = 0;
        for (g, end) in garbage.iter().zip(ends) {
            mixed.extend_from_slice(g);
            mixed.extend_from_slice(&bytes[start..end]);
            start = end;
        }
        for chunk in [1, 2, 7, 64, mixed.len()] {
            let mut d = Deframer::new();
            assert_eq!(deframe(&mut d, mixed.chunks(chunk)), want, "chunks of {chunk}");
            let t = d.tally();
            assert_eq!((t.garbage_bytes, t.resyncs), (8, 3), "chunks of {chunk}");
        }
    }

    #[test]
    fn a_false_start_at_the_end_never_holds_back_the_next_frames() {
        let (bytes, want, ends) = steps();
        let mut d = Deframer::new();
        // A chunk ending in a start byte that claims a 255-byte payload...
        let mut seqs = deframe(&mut d, [&[MAV_STX_V2, 0xFF, 0, 0, 0][..]]);
        assert_eq!(d.buffered(), 5);
        // ...does not stall the frames of the next chunk, though they are short of 255 bytes.
        seqs.extend(deframe(&mut d, [&bytes[..ends[0]]]));
        assert_eq!(seqs, want[..3]);
        assert_eq!((d.buffered(), d.tally().garbage_bytes), (0, 5));
    }

    #[test]
    fn a_corrupted_frame_is_dropped_and_the_next_one_read() {
        let (mut bytes, want, ends) = steps();
        bytes[ends[0] + 10] ^= 0x5A; // inside the second step's ODOMETRY
        let mut d = Deframer::new();
        let seqs = deframe(&mut d, bytes.chunks(13));
        let mut expected = want.clone();
        expected.remove(3);
        assert_eq!(seqs, expected);
        assert!(d.tally().garbage_bytes > 0);
        assert_eq!(d.buffered(), 0);
    }

    #[test]
    fn a_reset_forgets_the_unfinished_frame() {
        let (bytes, want) = stream();
        let mut d = Deframer::new();
        assert!(deframe(&mut d, [&bytes[..10]]).is_empty());
        d.reset();
        assert_eq!(d.buffered(), 0);
        assert_eq!(deframe(&mut d, [&bytes[..]]), want);
    }

    #[test]
    fn no_frame_is_longer_than_the_buffer_bound() {
        // Start byte, header, 32-bit system id (3 bytes more), payload, checksum, signature.
        assert_eq!(MAX_FRAME_LEN, 1 + 9 + 3 + 255 + 2 + 13);
    }
}
