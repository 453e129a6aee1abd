//! The HIL link over TCP: PX4's default simulator transport (the plant listens on
//! `4560 + instance`, the autopilot connects).
//!
//! The lockstep is the same as over UDP (the crate docs); only the carrier differs:
//!
//! * frames are reassembled from the byte stream by a [`Deframer`] (a frame may be cut
//!   anywhere, garbage is skipped and never stalls the frames behind it);
//! * a step's messages, or an answer with its requests, go out in one `write` with
//!   `TCP_NODELAY` set, so that Nagle's algorithm never holds a step back for the peer's ACK;
//! * the connection is the session: the plant's restart is a new connection, and a closed
//!   connection is seen at once instead of after a silence.
//!
//! [`FrameStream`] is one connected end: non-blocking, waited for with the same
//! [`Waiter`](crate::transport::Waiter) as a UDP socket (spin, then `poll(2)`).

use crate::codec::RawFrame;
use crate::stream::{Deframer, StreamTally};
use crate::transport::{nothing_yet, wait_for};
use std::io::{self, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::os::fd::{AsRawFd, RawFd};
use std::time::{Duration, Instant};

/// Bytes read per `read` call: a few steps' worth.
const READ_CHUNK: usize = 16 * 1024;
/// Longest a send waits for room in the socket's buffer: a peer that reads nothing for this
/// long is stuck, and the bytes not sent are counted as a failed send.
pub const SEND_TIMEOUT: Duration = Duration::from_millis(200);

/// What one [`FrameStream::pull`] got.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pulled {
    /// This many complete frames (possibly none: the bytes read ended mid-frame).
    Frames(usize),
    /// Nothing to read yet.
    Nothing,
    /// The peer closed the connection (or it broke).
    Closed,
}

/// One connected end of a TCP link (module docs).
#[derive(Debug)]
pub struct FrameStream {
    stream: TcpStream,
    peer: SocketAddr,
    deframer: Deframer,
    chunk: Vec<u8>,
}

impl FrameStream {
    /// Takes a connected stream: non-blocking, `TCP_NODELAY`.
    pub fn new(stream: TcpStream) -> io::Result<Self> {
        stream.set_nodelay(true)?;
        stream.set_nonblocking(true)?;
        let peer = stream.peer_addr()?;
        Ok(Self { stream, peer, deframer: Deframer::new(), chunk: vec![0; READ_CHUNK] })
    }

    /// The address of the other end.
    pub fn peer_addr(&self) -> SocketAddr {
        self.peer
    }

    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.stream.local_addr()
    }

    /// The socket, for [`crate::transport::Waiter::wait`].
    pub fn fd(&self) -> RawFd {
        self.stream.as_raw_fd()
    }

    /// What the deframer has seen on this connection (garbage skipped, frames).
    pub fn tally(&self) -> StreamTally {
        self.deframer.tally()
    }

    /// Reads what has arrived, without waiting, and calls `on_frame` for every frame it
    /// completes.
    pub fn pull(&mut self, on_frame: impl FnMut(RawFrame<'_>)) -> Pulled {
        match self.stream.read(&mut self.chunk) {
            Ok(0) => Pulled::Closed,
            Ok(n) => {
                let before = self.deframer.tally().frames;
                self.deframer.push(&self.chunk[..n], on_frame);
                Pulled::Frames((self.deframer.tally().frames - before) as usize)
            }
            Err(e) if nothing_yet(&e) => Pulled::Nothing,
            Err(_) => Pulled::Closed,
        }
    }

    /// Writes all of `bytes` (one `write` unless the socket's buffer is full), waiting up to
    /// [`SEND_TIMEOUT`] for room.
    pub fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
        let mut sent = 0;
        let deadline = Instant::now() + SEND_TIMEOUT;
        while sent < bytes.len() {
            match self.stream.write(&bytes[sent..]) {
                Ok(0) => return Err(io::ErrorKind::WriteZero.into()),
                Ok(n) => sent += n,
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                    let left = deadline.saturating_duration_since(Instant::now());
                    if left.is_zero() {
                        return Err(io::ErrorKind::TimedOut.into());
                    }
                    wait_for(self.fd(), libc::POLLOUT, None, left)?;
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::datagram::append;
    use crate::transport::{Spin, SpinMode, Waited, Waiter};
    use mavlink::dialects::common::{MavMessage, HEARTBEAT_DATA};
    use mavlink::MavHeader;
    use std::net::TcpListener;

    #[test]
    fn frames_cross_a_connection_and_a_close_is_seen() {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let mut client = FrameStream::new(TcpStream::connect(listener.local_addr().unwrap()).unwrap()).unwrap();
        let (server, _) = listener.accept().unwrap();
        let mut server = FrameStream::new(server).unwrap();
        let mut bytes = vec![0x00, 0xFD];
        for sequence in 0..3 {
            append(
                &mut bytes,
                MavHeader { system_id: 1, component_id: 1, sequence },
                &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()),
            );
        }
        client.send(&bytes).unwrap();
        let mut waiter = Waiter::new(SpinMode::Never);
        let mut seqs = Vec::new();
        while seqs.len() < 3 {
            let fd = server.fd();
            let got = waiter.wait(
                fd,
                Duration::from_secs(5),
                Spin::Fixed(Duration::ZERO),
                || false,
                || {
                    Ok(match server.pull(|f| seqs.push(f.header.sequence)) {
                        Pulled::Nothing => None,
                        p => Some(p),
                    })
                },
            );
            assert!(matches!(got.unwrap(), Waited::Got(Pulled::Frames(_))));
        }
        assert_eq!(seqs, [0, 1, 2]);
        assert_eq!(server.tally().garbage_bytes, 2);
        assert_eq!(server.peer_addr(), client.local_addr().unwrap());
        drop(client);
        let start = Instant::now();
        loop {
            match server.pull(|_| {}) {
                Pulled::Closed => break,
                _ => assert!(start.elapsed() < Duration::from_secs(5)),
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}
