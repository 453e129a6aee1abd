//! ULog reader: a whole `.ulg` file into memory, per the PX4 "ULog File Format" spec.
//!
//! [`ULog::read`] / [`ULog::parse`] give the header, the flag bits, the formats, info and
//! multi-info, the initial parameters and the parameter changes (with the time of the change),
//! the logged messages (`L` and tagged `C`), dropouts, and per subscribed topic (name,
//! multi_id) its records. [`ULog::series`] turns one field of a topic into `(timestamp µs,
//! value)` pairs; array elements are named `field[i]`, fields of nested formats
//! `field.sub` (as PX4's own tools name them).
//!
//! Robustness: a file cut short (a crash while logging) is read up to its last whole message
//! and [`ULog::truncated`] tells where it stopped; unknown message types are skipped (the spec
//! requires it); a malformed message is skipped with a note in [`ULog::warnings`]. A file with
//! incompatible flag bits other than "data appended" is refused, as the spec requires. Appended
//! data sections (the flag's offsets) are read after the main data section.

mod layout;
#[cfg(test)]
mod tests;

pub use layout::{FieldDef, FlatField, Format, Layout, Primitive, TypeRef, Value};

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

/// The file magic: "ULog" and three fixed bytes.
pub const MAGIC: [u8; 7] = [b'U', b'L', b'o', b'g', 0x01, 0x12, 0x35];
/// File header: magic, version (u8), start timestamp (u64).
const HEADER_LEN: usize = 16;
/// Message header: size (u16, without this header) and type (u8).
const MSG_HEADER_LEN: usize = 3;
/// `incompat_flags[0]` bit meaning "data appended at `appended_offsets`".
pub const INCOMPAT_DATA_APPENDED: u8 = 0x01;
/// Byte count of the flag-bits message body: compat[8], incompat[8], offsets u64[3].
const FLAG_BITS_LEN: usize = 40;

/// Message types.
mod kind {
    pub const FLAG_BITS: u8 = b'B';
    pub const FORMAT: u8 = b'F';
    pub const INFO: u8 = b'I';
    pub const MULTI_INFO: u8 = b'M';
    pub const PARAMETER: u8 = b'P';
    pub const PARAMETER_DEFAULT: u8 = b'Q';
    pub const ADD_LOGGED: u8 = b'A';
    pub const REMOVE_LOGGED: u8 = b'R';
    pub const DATA: u8 = b'D';
    pub const LOGGING: u8 = b'L';
    pub const LOGGING_TAGGED: u8 = b'C';
    pub const SYNC: u8 = b'S';
    pub const DROPOUT: u8 = b'O';
}

/// What is wrong with a file that cannot be read at all.
#[derive(Debug, thiserror::Error)]
pub enum ErrorKind {
    #[error("{0}")]
    Io(#[from] std::io::Error),
    #[error("the file is empty")]
    Empty,
    #[error("not a ULog file (bad magic {0:02x?})")]
    BadMagic(Vec<u8>),
    #[error("the ULog header is cut short ({0} of {HEADER_LEN} bytes)")]
    ShortHeader(usize),
    #[error("the flag bits message is {0} bytes, {FLAG_BITS_LEN} expected")]
    ShortFlagBits(usize),
    #[error("the log uses incompatible ULog features this reader does not know (incompat_flags {0:02x?})")]
    IncompatibleFlags([u8; 8]),
}

/// A file that cannot be read, with the file's name when it came from one.
#[derive(Debug)]
pub struct ULogError {
    pub path: Option<PathBuf>,
    pub kind: ErrorKind,
}

impl fmt::Display for ULogError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.path {
            Some(p) => write!(f, "{}: {}", p.display(), self.kind),
            None => write!(f, "{}", self.kind),
        }
    }
}

impl std::error::Error for ULogError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.kind.source()
    }
}

impl From<ErrorKind> for ULogError {
    fn from(kind: ErrorKind) -> Self {
        Self { path: None, kind }
    }
}

/// A parameter value set in the data section.
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterChange {
    /// The latest timestamp seen before the change, µs.
    pub timestamp: u64,
    pub name: String,
    pub value: Value,
}

/// A default parameter value (`Q`).
#[derive(Clone, Debug, PartialEq)]
pub struct DefaultParameter {
    /// Bit 0: system-wide default, bit 1: default of this configuration.
    pub default_types: u8,
    pub name: String,
    pub value: Value,
}

/// A logged string (`L`, or `C` with a tag).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LoggedMessage {
    /// µs.
    pub timestamp: u64,
    /// Syslog level 0 (emergency) .. 7 (debug); ULog stores it as the ASCII digit.
    pub level: u8,
    pub tag: Option<u16>,
    pub text: String,
}

/// Data lost by the writer (`O`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Dropout {
    /// The latest timestamp seen before the dropout, µs.
    pub timestamp: u64,
    pub duration_ms: u16,
}

/// The records of one subscription (topic name, multi_id).
#[derive(Clone, Debug, PartialEq)]
pub struct Topic {
    pub name: String,
    pub multi_id: u8,
    pub layout: Layout,
    timestamps: Vec<u64>,
    /// Records back to back, each `layout.size` bytes (missing trailing padding zero-filled).
    data: Vec<u8>,
}

impl Topic {
    fn new(name: String, multi_id: u8, layout: Layout) -> Self {
        Self { name, multi_id, layout, timestamps: Vec::new(), data: Vec::new() }
    }

    /// Number of records.
    pub fn len(&self) -> usize {
        self.timestamps.len()
    }

    /// True if no record was logged.
    pub fn is_empty(&self) -> bool {
        self.timestamps.is_empty()
    }

    /// The timestamps of the records (the `timestamp` field), µs.
    pub fn timestamps(&self) -> &[u64] {
        &self.timestamps
    }

    /// Raw bytes of record `i`.
    pub fn record(&self, i: usize) -> &[u8] {
        let size = self.layout.size;
        &self.data[i * size..(i + 1) * size]
    }

    /// Flattened field names, in record order.
    pub fn field_names(&self) -> impl Iterator<Item = &str> {
        self.layout.fields.iter().map(|f| f.name.as_str())
    }

    /// Field `field` of record `i` as a number.
    pub fn value(&self, i: usize, field: &str) -> Option<f64> {
        let f = self.layout.field(field)?;
        (i < self.len()).then(|| f.kind.to_f64(&self.record(i)[f.offset..]))
    }

    /// `(timestamp µs, value)` of `field` for every record; `None` if the topic has no such field.
    pub fn series(&self, field: &str) -> Option<Vec<(u64, f64)>> {
        let f = self.layout.field(field)?;
        Some((0..self.len()).map(|i| (self.timestamps[i], f.kind.to_f64(&self.record(i)[f.offset..]))).collect())
    }

    fn push(&mut self, body: &[u8], last_timestamp: u64) {
        let size = self.layout.size;
        let start = self.data.len();
        self.data.extend_from_slice(&body[..body.len().min(size)]);
        self.data.resize(start + size, 0);
        let timestamp = match self.layout.field("timestamp") {
            Some(f) => f.kind.to_f64(&self.data[start + f.offset..]) as u64,
            None => last_timestamp,
        };
        self.timestamps.push(timestamp);
    }
}

/// A parsed ULog file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ULog {
    pub version: u8,
    /// Logging start, µs.
    pub start_timestamp: u64,
    pub compat_flags: [u8; 8],
    pub incompat_flags: [u8; 8],
    pub appended_offsets: [u64; 3],
    pub formats: BTreeMap<String, Format>,
    pub info: BTreeMap<String, Value>,
    /// Multi-info values by key; continued values (`is_continued`) appended in order.
    pub multi_info: BTreeMap<String, Vec<Value>>,
    /// Parameters as in the header (the definitions section).
    pub parameters: BTreeMap<String, Value>,
    pub default_parameters: Vec<DefaultParameter>,
    /// Parameters set during the flight, in log order.
    pub parameter_changes: Vec<ParameterChange>,
    pub messages: Vec<LoggedMessage>,
    pub dropouts: Vec<Dropout>,
    /// Number of sync messages.
    pub syncs: usize,
    pub topics: Vec<Topic>,
    /// Messages skipped because they were malformed.
    pub warnings: Vec<String>,
    /// Byte offset of the incomplete message the file ends with, if it was cut short.
    pub truncated: Option<usize>,
}

impl ULog {
    /// Reads and parses `path`; errors name the file.
    pub fn read(path: &Path) -> Result<Self, ULogError> {
        let named = |kind| ULogError { path: Some(path.to_path_buf()), kind };
        let bytes = std::fs::read(path).map_err(|e| named(ErrorKind::Io(e)))?;
        Self::parse(&bytes).map_err(|e| named(e.kind))
    }

    /// Parses a whole file's bytes.
    pub fn parse(bytes: &[u8]) -> Result<Self, ULogError> {
        let mut log = Self::default();
        Parser::new(&mut log).run(bytes)?;
        Ok(log)
    }

    /// The topic `name` with `multi_id`.
    pub fn topic(&self, name: &str, multi_id: u8) -> Option<&Topic> {
        self.topics.iter().find(|t| t.name == name && t.multi_id == multi_id)
    }

    /// `(timestamp µs, value)` of `field` of topic `name` (multi_id 0); empty if the log lacks
    /// the topic or the field (see [`Topic::series`] to tell these apart).
    pub fn series(&self, topic: &str, field: &str) -> Vec<(u64, f64)> {
        self.topic(topic, 0).and_then(|t| t.series(field)).unwrap_or_default()
    }

    /// An info value that is a string.
    pub fn info_str(&self, key: &str) -> Option<&str> {
        self.info.get(key).and_then(Value::as_str)
    }

    /// The parameter's value at time `timestamp` (initial value, then the changes up to it).
    pub fn parameter_at(&self, name: &str, timestamp: u64) -> Option<&Value> {
        let changed = self.parameter_changes.iter().rfind(|c| c.name == name && c.timestamp <= timestamp);
        changed.map(|c| &c.value).or_else(|| self.parameters.get(name))
    }
}

/// Reads an `I`/`P`-style key (`u8` length, `type name`) and its value from `body`.
fn key_value(body: &[u8]) -> Result<(String, Value), String> {
    let (&len, rest) = body.split_first().ok_or("empty key/value message")?;
    let len = usize::from(len);
    if rest.len() < len {
        return Err(format!("key of {len} bytes in a message of {}", body.len()));
    }
    let key = String::from_utf8_lossy(&rest[..len]).into_owned();
    let (ty, name) = key.rsplit_once(' ').ok_or_else(|| format!("key '{key}' lacks a type"))?;
    let ty = TypeRef::parse(ty)?;
    let value = decode_value(&ty, &rest[len..])?;
    Ok((name.trim().to_string(), value))
}

fn decode_value(ty: &TypeRef, bytes: &[u8]) -> Result<Value, String> {
    let kind = Primitive::from_name(&ty.name).ok_or_else(|| format!("value of non-primitive type '{}'", ty.name))?;
    if kind == Primitive::Char && ty.array_len.is_some() {
        let text = String::from_utf8_lossy(bytes);
        return Ok(Value::Str(text.trim_end_matches('\0').to_string()));
    }
    let need = kind.size() * ty.count();
    if bytes.len() < need {
        return Err(format!("value of type {} needs {need} bytes, has {}", ty.name, bytes.len()));
    }
    Ok(match ty.array_len {
        None => kind.decode(bytes),
        Some(n) => Value::Array((0..n).map(|i| kind.decode(&bytes[i * kind.size()..])).collect()),
    })
}

fn u16_at(b: &[u8], at: usize) -> Option<u16> {
    b.get(at..at + 2).map(|s| u16::from_le_bytes([s[0], s[1]]))
}

fn u64_at(b: &[u8], at: usize) -> Option<u64> {
    b.get(at..at + 8).map(|s| {
        let mut a = [0u8; 8];
        a.copy_from_slice(s);
        u64::from_le_bytes(a)
    })
}

/// Parsing state over one file.
struct Parser<'a> {
    log: &'a mut ULog,
    /// Subscriptions by msg_id: index into `log.topics`.
    subscriptions: BTreeMap<u16, usize>,
    /// Set by the first message that only the data section has.
    in_data: bool,
    last_timestamp: u64,
}

impl<'a> Parser<'a> {
    fn new(log: &'a mut ULog) -> Self {
        Self { log, subscriptions: BTreeMap::new(), in_data: false, last_timestamp: 0 }
    }

    fn run(mut self, bytes: &[u8]) -> Result<(), ULogError> {
        if bytes.is_empty() {
            return Err(ErrorKind::Empty.into());
        }
        let magic_len = bytes.len().min(MAGIC.len());
        if bytes[..magic_len] != MAGIC[..magic_len] {
            return Err(ErrorKind::BadMagic(bytes[..magic_len].to_vec()).into());
        }
        if bytes.len() < HEADER_LEN {
            return Err(ErrorKind::ShortHeader(bytes.len()).into());
        }
        self.log.version = bytes[MAGIC.len()];
        self.log.start_timestamp = u64_at(bytes, MAGIC.len() + 1).unwrap_or(0);
        self.last_timestamp = self.log.start_timestamp;
        let mut pos = HEADER_LEN;
        if bytes.get(pos + 2) == Some(&kind::FLAG_BITS) {
            let size = usize::from(u16_at(bytes, pos).unwrap_or(0));
            let body = bytes.get(pos + MSG_HEADER_LEN..pos + MSG_HEADER_LEN + size).unwrap_or(&[]);
            self.flag_bits(body)?;
            pos += MSG_HEADER_LEN + size;
        }
        // Sections: the main one up to the first appended offset, then one per offset.
        let mut bounds: Vec<usize> = self
            .log
            .appended_offsets
            .iter()
            .filter(|&&o| o != 0)
            .map(|&o| usize::try_from(o).unwrap_or(usize::MAX).min(bytes.len()))
            .collect();
        bounds.push(bytes.len());
        for (i, &end) in bounds.iter().enumerate() {
            let start = if i == 0 { pos } else { bounds[i - 1] };
            if let Some(cut) = self.section(bytes, start.min(end), end) {
                if i + 1 == bounds.len() {
                    self.log.truncated = Some(cut);
                } else {
                    self.log.warnings.push(format!("data section ends with an incomplete message at byte {cut}"));
                }
            }
        }
        Ok(())
    }

    /// Checks the flag bits: incompatible flags other than "data appended" are refused.
    fn flag_bits(&mut self, body: &[u8]) -> Result<(), ULogError> {
        if body.len() < FLAG_BITS_LEN {
            return Err(ErrorKind::ShortFlagBits(body.len()).into());
        }
        self.log.compat_flags.copy_from_slice(&body[0..8]);
        self.log.incompat_flags.copy_from_slice(&body[8..16]);
        for (i, offset) in self.log.appended_offsets.iter_mut().enumerate() {
            *offset = u64_at(body, 16 + 8 * i).unwrap_or(0);
        }
        let mut unknown = self.log.incompat_flags;
        unknown[0] &= !INCOMPAT_DATA_APPENDED;
        if unknown.iter().any(|&b| b != 0) {
            return Err(ErrorKind::IncompatibleFlags(self.log.incompat_flags).into());
        }
        Ok(())
    }

    /// Reads the messages in `bytes[start..end]`; returns the offset of an incomplete last one.
    fn section(&mut self, bytes: &[u8], start: usize, end: usize) -> Option<usize> {
        let mut pos = start;
        while pos < end {
            let Some(size) = u16_at(bytes, pos).filter(|_| pos + MSG_HEADER_LEN <= end) else {
                return Some(pos);
            };
            let body_start = pos + MSG_HEADER_LEN;
            let body_end = body_start + usize::from(size);
            if body_end > end {
                return Some(pos);
            }
            if let Err(e) = self.message(bytes[pos + 2], &bytes[body_start..body_end]) {
                self.log.warnings.push(format!("message '{}' at byte {pos} skipped: {e}", char::from(bytes[pos + 2])));
            }
            pos = body_end;
        }
        None
    }

    fn message(&mut self, msg_type: u8, body: &[u8]) -> Result<(), String> {
        match msg_type {
            kind::FORMAT => {
                let format = Format::parse(&String::from_utf8_lossy(body))?;
                self.log.formats.insert(format.name.clone(), format);
            }
            kind::INFO => {
                let (key, value) = key_value(body)?;
                self.log.info.insert(key, value);
            }
            kind::MULTI_INFO => {
                let (_is_continued, rest) = body.split_first().ok_or("empty multi info")?;
                let (key, value) = key_value(rest)?;
                self.log.multi_info.entry(key).or_default().push(value);
            }
            kind::PARAMETER => {
                let (name, value) = key_value(body)?;
                if self.in_data {
                    let timestamp = self.last_timestamp;
                    self.log.parameter_changes.push(ParameterChange { timestamp, name, value });
                } else {
                    self.log.parameters.insert(name, value);
                }
            }
            kind::PARAMETER_DEFAULT => {
                let (&default_types, rest) = body.split_first().ok_or("empty default parameter")?;
                let (name, value) = key_value(rest)?;
                self.log.default_parameters.push(DefaultParameter { default_types, name, value });
            }
            kind::FLAG_BITS => return Err("flag bits after the header".into()),
            _ => return self.data_message(msg_type, body),
        }
        Ok(())
    }

    /// Messages of the data section.
    fn data_message(&mut self, msg_type: u8, body: &[u8]) -> Result<(), String> {
        let short = || format!("{} bytes is too short", body.len());
        match msg_type {
            kind::ADD_LOGGED => self.subscribe(body)?,
            kind::REMOVE_LOGGED => {
                let msg_id = u16_at(body, 0).ok_or_else(short)?;
                self.subscriptions.remove(&msg_id);
            }
            kind::DATA => {
                let msg_id = u16_at(body, 0).ok_or_else(short)?;
                let &index =
                    self.subscriptions.get(&msg_id).ok_or_else(|| format!("data of unsubscribed msg_id {msg_id}"))?;
                let topic = &mut self.log.topics[index];
                let record = &body[2..];
                if record.len() < topic.layout.min_size {
                    return Err(format!(
                        "{} record of {} bytes, {} expected",
                        topic.name,
                        record.len(),
                        topic.layout.size
                    ));
                }
                topic.push(record, self.last_timestamp);
                if let Some(&t) = topic.timestamps.last() {
                    self.last_timestamp = self.last_timestamp.max(t);
                }
            }
            kind::LOGGING | kind::LOGGING_TAGGED => {
                let tagged = msg_type == kind::LOGGING_TAGGED;
                let (tag, at) = if tagged { (Some(u16_at(body, 1).ok_or_else(short)?), 3) } else { (None, 1) };
                let timestamp = u64_at(body, at).ok_or_else(short)?;
                // ULog stores the level as an ASCII digit; a raw number is taken as it is.
                let level = if body[0] >= b'0' { body[0] - b'0' } else { body[0] };
                let text = String::from_utf8_lossy(&body[at + 8..]).trim_end_matches('\0').to_string();
                self.last_timestamp = self.last_timestamp.max(timestamp);
                self.log.messages.push(LoggedMessage { timestamp, level, tag, text });
            }
            kind::SYNC => self.log.syncs += 1,
            kind::DROPOUT => {
                let duration_ms = u16_at(body, 0).ok_or_else(short)?;
                self.log.dropouts.push(Dropout { timestamp: self.last_timestamp, duration_ms });
            }
            // The spec: unknown message types are skipped.
            _ => return Ok(()),
        }
        self.in_data = true;
        Ok(())
    }

    /// `A`: multi_id (u8), msg_id (u16), format name.
    fn subscribe(&mut self, body: &[u8]) -> Result<(), String> {
        if body.len() < 3 {
            return Err(format!("subscription of {} bytes", body.len()));
        }
        let multi_id = body[0];
        let msg_id = u16_at(body, 1).unwrap_or(0);
        let name = String::from_utf8_lossy(&body[3..]).trim_end_matches('\0').to_string();
        let layout = Layout::of(&self.log.formats, &name)?;
        let existing =
            self.log.topics.iter().position(|t| t.name == name && t.multi_id == multi_id && t.layout == layout);
        let index = existing.unwrap_or_else(|| {
            self.log.topics.push(Topic::new(name, multi_id, layout));
            self.log.topics.len() - 1
        });
        self.subscriptions.insert(msg_id, index);
        Ok(())
    }
}
