//! The plant's parameters and failures, relayed over the HIL link ([`hil::sim_params`]).
//!
//! * **`SIM_*` parameters** live in the autopilot's table, so every ground station reads and
//!   sets them (PARAM_SET, `.params` files, plan steps) with the usual checks and refusals.
//!   At every step the bridge compares them with what it last sent to the plant and queues a
//!   PARAM_SET (to the plant's component) for each that differs, all of them after a
//!   (re)connection. They leave with that step's answer, so the plant applies them at a step
//!   boundary fixed by the flight, and a flight is replayable from its parameter changes.
//!   The plant's PARAM_VALUE is checked against the value sent (a plant that keeps another
//!   value is announced); a plant that answers none within [`REPLY_STEPS`] steps is
//!   announced once per connection.
//! * **MAV_CMD_INJECT_FAILURE** (gated by `SYS_FAILURE_EN`, [`super::commands`]) is queued
//!   here and relayed the same way as a COMMAND_LONG; the ground station's COMMAND_ACK waits
//!   for the plant's: ACCEPTED (announced with a STATUSTEXT) or the plant's refusal. A plant
//!   that does not answer within [`REPLY_STEPS`] steps gets it UNSUPPORTED; one that does
//!   not step at all (lost), FAILED after [`WALL_TIMEOUT`] of wall time. Nothing waits
//!   unanswered.

use super::commands;
use super::outbox::{Outbox, PendingAck};
use crate::link::sim::PlantReply;
use crate::params::{Param, ParamStore};
use hil::ports::SIM_COMPONENT_ID;
use hil::sim_params::{describe_failure, SimParam, REPLY_STEPS};
use mavlink::dialects::common::{
    FailureType, FailureUnit, MavCmd, MavMessage, MavParamType, MavResult, MavSeverity, COMMAND_LONG_DATA,
    PARAM_SET_DATA,
};
use std::collections::VecDeque;
use std::time::Duration;

/// The plant's system id (the vehicle's: the plant is one of its components).
const PLANT_SYSTEM: u8 = 1;
/// How long a failure request may wait for a plant that does not step (wall time).
pub const WALL_TIMEOUT: Duration = Duration::from_secs(2);

/// A failure to inject, and whom to answer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FailureRequest {
    pub ack: PendingAck,
    pub unit: FailureUnit,
    pub kind: FailureType,
    pub instance: u8,
    /// The core's wall clock when it was asked.
    pub asked_at: Duration,
}

impl FailureRequest {
    fn text(&self) -> String {
        describe_failure(self.unit, self.kind, self.instance)
    }

    fn message(&self) -> MavMessage {
        MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: self.unit as u32 as f32,
            param2: self.kind as u32 as f32,
            param3: f32::from(self.instance),
            command: MavCmd::MAV_CMD_INJECT_FAILURE,
            target_system: PLANT_SYSTEM,
            target_component: SIM_COMPONENT_ID,
            ..Default::default()
        })
    }
}

/// The relay's state (module docs).
#[derive(Debug)]
pub struct PlantBridge {
    /// The autopilot's parameter of each [`SimParam`].
    params: [Param; SimParam::ALL.len()],
    /// The value last sent of each (`None`: to be sent).
    sent: [Option<f64>; SimParam::ALL.len()],
    /// PARAM_SETs sent and not answered: (parameter, value, step sent).
    waiting_params: Vec<(SimParam, f64, u64)>,
    /// Failures to send with the next answer, and those sent (with their step).
    queued: Vec<FailureRequest>,
    waiting: VecDeque<(FailureRequest, u64)>,
    /// A silent plant was announced in this connection.
    silence_told: bool,
    /// Steps seen.
    step: u64,
}

impl Default for PlantBridge {
    fn default() -> Self {
        let params = SimParam::ALL.map(|p| Param::from_name(p.name()).expect("every SIM_* parameter is in the table"));
        Self {
            params,
            sent: [None; SimParam::ALL.len()],
            waiting_params: Vec::new(),
            queued: Vec::new(),
            waiting: VecDeque::new(),
            silence_told: false,
            step: 0,
        }
    }
}

impl PlantBridge {
    /// Queues a failure for the plant (its ack follows the plant's).
    pub fn request_failure(&mut self, r: FailureRequest) {
        self.queued.push(r);
    }

    /// A new plant session (a restarted plant): every parameter is sent again; failures
    /// waiting for the old session are answered FAILED.
    pub fn reconnected(&mut self, out: &mut Outbox) {
        self.sent = [None; SimParam::ALL.len()];
        self.waiting_params.clear();
        self.silence_told = false;
        for (r, _) in std::mem::take(&mut self.waiting) {
            commands::ack(out, r.ack.route, r.ack.command, MavResult::MAV_RESULT_FAILED, r.ack.target);
            out.status(MavSeverity::MAV_SEVERITY_WARNING, &format!("Failure {}: simulator restarted", r.text()));
        }
    }

    /// One lockstep step: the plant's `replies` in, the requests for this step's answer
    /// appended to `requests`, the ground stations' answers and announcements in `out`.
    pub fn step(
        &mut self,
        params: &ParamStore,
        replies: Vec<PlantReply>,
        requests: &mut Vec<MavMessage>,
        out: &mut Outbox,
    ) {
        self.step += 1;
        for reply in replies {
            self.on_reply(reply, out);
        }
        self.expire(out);
        for (i, &param) in self.params.iter().enumerate() {
            let v = params.get(param);
            if self.sent[i] != Some(v) {
                let p = SimParam::ALL[i];
                self.sent[i] = Some(v);
                self.waiting_params.retain(|(q, ..)| *q != p);
                self.waiting_params.push((p, v, self.step));
                requests.push(MavMessage::PARAM_SET(PARAM_SET_DATA {
                    param_value: v as f32,
                    target_system: PLANT_SYSTEM,
                    target_component: SIM_COMPONENT_ID,
                    param_id: p.name().into(),
                    param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
                }));
            }
        }
        for r in self.queued.drain(..) {
            requests.push(r.message());
            self.waiting.push_back((r, self.step));
        }
    }

    fn on_reply(&mut self, reply: PlantReply, out: &mut Outbox) {
        match reply {
            PlantReply::Ack(a) if a.command == MavCmd::MAV_CMD_INJECT_FAILURE => {
                let Some((r, _)) = self.waiting.pop_front() else { return };
                commands::ack(out, r.ack.route, r.ack.command, a.result, r.ack.target);
                match (a.result, r.kind) {
                    (MavResult::MAV_RESULT_ACCEPTED, FailureType::FAILURE_TYPE_OK) => {
                        out.status(MavSeverity::MAV_SEVERITY_INFO, &format!("Failure cleared: {}", r.text()));
                    }
                    (MavResult::MAV_RESULT_ACCEPTED, _) => {
                        out.status(MavSeverity::MAV_SEVERITY_WARNING, &format!("Failure injected: {}", r.text()));
                    }
                    (result, _) => out.status(
                        MavSeverity::MAV_SEVERITY_WARNING,
                        &format!("Failure {} refused by the simulator: {result:?}", r.text()),
                    ),
                }
            }
            PlantReply::Ack(_) => {}
            PlantReply::Param(p) => {
                let name = super::params::id_of(&p.param_id);
                let Some(param) = SimParam::from_name(&name) else { return };
                let Some(at) = self.waiting_params.iter().position(|(q, ..)| *q == param) else { return };
                let (_, asked, _) = self.waiting_params.remove(at);
                if p.param_value != asked as f32 {
                    let text = format!("Simulator kept {name} = {} (asked {asked})", p.param_value);
                    out.status(MavSeverity::MAV_SEVERITY_WARNING, &text);
                }
            }
        }
    }

    /// Requests the plant did not answer within [`REPLY_STEPS`].
    fn expire(&mut self, out: &mut Outbox) {
        let late = |sent: u64, now: u64| now.saturating_sub(sent) > REPLY_STEPS;
        while let Some(&(r, sent)) = self.waiting.front() {
            if !late(sent, self.step) {
                break;
            }
            self.waiting.pop_front();
            commands::ack(out, r.ack.route, r.ack.command, MavResult::MAV_RESULT_UNSUPPORTED, r.ack.target);
            out.status(
                MavSeverity::MAV_SEVERITY_WARNING,
                &format!("Failure {}: the simulator did not answer", r.text()),
            );
        }
        let before = self.waiting_params.len();
        self.waiting_params.retain(|&(_, _, sent)| !late(sent, self.step));
        if self.waiting_params.len() < before && !self.silence_told {
            self.silence_told = true;
            out.status(MavSeverity::MAV_SEVERITY_WARNING, "Simulator does not answer SIM_* parameters");
        }
    }

    /// Wall time moved on to `now` without steps: failures waiting longer than
    /// [`WALL_TIMEOUT`] are answered FAILED.
    pub fn tick(&mut self, now: Duration, out: &mut Outbox) {
        let stale = |r: &FailureRequest| now.saturating_sub(r.asked_at) > WALL_TIMEOUT;
        let (mut old, queued): (Vec<_>, Vec<_>) = self.queued.drain(..).partition(stale);
        self.queued = queued;
        while self.waiting.front().is_some_and(|(r, _)| stale(r)) {
            old.extend(self.waiting.pop_front().map(|(r, _)| r));
        }
        for r in old {
            commands::ack(out, r.ack.route, r.ack.command, MavResult::MAV_RESULT_FAILED, r.ack.target);
            out.status(MavSeverity::MAV_SEVERITY_WARNING, &format!("Failure {}: no simulator", r.text()));
        }
    }

    /// True while requests wait for the plant.
    pub fn busy(&self) -> bool {
        !(self.queued.is_empty() && self.waiting.is_empty())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::ground::outbox::{LinkId, Route};
    use hil::sim_params::SIM_PARAMS;
    use mavlink::dialects::common::{COMMAND_ACK_DATA, PARAM_VALUE_DATA};

    fn route() -> Route {
        Route { link: LinkId::Udp(0), peer: "127.0.0.1:14550".parse().unwrap() }
    }

    fn request(instance: u8) -> FailureRequest {
        FailureRequest {
            ack: PendingAck { route: route(), command: MavCmd::MAV_CMD_INJECT_FAILURE, target: (255, 190) },
            unit: FailureUnit::FAILURE_UNIT_SYSTEM_MOTOR,
            kind: FailureType::FAILURE_TYPE_OFF,
            instance,
            asked_at: Duration::ZERO,
        }
    }

    fn acks(out: &Outbox) -> Vec<MavResult> {
        out.messages()
            .filter_map(|(_, m)| match m {
                MavMessage::COMMAND_ACK(a) => Some(a.result),
                _ => None,
            })
            .collect()
    }

    fn texts(out: &Outbox) -> Vec<String> {
        out.log.clone()
    }

    #[test]
    fn the_table_repeats_the_plants_parameters() {
        for d in SIM_PARAMS {
            let p = Param::from_name(d.name).unwrap_or_else(|| panic!("{} missing", d.name));
            let def = p.def();
            assert_eq!((def.default, def.min, def.max), (d.default, d.min, d.max), "{}", d.name);
            assert_eq!(def.unit, d.unit, "{}", d.name);
        }
    }

    #[test]
    fn all_parameters_go_at_connection_then_only_changes() {
        let mut b = PlantBridge::default();
        let mut store = ParamStore::default();
        let (mut req, mut out) = (Vec::new(), Outbox::default());
        b.step(&store, vec![], &mut req, &mut out);
        assert_eq!(req.len(), SimParam::ALL.len());
        req.clear();
        b.step(&store, vec![], &mut req, &mut out);
        assert!(req.is_empty());
        store.set(Param::SIM_I_SCALE_Y, 1.5).unwrap();
        b.step(&store, vec![], &mut req, &mut out);
        let [MavMessage::PARAM_SET(p)] = &req[..] else { panic!("{req:?}") };
        assert_eq!((super::super::params::id_of(&p.param_id).as_str(), p.param_value), ("SIM_I_SCALE_Y", 1.5));
        assert_eq!((p.target_system, p.target_component), (1, SIM_COMPONENT_ID));
        b.reconnected(&mut out);
        req.clear();
        b.step(&store, vec![], &mut req, &mut out);
        assert_eq!(req.len(), SimParam::ALL.len());
    }

    #[test]
    fn a_plant_that_keeps_another_value_or_never_answers_is_announced_once() {
        let mut b = PlantBridge::default();
        let store = ParamStore::default();
        let (mut req, mut out) = (Vec::new(), Outbox::default());
        b.step(&store, vec![], &mut req, &mut out);
        let kept = PlantReply::Param(PARAM_VALUE_DATA {
            param_value: 2.0,
            param_id: "SIM_MASS_SCALE".into(),
            ..Default::default()
        });
        b.step(&store, vec![kept], &mut req, &mut out);
        assert_eq!(texts(&out), vec!["Simulator kept SIM_MASS_SCALE = 2 (asked 1)".to_string()]);
        for _ in 0..2 * REPLY_STEPS {
            b.step(&store, vec![], &mut req, &mut out);
        }
        assert_eq!(texts(&out).len(), 2);
        assert_eq!(texts(&out)[1], "Simulator does not answer SIM_* parameters");
    }

    #[test]
    fn a_failure_is_acknowledged_with_the_plants_answer_or_after_the_wait() {
        let mut b = PlantBridge::default();
        let store = ParamStore::default();
        let (mut req, mut out) = (Vec::new(), Outbox::default());
        b.step(&store, vec![], &mut req, &mut out);
        b.request_failure(request(1));
        assert!(b.busy());
        req.clear();
        b.step(&store, vec![], &mut req, &mut out);
        let [MavMessage::COMMAND_LONG(c)] = &req[..] else { panic!("{req:?}") };
        assert_eq!((c.command, c.param1, c.param2, c.param3), (MavCmd::MAV_CMD_INJECT_FAILURE, 101.0, 1.0, 1.0));
        assert!(acks(&out).is_empty(), "the ack waits for the plant");
        let ack = PlantReply::Ack(COMMAND_ACK_DATA {
            command: MavCmd::MAV_CMD_INJECT_FAILURE,
            result: MavResult::MAV_RESULT_ACCEPTED,
            ..Default::default()
        });
        b.step(&store, vec![ack], &mut req, &mut out);
        assert_eq!(acks(&out), vec![MavResult::MAV_RESULT_ACCEPTED]);
        assert!(texts(&out).contains(&"Failure injected: motor 1 off".to_string()));
        assert!(!b.busy());
        // A plant that never answers: UNSUPPORTED after REPLY_STEPS steps, never silence.
        let mut out = Outbox::default();
        b.request_failure(request(2));
        for _ in 0..=REPLY_STEPS + 1 {
            b.step(&store, vec![], &mut req, &mut out);
        }
        assert_eq!(acks(&out), vec![MavResult::MAV_RESULT_UNSUPPORTED]);
        // A plant that does not step: FAILED on wall time.
        let mut out = Outbox::default();
        b.request_failure(request(3));
        b.tick(Duration::from_millis(100), &mut out);
        assert!(acks(&out).is_empty());
        b.tick(WALL_TIMEOUT * 2, &mut out);
        assert_eq!(acks(&out), vec![MavResult::MAV_RESULT_FAILED]);
        assert!(!b.busy());
    }
}
