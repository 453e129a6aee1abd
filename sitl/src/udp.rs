//! Batched UDP sends and CPU pinning: the two system-level tricks of the hot path.
//!
//! A lockstep step is 3-4 datagrams. Sent one `sendto` at a time, each datagram can wake the
//! blocked autopilot, which then runs, reads one datagram and blocks again: up to eight
//! context switches per step. [`send_batch`] hands all of a step's datagrams to the kernel in
//! one `sendmmsg(2)` on Linux (each still its own datagram, in order), so the autopilot
//! wakes once with the whole step queued. Elsewhere it falls back to a `send_to` loop.
//!
//! [`pin_to_cpu`] (`--cpu N`): on a VM, a wake-up across vCPUs costs tens of µs; keeping the
//! plant and the autopilot on one core is what makes ≫100× real time possible.

use std::io;
use std::net::{SocketAddr, UdpSocket};

/// Most datagrams sent by one [`send_batch`] call.
pub const MAX_BATCH: usize = 8;

/// Sends each slice of `datagrams` (at most [`MAX_BATCH`]) as its own datagram to `peer`, in
/// order.
#[cfg(target_os = "linux")]
pub fn send_batch(socket: &UdpSocket, datagrams: &[&[u8]], peer: SocketAddr) -> io::Result<()> {
    use std::os::fd::AsRawFd;
    assert!(datagrams.len() <= MAX_BATCH, "at most {MAX_BATCH} datagrams per batch");
    let addr = RawAddr::new(peer);
    // SAFETY: all-zero is a valid value for these plain C structs.
    let mut iov: [libc::iovec; MAX_BATCH] = unsafe { std::mem::zeroed() };
    let mut hdrs: [libc::mmsghdr; MAX_BATCH] = unsafe { std::mem::zeroed() };
    for (i, d) in datagrams.iter().enumerate() {
        iov[i] = libc::iovec { iov_base: d.as_ptr() as *mut libc::c_void, iov_len: d.len() };
        let h = &mut hdrs[i].msg_hdr;
        h.msg_name = addr.ptr() as *mut libc::c_void;
        h.msg_namelen = addr.len;
        h.msg_iov = &mut iov[i];
        h.msg_iovlen = 1;
    }
    let mut sent = 0;
    while sent < datagrams.len() {
        // SAFETY: `hdrs[sent..n]` point into `iov`, `addr` and `datagrams`, which outlive the
        // call; the kernel only reads them (and writes `msg_len`).
        let r = unsafe {
            libc::sendmmsg(socket.as_raw_fd(), hdrs[sent..].as_mut_ptr(), (datagrams.len() - sent) as libc::c_uint, 0)
        };
        if r < 0 {
            let e = io::Error::last_os_error();
            if e.kind() == io::ErrorKind::Interrupted {
                continue;
            }
            return Err(e);
        }
        sent += r as usize;
    }
    Ok(())
}

/// Portable fallback: one `send_to` per datagram.
#[cfg(not(target_os = "linux"))]
pub fn send_batch(socket: &UdpSocket, datagrams: &[&[u8]], peer: SocketAddr) -> io::Result<()> {
    for d in datagrams {
        socket.send_to(d, peer)?;
    }
    Ok(())
}

/// A socket address in C layout.
#[cfg(target_os = "linux")]
struct RawAddr {
    v4: libc::sockaddr_in,
    v6: libc::sockaddr_in6,
    is_v6: bool,
    len: libc::socklen_t,
}

#[cfg(target_os = "linux")]
impl RawAddr {
    fn new(a: SocketAddr) -> Self {
        // SAFETY: all-zero is a valid sockaddr_in / sockaddr_in6.
        let mut v4: libc::sockaddr_in = unsafe { std::mem::zeroed() };
        let mut v6: libc::sockaddr_in6 = unsafe { std::mem::zeroed() };
        match a {
            SocketAddr::V4(a) => {
                v4.sin_family = libc::AF_INET as libc::sa_family_t;
                v4.sin_port = a.port().to_be();
                v4.sin_addr = libc::in_addr { s_addr: u32::from_ne_bytes(a.ip().octets()) };
                Self { v4, v6, is_v6: false, len: std::mem::size_of::<libc::sockaddr_in>() as libc::socklen_t }
            }
            SocketAddr::V6(a) => {
                v6.sin6_family = libc::AF_INET6 as libc::sa_family_t;
                v6.sin6_port = a.port().to_be();
                v6.sin6_addr = libc::in6_addr { s6_addr: a.ip().octets() };
                v6.sin6_flowinfo = a.flowinfo();
                v6.sin6_scope_id = a.scope_id();
                Self { v4, v6, is_v6: true, len: std::mem::size_of::<libc::sockaddr_in6>() as libc::socklen_t }
            }
        }
    }

    fn ptr(&self) -> *const libc::c_void {
        if self.is_v6 {
            &self.v6 as *const _ as *const libc::c_void
        } else {
            &self.v4 as *const _ as *const libc::c_void
        }
    }
}

/// Pins the calling thread to CPU `cpu` (Linux; an error elsewhere).
#[cfg(target_os = "linux")]
pub fn pin_to_cpu(cpu: usize) -> io::Result<()> {
    if cpu >= libc::CPU_SETSIZE as usize {
        return Err(io::Error::new(io::ErrorKind::InvalidInput, format!("no CPU {cpu}")));
    }
    // SAFETY: a zeroed cpu_set_t is the empty set; CPU_SET stays within it (checked above);
    // sched_setaffinity only reads the set.
    let r = unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
    };
    if r == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

#[cfg(not(target_os = "linux"))]
pub fn pin_to_cpu(_cpu: usize) -> io::Result<()> {
    Err(io::Error::new(io::ErrorKind::Unsupported, "CPU pinning is implemented for Linux only"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn a_batch_arrives_as_separate_datagrams_in_order() {
        for bind in ["127.0.0.1:0", "[::1]:0"] {
            let Ok(rx) = UdpSocket::bind(bind) else { continue }; // no IPv6 on this host
            rx.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
            let tx = UdpSocket::bind(if bind.starts_with('[') { "[::1]:0" } else { "127.0.0.1:0" }).unwrap();
            let parts: [&[u8]; 4] = [b"one", b"two!", b"", b"four"];
            send_batch(&tx, &parts, rx.local_addr().unwrap()).unwrap();
            let mut buf = [0u8; 16];
            for p in parts {
                let (n, from) = rx.recv_from(&mut buf).unwrap();
                assert_eq!(&buf[..n], p);
                assert_eq!(from, tx.local_addr().unwrap());
            }
        }
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn pinning_to_cpu_zero_works_and_a_huge_cpu_is_refused() {
        std::thread::spawn(|| {
            pin_to_cpu(0).unwrap();
            assert!(pin_to_cpu(1 << 20).is_err());
        })
        .join()
        .unwrap();
    }
}
