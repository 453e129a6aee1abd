//! The journal: every input of a flight that does not come from the plant, in the order the
//! lockstep thread took it, tagged with the number of lockstep steps run before it.
//!
//! The plant is deterministic (its seed, its scenario and our answers decide everything it
//! does) and so is the autopilot given its inputs. What else reaches the flight is listed
//! here: the ground stations' frames as the core received them (after the I/O thread's
//! signing and address checks), the results of file work the I/O thread did for the core,
//! the wall-clock ticks of a mission transfer, and the measured speed factor (client timeouts
//! scale with it). Replaying these after the same steps, against the same plant, reproduces
//! the flight bit for bit.
//!
//! Each input encodes to a few bytes ([`Stamped::encode`], [`Stamped::decode`]): frames as
//! MAVLink 2 frames (the same decoder as the links reads them back), the rest field by field,
//! little-endian.

use crate::link::ground::outbox::{Incoming, LinkId, Payload, PendingAck, Route};
use crate::params::{Param, ParamStore};
use hil::datagram::{encode, parse_datagram, UnknownCommand};
use mavlink::dialects::common::MavCmd;
use mavlink::MavHeader;
use num_traits::FromPrimitive;
use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, SocketAddr};
use std::time::Duration;

/// One input to the flight from outside the plant.
#[derive(Debug, Clone)]
pub enum Input {
    /// A ground station's frame.
    Frame(Incoming),
    /// The end of a parameter save.
    ParamsSaved { result: Result<(), String>, ack: PendingAck },
    /// The end of a parameter load.
    ParamsLoaded { result: Result<ParamStore, String>, ack: PendingAck },
    /// The end of a plan save.
    PlanSaved { result: Result<(), String> },
    /// The end of a SETUP_SIGNING.
    SigningSet { result: Result<bool, String>, route: Route },
    /// A wall-clock tick that made a mission transfer retry or give up.
    Tick,
    /// A new measurement of the speed factor.
    SpeedFactor(f64),
}

/// An input with the core's wall clock when it was taken (the mission protocol's timeouts and
/// the refusal rate limit read that clock).
#[derive(Debug, Clone)]
pub struct Stamped {
    pub clock: Duration,
    pub input: Input,
}

/// A journal that does not decode.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum JournalError {
    #[error("the journal record ends early")]
    Truncated,
    #[error("unknown journal record kind {0}")]
    UnknownKind(u8),
    #[error("a journal record holds a bad {0}")]
    Bad(&'static str),
}

const FRAME: u8 = 1;
const UNKNOWN_COMMAND: u8 = 2;
const PARAMS_SAVED: u8 = 3;
const PARAMS_LOADED: u8 = 4;
const PLAN_SAVED: u8 = 5;
const SIGNING_SET: u8 = 6;
const TICK: u8 = 7;
const SPEED_FACTOR: u8 = 8;

/// Little-endian field writer.
#[derive(Default)]
struct Writer(Vec<u8>);

impl Writer {
    fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    fn u16(&mut self, v: u16) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    fn bytes(&mut self, b: &[u8]) {
        self.u16(u16::try_from(b.len()).unwrap_or(u16::MAX));
        self.0.extend_from_slice(&b[..b.len().min(usize::from(u16::MAX))]);
    }
    fn clock(&mut self, d: Duration) {
        self.u64(u64::try_from(d.as_nanos()).unwrap_or(u64::MAX));
    }
    fn header(&mut self, h: MavHeader) {
        self.0.extend_from_slice(&h.system_id.to_le_bytes());
        self.u8(h.component_id);
        self.u8(h.sequence);
    }
    fn route(&mut self, r: Route) {
        match r.link {
            LinkId::Udp(i) => {
                self.u8(0);
                self.u8(i);
            }
            LinkId::Tcp => {
                self.u8(1);
                self.u8(0);
            }
        }
        match r.peer.ip() {
            IpAddr::V4(a) => {
                self.u8(4);
                self.0.extend_from_slice(&a.octets());
            }
            IpAddr::V6(a) => {
                self.u8(6);
                self.0.extend_from_slice(&a.octets());
            }
        }
        self.u16(r.peer.port());
    }
    fn ack(&mut self, a: PendingAck) {
        self.route(a.route);
        self.u16(a.command as u16);
        self.u8(a.target.0);
        self.u8(a.target.1);
    }
    fn outcome<T>(&mut self, r: &Result<T, String>, ok: impl FnOnce(&mut Self, &T)) {
        match r {
            Ok(v) => {
                self.u8(1);
                ok(self, v);
            }
            Err(why) => {
                self.u8(0);
                self.bytes(why.as_bytes());
            }
        }
    }
}

/// Little-endian field reader.
struct Reader<'a>(&'a [u8]);

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], JournalError> {
        if self.0.len() < n {
            return Err(JournalError::Truncated);
        }
        let (head, rest) = self.0.split_at(n);
        self.0 = rest;
        Ok(head)
    }
    fn u8(&mut self) -> Result<u8, JournalError> {
        Ok(self.take(1)?[0])
    }
    fn u16(&mut self) -> Result<u16, JournalError> {
        let b = self.take(2)?;
        Ok(u16::from_le_bytes([b[0], b[1]]))
    }
    fn u64(&mut self) -> Result<u64, JournalError> {
        let mut a = [0; 8];
        a.copy_from_slice(self.take(8)?);
        Ok(u64::from_le_bytes(a))
    }
    fn f64(&mut self) -> Result<f64, JournalError> {
        Ok(f64::from_bits(self.u64()?))
    }
    fn bytes(&mut self) -> Result<&'a [u8], JournalError> {
        let n = self.u16()?;
        self.take(usize::from(n))
    }
    fn text(&mut self) -> Result<String, JournalError> {
        Ok(String::from_utf8_lossy(self.bytes()?).into_owned())
    }
    fn clock(&mut self) -> Result<Duration, JournalError> {
        Ok(Duration::from_nanos(self.u64()?))
    }
    fn header(&mut self) -> Result<MavHeader, JournalError> {
        let mut id = [0; 4];
        id.copy_from_slice(self.take(4)?);
        Ok(MavHeader { system_id: u32::from_le_bytes(id), component_id: self.u8()?, sequence: self.u8()? })
    }
    fn route(&mut self) -> Result<Route, JournalError> {
        let link = match (self.u8()?, self.u8()?) {
            (0, i) => LinkId::Udp(i),
            (1, _) => LinkId::Tcp,
            _ => return Err(JournalError::Bad("link")),
        };
        let ip = match self.u8()? {
            4 => {
                let mut a = [0; 4];
                a.copy_from_slice(self.take(4)?);
                IpAddr::V4(Ipv4Addr::from(a))
            }
            6 => {
                let mut a = [0; 16];
                a.copy_from_slice(self.take(16)?);
                IpAddr::V6(Ipv6Addr::from(a))
            }
            _ => return Err(JournalError::Bad("address")),
        };
        Ok(Route { link, peer: SocketAddr::new(ip, self.u16()?) })
    }
    fn ack(&mut self) -> Result<PendingAck, JournalError> {
        let route = self.route()?;
        let command = MavCmd::from_u16(self.u16()?).ok_or(JournalError::Bad("command"))?;
        Ok(PendingAck { route, command, target: (self.u8()?, self.u8()?) })
    }
    fn outcome<T>(
        &mut self,
        ok: impl FnOnce(&mut Self) -> Result<T, JournalError>,
    ) -> Result<Result<T, String>, JournalError> {
        match self.u8()? {
            1 => Ok(Ok(ok(self)?)),
            0 => Ok(Err(self.text()?)),
            _ => Err(JournalError::Bad("result")),
        }
    }
}

fn write_params(w: &mut Writer, params: &ParamStore) {
    let values: Vec<(Param, f64)> = params.iter().collect();
    w.u16(u16::try_from(values.len()).unwrap_or(u16::MAX));
    for (param, value) in values {
        w.u16(param.index() as u16);
        w.f64(value);
    }
}

fn read_params(r: &mut Reader<'_>) -> Result<ParamStore, JournalError> {
    let mut params = ParamStore::default();
    for _ in 0..r.u16()? {
        let param = Param::from_index(usize::from(r.u16()?)).ok_or(JournalError::Bad("parameter"))?;
        params.set(param, r.f64()?).map_err(|_| JournalError::Bad("parameter value"))?;
    }
    Ok(params)
}

impl Stamped {
    /// The record's bytes.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = Writer::default();
        w.clock(self.clock);
        match &self.input {
            Input::Frame(incoming) => match &incoming.payload {
                Payload::Message(msg) => {
                    w.u8(FRAME);
                    w.route(incoming.route);
                    w.bytes(&encode(incoming.header, msg));
                }
                Payload::UnknownCommand(u) => {
                    w.u8(UNKNOWN_COMMAND);
                    w.route(incoming.route);
                    w.header(u.header);
                    w.u16(u.command);
                    w.u8(u.target_system);
                    w.u8(u.target_component);
                    match u.item {
                        Some((seq, kind)) => {
                            w.u8(1);
                            w.u16(seq);
                            w.u8(kind);
                        }
                        None => w.u8(0),
                    }
                }
            },
            Input::ParamsSaved { result, ack } => {
                w.u8(PARAMS_SAVED);
                w.ack(*ack);
                w.outcome(result, |_, ()| {});
            }
            Input::ParamsLoaded { result, ack } => {
                w.u8(PARAMS_LOADED);
                w.ack(*ack);
                w.outcome(result, write_params);
            }
            Input::PlanSaved { result } => {
                w.u8(PLAN_SAVED);
                w.outcome(result, |_, ()| {});
            }
            Input::SigningSet { result, route } => {
                w.u8(SIGNING_SET);
                w.route(*route);
                w.outcome(result, |w, on| w.u8(u8::from(*on)));
            }
            Input::Tick => w.u8(TICK),
            Input::SpeedFactor(f) => {
                w.u8(SPEED_FACTOR);
                w.f64(*f);
            }
        }
        w.0
    }

    /// Reads a record written by [`Stamped::encode`].
    pub fn decode(bytes: &[u8]) -> Result<Self, JournalError> {
        let mut r = Reader(bytes);
        let clock = r.clock()?;
        let input = match r.u8()? {
            FRAME => {
                let route = r.route()?;
                let mut frames = parse_datagram(r.bytes()?).frames;
                let (header, msg) = frames.pop().ok_or(JournalError::Bad("frame"))?;
                Input::Frame(Incoming::message(route, header, msg))
            }
            UNKNOWN_COMMAND => {
                let (route, header) = (r.route()?, r.header()?);
                let (command, target_system, target_component) = (r.u16()?, r.u8()?, r.u8()?);
                let item = match r.u8()? {
                    1 => Some((r.u16()?, r.u8()?)),
                    _ => None,
                };
                let u = UnknownCommand { header, command, target_system, target_component, item };
                Input::Frame(Incoming { route, header, payload: Payload::UnknownCommand(u) })
            }
            PARAMS_SAVED => {
                let ack = r.ack()?;
                Input::ParamsSaved { ack, result: r.outcome(|_| Ok(()))? }
            }
            PARAMS_LOADED => {
                let ack = r.ack()?;
                Input::ParamsLoaded { ack, result: r.outcome(read_params)? }
            }
            PLAN_SAVED => Input::PlanSaved { result: r.outcome(|_| Ok(()))? },
            SIGNING_SET => {
                let route = r.route()?;
                Input::SigningSet { route, result: r.outcome(|r| Ok(r.u8()? != 0))? }
            }
            TICK => Input::Tick,
            SPEED_FACTOR => Input::SpeedFactor(r.f64()?),
            kind => return Err(JournalError::UnknownKind(kind)),
        };
        if r.0.is_empty() {
            Ok(Self { clock, input })
        } else {
            Err(JournalError::Bad("record length"))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::{MavMessage, PARAM_SET_DATA};

    fn route() -> Route {
        Route { link: LinkId::Udp(1), peer: "127.0.0.1:14550".parse().unwrap() }
    }

    fn round_trip(input: &Input) -> Input {
        let stamped = Stamped { clock: Duration::from_nanos(123_456_789), input: input.clone() };
        let bytes = stamped.encode();
        let back = Stamped::decode(&bytes).unwrap();
        assert_eq!(back.encode(), bytes, "{input:?}");
        assert_eq!(back.clock, stamped.clock);
        back.input
    }

    #[test]
    fn a_frame_comes_back_as_the_same_message_from_the_same_peer() {
        let mut param_id = [0u8; 16];
        param_id[..8].copy_from_slice(b"RATE_CTR");
        let msg = MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: 2.0,
            target_system: 1,
            param_id: param_id.into(),
            ..Default::default()
        });
        let header = MavHeader { system_id: 255, component_id: 190, sequence: 7 };
        let input = Input::Frame(Incoming::message(route(), header, msg.clone()));
        let Input::Frame(incoming) = round_trip(&input) else { panic!() };
        assert_eq!(incoming.route, route());
        assert_eq!(incoming.header, header);
        assert!(matches!(incoming.payload, Payload::Message(m) if *m == msg));
    }

    #[test]
    fn every_other_input_round_trips() {
        let ack = PendingAck {
            route: Route { link: LinkId::Tcp, peer: "[::1]:5760".parse().unwrap() },
            command: MavCmd::MAV_CMD_PREFLIGHT_STORAGE,
            target: (255, 0),
        };
        let mut params = ParamStore::default();
        params.set(Param::RATE_CTRL, 1.0).unwrap();
        let unknown = UnknownCommand {
            header: MavHeader { system_id: 9, component_id: 1, sequence: 3 },
            command: 31_999,
            target_system: 1,
            target_component: 1,
            item: Some((4, 0)),
        };
        let inputs = [
            Input::Frame(Incoming {
                route: route(),
                header: unknown.header,
                payload: Payload::UnknownCommand(unknown),
            }),
            Input::ParamsSaved { result: Ok(()), ack },
            Input::ParamsSaved { result: Err("disk full".into()), ack },
            Input::ParamsLoaded { result: Ok(params.clone()), ack },
            Input::PlanSaved { result: Err("read-only".into()) },
            Input::SigningSet { result: Ok(true), route: route() },
            Input::Tick,
            Input::SpeedFactor(123.25),
        ];
        for input in &inputs {
            round_trip(input);
        }
        let Input::ParamsLoaded { result: Ok(back), .. } = round_trip(&inputs[3]) else { panic!() };
        assert_eq!(back.get(Param::RATE_CTRL), 1.0);
    }

    #[test]
    fn damaged_records_are_errors_not_panics() {
        let bytes = Stamped { clock: Duration::ZERO, input: Input::SpeedFactor(2.0) }.encode();
        assert!(matches!(Stamped::decode(&bytes[..12]), Err(JournalError::Truncated)));
        let mut unknown = bytes.clone();
        unknown[8] = 200;
        assert!(matches!(Stamped::decode(&unknown), Err(JournalError::UnknownKind(200))));
        assert!(Stamped::decode(&[]).is_err());
        let mut long = bytes.clone();
        long.push(0);
        assert!(Stamped::decode(&long).is_err());
    }
}
