//! MAVLink 2 message signing: the secret key, the check of every incoming frame, the signature
//! of every outgoing one, and SETUP_SIGNING. Pure: the caller passes the time, the shell
//! ([`crate::link::io`]) owns the state, reads and writes the key file.
//!
//! A signed frame carries 13 more bytes after its checksum: a link id, a 48-bit timestamp in
//! 10 µs units since 2015-01-01T00:00:00Z, and the first 48 bits of SHA-256 over the secret
//! key and the frame from its start byte to the end of the timestamp (the `mavlink` crate's
//! `MAVLinkV2MessageRaw::calculate_signature`).
//!
//! While a key is set ("signing on"):
//!
//! * every frame must be signed with it, except the messages PX4 accepts unsigned on every
//!   link ([`ACCEPTED_UNSIGNED`]: HEARTBEAT, RADIO_STATUS); MAVLink 1 frames cannot be signed,
//!   so they count as unsigned. There is no "secure link" exception (ArduPilot's USB channel
//!   0): any process on the machine can reach every link here;
//! * replays are refused by timestamp, per stream (link id, system, component) as the MAVLink
//!   C library and PX4 do: a stream's timestamps must increase, and a new stream may start at
//!   most [`NEW_STREAM_SLACK`] (one minute) behind this vehicle's own timestamp. At most
//!   [`MAX_STREAMS`] streams are remembered; a further one is refused;
//! * every refused frame is dropped without an answer and counted by reason ([`Refused`]);
//! * every outgoing frame is signed (link id [`LINK_ID`]), with a timestamp that is never
//!   behind the wall clock and grows by one each frame.
//!
//! SETUP_SIGNING ([`setup`]) sets the key and the initial timestamp; a key of all zeros turns
//! signing off (ArduPilot and PX4 do so for an all-zero key with a zero timestamp; a zero
//! key is public, so it turns signing off whatever the timestamp). While signing is on,
//! SETUP_SIGNING passes the check above only when signed with the current key, so only a
//! holder of the key can change or remove it (PX4: "changing an active link to disabled
//! requires a signed message"). While it is off, anyone may set the first key, as on PX4
//! and ArduPilot. The shell writes the key file first and switches to the new key only once
//! it is stored.

use super::outbox::{Effect, Outbox, Route};
use super::{refuse, Sender};
use hil::codec::{checksum, RawFrame};
use mavlink::consts::{self, v2};
use mavlink::dialects::common::{MavMessage, MavSeverity, HEARTBEAT_DATA, RADIO_STATUS_DATA, SETUP_SIGNING_DATA};
use mavlink::{MAVLinkV2MessageRaw, MavlinkVersion, Message, MessageData, MAV_STX_V2};

/// Length of a secret key, bytes.
pub const KEY_LEN: usize = 32;
/// The signing epoch, 2015-01-01T00:00:00Z, in Unix seconds.
pub const EPOCH_UNIX_S: u64 = 1_420_070_400;
/// Timestamp units per second (10 µs each).
pub const TICKS_PER_S: u64 = 100_000;
/// Timestamps are 48 bits: every one is below this.
pub const TIMESTAMP_END: u64 = 1 << 48;
/// How far behind this vehicle's timestamp a new stream may start: one minute, as in the
/// MAVLink C library, pymavlink and the `mavlink` crate.
pub const NEW_STREAM_SLACK: u64 = 60 * TICKS_PER_S;
/// Streams remembered for replay protection (the C library's `MAVLINK_MAX_SIGNING_STREAMS`).
pub const MAX_STREAMS: usize = 16;
/// Messages accepted unsigned (or wrongly signed) while signing is on: PX4's list
/// (`mavlink_sign_control.cpp`), for link discovery and radios that cannot sign.
pub const ACCEPTED_UNSIGNED: [u32; 2] = [HEARTBEAT_DATA::ID, RADIO_STATUS_DATA::ID];
/// The link id of the frames this vehicle signs.
pub const LINK_ID: u8 = 0;

/// A MAVLink 2 signing key; never all zeros. Its `Debug` does not show it.
#[derive(Clone, PartialEq, Eq)]
pub struct SecretKey([u8; KEY_LEN]);

impl std::fmt::Debug for SecretKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("SecretKey(..)")
    }
}

impl SecretKey {
    /// The key of `bytes`, or `None` for all zeros (signing off).
    pub fn new(bytes: [u8; KEY_LEN]) -> Option<Self> {
        bytes.iter().any(|&b| b != 0).then_some(Self(bytes))
    }

    pub fn bytes(&self) -> &[u8; KEY_LEN] {
        &self.0
    }

    /// The key from 64 hexadecimal digits.
    pub fn from_hex(hex: &str) -> Result<Option<Self>, String> {
        let hex = hex.trim();
        if hex.len() != 2 * KEY_LEN || !hex.is_ascii() {
            return Err(format!("a key is {} hexadecimal digits, not {}", 2 * KEY_LEN, hex.len()));
        }
        let mut bytes = [0u8; KEY_LEN];
        for (i, b) in bytes.iter_mut().enumerate() {
            *b = u8::from_str_radix(&hex[2 * i..2 * i + 2], 16)
                .map_err(|_| "a key is hexadecimal digits".to_string())?;
        }
        Ok(Self::new(bytes))
    }

    pub fn to_hex(&self) -> String {
        self.0.iter().map(|b| format!("{b:02x}")).collect()
    }
}

/// The signing timestamp of a Unix time: 10 µs units since 2015-01-01 (0 before it).
pub fn timestamp_of_unix(since_unix_epoch: std::time::Duration) -> u64 {
    let ticks = since_unix_epoch.as_micros().saturating_sub(u128::from(EPOCH_UNIX_S) * 1_000_000) / 10;
    u64::try_from(ticks).unwrap_or(u64::MAX).min(TIMESTAMP_END - 1)
}

/// Why a frame was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refusal {
    /// Not signed (or MAVLink 1), and not one of [`ACCEPTED_UNSIGNED`].
    Unsigned,
    /// Signed, but not with this vehicle's key (or a corrupted signature).
    BadSignature,
    /// Correctly signed, but its timestamp is not newer than its stream's last, or a new
    /// stream starts more than [`NEW_STREAM_SLACK`] in the past.
    Replay,
    /// Correctly signed, a new stream, but [`MAX_STREAMS`] are remembered already.
    TooManyStreams,
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Unsigned => "unsigned",
            Self::BadSignature => "bad signature",
            Self::Replay => "replay",
            Self::TooManyStreams => "too many streams",
        })
    }
}

/// Frames refused so far, by reason.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Refused {
    pub unsigned: u64,
    pub bad_signature: u64,
    pub replay: u64,
    pub too_many_streams: u64,
}

impl std::fmt::Display for Refused {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "unsigned {}, bad signature {}, replay {}, too many streams {}",
            self.unsigned, self.bad_signature, self.replay, self.too_many_streams
        )
    }
}

impl Refused {
    fn count(&mut self, why: Refusal) {
        let n = match why {
            Refusal::Unsigned => &mut self.unsigned,
            Refusal::BadSignature => &mut self.bad_signature,
            Refusal::Replay => &mut self.replay,
            Refusal::TooManyStreams => &mut self.too_many_streams,
        };
        *n += 1;
    }
}

/// One sender's signed stream: its last accepted timestamp.
#[derive(Clone, Copy, Debug)]
struct Stream {
    link_id: u8,
    system_id: u32,
    component_id: u8,
    timestamp: u64,
}

/// The signing state of all links together (one key, one stream table, so that a frame
/// accepted on one link cannot be replayed on another).
#[derive(Debug, Default)]
pub struct Signing {
    key: Option<SecretKey>,
    /// This vehicle's timestamp: the largest one sent or accepted, never behind the clock.
    timestamp: u64,
    streams: Vec<Stream>,
    pub refused: Refused,
}

/// Where the signature block of a signed frame starts, and the signature value.
const fn value_at(frame_len: usize) -> usize {
    frame_len - v2::SIGNATURE_VALUE_SIZE
}

/// The signature of a signed frame (its last six bytes are not read): SHA-256 over the key and
/// everything from the start byte to the end of the timestamp, first 48 bits.
fn signature(key: &SecretKey, frame: &[u8]) -> Option<[u8; v2::SIGNATURE_VALUE_SIZE]> {
    if frame.len() > consts::MAX_FRAME_SIZE {
        return None;
    }
    let mut raw = MAVLinkV2MessageRaw::new();
    raw.as_mut_slice()[..frame.len()].copy_from_slice(frame);
    let mut value = [0u8; v2::SIGNATURE_VALUE_SIZE];
    raw.calculate_signature(key.bytes(), &mut value);
    Some(value)
}

/// The message id of a MAVLink 2 frame.
fn message_id_v2(frame: &[u8]) -> u32 {
    let at = if frame[v2::INCOMPAT_FLAGS_OFFSET] & v2::IFLAG_SYSID32 != 0 { 10 } else { 7 };
    u32::from_le_bytes([frame[at], frame[at + 1], frame[at + 2], 0])
}

impl Signing {
    /// Signing with `key` (off for `None`), this vehicle's timestamp starting at `timestamp`.
    pub fn new(key: Option<SecretKey>, timestamp: u64) -> Self {
        Self { key, timestamp: timestamp.min(TIMESTAMP_END - 1), ..Self::default() }
    }

    pub fn is_on(&self) -> bool {
        self.key.is_some()
    }

    /// A new key (or none: off) and initial timestamp, from SETUP_SIGNING or the key file.
    /// This vehicle's timestamp never goes back; the streams stay remembered.
    pub fn set_key(&mut self, key: Option<SecretKey>, timestamp: u64) {
        self.key = key;
        self.timestamp = self.timestamp.max(timestamp.min(TIMESTAMP_END - 1));
    }

    /// Whether `raw` may go on to the core, at signing time `now` (the wall clock,
    /// [`timestamp_of_unix`]). A refusal is counted.
    pub fn check(&mut self, raw: &RawFrame<'_>, now: u64) -> Result<(), Refusal> {
        let result = self.verdict(raw, now);
        if let Err(why) = result {
            self.refused.count(why);
        }
        result
    }

    fn verdict(&mut self, raw: &RawFrame<'_>, now: u64) -> Result<(), Refusal> {
        let Some(key) = &self.key else { return Ok(()) };
        if ACCEPTED_UNSIGNED.contains(&raw.message_id) {
            return Ok(());
        }
        let frame = raw.frame;
        let signed = raw.version == MavlinkVersion::V2
            && frame.get(v2::INCOMPAT_FLAGS_OFFSET).is_some_and(|f| f & v2::IFLAG_SIGNED != 0)
            && frame.len() > v2::SIGNATURE_SIZE;
        if !signed {
            return Err(Refusal::Unsigned);
        }
        let block = &frame[frame.len() - v2::SIGNATURE_SIZE..];
        if signature(key, frame).is_none_or(|s| s[..] != frame[value_at(frame.len())..]) {
            return Err(Refusal::BadSignature);
        }
        let link_id = block[0];
        let mut ts = [0u8; 8];
        ts[..v2::SIGNATURE_TIMESTAMP_SIZE].copy_from_slice(&block[1..=v2::SIGNATURE_TIMESTAMP_SIZE]);
        let timestamp = u64::from_le_bytes(ts);
        self.timestamp = self.timestamp.max(now);
        let (system_id, component_id) = (raw.header.system_id, raw.header.component_id);
        let full = self.streams.len() >= MAX_STREAMS;
        let known = self
            .streams
            .iter_mut()
            .find(|s| (s.link_id, s.system_id, s.component_id) == (link_id, system_id, component_id));
        match known {
            Some(s) if timestamp <= s.timestamp => return Err(Refusal::Replay),
            Some(s) => s.timestamp = timestamp,
            None if timestamp.saturating_add(NEW_STREAM_SLACK) < self.timestamp => return Err(Refusal::Replay),
            None if full => return Err(Refusal::TooManyStreams),
            None => self.streams.push(Stream { link_id, system_id, component_id, timestamp }),
        }
        self.timestamp = self.timestamp.max(timestamp);
        Ok(())
    }

    /// Signs `frame`, one unsigned MAVLink 2 frame, in place at signing time `now` (nothing
    /// while signing is off): sets the signed flag, recomputes the checksum, appends link id,
    /// timestamp and signature.
    pub fn sign(&mut self, frame: &mut Vec<u8>, now: u64) {
        let Some(key) = &self.key else { return };
        let unsigned_v2 = frame.first() == Some(&MAV_STX_V2)
            && frame.len() > v2::MIN_HEADER_SIZE + consts::STX_SIZE
            && frame[v2::INCOMPAT_FLAGS_OFFSET] & v2::IFLAG_SIGNED == 0;
        if !unsigned_v2 {
            return;
        }
        frame[v2::INCOMPAT_FLAGS_OFFSET] |= v2::IFLAG_SIGNED;
        let crc_at = frame.len() - consts::CHECKSUM_SIZE;
        let crc = checksum(&frame[consts::STX_SIZE..crc_at], MavMessage::extra_crc(message_id_v2(frame)));
        frame[crc_at..].copy_from_slice(&crc.to_le_bytes());
        let timestamp = self.timestamp.max(now).min(TIMESTAMP_END - 1);
        self.timestamp = timestamp + 1;
        frame.push(LINK_ID);
        frame.extend_from_slice(&timestamp.to_le_bytes()[..v2::SIGNATURE_TIMESTAMP_SIZE]);
        frame.extend_from_slice(&[0; v2::SIGNATURE_VALUE_SIZE]);
        if let Some(value) = signature(key, frame) {
            let at = value_at(frame.len());
            frame[at..].copy_from_slice(&value);
        }
    }
}

/// The text of a key file: the key in hexadecimal and the timestamp it was set with.
pub fn key_file_text(key: &SecretKey, timestamp: u64) -> String {
    format!(
        "# MAVLink 2 signing key (SETUP_SIGNING). Whoever can read this file can command the vehicle.\n\
         key {}\ntimestamp {timestamp}\n",
        key.to_hex()
    )
}

/// The key and timestamp of a key file's text (`key <64 hex digits>`, optional
/// `timestamp <10 µs units since 2015>`, `#` comments); `None` for an all-zero key.
pub fn parse_key_file(text: &str) -> Result<Option<(SecretKey, u64)>, String> {
    let (mut key, mut timestamp) = (None, 0);
    for (n, line) in text.lines().enumerate().map(|(i, l)| (i + 1, l.trim())) {
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let (name, value) = line.split_once(char::is_whitespace).unwrap_or((line, ""));
        match name {
            "key" => key = Some(SecretKey::from_hex(value).map_err(|e| format!("line {n}: {e}"))?),
            "timestamp" => {
                timestamp = value
                    .trim()
                    .parse::<u64>()
                    .ok()
                    .filter(|&t| t < TIMESTAMP_END)
                    .ok_or_else(|| format!("line {n}: a timestamp is a whole number below 2^48"))?;
            }
            other => return Err(format!("line {n}: unknown entry `{other}` (key, timestamp)")),
        }
    }
    let key = key.ok_or("no `key` line")?;
    Ok(key.map(|k| (k, timestamp)))
}

/// SETUP_SIGNING for this vehicle (it passed the signature check already): the shell stores
/// the key ([`Effect::SetupSigning`]) and reports back ([`key_stored`]).
pub fn setup(sender: Sender, s: &SETUP_SIGNING_DATA, out: &mut Outbox) {
    if s.initial_timestamp >= TIMESTAMP_END {
        return refuse(out, "SETUP_SIGNING: initial timestamp beyond 48 bits");
    }
    out.effects.push(Effect::SetupSigning {
        key: SecretKey::new(s.secret_key),
        timestamp: s.initial_timestamp,
        route: sender.route,
    });
}

/// The shell's result of an [`Effect::SetupSigning`]: `Ok(on)` once the key file is written
/// (or removed) and the links use the new key, else why not (the old key stays).
pub fn key_stored(result: Result<bool, String>, route: Route) -> Outbox {
    let mut out = Outbox::default();
    match result {
        Ok(true) => out.status(MavSeverity::MAV_SEVERITY_INFO, "MAVLink 2 signing on"),
        Ok(false) => out.status(MavSeverity::MAV_SEVERITY_INFO, "MAVLink 2 signing off"),
        Err(e) => {
            let text = format!("SETUP_SIGNING: key not stored: {e}");
            out.reply(route, super::outbox::status_text(MavSeverity::MAV_SEVERITY_WARNING, &text));
            out.log.push(text);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::ground::outbox::LinkId;
    use hil::codec::for_each_raw_frame;
    use hil::datagram::encode;
    use mavlink::dialects::common::{MavCmd, COMMAND_LONG_DATA};
    use mavlink::{MavHeader, SigningConfig, SigningData};

    const NOW: u64 = 3_000_000_000_000; // 2024, in 10 µs units since 2015

    fn key(b: u8) -> SecretKey {
        SecretKey::new([b; KEY_LEN]).unwrap()
    }

    fn command() -> MavMessage {
        MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            param1: 1.0,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        })
    }

    fn header(system_id: u32) -> MavHeader {
        MavHeader { system_id, component_id: 190, sequence: 3 }
    }

    /// A frame of `msg` signed by the `mavlink` crate's own signer with `key` and `link_id`.
    fn crate_signed(key: &SecretKey, link_id: u8, msg: &MavMessage) -> Vec<u8> {
        let data = SigningData::from_config(SigningConfig::new(*key.bytes(), link_id, true, false));
        let mut out = Vec::new();
        mavlink::write_v2_msg_signed(&mut out, header(255), msg, Some(&data)).unwrap();
        out
    }

    /// A frame signed by our signer, as a ground station with `key` would send it.
    fn signed_at(key: &SecretKey, timestamp: u64, msg: &MavMessage) -> Vec<u8> {
        let mut frame = encode(header(255), msg);
        Signing::new(Some(key.clone()), timestamp).sign(&mut frame, 0);
        frame
    }

    fn check(s: &mut Signing, bytes: &[u8], now: u64) -> Result<(), Refusal> {
        let mut result = None;
        for_each_raw_frame(bytes, |raw| result = Some(s.check(&raw, now)));
        result.expect("a CRC-valid frame")
    }

    #[test]
    fn frames_signed_by_the_crate_pass_and_ours_verify_with_the_crate() {
        let k = key(7);
        let mut s = Signing::new(Some(k.clone()), 0);
        assert_eq!(check(&mut s, &crate_signed(&k, 2, &command()), NOW), Ok(()));
        // The other way round: the crate's verifier accepts what we sign.
        let data = SigningData::from_config(SigningConfig::new(*k.bytes(), 0, false, false));
        let mut frame = encode(header(1), &command());
        // The crate's verifier reads the wall clock: sign at it.
        let now = timestamp_of_unix(std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap());
        s.sign(&mut frame, now);
        let mut reader = mavlink::MavlinkReader::new(&frame[..]);
        let raw = reader.read_any_raw_message_signed::<MavMessage>(Some(&data));
        assert!(raw.is_ok(), "{:?}", raw.err());
        // ...and only with the right key.
        let wrong = SigningData::from_config(SigningConfig::new([9; KEY_LEN], 0, false, false));
        let mut reader = mavlink::MavlinkReader::new(&frame[..]);
        assert!(reader.read_any_raw_message_signed::<MavMessage>(Some(&wrong)).is_err());
    }

    #[test]
    fn while_off_everything_passes_and_nothing_is_signed() {
        let mut s = Signing::default();
        assert!(!s.is_on());
        assert_eq!(check(&mut s, &encode(header(255), &command()), NOW), Ok(()));
        assert_eq!(check(&mut s, &signed_at(&key(3), NOW, &command()), NOW), Ok(()));
        let mut frame = encode(header(1), &command());
        let before = frame.clone();
        s.sign(&mut frame, NOW);
        assert_eq!(frame, before);
    }

    #[test]
    fn while_on_unsigned_wrong_key_and_corrupted_frames_are_refused_and_counted() {
        let k = key(1);
        let mut s = Signing::new(Some(k.clone()), NOW);
        assert_eq!(check(&mut s, &encode(header(255), &command()), NOW), Err(Refusal::Unsigned));
        let mut v1 = Vec::new();
        mavlink::write_v1_msg(&mut v1, header(255), &MavMessage::PING(Default::default())).unwrap();
        assert_eq!(check(&mut s, &v1, NOW), Err(Refusal::Unsigned));
        assert_eq!(check(&mut s, &signed_at(&key(2), NOW, &command()), NOW), Err(Refusal::BadSignature));
        let mut corrupted = signed_at(&k, NOW, &command());
        let last = corrupted.len() - 1;
        corrupted[last] ^= 0x01;
        assert_eq!(check(&mut s, &corrupted, NOW), Err(Refusal::BadSignature));
        // A changed payload with a recomputed CRC no longer matches its signature either.
        let mut tampered = signed_at(&k, NOW + 1, &command());
        let payload_at = consts::STX_SIZE + v2::MIN_HEADER_SIZE;
        tampered[payload_at] ^= 0x40;
        let crc_at = tampered.len() - v2::SIGNATURE_SIZE - consts::CHECKSUM_SIZE;
        let crc = checksum(&tampered[1..crc_at], COMMAND_LONG_DATA::EXTRA_CRC);
        tampered[crc_at..crc_at + 2].copy_from_slice(&crc.to_le_bytes());
        assert_eq!(check(&mut s, &tampered, NOW), Err(Refusal::BadSignature));
        assert_eq!(s.refused, Refused { unsigned: 2, bad_signature: 3, replay: 0, too_many_streams: 0 });
        assert_eq!(check(&mut s, &signed_at(&k, NOW, &command()), NOW), Ok(()));
    }

    #[test]
    fn heartbeats_and_radio_status_pass_unsigned_but_setup_signing_does_not() {
        let mut s = Signing::new(Some(key(1)), NOW);
        let hb = MavMessage::HEARTBEAT(Default::default());
        assert_eq!(check(&mut s, &encode(header(255), &hb), NOW), Ok(()));
        assert_eq!(check(&mut s, &signed_at(&key(2), NOW, &hb), NOW), Ok(()));
        let radio = MavMessage::RADIO_STATUS(Default::default());
        assert_eq!(check(&mut s, &encode(header(51), &radio), NOW), Ok(()));
        let blank = MavMessage::SETUP_SIGNING(SETUP_SIGNING_DATA { target_system: 1, ..Default::default() });
        assert_eq!(check(&mut s, &encode(header(255), &blank), NOW), Err(Refusal::Unsigned));
        assert_eq!(check(&mut s, &signed_at(&key(1), NOW, &blank), NOW), Ok(()));
    }

    #[test]
    fn a_replayed_frame_is_refused_by_its_timestamp_on_any_link() {
        let k = key(5);
        let mut s = Signing::new(Some(k.clone()), NOW);
        let first = signed_at(&k, NOW + 10, &command());
        assert_eq!(check(&mut s, &first, NOW), Ok(()));
        assert_eq!(check(&mut s, &first, NOW), Err(Refusal::Replay));
        // An older timestamp of the same stream, correctly signed, is a replay too.
        assert_eq!(check(&mut s, &signed_at(&k, NOW + 9, &command()), NOW), Err(Refusal::Replay));
        assert_eq!(check(&mut s, &signed_at(&k, NOW + 11, &command()), NOW), Ok(()));
        // A new stream (another sender) may start up to a minute in the past, not more.
        let other = |t: u64| {
            let mut f = encode(header(254), &command());
            Signing::new(Some(k.clone()), t).sign(&mut f, 0);
            f
        };
        assert_eq!(check(&mut s, &other(NOW - NEW_STREAM_SLACK - 100), NOW), Err(Refusal::Replay));
        assert_eq!(check(&mut s, &other(NOW - NEW_STREAM_SLACK + 100), NOW), Ok(()));
        assert_eq!(s.refused.replay, 3);
    }

    #[test]
    fn the_stream_table_is_bounded() {
        let k = key(5);
        let mut s = Signing::new(Some(k.clone()), NOW);
        for sys in 0..MAX_STREAMS as u32 {
            let mut f = encode(header(100 + sys), &command());
            Signing::new(Some(k.clone()), NOW).sign(&mut f, 0);
            assert_eq!(check(&mut s, &f, NOW), Ok(()));
        }
        let mut f = encode(header(99), &command());
        Signing::new(Some(k.clone()), NOW).sign(&mut f, 0);
        assert_eq!(check(&mut s, &f, NOW), Err(Refusal::TooManyStreams));
        // Known streams go on.
        let mut f = encode(header(100), &command());
        Signing::new(Some(k), NOW + 1).sign(&mut f, 0);
        assert_eq!(check(&mut s, &f, NOW), Ok(()));
    }

    #[test]
    fn outgoing_timestamps_grow_and_never_fall_behind_the_clock_or_an_accepted_frame() {
        let k = key(8);
        let mut s = Signing::new(Some(k.clone()), 100);
        let stamp = |f: &[u8]| {
            let mut t = [0u8; 8];
            let at = f.len() - v2::SIGNATURE_SIZE + 1;
            t[..6].copy_from_slice(&f[at..at + 6]);
            u64::from_le_bytes(t)
        };
        let mut a = encode(header(1), &command());
        s.sign(&mut a, NOW);
        let mut b = encode(header(1), &command());
        s.sign(&mut b, NOW);
        assert_eq!((stamp(&a), stamp(&b)), (NOW, NOW + 1));
        assert_eq!(check(&mut s, &signed_at(&k, NOW + 500, &command()), NOW), Ok(()));
        let mut c = encode(header(1), &command());
        s.sign(&mut c, NOW);
        assert_eq!(stamp(&c), NOW + 500);
        // The signed frame is a CRC-valid frame that decodes to the same message.
        let mut n = 0;
        for_each_raw_frame(&c, |raw| {
            assert_eq!(raw.frame.len(), c.len());
            assert!(matches!(
                hil::datagram::decode(&raw),
                hil::datagram::Decoded::Message(_, MavMessage::COMMAND_LONG(_))
            ));
            n += 1;
        });
        assert_eq!(n, 1);
    }

    #[test]
    fn a_new_key_replaces_the_old_one_and_a_zero_key_turns_signing_off() {
        let mut s = Signing::new(Some(key(1)), NOW);
        s.set_key(Some(key(2)), 5);
        assert_eq!(check(&mut s, &signed_at(&key(1), NOW, &command()), NOW), Err(Refusal::BadSignature));
        assert_eq!(check(&mut s, &signed_at(&key(2), NOW, &command()), NOW), Ok(()));
        assert!(SecretKey::new([0; KEY_LEN]).is_none());
        s.set_key(SecretKey::new([0; KEY_LEN]), 0);
        assert!(!s.is_on());
        assert_eq!(check(&mut s, &encode(header(255), &command()), NOW), Ok(()));
    }

    #[test]
    fn setup_signing_asks_the_shell_to_store_the_key_and_refuses_a_timestamp_past_48_bits() {
        let sender = Sender {
            route: Route { link: LinkId::Udp(1), peer: "127.0.0.1:40000".parse().unwrap() },
            header: header(255),
        };
        let mut out = Outbox::default();
        let s = SETUP_SIGNING_DATA {
            secret_key: [4; KEY_LEN],
            initial_timestamp: 77,
            target_system: 1,
            target_component: 1,
        };
        setup(sender, &s, &mut out);
        match &out.effects[..] {
            [Effect::SetupSigning { key: Some(k), timestamp: 77, route }] => {
                assert_eq!((k, *route), (&key(4), sender.route));
            }
            other => panic!("{other:?}"),
        }
        assert!(!format!("{:?}", out.effects).contains("4, 4"), "the key is not in Debug output");
        let mut out = Outbox::default();
        setup(sender, &SETUP_SIGNING_DATA { secret_key: [0; KEY_LEN], ..s }, &mut out);
        assert!(matches!(&out.effects[..], [Effect::SetupSigning { key: None, .. }]));
        let mut out = Outbox::default();
        setup(sender, &SETUP_SIGNING_DATA { initial_timestamp: TIMESTAMP_END, ..s }, &mut out);
        assert!(out.effects.is_empty());
        assert_eq!(out.refusals.len(), 1, "a STATUSTEXT says why (to the sender, from the core)");
        let failed = key_stored(Err("disk full".into()), sender.route);
        assert!(
            matches!(failed.messages().next(), Some((super::super::Dest::Reply(r), MavMessage::STATUSTEXT(_))) if r == sender.route)
        );
    }

    #[test]
    fn key_files_round_trip_and_bad_ones_are_errors() {
        let k = key(0xAB);
        assert_eq!(parse_key_file(&key_file_text(&k, 1234)), Ok(Some((k.clone(), 1234))));
        assert_eq!(parse_key_file(&format!("key {}\n", "00".repeat(32))), Ok(None));
        assert_eq!(parse_key_file(&format!("# c\n\nkey {}\n", k.to_hex())), Ok(Some((k, 0))));
        for bad in [
            "",
            "key 12",
            &format!("key {}\ntimestamp -1", "ab".repeat(32)),
            &format!("key {}", "zz".repeat(32)),
            "color blue",
        ] {
            assert!(parse_key_file(bad).is_err(), "{bad:?}");
        }
        assert!(parse_key_file(&format!("key {}\ntimestamp {TIMESTAMP_END}", "ab".repeat(32))).is_err());
    }

    #[test]
    fn the_timestamp_counts_ten_microseconds_since_2015() {
        let at = |s: u64, us: u64| timestamp_of_unix(std::time::Duration::from_micros(s * 1_000_000 + us));
        assert_eq!(at(EPOCH_UNIX_S, 0), 0);
        assert_eq!(at(EPOCH_UNIX_S + 1, 25), 100_002);
        assert_eq!(at(0, 0), 0);
    }
}
