//! The TCP server link: ArduPilot SITL's convention (`tcp:127.0.0.1:5760` for instance 0,
//! plus 10 per instance), which is what MAVProxy (`--master tcp:127.0.0.1:5760`) and
//! QGroundControl's TCP links connect to. Any number of clients may connect; each gets every
//! broadcast and the replies to its own requests.
//!
//! A TCP stream may split a frame across reads, so each connection keeps its own
//! `hil::datagram::StreamParser`. Writes go through a bounded queue to a writer task, so a slow
//! client loses frames (counted) instead of stalling the other links. Every frame passes the
//! signing [`super::Gate`] shared with the UDP links before it is decoded.

use super::{lock, Inbound, IoCounters, SharedGate};
use crate::link::ground::{Incoming, LinkId, Payload, Route};
use hil::datagram::{decode, Decoded, StreamParser};
use std::net::SocketAddr;
use std::sync::Arc;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::sync::mpsc;

/// Frames queued for one client, at most.
pub const WRITE_QUEUE: usize = 1024;
/// Bytes read at once.
const READ_CHUNK: usize = 4096;

/// One accepted client.
pub struct Connection {
    pub peer: SocketAddr,
    pub inbox: mpsc::Sender<Inbound>,
    pub waker: Arc<hil::transport::Waker>,
    pub counters: Arc<IoCounters>,
    pub gate: SharedGate,
    /// Where every frame is recorded (`--tlog`).
    pub tlog: Option<super::tlog::Tlog>,
}

impl Connection {
    /// Reads frames until the client goes away, while a writer task sends what `outgoing`
    /// brings.
    pub async fn serve(self, stream: tokio::net::TcpStream, mut outgoing: mpsc::Receiver<Arc<[u8]>>) {
        if stream.set_nodelay(true).is_err() {
            tracing::debug!("autopilot: TCP link {}: no TCP_NODELAY", self.peer);
        }
        let (mut rd, mut wr) = stream.into_split();
        let writer = tokio::spawn(async move {
            while let Some(bytes) = outgoing.recv().await {
                if wr.write_all(&bytes).await.is_err() {
                    break;
                }
            }
        });
        tracing::info!("autopilot: TCP link {} connected", self.peer);
        let route = Route { link: LinkId::Tcp, peer: self.peer };
        let mut parser = StreamParser::default();
        let mut buf = vec![0u8; READ_CHUNK];
        loop {
            let n = match rd.read(&mut buf).await {
                Ok(0) | Err(_) => break,
                Ok(n) => n,
            };
            let mut any = false;
            let mut recorded = super::tlog::TlogBatch::default();
            let mut gate = lock(&self.gate);
            parser.push_raw(&buf[..n], |raw| {
                let Some(raw) = raw else { return IoCounters::add(&self.counters.malformed, 1) };
                if self.tlog.is_some() {
                    recorded.push(raw.frame);
                }
                if !gate.admit(&raw, self.peer) {
                    return;
                }
                let incoming = match decode(&raw) {
                    Decoded::Message(header, m) => Incoming::message(route, header, m),
                    Decoded::UnknownCommand(u) => {
                        Incoming { route, header: u.header, payload: Payload::UnknownCommand(u) }
                    }
                    Decoded::Rejected => return IoCounters::add(&self.counters.malformed, 1),
                };
                any = true;
                let counter = if self.inbox.try_send(Inbound::Frame(incoming)).is_ok() {
                    &self.counters.received
                } else {
                    &self.counters.dropped
                };
                IoCounters::add(counter, 1);
            });
            drop(gate);
            if let Some(t) = &self.tlog {
                t.record(recorded);
            }
            if any && self.waker.wake().is_err() {
                tracing::error!("autopilot: cannot wake the lockstep thread");
            }
        }
        writer.abort();
        tracing::info!("autopilot: TCP link {} closed", self.peer);
    }
}
