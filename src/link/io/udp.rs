//! The UDP ground-station channels, with PX4 SITL's ports.
//!
//! Instance N binds 127.0.0.1:18570+N and sends to 127.0.0.1:14550 (QGroundControl's port),
//! and binds 127.0.0.1:14580+N and sends to 127.0.0.1:14540+N (the API port of MAVSDK and
//! MAVROS; instances past 9 all use 14549, as PX4 does). Each channel answers every peer that
//! talks to it: a table of the last [`MAX_PEERS`] addresses, not one remembered address.

use std::net::{Ipv4Addr, SocketAddr, SocketAddrV4};

/// Most peers one channel remembers (the oldest is dropped first).
pub const MAX_PEERS: usize = 16;

/// PX4's GCS port (QGroundControl listens here).
pub const GCS_PORT: u16 = 14550;
/// PX4's offboard API port for instance 0 (MAVSDK, MAVROS).
pub const API_PORT: u16 = 14540;
/// PX4's local ports of the two links for instance 0.
pub const GCS_LOCAL_PORT: u16 = 18570;
pub const API_LOCAL_PORT: u16 = 14580;

/// (local port, default remote port) of the two PX4 SITL links of `instance`.
pub fn px4_ports(instance: u16) -> [(u16, u16); 2] {
    [(GCS_LOCAL_PORT + instance, GCS_PORT), (API_LOCAL_PORT + instance, API_PORT + instance.min(9))]
}

/// The loopback address with `port`.
pub fn localhost(port: u16) -> SocketAddr {
    SocketAddr::V4(SocketAddrV4::new(Ipv4Addr::LOCALHOST, port))
}

/// Where one channel sends: its default remote and every peer heard from.
#[derive(Clone, Debug)]
pub struct Peers {
    default_remote: SocketAddr,
    peers: Vec<SocketAddr>,
}

impl Peers {
    pub fn new(default_remote: SocketAddr) -> Self {
        Self { default_remote, peers: Vec::new() }
    }

    /// Remembers `from` (a peer that sent a valid frame).
    pub fn heard(&mut self, from: SocketAddr) {
        if from == self.default_remote || self.peers.contains(&from) {
            return;
        }
        if self.peers.len() >= MAX_PEERS {
            self.peers.remove(0);
        }
        self.peers.push(from);
    }

    /// The default remote, then every other peer, each once.
    pub fn targets(&self) -> impl Iterator<Item = SocketAddr> + '_ {
        std::iter::once(self.default_remote).chain(self.peers.iter().copied())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn instances_shift_the_local_and_api_ports_as_px4_does() {
        assert_eq!(px4_ports(0), [(18570, 14550), (14580, 14540)]);
        assert_eq!(px4_ports(3), [(18573, 14550), (14583, 14543)]);
        assert_eq!(px4_ports(12)[1], (14592, 14549));
    }

    #[test]
    fn the_peer_table_keeps_each_peer_once_and_forgets_the_oldest() {
        let mut p = Peers::new(localhost(14550));
        p.heard(localhost(14550));
        p.heard(localhost(40000));
        p.heard(localhost(40000));
        assert_eq!(p.targets().collect::<Vec<_>>(), vec![localhost(14550), localhost(40000)]);
        for port in 0..MAX_PEERS as u16 {
            p.heard(localhost(41000 + port));
        }
        let t: Vec<_> = p.targets().collect();
        assert_eq!(t.len(), 1 + MAX_PEERS);
        assert!(!t.contains(&localhost(40000)));
    }
}
