//! The plant's end of the link, over UDP or TCP: what [`crate::link::LockstepServer`] sends
//! through and waits on.
//!
//! UDP: one socket; the peer is an address (the server's peer rules decide who it is).
//!
//! TCP: a listener and at most one connection, the peer. A connection that arrives while the
//! peer is alive is accepted and closed at once, and counted as `refused`; once the peer is
//! gone (its connection closed, or silent for the peer timeout) the next connection takes
//! over. Frames are reassembled from the stream ([`hil::stream`]); the server sees the
//! complete frames of each read as one datagram.

use hil::tcp::{FrameStream, Pulled};
use hil::transport::{LockstepSocket, Received, Spin, SpinMode, Waited, Waiter, MAX_BATCH};
use std::io;
use std::net::{SocketAddr, TcpListener};
use std::os::fd::AsRawFd;
use std::time::{Duration, Instant};

/// The carrier of the HIL link.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Transport {
    /// Datagrams (the default).
    #[default]
    Udp,
    /// PX4's default simulator transport: the plant listens, the autopilot connects.
    Tcp,
}

impl std::str::FromStr for Transport {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "udp" => Ok(Transport::Udp),
            "tcp" => Ok(Transport::Tcp),
            other => Err(format!("transport `{other}`: use udp or tcp")),
        }
    }
}

/// How often a connected TCP plant looks for a new connection (to refuse it, or to let it take
/// over from a silent peer) while it waits for answers.
const ACCEPT_EVERY: Duration = Duration::from_millis(20);

/// What one [`Wire::receive`] produced.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Incoming {
    /// `n` bytes of frames from `src` in the buffer.
    Datagram(usize, SocketAddr),
    /// A new TCP connection from this address is the peer now.
    Connected(SocketAddr),
    /// The peer's TCP connection closed.
    Closed,
}

/// The TCP end: the listener and the peer's connection.
pub struct TcpWire {
    listener: TcpListener,
    conn: Option<FrameStream>,
    waiter: Waiter,
    last_accept: Option<Instant>,
    /// Connections refused while the peer was alive.
    pub refused: u64,
    /// Garbage runs seen in the peer's streams (resynchronizations), not yet reported.
    garbage: u64,
}

/// The plant's end of the link (module docs).
pub enum Wire {
    Udp(LockstepSocket),
    Tcp(TcpWire),
}

impl Wire {
    /// Binds (UDP) or listens on (TCP) `addr`.
    pub fn bind(addr: SocketAddr, transport: Transport, spin: SpinMode) -> io::Result<Self> {
        Ok(match transport {
            Transport::Udp => Wire::Udp(LockstepSocket::bind(addr, spin)?),
            Transport::Tcp => {
                let listener = TcpListener::bind(addr)?;
                listener.set_nonblocking(true)?;
                Wire::Tcp(TcpWire {
                    listener,
                    conn: None,
                    waiter: Waiter::new(spin),
                    last_accept: None,
                    refused: 0,
                    garbage: 0,
                })
            }
        })
    }

    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        match self {
            Wire::Udp(s) => s.local_addr(),
            Wire::Tcp(t) => t.listener.local_addr(),
        }
    }

    /// Connections refused while the peer was alive (TCP).
    pub fn refused(&self) -> u64 {
        match self {
            Wire::Udp(_) => 0,
            Wire::Tcp(t) => t.refused,
        }
    }

    /// Garbage runs of the stream since the last call (TCP; UDP counts garbage datagrams).
    pub fn take_garbage(&mut self) -> u64 {
        match self {
            Wire::Udp(_) => 0,
            Wire::Tcp(t) => std::mem::take(&mut t.garbage),
        }
    }

    /// Sends a step (`bytes`, cut into datagrams at `ends` when `split`) to `peer`: over TCP
    /// the whole step in one write to the connection (nothing without one).
    pub fn send_step(&mut self, bytes: &[u8], ends: &[usize], split: bool, peer: SocketAddr) -> io::Result<()> {
        match self {
            Wire::Udp(socket) if split => {
                let mut start = 0;
                let slices: Vec<&[u8]> = ends
                    .iter()
                    .map(|&end| {
                        let s = &bytes[start..end];
                        start = end;
                        s
                    })
                    .collect();
                slices.chunks(MAX_BATCH).try_for_each(|batch| socket.send_batch(batch, peer))
            }
            Wire::Udp(socket) => socket.send_to(bytes, peer).map(|_| ()),
            Wire::Tcp(t) => match &mut t.conn {
                Some(c) => c.send(bytes),
                None => Ok(()),
            },
        }
    }

    /// Waits up to `timeout` for the peer. `peer_alive` says whether a new TCP connection
    /// must be refused (true) or becomes the peer.
    pub fn receive(
        &mut self,
        rx: &mut [u8],
        timeout: Duration,
        spin: Spin,
        peer_alive: bool,
    ) -> io::Result<Option<Incoming>> {
        match self {
            Wire::Udp(socket) => Ok(match socket.recv(rx, timeout, spin, || false)? {
                Received::Datagram(n, src) => Some(Incoming::Datagram(n, src)),
                Received::Woken | Received::TimedOut => None,
            }),
            Wire::Tcp(t) => t.receive(rx, timeout, spin, peer_alive),
        }
    }
}

impl TcpWire {
    /// A pending connection: refused while the peer is alive, else the new peer.
    fn accept(&mut self, peer_alive: bool) -> io::Result<Option<Incoming>> {
        self.last_accept = Some(Instant::now());
        loop {
            let (stream, src) = match self.listener.accept() {
                Ok(s) => s,
                Err(e) if matches!(e.kind(), io::ErrorKind::WouldBlock | io::ErrorKind::Interrupted) => {
                    return Ok(None)
                }
                // A connection reset before it was accepted, say: not the listener's fault.
                Err(_) => return Ok(None),
            };
            if peer_alive && self.conn.is_some() {
                self.refused += 1;
                crate::link::note(&format!("sitl: refused TCP connection from {src}: the link belongs to a live peer"));
                drop(stream);
                continue;
            }
            match FrameStream::new(stream) {
                Ok(c) => {
                    self.conn = Some(c);
                    return Ok(Some(Incoming::Connected(src)));
                }
                Err(e) => crate::link::note(&format!("sitl: TCP connection from {src} failed: {e}")),
            }
        }
    }

    fn receive(
        &mut self,
        rx: &mut [u8],
        timeout: Duration,
        spin: Spin,
        peer_alive: bool,
    ) -> io::Result<Option<Incoming>> {
        if self.conn.is_none() || self.last_accept.is_none_or(|t| t.elapsed() >= ACCEPT_EVERY) {
            if let Some(event) = self.accept(peer_alive)? {
                return Ok(Some(event));
            }
        }
        let Some(conn) = self.conn.as_mut() else {
            // No peer: wait for a connection.
            let fd = self.listener.as_raw_fd();
            let timeout = timeout.min(ACCEPT_EVERY);
            self.waiter.wait(fd, timeout, Spin::Fixed(Duration::ZERO), || false, || Ok(None::<()>))?;
            return self.accept(peer_alive);
        };
        let fd = conn.fd();
        let mut n = 0;
        let garbage_before = conn.tally().resyncs;
        let got = self.waiter.wait(
            fd,
            timeout,
            spin,
            || false,
            || {
                let pulled = conn.pull(|f| {
                    if let Some(dst) = rx.get_mut(n..n + f.frame.len()) {
                        dst.copy_from_slice(f.frame);
                        n += f.frame.len();
                    }
                });
                Ok(match pulled {
                    Pulled::Frames(0) | Pulled::Nothing => None,
                    p => Some(p),
                })
            },
        )?;
        self.garbage += conn.tally().resyncs - garbage_before;
        Ok(match got {
            Waited::Got(Pulled::Closed) => {
                let peer = conn.peer_addr();
                self.conn = None;
                crate::link::note(&format!("sitl: TCP connection from {peer} closed"));
                Some(Incoming::Closed)
            }
            Waited::Got(_) if n > 0 => Some(Incoming::Datagram(n, conn.peer_addr())),
            _ => None,
        })
    }
}
