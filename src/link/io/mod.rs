//! The I/O shell of the ground-station links: one thread with a tokio `current_thread`
//! runtime. It owns every GCS socket, parses what arrives (`hil::datagram`), hands the frames
//! to the lockstep thread through a bounded queue and wakes it, encodes and sends what the
//! ground-station core put in its outboxes, and does the core's file work. It makes no
//! protocol decision of its own.
//!
//! Links: the two UDP channels of PX4 SITL ([`udp`]) and a TCP server on 127.0.0.1:5760+10·N,
//! the port ArduPilot SITL users point MAVProxy and QGroundControl at ([`tcp`]).
//!
//! Queues are bounded and never block the lockstep thread: a frame that finds its queue full
//! is dropped and counted ([`IoCounters`]), as UDP itself would drop it.
//!
//! MAVLink 2 signing ([`crate::link::ground::signing`]) happens here, on every link alike: each
//! CRC-valid frame passes the [`Gate`] before it is decoded (a refused frame is dropped,
//! counted and logged at most once a second; its sender does not enter the peer table), and
//! every outgoing frame is signed while a key is set. The key is read from its file at start
//! (`--signing-key`, no file = signing off) and replaced on SETUP_SIGNING
//! ([`Effect::SetupSigning`]), once the new file is written.
//!
//! Log download ([`logs`]) is served here, from the core's [`Effect::Logs`], so that its
//! thousands of LOG_DATA messages never pass through the lockstep thread; `--tlog` records
//! every frame of every link, both ways ([`tlog`]).

pub mod logs;
pub mod storage;
pub mod tcp;
pub mod tlog;
pub mod udp;

use super::ground::signing::{self, Refused, SecretKey, Signing};
use super::ground::{Dest, Effect, Frame, Incoming, LinkId, Outgoing, Payload, PendingAck, Route};
use crate::params::ParamStore;
use hil::codec::{for_each_raw_frame, RawFrame};
use hil::datagram::{decode, encode_into, encode_unknown_command_ack, Decoded};
use mavlink::MavHeader;
use std::collections::HashMap;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};
use tokio::sync::mpsc;

/// The ArduPilot SITL convention: instance N serves TCP on 5760 + 10·N.
pub const TCP_BASE_PORT: u16 = 5760;
/// Frames the lockstep thread has not taken yet, at most.
pub const INBOX_CAPACITY: usize = 4096;
/// Outgoing batches not yet sent, at most.
pub const OUTBOX_CAPACITY: usize = 1024;
/// Largest UDP datagram read.
const RX_BUFFER: usize = 65_536;
/// Refused frames and refused peers are logged at most this often (each line says the totals).
const REFUSAL_LOG_EVERY: Duration = Duration::from_secs(1);

/// The TCP port of `instance`, or `None` past the last port.
pub fn tcp_port(instance: u16) -> Option<u16> {
    instance.checked_mul(10).and_then(|o| TCP_BASE_PORT.checked_add(o))
}

/// What the shell hands to the lockstep thread.
#[derive(Debug)]
pub enum Inbound {
    Frame(Incoming),
    ParamsSaved {
        result: Result<(), String>,
        ack: PendingAck,
    },
    ParamsLoaded {
        result: Result<ParamStore, String>,
        ack: PendingAck,
    },
    PlanSaved {
        result: Result<(), String>,
    },
    /// The end of an [`Effect::SetupSigning`]: `Ok(on)` once the key is stored and in use.
    SigningSet {
        result: Result<bool, String>,
        route: Route,
    },
}

/// What the lockstep thread hands to the shell.
#[derive(Debug)]
pub enum ToIo {
    Frames(Vec<Outgoing>),
    Effect(Effect),
}

/// Counters of the links, readable from any thread.
#[derive(Debug, Default)]
pub struct IoCounters {
    /// Frames handed to the lockstep thread.
    pub received: AtomicU64,
    /// Datagrams without a usable frame (dropped).
    pub malformed: AtomicU64,
    /// Frames sent (one per destination).
    pub sent: AtomicU64,
    /// Frames not sent: a full socket buffer or queue, an unreachable peer.
    pub dropped: AtomicU64,
}

impl IoCounters {
    fn add(counter: &AtomicU64, n: u64) {
        counter.fetch_add(n, Ordering::Relaxed);
    }

    /// (received, malformed, sent, dropped) now.
    pub fn snapshot(&self) -> (u64, u64, u64, u64) {
        let r = |c: &AtomicU64| c.load(Ordering::Relaxed);
        (r(&self.received), r(&self.malformed), r(&self.sent), r(&self.dropped))
    }
}

/// Everything the shell needs from its caller.
pub struct IoConfig {
    pub instance: u16,
    pub system_id: u8,
    /// Where the GCS channel sends telemetry (`--gcs`, in order); empty: 127.0.0.1:14550.
    pub gcs: Vec<SocketAddr>,
    /// Wakes the lockstep thread when frames are waiting.
    pub waker: Arc<hil::transport::Waker>,
    /// The MAVLink 2 signing key file: read at start (missing: signing off), written on
    /// SETUP_SIGNING.
    pub signing_key_file: PathBuf,
    /// `--log-dir`: the logs are `<log_dir>/log/<date>/<time>.ulg`.
    pub log_dir: PathBuf,
    /// Where every frame of the links is recorded (`--tlog`).
    pub tlog: Option<tlog::Tlog>,
}

/// The signing check of every link, with its rate-limited log of refusals. One for all links
/// (one stream table: a frame accepted on one link cannot be replayed on another).
#[derive(Debug, Default)]
pub struct Gate {
    pub signing: Signing,
    last_log: Option<Instant>,
}

/// The signing time now: the wall clock (10 µs units since 2015).
fn signing_now() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, signing::timestamp_of_unix)
}

impl Gate {
    /// Whether `raw` from `from` may go on to be decoded; a refusal is counted and logged.
    pub fn admit(&mut self, raw: &RawFrame<'_>, from: SocketAddr) -> bool {
        if !self.signing.is_on() {
            return true;
        }
        let Err(why) = self.signing.check(raw, signing_now()) else { return true };
        if self.last_log.is_none_or(|t| t.elapsed() >= REFUSAL_LOG_EVERY) {
            self.last_log = Some(Instant::now());
            tracing::warn!(
                "autopilot: signing: refused message {} from {from} ({why}); refused so far: {}",
                raw.message_id,
                self.signing.refused
            );
        }
        false
    }

    /// Signs one encoded frame (nothing while signing is off).
    fn sign(&mut self, frame: &mut Vec<u8>, now: u64) {
        self.signing.sign(frame, now);
    }
}

/// The gate shared by the links (all on the I/O thread; the lock is never contended).
pub type SharedGate = Arc<Mutex<Gate>>;

/// Locks the gate; a panic elsewhere while it was held leaves it usable.
pub fn lock(gate: &SharedGate) -> std::sync::MutexGuard<'_, Gate> {
    gate.lock().unwrap_or_else(PoisonError::into_inner)
}

/// The running shell, as the lockstep thread sees it.
pub struct Io {
    pub inbox: mpsc::Receiver<Inbound>,
    outbox: mpsc::Sender<ToIo>,
    pub counters: Arc<IoCounters>,
    /// The bound endpoints, for the start-up line.
    pub endpoints: Vec<String>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Io {
    /// Binds every link (so that a port in use is an error here) and starts the shell thread.
    pub fn start(cfg: IoConfig) -> std::io::Result<Self> {
        let key = storage::load_signing_key(&cfg.signing_key_file).map_err(|e| {
            std::io::Error::new(std::io::ErrorKind::InvalidData, format!("signing key {e} (fix or delete the file)"))
        })?;
        if key.is_some() {
            tracing::info!("autopilot: MAVLink 2 signing on (key file {})", cfg.signing_key_file.display());
        }
        let (key, timestamp) = key.map_or((None, 0), |(k, t)| (Some(k), t));
        let gate = Arc::new(Mutex::new(Gate { signing: Signing::new(key, timestamp), last_log: None }));
        let mut udp = Vec::new();
        let mut endpoints = Vec::new();
        let in_use = |what: String| move |e: std::io::Error| std::io::Error::new(e.kind(), format!("{what}: {e}"));
        for (channel, (local, remote)) in udp::px4_ports(cfg.instance).into_iter().enumerate() {
            let remotes = match channel {
                0 if !cfg.gcs.is_empty() => cfg.gcs.clone(),
                _ => vec![udp::localhost(remote)],
            };
            let bind = udp::bind_address(local, &remotes);
            let socket = std::net::UdpSocket::bind(bind).map_err(in_use(format!("GCS link udp {bind}")))?;
            socket.set_nonblocking(true)?;
            let to: Vec<String> = remotes.iter().map(ToString::to_string).collect();
            endpoints.push(format!("udp {} -> {}", socket.local_addr()?, to.join(" + ")));
            udp.push((socket, udp::Peers::with_defaults(remotes)));
        }
        let port = tcp_port(cfg.instance).ok_or_else(|| {
            std::io::Error::new(std::io::ErrorKind::InvalidInput, "instance too large for a TCP port")
        })?;
        let listener = std::net::TcpListener::bind(udp::localhost(port))
            .map_err(in_use(format!("GCS link tcp 127.0.0.1:{port}")))?;
        listener.set_nonblocking(true)?;
        endpoints.push(format!("tcp {} (server)", listener.local_addr()?));
        let (inbox_tx, inbox) = mpsc::channel(INBOX_CAPACITY);
        let (outbox, outbox_rx) = mpsc::channel(OUTBOX_CAPACITY);
        let (log_work, log_rx) = mpsc::channel(logs::WORK_QUEUE);
        let counters = Arc::new(IoCounters::default());
        let shell = Shell {
            inbox: inbox_tx,
            waker: cfg.waker,
            counters: Arc::clone(&counters),
            header: MavHeader {
                system_id: u32::from(cfg.system_id),
                component_id: super::ground::COMPONENT_ID,
                sequence: 0,
            },
            peers: Vec::new(),
            conns: HashMap::new(),
            tx: Vec::with_capacity(300),
            gate,
            signing_key_file: cfg.signing_key_file,
            last_peer_log: None,
            logs: logs::LogServer::new(&cfg.log_dir, log_work),
            tlog: cfg.tlog,
        };
        let thread = std::thread::Builder::new()
            .name("gcs-io".into())
            .spawn(move || shell.run(udp, listener, outbox_rx, log_rx))?;
        Ok(Self { inbox, outbox, counters, endpoints, thread: Some(thread) })
    }

    /// Queues frames for sending (dropped and counted if the shell is that far behind).
    pub fn send(&self, frames: Vec<Outgoing>) {
        let n = frames.len() as u64;
        if n > 0 && self.outbox.try_send(ToIo::Frames(frames)).is_err() {
            IoCounters::add(&self.counters.dropped, n);
        }
    }

    /// Queues file work. Refused only when the shell has stopped.
    pub fn effect(&self, effect: Effect) -> Result<(), Effect> {
        self.outbox.try_send(ToIo::Effect(effect)).map_err(|e| match e.into_inner() {
            ToIo::Effect(e) => e,
            ToIo::Frames(_) => unreachable!("an effect was sent"),
        })
    }

    /// Sends what is queued, stops the shell and waits for it.
    pub fn shutdown(mut self) {
        let thread = self.thread.take();
        drop(self);
        if let Some(t) = thread {
            if t.join().is_err() {
                tracing::error!("autopilot: the GCS I/O thread panicked");
            }
        }
    }
}

/// The largest datagram the frames of one destination are packed into: below any Ethernet
/// MTU, so a packed datagram is never fragmented on a real network either.
pub const MAX_DATAGRAM: usize = 1400;

/// One destination of outgoing frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Target {
    Udp(u8, SocketAddr),
    Tcp(SocketAddr),
}

/// The frames of one batch, per destination, in order.
#[derive(Default)]
struct Packer {
    /// (destination, packed frames, how many).
    buffers: Vec<(Target, Vec<u8>, u64)>,
}

impl Packer {
    /// Adds `frame` for `target`, handing a full buffer to `deliver` first.
    fn push(&mut self, target: Target, frame: &[u8], deliver: &mut impl FnMut(Target, &[u8], u64)) {
        let i = match self.buffers.iter().position(|(t, _, _)| *t == target) {
            Some(i) => i,
            None => {
                self.buffers.push((target, Vec::with_capacity(MAX_DATAGRAM), 0));
                self.buffers.len() - 1
            }
        };
        let (_, buf, n) = &mut self.buffers[i];
        if !buf.is_empty() && buf.len() + frame.len() > MAX_DATAGRAM {
            deliver(target, buf, *n);
            buf.clear();
            *n = 0;
        }
        buf.extend_from_slice(frame);
        *n += 1;
    }

    /// Hands every non-empty buffer to `deliver`.
    fn finish(&mut self, deliver: &mut impl FnMut(Target, &[u8], u64)) {
        for (target, buf, n) in &self.buffers {
            if !buf.is_empty() {
                deliver(*target, buf, *n);
            }
        }
        self.buffers.clear();
    }
}

/// The shell's state on its own thread.
struct Shell {
    inbox: mpsc::Sender<Inbound>,
    waker: Arc<hil::transport::Waker>,
    counters: Arc<IoCounters>,
    header: MavHeader,
    peers: Vec<udp::Peers>,
    /// Open TCP connections by remote address: the queue of their writer task.
    conns: HashMap<SocketAddr, mpsc::Sender<Arc<[u8]>>>,
    tx: Vec<u8>,
    gate: SharedGate,
    signing_key_file: PathBuf,
    last_peer_log: Option<Instant>,
    logs: logs::LogServer,
    tlog: Option<tlog::Tlog>,
}

impl Shell {
    fn run(
        mut self,
        udp: Vec<(std::net::UdpSocket, udp::Peers)>,
        listener: std::net::TcpListener,
        mut outbox: mpsc::Receiver<ToIo>,
        mut log_work: mpsc::Receiver<logs::LogWork>,
    ) {
        let rt = match tokio::runtime::Builder::new_current_thread().enable_io().build() {
            Ok(rt) => rt,
            Err(e) => return tracing::error!("autopilot: cannot start the GCS I/O runtime: {e}"),
        };
        rt.block_on(async move {
            let mut sockets = Vec::new();
            for (s, peers) in udp {
                match tokio::net::UdpSocket::from_std(s) {
                    Ok(s) => sockets.push(s),
                    Err(e) => return tracing::error!("autopilot: GCS UDP link: {e}"),
                }
                self.peers.push(peers);
            }
            let listener = match tokio::net::TcpListener::from_std(listener) {
                Ok(l) => l,
                Err(e) => return tracing::error!("autopilot: GCS TCP link: {e}"),
            };
            let (closed_tx, mut closed) = mpsc::channel::<SocketAddr>(16);
            let (mut buf0, mut buf1) = (vec![0u8; RX_BUFFER], vec![0u8; RX_BUFFER]);
            let [gcs, api] = &sockets[..] else { unreachable!("two PX4 links are bound") };
            loop {
                tokio::select! {
                    r = gcs.recv_from(&mut buf0) => if let Ok((n, from)) = r { self.datagram(0, &buf0[..n], from) },
                    r = api.recv_from(&mut buf1) => if let Ok((n, from)) = r { self.datagram(1, &buf1[..n], from) },
                    r = listener.accept() => if let Ok((stream, peer)) = r { self.accept(stream, peer, closed_tx.clone()) },
                    Some(peer) = closed.recv() => { self.conns.remove(&peer); }
                    Some(work) = log_work.recv() => { let frames = self.logs.done(work); self.send(&sockets, frames) }
                    msg = outbox.recv() => match msg {
                        Some(ToIo::Frames(frames)) => self.send(&sockets, frames),
                        Some(ToIo::Effect(Effect::Logs(request))) => {
                            let frames = self.logs.request(request);
                            self.send(&sockets, frames);
                        }
                        Some(ToIo::Effect(e)) => self.effect(e),
                        None => break,
                    },
                }
            }
            self.report();
        });
    }

    /// The refusals of the whole run, in one line at the end.
    fn report(&self) {
        let refused: Refused = lock(&self.gate).signing.refused;
        let peers: u64 = self.peers.iter().map(|p| p.refused).sum();
        tracing::info!("autopilot: GCS links stopped; signing refused: {refused}; new peers refused: {peers}");
    }

    /// Hands a frame to the lockstep thread.
    fn deliver(&self, inbound: Inbound) {
        if self.inbox.try_send(inbound).is_err() {
            IoCounters::add(&self.counters.dropped, 1);
        } else {
            IoCounters::add(&self.counters.received, 1);
        }
    }

    fn wake(&self) {
        if self.waker.wake().is_err() {
            tracing::error!("autopilot: cannot wake the lockstep thread");
        }
    }

    /// One datagram from UDP channel `channel`: each frame passes the signing gate, then is
    /// decoded and handed over. A sender with at least one frame handed over enters the
    /// channel's peer table.
    fn datagram(&mut self, channel: u8, bytes: &[u8], from: SocketAddr) {
        let route = Route { link: LinkId::Udp(channel), peer: from };
        let (mut delivered, mut refused) = (0usize, 0usize);
        let mut recorded = tlog::TlogBatch::default();
        {
            let mut gate = lock(&self.gate);
            for_each_raw_frame(bytes, |raw| {
                if self.tlog.is_some() {
                    recorded.push(raw.frame);
                }
                if !gate.admit(&raw, from) {
                    refused += 1;
                    return;
                }
                let incoming = match decode(&raw) {
                    Decoded::Message(header, m) => Incoming::message(route, header, m),
                    Decoded::UnknownCommand(u) => {
                        Incoming { route, header: u.header, payload: Payload::UnknownCommand(u) }
                    }
                    Decoded::Rejected => return,
                };
                delivered += 1;
                self.deliver(Inbound::Frame(incoming));
            });
        }
        if let Some(t) = &self.tlog {
            t.record(recorded);
        }
        if delivered == 0 {
            // Refused frames are counted by the gate; anything else held nothing usable.
            if refused == 0 {
                IoCounters::add(&self.counters.malformed, 1);
            }
            return;
        }
        let peers = &mut self.peers[usize::from(channel)];
        if !peers.heard(from, Instant::now()) && self.last_peer_log.is_none_or(|t| t.elapsed() >= REFUSAL_LOG_EVERY) {
            self.last_peer_log = Some(Instant::now());
            tracing::warn!(
                "autopilot: GCS link udp {channel}: peer table full of active peers, {from} gets no telemetry \
                 (refused so far: {})",
                peers.refused
            );
        }
        self.wake();
    }

    fn accept(&mut self, stream: tokio::net::TcpStream, peer: SocketAddr, closed: mpsc::Sender<SocketAddr>) {
        let (tx, rx) = mpsc::channel(tcp::WRITE_QUEUE);
        self.conns.insert(peer, tx);
        let link = tcp::Connection {
            peer,
            inbox: self.inbox.clone(),
            waker: Arc::clone(&self.waker),
            counters: Arc::clone(&self.counters),
            gate: Arc::clone(&self.gate),
            tlog: self.tlog.clone(),
        };
        tokio::spawn(async move {
            link.serve(stream, rx).await;
            // The main loop may already be gone at shutdown: nothing left to tell then.
            if closed.send(peer).await.is_err() {
                tracing::debug!("autopilot: TCP link {peer} closed after shutdown");
            }
        });
    }

    /// Encodes each frame once and sends it to its destinations, packing the frames of one
    /// destination into as few datagrams as fit ([`MAX_DATAGRAM`]): every MAVLink reader
    /// parses several frames per datagram, and each datagram saved is a system call and a
    /// trip through the network stack (the telemetry of a 100x lockstep is thousands of
    /// messages per second).
    fn send(&mut self, sockets: &[tokio::net::UdpSocket], frames: Vec<Outgoing>) {
        let mut packer = Packer::default();
        let mut deliver = |target: Target, bytes: &[u8], n: u64| {
            let sent = match target {
                Target::Udp(ch, to) => sockets.get(usize::from(ch)).is_some_and(|s| s.try_send_to(bytes, to).is_ok()),
                Target::Tcp(peer) => self.conns.get(&peer).is_some_and(|c| c.try_send(bytes.into()).is_ok()),
            };
            IoCounters::add(if sent { &self.counters.sent } else { &self.counters.dropped }, n);
        };
        let mut targets = Vec::new();
        let gate = Arc::clone(&self.gate);
        let mut gate = lock(&gate);
        let now = if gate.signing.is_on() { signing_now() } else { 0 };
        let mut recorded = tlog::TlogBatch::default();
        for out in frames {
            let header = self.header;
            self.header.sequence = self.header.sequence.wrapping_add(1);
            match &out.frame {
                Frame::Message(m) => encode_into(&mut self.tx, header, m),
                Frame::UnknownCommandAck { command, result, target } => {
                    self.tx = encode_unknown_command_ack(header, *command, *result, *target);
                }
            }
            gate.sign(&mut self.tx, now);
            targets.clear();
            match out.dest {
                Dest::All => {
                    for (ch, peers) in self.peers.iter().enumerate() {
                        targets.extend(peers.targets().map(|to| Target::Udp(ch as u8, to)));
                    }
                    targets.extend(self.conns.keys().map(|&peer| Target::Tcp(peer)));
                }
                Dest::Reply(Route { link: LinkId::Udp(ch), peer }) => targets.push(Target::Udp(ch, peer)),
                Dest::Reply(Route { link: LinkId::Tcp, peer }) => targets.push(Target::Tcp(peer)),
            }
            // A frame with no one to go to (no peer yet) never reaches a link: not recorded.
            if self.tlog.is_some() && !targets.is_empty() {
                recorded.push(&self.tx);
            }
            for &t in &targets {
                packer.push(t, &self.tx, &mut deliver);
            }
        }
        packer.finish(&mut deliver);
        if let Some(t) = &self.tlog {
            t.record(recorded);
        }
    }

    /// File work on tokio's blocking pool; the result goes back to the lockstep thread.
    fn effect(&self, effect: Effect) {
        let inbox = self.inbox.clone();
        let waker = Arc::clone(&self.waker);
        let gate = Arc::clone(&self.gate);
        let key_file = self.signing_key_file.clone();
        tokio::task::spawn_blocking(move || {
            let inbound = match effect {
                Effect::SaveParams { params, path, ack } => {
                    Inbound::ParamsSaved { result: storage::save(&params, &path), ack }
                }
                Effect::LoadParams { params, path, ack } => {
                    Inbound::ParamsLoaded { result: storage::load(*params, &path), ack }
                }
                Effect::SavePlan { path, text } => Inbound::PlanSaved { result: storage::save_plan(&path, &text) },
                Effect::SetupSigning { key, timestamp, route } => {
                    Inbound::SigningSet { result: set_signing(&gate, &key_file, key, timestamp), route }
                }
                // Served by the shell's loop ([`logs`]), which answers the client itself.
                Effect::Logs(_) => return,
            };
            // The queue only refuses when the lockstep thread has gone: the ack has no one to go to.
            if inbox.blocking_send(inbound).is_ok() && waker.wake().is_err() {
                tracing::error!("autopilot: cannot wake the lockstep thread");
            }
        });
    }
}

/// One key change at a time (file and links), whatever the order the blocking pool runs them.
static KEY_CHANGE: Mutex<()> = Mutex::new(());

/// Stores the signing key (or removes the file), then switches every link to it.
fn set_signing(
    gate: &SharedGate,
    path: &std::path::Path,
    key: Option<SecretKey>,
    timestamp: u64,
) -> Result<bool, String> {
    let _one_at_a_time = KEY_CHANGE.lock().unwrap_or_else(PoisonError::into_inner);
    storage::save_signing_key(path, key.as_ref(), timestamp)?;
    let on = key.is_some();
    lock(gate).signing.set_key(key, timestamp);
    tracing::info!("autopilot: MAVLink 2 signing {} (key file {})", if on { "on" } else { "off" }, path.display());
    Ok(on)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_packed_per_destination_in_order_and_below_the_limit() {
        let a = Target::Udp(0, udp::localhost(1));
        let b = Target::Tcp(udp::localhost(2));
        let mut sent: Vec<(Target, Vec<u8>, u64)> = Vec::new();
        let mut deliver = |t: Target, bytes: &[u8], n: u64| sent.push((t, bytes.to_vec(), n));
        let mut p = Packer::default();
        for k in 0..100u8 {
            p.push(a, &[k; 60], &mut deliver);
            if k % 10 == 0 {
                p.push(b, &[k; 10], &mut deliver);
            }
        }
        p.finish(&mut deliver);
        let to_a: Vec<_> = sent.iter().filter(|(t, _, _)| *t == a).collect();
        assert!(to_a.iter().all(|(_, bytes, _)| bytes.len() <= MAX_DATAGRAM));
        assert_eq!(to_a.iter().map(|(_, _, n)| n).sum::<u64>(), 100);
        assert_eq!(to_a.len(), 100usize.div_ceil(MAX_DATAGRAM / 60));
        let order: Vec<u8> = to_a.iter().flat_map(|(_, bytes, _)| bytes.chunks(60).map(|c| c[0])).collect();
        assert_eq!(order, (0..100).collect::<Vec<u8>>());
        let to_b: Vec<_> = sent.iter().filter(|(t, _, _)| *t == b).collect();
        assert_eq!((to_b.len(), to_b[0].2), (1, 10));
    }
}
