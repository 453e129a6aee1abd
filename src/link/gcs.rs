//! Ground-station links with PX4's SITL conventions: one socket sends to 127.0.0.1:14550 (GCS),
//! another to 127.0.0.1:14540 (API/offboard, 14540 + instance), and each answers every peer
//! that talks to it: a peer table, not one remembered address.

use super::frame::{encode_into, encode_raw_command_ack, parse_datagram, UnknownCommand};
use mavlink::dialects::common::*;
use mavlink::MavHeader;
use std::net::{Ipv4Addr, SocketAddr, SocketAddrV4, UdpSocket};

/// Local and default remote ports of the two PX4 SITL links for `instance`.
pub fn px4_ports(instance: u16) -> [(u16, u16); 2] {
    [(18570 + instance, 14550), (14580 + instance, 14540 + instance.min(9))]
}

/// One UDP socket with its default remote and the peers that talked to it.
pub struct Channel {
    socket: UdpSocket,
    default_remote: SocketAddr,
    peers: Vec<SocketAddr>,
}

impl Channel {
    fn targets(&self) -> impl Iterator<Item = &SocketAddr> {
        std::iter::once(&self.default_remote).chain(self.peers.iter().filter(move |p| **p != self.default_remote))
    }
}

/// What arrived: a decoded message, or a command the dialect does not know.
#[derive(Debug)]
#[allow(clippy::large_enum_variant)] // built and consumed at once, never stored in bulk
pub enum Payload {
    Message(MavMessage),
    UnknownCommand(UnknownCommand),
}

/// A received frame and the channel/peer it came from.
#[derive(Debug)]
pub struct Incoming {
    pub channel: usize,
    pub from: SocketAddr,
    pub header: MavHeader,
    pub payload: Payload,
}

/// Counters of the GCS links.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GcsCounters {
    pub received: u64,
    pub malformed: u64,
    pub sent: u64,
}

/// All GCS channels of the vehicle.
pub struct GcsLink {
    channels: Vec<Channel>,
    header: MavHeader,
    tx: Vec<u8>,
    rx: Vec<u8>,
    pub counters: GcsCounters,
}

/// Most peers one channel remembers (oldest dropped first).
const MAX_PEERS: usize = 16;

impl GcsLink {
    /// Binds the PX4 ports of `instance` on 127.0.0.1.
    pub fn bind(instance: u16, system_id: u8) -> std::io::Result<Self> {
        let mut channels = Vec::new();
        for (local, remote) in px4_ports(instance) {
            let socket = UdpSocket::bind(SocketAddrV4::new(Ipv4Addr::LOCALHOST, local))?;
            socket.set_nonblocking(true)?;
            let default_remote = SocketAddr::V4(SocketAddrV4::new(Ipv4Addr::LOCALHOST, remote));
            channels.push(Channel { socket, default_remote, peers: Vec::new() });
        }
        Ok(Self {
            channels,
            header: MavHeader { system_id: system_id as u32, component_id: 1, sequence: 0 },
            tx: Vec::with_capacity(300),
            rx: vec![0; 4096],
            counters: GcsCounters::default(),
        })
    }

    /// The channels' sockets, for waiting on them together with the simulator link.
    pub fn raw_fds(&self) -> Vec<std::os::fd::RawFd> {
        self.channels.iter().map(|c| std::os::fd::AsRawFd::as_raw_fd(&c.socket)).collect()
    }

    /// Local addresses of the channels.
    pub fn local_addrs(&self) -> Vec<SocketAddr> {
        self.channels.iter().filter_map(|c| c.socket.local_addr().ok()).collect()
    }

    fn encode(&mut self, msg: &MavMessage) {
        let h = self.header;
        self.header.sequence = self.header.sequence.wrapping_add(1);
        encode_into(&mut self.tx, h, msg);
    }

    /// Sends to every default remote and every peer of every channel.
    pub fn broadcast(&mut self, msg: &MavMessage) {
        self.encode(msg);
        for c in &self.channels {
            for t in c.targets() {
                if c.socket.send_to(&self.tx, t).is_ok() {
                    self.counters.sent += 1;
                }
            }
        }
    }

    /// Sends to one peer on one channel.
    pub fn send_to(&mut self, channel: usize, to: SocketAddr, msg: &MavMessage) {
        self.encode(msg);
        if let Some(c) = self.channels.get(channel) {
            if c.socket.send_to(&self.tx, to).is_ok() {
                self.counters.sent += 1;
            }
        }
    }

    /// A COMMAND_ACK for a raw command id (one the dialect has no enum value for).
    pub fn send_raw_ack(&mut self, channel: usize, to: SocketAddr, command: u16, result: u8, target: (u8, u8)) {
        let h = self.header;
        self.header.sequence = self.header.sequence.wrapping_add(1);
        let bytes = encode_raw_command_ack(h, command, result, target.0, target.1);
        if let Some(c) = self.channels.get(channel) {
            if c.socket.send_to(&bytes, to).is_ok() {
                self.counters.sent += 1;
            }
        }
    }

    /// A STATUSTEXT to everyone (text cut to 50 bytes).
    pub fn status_text(&mut self, severity: MavSeverity, text: &str) {
        let mut bytes = [0u8; 50];
        for (b, c) in bytes.iter_mut().zip(text.bytes()) {
            *b = c;
        }
        self.broadcast(&MavMessage::STATUSTEXT(STATUSTEXT_DATA { severity, text: bytes.into(), id: 0, chunk_seq: 0 }));
    }

    /// Drains every channel without blocking. Malformed datagrams are counted and dropped.
    pub fn poll(&mut self) -> Vec<Incoming> {
        let mut out = Vec::new();
        for (i, c) in self.channels.iter_mut().enumerate() {
            while let Ok((n, from)) = c.socket.recv_from(&mut self.rx) {
                let d = parse_datagram(&self.rx[..n]);
                if d.is_malformed() {
                    self.counters.malformed += 1;
                    continue;
                }
                if !c.peers.contains(&from) {
                    if c.peers.len() >= MAX_PEERS {
                        c.peers.remove(0);
                    }
                    c.peers.push(from);
                }
                for (header, message) in d.frames {
                    self.counters.received += 1;
                    out.push(Incoming { channel: i, from, header, payload: Payload::Message(message) });
                }
                for u in d.unknown_commands {
                    self.counters.received += 1;
                    out.push(Incoming { channel: i, from, header: u.header, payload: Payload::UnknownCommand(u) });
                }
            }
        }
        out
    }
}
