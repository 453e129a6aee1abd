//! What a replay needs from a flight log, and the check that the replay flew the same.
//!
//! The journal travels in the ULog as the topic [`TOPIC`]: each journal record is cut into
//! chunks of [`CHUNK`] bytes (`more` = 1 on every chunk but the last), stamped with the
//! simulated time of the last step and the number of steps run before the input.

use super::Record;
use crate::params::{Param, ParamStore};
use crate::ulog::reader::{Topic, ULog};

/// The journal's topic.
pub const TOPIC: &str = "replay_input";
/// Journal bytes per ULog record.
pub const CHUNK: usize = 200;
/// The topic's ULog format.
pub const FORMAT: &str = "replay_input:uint64_t timestamp;uint64_t steps;uint16_t len;uint8_t more;uint8_t[200] data;";
/// Bytes of one encoded chunk (the format's fields back to back).
pub const CHUNK_RECORD: usize = 8 + 8 + 2 + 1 + CHUNK;

/// Info keys of the header that a replay reads.
pub mod info {
    /// The autopilot's command line, as a JSON array of strings.
    pub const ARGS: &str = "ap_args";
    /// The `--plan` file's text.
    pub const PLAN: &str = "plan_toml";
    /// The `--scenario` file's text.
    pub const SCENARIO: &str = "scenario_toml";
    /// The stored mission, fence and rally plans at start (QGC WPL 110 text), by kind:
    /// `stored_mission`, `stored_fence`, `stored_rally`.
    pub const STORED_PREFIX: &str = "stored_";
}

/// The ULog records of one journal record, each [`CHUNK_RECORD`] bytes.
pub fn chunks(record: &Record) -> Vec<[u8; CHUNK_RECORD]> {
    let pieces: Vec<&[u8]> = if record.bytes.is_empty() { vec![&[]] } else { record.bytes.chunks(CHUNK).collect() };
    let last = pieces.len() - 1;
    pieces
        .iter()
        .enumerate()
        .map(|(i, piece)| {
            let mut out = [0u8; CHUNK_RECORD];
            out[..8].copy_from_slice(&record.time_usec.to_le_bytes());
            out[8..16].copy_from_slice(&record.steps.to_le_bytes());
            out[16..18].copy_from_slice(&(piece.len() as u16).to_le_bytes());
            out[18] = u8::from(i < last);
            out[19..19 + piece.len()].copy_from_slice(piece);
            out
        })
        .collect()
}

/// The journal records of a log, reassembled from their chunks.
pub fn records(log: &ULog) -> Result<Vec<Record>, String> {
    let Some(topic) = log.topic(TOPIC, 0) else { return Ok(Vec::new()) };
    let field =
        |name: &str| topic.layout.field(name).map(|f| f.offset).ok_or_else(|| format!("{TOPIC} lacks `{name}`"));
    let (steps, len, more, data) = (field("steps")?, field("len")?, field("more")?, field("data[0]")?);
    let mut out = Vec::new();
    let mut open: Option<Record> = None;
    for i in 0..topic.len() {
        let r = topic.record(i);
        let n = usize::from(u16::from_le_bytes([r[len], r[len + 1]])).min(CHUNK);
        let mut s = [0u8; 8];
        s.copy_from_slice(&r[steps..steps + 8]);
        let rec = open.get_or_insert_with(|| Record {
            steps: u64::from_le_bytes(s),
            time_usec: topic.timestamps()[i],
            bytes: Vec::new(),
        });
        rec.bytes.extend_from_slice(&r[data..data + n]);
        if r[more] == 0 {
            out.extend(open.take());
        }
    }
    if open.is_some() {
        return Err(format!("the log ends inside a {TOPIC} record (cut short?)"));
    }
    Ok(out)
}

/// The parameters at the start of the log (names it does not know are left out; a replay
/// by another version warns about them).
pub fn parameters(log: &ULog) -> (ParamStore, Vec<String>) {
    let mut params = ParamStore::default();
    let mut unknown = Vec::new();
    for (name, value) in &log.parameters {
        match (Param::from_name(name), value.as_f64()) {
            (Some(p), Some(v)) if params.set(p, v).is_ok() => {}
            _ => unknown.push(name.clone()),
        }
    }
    (params, unknown)
}

/// How two logs compare.
#[derive(Debug, Default, PartialEq, Eq)]
pub struct Comparison {
    /// Records compared, all topics.
    pub records: usize,
    /// Logged messages compared.
    pub messages: usize,
    /// The differences (empty: bit-identical), the first few.
    pub differences: Vec<String>,
}

/// Differences reported at most.
const MAX_DIFFERENCES: usize = 10;

fn differing_field(topic: &Topic, a: &[u8], b: &[u8]) -> String {
    let at = a.iter().zip(b).position(|(x, y)| x != y).unwrap_or(0);
    let field = topic.layout.fields.iter().rev().find(|f| f.offset <= at).map_or("?", |f| f.name.as_str());
    field.to_string()
}

/// Compares every topic of `original` up to simulated time `until` (µs) with `replay`,
/// record by record and byte by byte, and the logged messages and parameter changes.
pub fn compare(original: &ULog, replay: &ULog, until: u64) -> Comparison {
    let mut c = Comparison::default();
    let differ = |c: &mut Comparison, what: String| {
        if c.differences.len() < MAX_DIFFERENCES {
            c.differences.push(what);
        }
    };
    for topic in &original.topics {
        let Some(other) = replay.topic(&topic.name, topic.multi_id) else {
            differ(&mut c, format!("{} is missing from the replay", topic.name));
            continue;
        };
        let n = topic.timestamps().iter().take_while(|&&t| t <= until).count();
        let m = other.timestamps().iter().take_while(|&&t| t <= until).count();
        if n != m {
            differ(&mut c, format!("{}: {n} records up to t = {until} us, the replay has {m}", topic.name));
        }
        for i in 0..n.min(m) {
            c.records += 1;
            let (a, b) = (topic.record(i), other.record(i));
            if a != b {
                let field = differing_field(topic, a, b);
                let t = topic.timestamps()[i];
                differ(&mut c, format!("{}[{i}] (t = {t} us) differs first in `{field}`", topic.name));
                break;
            }
        }
    }
    let upto = |log: &ULog| {
        log.messages
            .iter()
            .filter(|m| m.timestamp <= until)
            .map(|m| (m.timestamp, m.level, m.text.clone()))
            .collect::<Vec<_>>()
    };
    let (a, b) = (upto(original), upto(replay));
    c.messages = a.len();
    if let Some(i) = (0..a.len().max(b.len())).find(|&i| a.get(i) != b.get(i)) {
        differ(&mut c, format!("logged message {i} differs: {:?} against {:?}", a.get(i), b.get(i)));
    }
    let changes = |log: &ULog| {
        log.parameter_changes
            .iter()
            .filter(|p| p.timestamp <= until)
            .map(|p| (p.timestamp, p.name.clone(), format!("{:?}", p.value)))
            .collect::<Vec<_>>()
    };
    if changes(original) != changes(replay) {
        differ(&mut c, "the parameter changes differ".to_string());
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_record_is_cut_into_chunks_that_carry_its_step_and_time() {
        let record = Record { steps: 42, time_usec: 42_000, bytes: (0..=255u8).cycle().take(450).collect() };
        let c = chunks(&record);
        assert_eq!(c.len(), 3);
        assert_eq!(u64::from_le_bytes(c[2][..8].try_into().unwrap()), 42_000);
        assert_eq!(u64::from_le_bytes(c[0][8..16].try_into().unwrap()), 42);
        assert_eq!([c[0][18], c[1][18], c[2][18]], [1, 1, 0]);
        assert_eq!(u16::from_le_bytes([c[2][16], c[2][17]]), 50);
        let joined: Vec<u8> =
            c.iter().flat_map(|r| r[19..19 + usize::from(u16::from_le_bytes([r[16], r[17]]))].to_vec()).collect();
        assert_eq!(joined, record.bytes);
        assert_eq!(chunks(&Record { steps: 0, time_usec: 0, bytes: Vec::new() }).len(), 1);
    }
}
