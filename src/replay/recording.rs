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

/// A journal record's bytes in chunks of at most [`CHUNK`], each with its `more` flag (true
/// on all but the last; an empty record is one empty chunk).
pub fn pieces(bytes: &[u8]) -> impl Iterator<Item = (&[u8], bool)> {
    let n = bytes.len().div_ceil(CHUNK).max(1);
    (0..n).map(move |i| (&bytes[(i * CHUNK).min(bytes.len())..((i + 1) * CHUNK).min(bytes.len())], i + 1 < n))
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
    fn a_record_is_cut_into_chunks_with_their_more_flags() {
        let bytes: Vec<u8> = (0..=255u8).cycle().take(450).collect();
        let p: Vec<_> = pieces(&bytes).collect();
        assert_eq!(
            p.iter().map(|(b, more)| (b.len(), *more)).collect::<Vec<_>>(),
            [(200, true), (200, true), (50, false)]
        );
        assert_eq!(p.iter().flat_map(|(b, _)| b.to_vec()).collect::<Vec<_>>(), bytes);
        assert_eq!(pieces(&[]).collect::<Vec<_>>(), [(&[][..], false)]);
        assert_eq!(pieces(&[7; 200]).count(), 1);
    }
}
