//! The autopilot's end of the HIL link, over UDP or TCP ([`super::sim::SimLink`] sends and
//! waits through it).
//!
//! UDP: one socket connected to the plant's address; each datagram is one unit for the link.
//!
//! TCP (`--sim tcp://HOST:PORT`, PX4's default: the plant listens, the autopilot connects):
//! until the plant listens, a connection is tried again with a back-off from
//! [`FIRST_RETRY`] up to [`MAX_RETRY`]; a connection that drops is tried again at once (a
//! restarted plant is a new connection, a new session for the link). The frames of the stream
//! ([`hil::stream`]) are cut into units for the link after every HIL_SENSOR (the last message
//! of a step) and at the end of each read, so that a unit is a step as a datagram is.

use hil::tcp::{FrameStream, Pulled};
use hil::transport::{LockstepSocket, Received, Spin, SpinMode, Waited, Waiter, Waker};
use mavlink::dialects::common::HIL_SENSOR_DATA;
use mavlink::MessageData;
use std::collections::VecDeque;
use std::fmt;
use std::io;
use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
use std::str::FromStr;
use std::time::{Duration, Instant};

/// The first wait before connecting again to a plant that does not listen yet.
pub const FIRST_RETRY: Duration = Duration::from_millis(50);
/// The longest wait between two connection attempts.
pub const MAX_RETRY: Duration = Duration::from_secs(1);
/// How long one connection attempt may take (a remote plant that does not answer).
const CONNECT_TIMEOUT: Duration = Duration::from_millis(200);

/// Where the plant is, and over what: `tcp://HOST:PORT`, `udp://HOST:PORT` or `HOST:PORT`
/// (UDP).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SimEndpoint {
    pub addr: SocketAddr,
    pub tcp: bool,
}

impl SimEndpoint {
    /// The plant at `addr` over UDP.
    pub fn udp(addr: SocketAddr) -> Self {
        Self { addr, tcp: false }
    }

    /// The plant listening at `addr` over TCP.
    pub fn tcp(addr: SocketAddr) -> Self {
        Self { addr, tcp: true }
    }
}

impl FromStr for SimEndpoint {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let (tcp, rest) = match s.split_once("://") {
            Some(("tcp", rest)) => (true, rest),
            Some(("udp", rest)) => (false, rest),
            Some((scheme, _)) => return Err(format!("`{s}`: unknown scheme {scheme}:// (use tcp:// or udp://)")),
            None => (false, s),
        };
        let addr = match rest.parse::<SocketAddr>() {
            Ok(a) => a,
            Err(_) => rest
                .to_socket_addrs()
                .map_err(|e| format!("`{s}`: {e} (use HOST:PORT)"))?
                .next()
                .ok_or_else(|| format!("`{s}`: no address"))?,
        };
        Ok(Self { addr, tcp })
    }
}

impl fmt::Display for SimEndpoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.tcp {
            write!(f, "tcp://{}", self.addr)
        } else {
            write!(f, "{}", self.addr)
        }
    }
}

/// What one [`SimWire::recv`] produced.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Got {
    /// A unit of this many bytes of frames is in the buffer.
    Unit(usize),
    /// A datagram from an address that is not the plant's.
    Foreign,
    /// A TCP connection to the plant was just made: a new session.
    Connected,
    /// Another thread has work for this one.
    Woken,
    /// Nothing.
    Idle,
}

/// The TCP end: the connection (when there is one) and the units read from it.
struct TcpClient {
    plant: SocketAddr,
    conn: Option<FrameStream>,
    waiter: Waiter,
    next_try: Instant,
    retry: Duration,
    /// Frames read and not yet handed out, and where each unit of them ends.
    frames: Vec<u8>,
    ends: VecDeque<usize>,
    taken: usize,
}

impl TcpClient {
    /// Tries to connect if it is time to.
    fn try_connect(&mut self, now: Instant) -> bool {
        if self.conn.is_some() || now < self.next_try {
            return false;
        }
        match TcpStream::connect_timeout(&self.plant, CONNECT_TIMEOUT).and_then(FrameStream::new) {
            Ok(c) => {
                self.conn = Some(c);
                self.retry = FIRST_RETRY;
                self.frames.clear();
                self.ends.clear();
                self.taken = 0;
                true
            }
            Err(_) => {
                self.next_try = Instant::now() + self.retry;
                self.retry = (self.retry * 2).min(MAX_RETRY);
                false
            }
        }
    }

    /// The next unit read, copied to `rx`.
    fn next_unit(&mut self, rx: &mut [u8]) -> Option<usize> {
        let end = self.ends.pop_front()?;
        let unit = &self.frames[self.taken..end];
        let n = unit.len().min(rx.len());
        rx[..n].copy_from_slice(&unit[..n]);
        self.taken = end;
        if self.ends.is_empty() {
            self.frames.clear();
            self.taken = 0;
        }
        Some(n)
    }

    /// Reads what has arrived into units; `Closed` drops the connection.
    fn pull(conn: &mut FrameStream, frames: &mut Vec<u8>, ends: &mut VecDeque<usize>) -> Pulled {
        let pulled = conn.pull(|f| {
            frames.extend_from_slice(f.frame);
            if f.message_id == HIL_SENSOR_DATA::ID {
                ends.push_back(frames.len());
            }
        });
        // Frames after the last HIL_SENSOR of the read are a unit of their own.
        if frames.len() > ends.back().copied().unwrap_or(0) {
            ends.push_back(frames.len());
        }
        pulled
    }

    fn recv(&mut self, rx: &mut [u8], timeout: Duration, spin: Spin, pending: impl FnMut() -> bool) -> Got {
        if let Some(n) = self.next_unit(rx) {
            return Got::Unit(n);
        }
        if self.try_connect(Instant::now()) {
            return Got::Connected;
        }
        if self.conn.is_none() {
            // Not connected: wait (wakeable) until the next attempt.
            let left = self.next_try.saturating_duration_since(Instant::now()).min(timeout);
            return match self.waiter.wait(-1, left, Spin::Fixed(Duration::ZERO), pending, || Ok(None::<()>)) {
                Ok(Waited::Woken) => Got::Woken,
                _ => Got::Idle,
            };
        }
        let Self { conn, waiter, frames, ends, .. } = self;
        let Some(c) = conn.as_mut() else { return Got::Idle };
        let fd = c.fd();
        let got = waiter.wait(fd, timeout, spin, pending, || {
            Ok(match Self::pull(c, frames, ends) {
                Pulled::Frames(0) | Pulled::Nothing => None,
                p => Some(p),
            })
        });
        match got {
            Ok(Waited::Got(Pulled::Closed)) | Err(_) => {
                // Try again at once: the plant may be back already.
                (self.conn, self.next_try, self.retry) = (None, Instant::now(), FIRST_RETRY);
                Got::Idle
            }
            Ok(Waited::Woken) => Got::Woken,
            Ok(_) => self.next_unit(rx).map_or(Got::Idle, Got::Unit),
        }
    }

    /// Takes a unit read already, or one the socket holds now (no waiting).
    fn recv_now(&mut self, rx: &mut [u8]) -> Option<usize> {
        if let Some(n) = self.next_unit(rx) {
            return Some(n);
        }
        let conn = self.conn.as_mut()?;
        if Self::pull(conn, &mut self.frames, &mut self.ends) == Pulled::Closed {
            (self.conn, self.next_try, self.retry) = (None, Instant::now(), FIRST_RETRY);
        }
        self.next_unit(rx)
    }
}

/// The autopilot's end of the link (module docs).
pub struct SimWire(Inner);

enum Inner {
    Udp { socket: LockstepSocket, plant: SocketAddr },
    Tcp(Box<TcpClient>),
}

impl SimWire {
    /// A UDP socket connected to the plant, or a TCP client that connects when the plant
    /// listens.
    pub fn open(plant: SimEndpoint, spin: SpinMode) -> io::Result<Self> {
        if plant.tcp {
            return Ok(SimWire(Inner::Tcp(Box::new(TcpClient {
                plant: plant.addr,
                conn: None,
                waiter: Waiter::new(spin),
                next_try: Instant::now(),
                retry: FIRST_RETRY,
                frames: Vec::new(),
                ends: VecDeque::new(),
                taken: 0,
            }))));
        }
        let socket = LockstepSocket::bind(SocketAddr::new(plant.addr.ip(), 0), spin)?;
        socket.connect(plant.addr)?;
        Ok(SimWire(Inner::Udp { socket, plant: plant.addr }))
    }

    /// The local address (TCP: of the connection, or unspecified before there is one).
    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        match &self.0 {
            Inner::Udp { socket, .. } => socket.local_addr(),
            Inner::Tcp(t) => match &t.conn {
                Some(c) => c.local_addr(),
                None => Ok(SocketAddr::new(std::net::Ipv4Addr::UNSPECIFIED.into(), 0)),
            },
        }
    }

    pub fn waker(&mut self) -> io::Result<Waker> {
        match &mut self.0 {
            Inner::Udp { socket, .. } => socket.waker(),
            Inner::Tcp(t) => t.waiter.waker(),
        }
    }

    pub fn spinning(&self) -> bool {
        match &self.0 {
            Inner::Udp { socket, .. } => socket.spinning(),
            Inner::Tcp(t) => t.waiter.spinning(),
        }
    }

    /// Sends `bytes` (one datagram, or one write); an error when it could not be sent.
    pub fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
        match &mut self.0 {
            Inner::Udp { socket, .. } => socket.send(bytes).map(|_| ()),
            Inner::Tcp(t) => match &mut t.conn {
                Some(c) => c.send(bytes),
                None => Err(io::ErrorKind::NotConnected.into()),
            },
        }
    }

    /// Waits up to `timeout` for the next unit from the plant.
    pub fn recv(&mut self, rx: &mut [u8], timeout: Duration, spin: Spin, pending: impl FnMut() -> bool) -> Got {
        match &mut self.0 {
            Inner::Udp { socket, plant } => match socket.recv(rx, timeout, spin, pending) {
                Ok(Received::Datagram(n, from)) if from == *plant => Got::Unit(n),
                Ok(Received::Datagram(..)) => Got::Foreign,
                Ok(Received::Woken) => Got::Woken,
                Ok(Received::TimedOut) | Err(_) => Got::Idle,
            },
            Inner::Tcp(t) => t.recv(rx, timeout, spin, pending),
        }
    }

    /// The next unit if one is already here (no waiting).
    pub fn recv_now(&mut self, rx: &mut [u8]) -> Option<usize> {
        match &mut self.0 {
            Inner::Udp { socket, plant } => match socket.try_recv(rx) {
                Ok(Some((n, from))) if from == *plant => Some(n),
                _ => None,
            },
            Inner::Tcp(t) => t.recv_now(rx),
        }
    }

    /// False while a TCP link has no connection (nothing can be sent yet).
    pub fn connected(&self) -> bool {
        match &self.0 {
            Inner::Udp { .. } => true,
            Inner::Tcp(t) => t.conn.is_some(),
        }
    }

    /// True when units already read wait to be taken (TCP: several steps in one read).
    pub fn queued(&self) -> bool {
        matches!(&self.0, Inner::Tcp(t) if !t.ends.is_empty())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_parse_with_and_without_a_scheme() {
        let a: SocketAddr = "127.0.0.1:4560".parse().unwrap();
        assert_eq!("tcp://127.0.0.1:4560".parse::<SimEndpoint>(), Ok(SimEndpoint::tcp(a)));
        assert_eq!("udp://127.0.0.1:4560".parse::<SimEndpoint>(), Ok(SimEndpoint::udp(a)));
        assert_eq!("127.0.0.1:4560".parse::<SimEndpoint>(), Ok(SimEndpoint::udp(a)));
        assert_eq!("localhost:4560".parse::<SimEndpoint>().map(|e| e.addr.port()), Ok(4560));
        assert!("serial:///dev/ttyUSB0".parse::<SimEndpoint>().is_err());
        assert!("tcp://nowhere".parse::<SimEndpoint>().is_err());
        assert_eq!(SimEndpoint::tcp(a).to_string(), "tcp://127.0.0.1:4560");
        assert_eq!(SimEndpoint::udp(a).to_string(), "127.0.0.1:4560");
    }
}
