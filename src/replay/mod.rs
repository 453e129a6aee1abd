//! Replay: a flight flown again from its log, bit for bit.
//!
//! A flight is decided by three things: the plant (its scenario and seed), the autopilot's
//! start (parameters, stored plans, command line) and what came from outside while flying.
//! The first two are in the ULog's header (the `sim_args` and `ap_args` info strings, the
//! parameter section, the stored plans as info strings); the third is the [`journal`], logged
//! as the `replay_input` topic: every ground-station frame the core handled, the outcome of
//! every file operation, every mission-transfer timeout and every measurement of the speed
//! factor, each tagged with the number of lockstep steps run before it.
//!
//! `autopilot replay LOG.ulg` starts the same plant, runs the autopilot without ground-station
//! links and feeds the journal back after the same steps ([`Script`]). Files are never written
//! during a replay (saves are only journaled outcomes), so a replay can run beside the flight
//! it repeats. The plant must be deterministic, which ours is in lockstep; the log must start
//! at boot (`SDLOG_MODE` 1 or 2) so that nothing before it is missing.

pub mod journal;
pub mod recording;

use crate::link::io::Inbound;
use journal::{Input, Stamped};
use std::collections::VecDeque;

impl From<Inbound> for Input {
    fn from(inbound: Inbound) -> Self {
        match inbound {
            Inbound::Frame(f) => Input::Frame(f),
            Inbound::ParamsSaved { result, ack } => Input::ParamsSaved { result, ack },
            Inbound::ParamsLoaded { result, ack } => Input::ParamsLoaded { result, ack },
            Inbound::PlanSaved { result } => Input::PlanSaved { result },
            Inbound::SigningSet { result, route } => Input::SigningSet { result, route },
        }
    }
}

/// One journal record as logged: the input, after `steps` lockstep steps, at simulated time
/// `time_usec` (the last step's).
#[derive(Debug, Clone)]
pub struct Record {
    pub steps: u64,
    pub time_usec: u64,
    pub bytes: Vec<u8>,
}

/// The journal being written: records wait here until the flight log takes them
/// ([`Recorder::take`]) at the end of the step.
#[derive(Debug, Default)]
pub struct Recorder {
    records: Vec<Record>,
}

impl Recorder {
    pub fn record(&mut self, steps: u64, time_usec: u64, input: &Stamped) {
        self.records.push(Record { steps, time_usec, bytes: input.encode() });
    }

    /// The records since the last call.
    pub fn take(&mut self) -> Vec<Record> {
        std::mem::take(&mut self.records)
    }

    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }
}

/// A journal being replayed: inputs in order, each due after its number of steps.
#[derive(Debug, Default)]
pub struct Script {
    inputs: VecDeque<(u64, Stamped)>,
}

impl Script {
    /// From logged records, in the order they were written.
    pub fn from_records(records: &[Record]) -> Result<Self, journal::JournalError> {
        let inputs = records.iter().map(|r| Ok((r.steps, Stamped::decode(&r.bytes)?))).collect::<Result<_, _>>()?;
        Ok(Self { inputs })
    }

    /// The next input due once `steps` steps have run (inputs of earlier steps first: they
    /// cannot be late in a faithful replay, but a damaged journal must not stall it).
    pub fn next_due(&mut self, steps: u64) -> Option<Stamped> {
        if self.inputs.front().is_some_and(|(due, _)| *due <= steps) {
            self.inputs.pop_front().map(|(_, s)| s)
        } else {
            None
        }
    }

    /// Inputs not yet replayed.
    pub fn len(&self) -> usize {
        self.inputs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.inputs.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn inputs_come_out_after_their_step_in_order() {
        let mut rec = Recorder::default();
        let at = |f| Stamped { clock: Duration::ZERO, input: Input::SpeedFactor(f) };
        rec.record(0, 0, &at(1.0));
        rec.record(3, 3000, &at(2.0));
        rec.record(3, 3000, &at(3.0));
        let mut script = Script::from_records(&rec.take()).unwrap();
        assert!(rec.is_empty());
        let factor = |s: Option<Stamped>| match s.map(|s| s.input) {
            Some(Input::SpeedFactor(f)) => Some(f),
            _ => None,
        };
        assert_eq!(factor(script.next_due(0)), Some(1.0));
        assert_eq!(factor(script.next_due(0)), None);
        assert_eq!(factor(script.next_due(2)), None);
        assert_eq!(factor(script.next_due(3)), Some(2.0));
        assert_eq!(factor(script.next_due(3)), Some(3.0));
        assert!(script.is_empty());
    }
}
