//! The ULog wire format (PX4's "ULog File Format"), message by message: pure byte encoding
//! into a `Vec<u8>`, no I/O.
//!
//! A file is a 16-byte header (magic, version, timestamp), the flag bits `B`, the definitions
//! (`F` formats, `I` info, `P` parameters) and the data section (`A` subscriptions, `D` data,
//! `L` logged strings, `P` parameter changes, `S` sync, `O` dropouts). Every message after the
//! header starts with `uint16 msg_size` (the payload, without these 3 bytes) and
//! `uint8 msg_type`. All numbers are little-endian.
//!
//! A `D` message's payload is `uint16 msg_id` and the topic's fields packed in the order of
//! its format; [`Record`] inserts the `_padding` bytes the format declares (each field
//! aligned to its own size relative to the start of the fields, as a C struct would be),
//! so that the format and the bytes come from one rule ([`super::topics::Layout`]).

/// `ULog` then 0x01 0x12 0x35.
pub const MAGIC: [u8; 7] = [0x55, 0x4c, 0x6f, 0x67, 0x01, 0x12, 0x35];
/// The file format version written (1: flag bits required).
pub const VERSION: u8 = 1;
/// The magic of a sync message.
pub const SYNC_MAGIC: [u8; 8] = [0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12];
/// Bytes of a message header (msg_size, msg_type).
pub const MSG_HEADER: usize = 3;
/// The largest payload a message can carry (msg_size is 16 bits).
pub const MAX_PAYLOAD: usize = u16::MAX as usize;

/// The message types written.
pub mod kind {
    /// Flag bits.
    pub const FLAG_BITS: u8 = b'B';
    /// Format definition.
    pub const FORMAT: u8 = b'F';
    /// Information (key/value).
    pub const INFO: u8 = b'I';
    /// Parameter (in the definitions: initial value; in the data section: a change).
    pub const PARAMETER: u8 = b'P';
    /// Subscription of a topic: binds a msg_id to a format.
    pub const ADD_LOGGED: u8 = b'A';
    /// One sample of a subscribed topic.
    pub const DATA: u8 = b'D';
    /// A logged string.
    pub const LOGGING: u8 = b'L';
    /// Synchronisation magic.
    pub const SYNC: u8 = b'S';
    /// Data lost here, for `duration` ms.
    pub const DROPOUT: u8 = b'O';
}

/// Writes a message header with a payload size patched by [`end`]; returns where the
/// payload starts.
fn begin(out: &mut Vec<u8>, msg_type: u8) -> usize {
    out.extend_from_slice(&[0, 0, msg_type]);
    out.len()
}

/// Patches the payload size of the message begun at `payload` (a payload over
/// [`MAX_PAYLOAD`] is cut there: only the variable-length strings can be that long).
fn end(out: &mut Vec<u8>, payload: usize) {
    let len = (out.len() - payload).min(MAX_PAYLOAD);
    out.truncate(payload + len);
    out[payload - MSG_HEADER..payload - 1].copy_from_slice(&(len as u16).to_le_bytes());
}

/// The file header: magic, version and the timestamp (µs) of the log's start, then the flag
/// bits message (no compatibility or incompatibility flags, no appended data).
pub fn file_header(out: &mut Vec<u8>, timestamp: u64) {
    out.extend_from_slice(&MAGIC);
    out.push(VERSION);
    out.extend_from_slice(&timestamp.to_le_bytes());
    let p = begin(out, kind::FLAG_BITS);
    // compat_flags[8], incompat_flags[8], appended_offsets[3] (uint64).
    out.extend_from_slice(&[0u8; 8 + 8 + 3 * 8]);
    end(out, p);
}

/// A format definition: `name:type field;type field;...` (the fields as
/// [`super::topics::Layout::format`] gives them).
pub fn format(out: &mut Vec<u8>, name: &str, fields: &str) {
    let p = begin(out, kind::FORMAT);
    out.extend_from_slice(name.as_bytes());
    out.push(b':');
    out.extend_from_slice(fields.as_bytes());
    end(out, p);
}

/// A key/value message (`I` info, `P` parameter): `uint8 key_len`, `key` = "type name", value.
fn key_value(out: &mut Vec<u8>, msg_type: u8, key: &str, value: &[u8]) {
    let p = begin(out, msg_type);
    let key = &key.as_bytes()[..key.len().min(u8::MAX as usize)];
    out.push(key.len() as u8);
    out.extend_from_slice(key);
    out.extend_from_slice(value);
    end(out, p);
}

/// An info message with a string value: key `char[len] name`.
pub fn info_str(out: &mut Vec<u8>, name: &str, value: &str) {
    // The value must fit the message with its key (cut on a character boundary).
    let mut n = value.len().min(MAX_PAYLOAD - 300);
    while !value.is_char_boundary(n) {
        n -= 1;
    }
    key_value(out, kind::INFO, &format!("char[{n}] {name}"), &value.as_bytes()[..n]);
}

/// A parameter of type int32: key `int32_t NAME`.
pub fn parameter_i32(out: &mut Vec<u8>, name: &str, value: i32) {
    key_value(out, kind::PARAMETER, &format!("int32_t {name}"), &value.to_le_bytes());
}

/// A parameter of type float: key `float NAME`.
pub fn parameter_f32(out: &mut Vec<u8>, name: &str, value: f32) {
    key_value(out, kind::PARAMETER, &format!("float {name}"), &value.to_le_bytes());
}

/// Subscribes `msg_id` (instance `multi_id`) to the format `name`.
pub fn add_logged(out: &mut Vec<u8>, multi_id: u8, msg_id: u16, name: &str) {
    let p = begin(out, kind::ADD_LOGGED);
    out.push(multi_id);
    out.extend_from_slice(&msg_id.to_le_bytes());
    out.extend_from_slice(name.as_bytes());
    end(out, p);
}

/// A logged string; `level` is the ASCII digit of its syslog level ('0' emergency ..
/// '7' debug; MAVLink's severities have the same numbers).
pub fn logged_string(out: &mut Vec<u8>, level: u8, timestamp: u64, text: &str) {
    let p = begin(out, kind::LOGGING);
    out.push(level);
    out.extend_from_slice(&timestamp.to_le_bytes());
    out.extend_from_slice(text.as_bytes());
    end(out, p);
}

/// The log level of a MAVLink severity (0 emergency .. 7 debug).
pub fn level_of_severity(severity: u8) -> u8 {
    b'0' + severity.min(7)
}

/// A sync message (lets a reader find the next message after corrupt data).
pub fn sync(out: &mut Vec<u8>) {
    let p = begin(out, kind::SYNC);
    out.extend_from_slice(&SYNC_MAGIC);
    end(out, p);
}

/// Bytes of a dropout message.
pub const DROPOUT_LEN: usize = MSG_HEADER + 2;

/// A dropout: data was lost here for `duration_ms`.
pub fn dropout(out: &mut Vec<u8>, duration_ms: u16) {
    let p = begin(out, kind::DROPOUT);
    out.extend_from_slice(&duration_ms.to_le_bytes());
    end(out, p);
}

/// Sets the duration of the dropout message that starts at `at`.
pub fn patch_dropout(out: &mut [u8], at: usize, duration_ms: u16) {
    out[at + MSG_HEADER..at + DROPOUT_LEN].copy_from_slice(&duration_ms.to_le_bytes());
}

/// The largest data message, header included (every topic's layout must fit).
pub const MAX_DATA_MESSAGE: usize = 256;
/// Bytes before a data message's fields: msg_size, msg_type, msg_id.
const DATA_HEADER: usize = MSG_HEADER + 2;

/// A data message under construction, on the stack: `uint16 msg_id` and the fields, appended
/// in the order of the topic's format, then copied to the buffer at once. Each scalar is
/// aligned to its size (at most 8) from the start of the fields, with zero bytes: the
/// `_padding` fields of the format.
pub struct Record {
    bytes: [u8; MAX_DATA_MESSAGE],
    len: usize,
}

impl Record {
    #[inline]
    fn put<const N: usize>(&mut self, v: [u8; N]) {
        self.bytes[self.len..self.len + N].copy_from_slice(&v);
        self.len += N;
    }

    #[inline]
    fn align(&mut self, size: usize) {
        // The bytes are zero already: skipping them is the padding.
        let misalign = (self.len - DATA_HEADER) % size;
        if misalign != 0 {
            self.len += size - misalign;
        }
    }

    /// A `uint64_t` (every topic starts with its `timestamp`).
    #[inline]
    pub fn u64(&mut self, v: u64) -> &mut Self {
        self.align(8);
        self.put(v.to_le_bytes());
        self
    }

    /// A `double`.
    #[inline]
    pub fn f64(&mut self, v: f64) -> &mut Self {
        self.align(8);
        self.put(v.to_le_bytes());
        self
    }

    /// A `float` (from an f64: rounded to nearest).
    #[inline]
    pub fn f32(&mut self, v: f64) -> &mut Self {
        self.align(4);
        self.put((v as f32).to_le_bytes());
        self
    }

    /// A `float[N]`.
    #[inline]
    pub fn f32s<const N: usize>(&mut self, v: [f64; N]) -> &mut Self {
        self.align(4);
        for x in v {
            self.put((x as f32).to_le_bytes());
        }
        self
    }

    /// A `uint16_t`.
    #[inline]
    pub fn u16(&mut self, v: u16) -> &mut Self {
        self.align(2);
        self.put(v.to_le_bytes());
        self
    }

    /// A `uint8_t[N]`: `v`, zero-filled to `n` bytes (cut at `n`).
    #[inline]
    pub fn u8s(&mut self, v: &[u8], n: usize) -> &mut Self {
        let v = &v[..v.len().min(n)];
        self.bytes[self.len..self.len + v.len()].copy_from_slice(v);
        // The rest is zero already.
        self.len += n;
        self
    }

    /// A `uint8_t`.
    #[inline]
    pub fn u8(&mut self, v: u8) -> &mut Self {
        self.put([v]);
        self
    }

    /// A `bool` (one byte, 0 or 1).
    #[inline]
    pub fn bool(&mut self, v: bool) -> &mut Self {
        self.put([u8::from(v)]);
        self
    }

    /// Bytes of the fields written so far.
    pub fn len(&self) -> usize {
        self.len - DATA_HEADER
    }

    /// True before the first field.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A data message of `msg_id` whose fields `fill` writes; returns the size of its fields.
/// Panics if they pass [`MAX_DATA_MESSAGE`] (a topic's layout is checked against it).
#[inline]
pub fn data(out: &mut Vec<u8>, msg_id: u16, fill: impl FnOnce(&mut Record)) -> usize {
    let mut r = Record { bytes: [0; MAX_DATA_MESSAGE], len: DATA_HEADER };
    r.bytes[2] = kind::DATA;
    r.bytes[3..5].copy_from_slice(&msg_id.to_le_bytes());
    fill(&mut r);
    let payload = (r.len - MSG_HEADER) as u16;
    r.bytes[..2].copy_from_slice(&payload.to_le_bytes());
    out.extend_from_slice(&r.bytes[..r.len]);
    r.len()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The header of a message: (msg_size, msg_type) and the payload.
    fn split(bytes: &[u8]) -> (u16, u8, &[u8]) {
        (u16::from_le_bytes([bytes[0], bytes[1]]), bytes[2], &bytes[3..])
    }

    #[test]
    fn the_file_header_is_magic_version_timestamp_then_40_bytes_of_flag_bits() {
        let mut out = Vec::new();
        file_header(&mut out, 0x0102_0304_0506_0708);
        assert_eq!(&out[..8], b"ULog\x01\x12\x35\x01");
        assert_eq!(&out[8..16], &[8, 7, 6, 5, 4, 3, 2, 1]);
        let (size, kind, payload) = split(&out[16..]);
        assert_eq!((size, kind, payload.len()), (40, b'B', 40));
        assert!(payload.iter().all(|&b| b == 0));
    }

    #[test]
    fn format_info_and_parameters_are_laid_out_as_the_spec_says() {
        let mut out = Vec::new();
        format(&mut out, "t", "uint64_t timestamp;float x;");
        assert_eq!(out, b"\x1d\x00Ft:uint64_t timestamp;float x;");
        out.clear();
        info_str(&mut out, "sys_name", "autopilot");
        // key_len 18 = "char[9] sys_name", then the value.
        assert_eq!(out, b"\x1a\x00I\x10char[9] sys_nameautopilot");
        out.clear();
        parameter_i32(&mut out, "RATE_CTRL", -2);
        assert_eq!(out, b"\x16\x00P\x11int32_t RATE_CTRL\xfe\xff\xff\xff");
        out.clear();
        parameter_f32(&mut out, "AC_K1_P", 1.5);
        assert_eq!(out, b"\x12\x00P\x0dfloat AC_K1_P\x00\x00\xc0\x3f");
    }

    #[test]
    fn subscription_data_string_sync_and_dropout_messages() {
        let mut out = Vec::new();
        add_logged(&mut out, 0, 0x0203, "vehicle_status");
        assert_eq!(out, b"\x11\x00A\x00\x03\x02vehicle_status");
        out.clear();
        let size = data(&mut out, 7, |r| {
            r.u64(0x11).u8(2).bool(true).f32(1.0).f32s([2.0, -0.5]).f64(0.25);
        });
        // Fields: u64 @0, u8 @8, bool @9, pad 2, f32 @12, f32[2] @16, pad 0, f64 @24 (32).
        assert_eq!(size, 32);
        let (msg_size, kind, p) = split(&out);
        assert_eq!((msg_size, kind), (34, b'D'));
        assert_eq!(&p[..2], &[7, 0]);
        let f = &p[2..];
        assert_eq!(&f[..8], &0x11u64.to_le_bytes());
        assert_eq!(&f[8..12], &[2, 1, 0, 0]);
        assert_eq!(&f[12..16], &1.0f32.to_le_bytes());
        assert_eq!(&f[16..24], &[2.0f32.to_le_bytes(), (-0.5f32).to_le_bytes()].concat()[..]);
        assert_eq!(&f[24..32], &0.25f64.to_le_bytes());
        out.clear();
        logged_string(&mut out, level_of_severity(4), 1000, "Hi");
        assert_eq!(out, b"\x0b\x00L4\xe8\x03\x00\x00\x00\x00\x00\x00Hi");
        out.clear();
        sync(&mut out);
        assert_eq!(out, b"\x08\x00S\x2f\x73\x13\x20\x25\x0c\xbb\x12");
        out.clear();
        dropout(&mut out, 0);
        patch_dropout(&mut out, 0, 300);
        assert_eq!(out, b"\x02\x00O\x2c\x01");
        assert_eq!(out.len(), DROPOUT_LEN);
    }

    #[test]
    fn an_over_long_string_is_cut_to_the_largest_payload() {
        let mut out = Vec::new();
        logged_string(&mut out, b'6', 0, &"x".repeat(70_000));
        assert_eq!(split(&out).0 as usize, MAX_PAYLOAD);
        assert_eq!(out.len(), MAX_PAYLOAD + MSG_HEADER);
    }
}
