//! The UDP ground-station channels, with PX4 SITL's ports.
//!
//! Instance N binds 127.0.0.1:18570+N and sends to 127.0.0.1:14550 (QGroundControl's port),
//! and binds 127.0.0.1:14580+N and sends to 127.0.0.1:14540+N (the API port of MAVSDK and
//! MAVROS; instances past 9 all use 14549, as PX4 does). `--gcs HOST:PORT` (repeatable)
//! replaces 127.0.0.1:14550 by its addresses. Several instances all sending to 14550 is what
//! PX4's multi-vehicle SITL does: each comes from its own local port with its own system id
//! (`MAV_SYS_ID`), and a ground station answers each vehicle at the port it came from. Each channel answers every peer that
//! talks to it: a table of up to [`MAX_PEERS`] addresses, not one remembered address.
//!
//! When the table is full, a new peer takes the place of the one silent for longest, but
//! never of an active one (heard within [`PEER_ACTIVE`] of wall time: ground stations send
//! a HEARTBEAT every second of wall time, whatever the simulation's speed). When every peer
//! is active the new one is refused (counted; its requests are still answered, since replies
//! go to the sender's address, but it gets no broadcast telemetry until a place frees up).
//! So a burst of frames from new ports can never cut off a ground station that is talking.

use std::net::{Ipv4Addr, SocketAddr, SocketAddrV4};
use std::time::{Duration, Instant};

/// Most peers one channel remembers.
pub const MAX_PEERS: usize = 16;
/// A peer heard within this much wall time is active: never evicted.
pub const PEER_ACTIVE: Duration = Duration::from_secs(5);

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

/// Where a channel with `local` port binds to reach `remotes`: the loopback address, unless a
/// remote is elsewhere (`--gcs` to a Docker host or a WSL Windows side), then every interface
/// (a socket bound to 127.0.0.1 cannot send off the machine).
pub fn bind_address(local: u16, remotes: &[SocketAddr]) -> SocketAddr {
    if remotes.iter().all(|r| r.ip().is_loopback()) {
        localhost(local)
    } else {
        SocketAddr::V4(SocketAddrV4::new(Ipv4Addr::UNSPECIFIED, local))
    }
}

/// Where one channel sends: its default remotes and every peer heard from.
#[derive(Clone, Debug)]
pub struct Peers {
    /// Always sent to, in this order (a ground station may listen there before it talks).
    defaults: Vec<SocketAddr>,
    /// Each peer and when it was last heard.
    peers: Vec<(SocketAddr, Instant)>,
    /// New peers refused because every place was held by an active one.
    pub refused: u64,
}

impl Peers {
    pub fn new(default_remote: SocketAddr) -> Self {
        Self::with_defaults(vec![default_remote])
    }

    /// A channel that always sends to each of `defaults` (duplicates dropped).
    pub fn with_defaults(mut defaults: Vec<SocketAddr>) -> Self {
        let mut seen = Vec::with_capacity(defaults.len());
        defaults.retain(|d| {
            let new = !seen.contains(d);
            seen.push(*d);
            new
        });
        Self { defaults, peers: Vec::new(), refused: 0 }
    }

    /// Remembers `from` (a peer that sent a valid frame) as heard at `now`. False when the
    /// table is full of active peers and `from` was refused (counted in [`Self::refused`]).
    pub fn heard(&mut self, from: SocketAddr, now: Instant) -> bool {
        if self.defaults.contains(&from) {
            return true;
        }
        if let Some(p) = self.peers.iter_mut().find(|(a, _)| *a == from) {
            p.1 = now;
            return true;
        }
        if self.peers.len() < MAX_PEERS {
            self.peers.push((from, now));
            return true;
        }
        let silent = self.peers.iter_mut().min_by_key(|(_, heard)| *heard);
        match silent {
            Some(p) if now.saturating_duration_since(p.1) >= PEER_ACTIVE => {
                *p = (from, now);
                true
            }
            _ => {
                self.refused += 1;
                false
            }
        }
    }

    /// The default remotes, then every other peer, each once.
    pub fn targets(&self) -> impl Iterator<Item = SocketAddr> + '_ {
        self.defaults.iter().copied().chain(self.peers.iter().map(|(a, _)| *a))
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
    fn gcs_remotes_are_each_sent_to_once_before_the_peers() {
        let t0 = Instant::now();
        let docker: SocketAddr = "172.17.0.1:14550".parse().unwrap();
        let mut p = Peers::with_defaults(vec![docker, localhost(14550), docker]);
        assert!(p.heard(docker, t0));
        assert!(p.heard(localhost(40000), t0));
        assert_eq!(p.targets().collect::<Vec<_>>(), vec![docker, localhost(14550), localhost(40000)]);
    }

    #[test]
    fn a_remote_off_the_machine_binds_every_interface() {
        assert_eq!(bind_address(18570, &[localhost(14550)]), localhost(18570));
        let wsl: SocketAddr = "192.168.1.20:14550".parse().unwrap();
        assert_eq!(bind_address(18571, &[localhost(14550), wsl]), "0.0.0.0:18571".parse().unwrap());
    }

    #[test]
    fn the_peer_table_keeps_each_peer_once() {
        let t0 = Instant::now();
        let mut p = Peers::new(localhost(14550));
        assert!(p.heard(localhost(14550), t0));
        assert!(p.heard(localhost(40000), t0));
        assert!(p.heard(localhost(40000), t0 + Duration::from_secs(1)));
        assert_eq!(p.targets().collect::<Vec<_>>(), vec![localhost(14550), localhost(40000)]);
    }

    /// The reproduction of the issue: 16 new ports in a burst used to evict a ground station.
    #[test]
    fn a_burst_of_new_ports_never_evicts_an_active_peer_and_is_refused_and_counted() {
        let t0 = Instant::now();
        let mut p = Peers::new(localhost(14550));
        let gcs = localhost(40000);
        p.heard(gcs, t0);
        let burst = t0 + Duration::from_secs(2);
        let accepted = (0..MAX_PEERS as u16 + 4).filter(|&k| p.heard(localhost(41000 + k), burst)).count();
        assert_eq!(accepted, MAX_PEERS - 1);
        assert_eq!(p.refused, 5);
        let t: Vec<_> = p.targets().collect();
        assert_eq!(t.len(), 1 + MAX_PEERS);
        assert!(t.contains(&gcs));
    }

    #[test]
    fn when_full_the_longest_silent_peer_gives_way_once_it_is_no_longer_active() {
        let t0 = Instant::now();
        let mut p = Peers::new(localhost(14550));
        for k in 0..MAX_PEERS as u16 {
            p.heard(localhost(41000 + k), t0 + Duration::from_millis(u64::from(k)));
        }
        // The first one added keeps talking; the second one is the longest silent.
        let later = t0 + PEER_ACTIVE + Duration::from_millis(1);
        p.heard(localhost(41000), later);
        assert!(p.heard(localhost(42000), later));
        let t: Vec<_> = p.targets().collect();
        assert!(t.contains(&localhost(41000)) && t.contains(&localhost(42000)));
        assert!(!t.contains(&localhost(41001)));
        assert_eq!(p.refused, 0);
        // Not yet silent long enough: refused.
        assert!(!p.heard(localhost(42001), t0 + PEER_ACTIVE));
        assert_eq!(p.refused, 1);
    }
}
