//! The lockstep socket tricks both ends use: waiting for the peer, batched sends, pinning.
//!
//! A lockstep exchange is strictly serial: each end computes, sends, and waits for the other.
//! Blocked in `recv`, a process costs a wake-up when the peer's datagram arrives; on a VM a
//! wake-up across vCPUs is tens of µs, several times the whole exchange (a loopback UDP round
//! trip is about 4 µs). [`SpinWait`] is the idle strategy of low-latency messaging systems
//! (Aeron's back-off idle strategy): poll the socket for a short, bounded time, yielding the
//! CPU between polls so a peer on the same core can run, and only then block. It gives up
//! spinning by itself when spins keep missing (the peer is paced, e.g. at real time), so an
//! idle or real-time link never burns CPU.
//!
//! A lockstep step may be several datagrams. Sent one `sendto` at a time, each can wake the
//! blocked peer. [`LockstepSocket::send_batch`] hands all of them to the kernel in one `sendmmsg(2)` on Linux
//! (each still its own datagram, in order). Elsewhere it falls back to a `send_to` loop.
//!
//! [`pin_to_cpu`] keeps a process on one core (`--pin`): with both ends pinned to one core the
//! wake-ups stay on that core.

use std::io;
use std::net::{SocketAddr, UdpSocket};
use std::os::fd::{AsRawFd, RawFd};
use std::os::unix::net::UnixDatagram;
use std::time::{Duration, Instant};

/// Longest one wait polls before blocking. The peer of a free-running lockstep answers within
/// a few µs; a paced peer (real time) takes far longer, and spinning for it would only burn CPU.
pub const SPIN_BUDGET: Duration = Duration::from_micros(40);
/// Polls without yielding before the first `sched_yield`: a free-running peer on another core
/// answers within this window, and a yield there would only cost a trip through the scheduler.
const PURE_SPIN: Duration = Duration::from_micros(20);
/// Polls between two readings of the clock while spinning without yielding.
const CLOCK_EVERY: u32 = 8;
/// The score of [`SpinWait`]: +1 per hit, −[`MISS_COST`] per miss, spinning at or above
/// [`SPIN_THRESHOLD`]. One miss in four hits is already too many: a peer that answers only
/// every other time within the budget is paced, and the misses cost more than the hits save.
const MAX_SCORE: u32 = 16;
const MISS_COST: u32 = 4;
const SPIN_THRESHOLD: u32 = 8;
/// While stopped, every this many blocking waits one spin is tried again (only while the
/// caller says the peer is fast, see [`SpinWait::wait_budget`]).
pub const PROBE_EVERY: u32 = 256;

/// Whether to poll before blocking, learnt from how the last spins went.
#[derive(Clone, Debug)]
pub struct SpinWait {
    enabled: bool,
    score: u32,
    blocked: u32,
}

/// The outcome of one [`SpinWait::spin`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Spun<T> {
    /// The poll produced a value in time.
    Hit(T),
    /// The budget ran out: block now.
    Miss,
}

impl SpinWait {
    /// A strategy that starts out spinning (`enabled`) or never spins.
    pub fn new(enabled: bool) -> Self {
        Self { enabled, score: MAX_SCORE, blocked: 0 }
    }

    /// Allows or forbids spinning from now on (a paced plant forbids it).
    pub fn set_enabled(&mut self, enabled: bool) {
        self.enabled = enabled;
    }

    /// True while the last spins paid off.
    pub fn spinning(&self) -> bool {
        self.enabled && self.score >= SPIN_THRESHOLD
    }

    /// How long the next wait should poll before blocking: [`SPIN_BUDGET`] while spins pay
    /// off; otherwise zero, except for a probe every [`PROBE_EVERY`] waits when `peer_fast`
    /// (the caller's view that the peer has lately been answering quickly).
    pub fn wait_budget(&mut self, peer_fast: bool) -> Duration {
        if !self.enabled {
            return Duration::ZERO;
        }
        if self.score >= SPIN_THRESHOLD {
            return SPIN_BUDGET;
        }
        self.blocked = self.blocked.wrapping_add(1);
        if peer_fast && self.blocked.is_multiple_of(PROBE_EVERY) {
            SPIN_BUDGET
        } else {
            Duration::ZERO
        }
    }

    /// Records whether a spin found the peer's datagram. A hit of a probe resumes spinning.
    pub fn record(&mut self, hit: bool) {
        if hit {
            self.score = (self.score + 1).clamp(SPIN_THRESHOLD, MAX_SCORE);
            self.blocked = 0;
        } else {
            self.score = self.score.saturating_sub(MISS_COST);
        }
    }

    /// Polls `try_once` for up to `budget`, yielding the CPU between polls after the first
    /// few µs, and records the outcome.
    pub fn spin<T>(&mut self, budget: Duration, mut try_once: impl FnMut() -> Option<T>) -> Spun<T> {
        if budget.is_zero() {
            return Spun::Miss;
        }
        let start = Instant::now();
        let mut tries = 0u32;
        let mut yielding = false;
        loop {
            if let Some(v) = try_once() {
                self.record(true);
                return Spun::Hit(v);
            }
            tries = tries.wrapping_add(1);
            // A poll is a system call (~0.5 µs); reading the clock after every one of them
            // would cost as much again.
            if yielding || tries.is_multiple_of(CLOCK_EVERY) {
                let waited = start.elapsed();
                if waited >= budget {
                    self.record(false);
                    return Spun::Miss;
                }
                yielding = waited >= PURE_SPIN;
            }
            if yielding {
                std::thread::yield_now();
            }
        }
    }
}

/// What one [`LockstepSocket::recv`] produced.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Received {
    /// A datagram of this many bytes from this address is in the buffer.
    Datagram(usize, SocketAddr),
    /// Another thread asked this one to look at its inbox ([`LockstepSocket::waker`]).
    Woken,
    /// Nothing within the timeout.
    TimedOut,
}

/// How long a [`LockstepSocket::recv`] may poll before it blocks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Spin {
    /// As [`SpinWait`] has learnt (`peer_fast`: the caller has seen the peer answer quickly
    /// lately, which allows an occasional probe once spinning has stopped).
    Adaptive { peer_fast: bool },
    /// Exactly this long (zero: block at once). A free-running time master spins with a
    /// long budget, so that its peer's adaptive spins always find it awake.
    Fixed(Duration),
}

/// True when this thread may run on more than one CPU: spinning for a peer on the only CPU
/// there is just delays it.
pub fn can_spin() -> bool {
    std::thread::available_parallelism().is_ok_and(|n| n.get() > 1)
}

/// Whether a [`LockstepSocket`] may spin at all.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SpinMode {
    /// When this thread may run on more than one CPU ([`can_spin`]).
    #[default]
    Auto,
    /// Always: the caller has put this end and its peer on different CPUs.
    Always,
    /// Never.
    Never,
}

impl SpinMode {
    /// Whether spinning is allowed here.
    pub fn allowed(self) -> bool {
        match self {
            SpinMode::Auto => can_spin(),
            SpinMode::Always => true,
            SpinMode::Never => false,
        }
    }
}

impl std::str::FromStr for SpinMode {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "auto" => Ok(SpinMode::Auto),
            "always" => Ok(SpinMode::Always),
            "never" => Ok(SpinMode::Never),
            other => Err(format!("spin mode `{other}`: use auto, always or never")),
        }
    }
}

/// Wakes a [`LockstepSocket::recv`] of another thread (blocked or spinning).
///
/// It is one end of a Unix datagram pair whose other end the waiting thread polls beside its
/// UDP socket; a wake-up is one byte. While a wake-up is already pending, more are dropped by
/// the full queue, which is all they would say.
#[derive(Debug)]
pub struct Waker {
    tx: UnixDatagram,
}

impl Waker {
    /// Makes the waiting thread's current or next [`LockstepSocket::recv`] return
    /// [`Received::Woken`].
    pub fn wake(&self) -> io::Result<()> {
        match self.tx.send(&[1]) {
            Ok(_) => Ok(()),
            // A full queue: wake-ups are already waiting to be seen.
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => Ok(()),
            Err(e) => Err(e),
        }
    }
}

/// The result of a non-blocking receive: `ConnectionRefused` (an ICMP error of an earlier
/// send, e.g. to a plant that is not up yet) and `WouldBlock` are "nothing yet".
pub(crate) fn nothing_yet(e: &io::Error) -> bool {
    matches!(e.kind(), io::ErrorKind::WouldBlock | io::ErrorKind::Interrupted | io::ErrorKind::ConnectionRefused)
}

/// How a [`Waiter::wait`] ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Waited<T> {
    /// The poll produced this.
    Got(T),
    /// Another thread asked this one to look at its inbox ([`Waker`]).
    Woken,
    /// Nothing within the timeout.
    TimedOut,
}

/// The waiting half of a lockstep end, whatever its socket: [`SpinWait`] first, then
/// `poll(2)` on the socket and on the [`Waker`]'s pipe.
///
/// `poll(2)` rather than `epoll`: an epoll registration stays on the socket's wait queue, so
/// every datagram the peer sends would run epoll's callback even while this end spins and
/// nobody sleeps; `poll` is on the queue only while it blocks.
#[derive(Debug)]
pub struct Waiter {
    wake_rx: Option<UnixDatagram>,
    spin: SpinWait,
}

impl Waiter {
    /// A waiter that may spin as `spin` says.
    pub fn new(spin: SpinMode) -> Self {
        Self { wake_rx: None, spin: SpinWait::new(spin.allowed()) }
    }

    /// A handle that makes a blocked or spinning [`Self::wait`] return [`Waited::Woken`].
    pub fn waker(&mut self) -> io::Result<Waker> {
        let (tx, rx) = UnixDatagram::pair()?;
        tx.set_nonblocking(true)?;
        rx.set_nonblocking(true)?;
        self.wake_rx = Some(rx);
        Ok(Waker { tx })
    }

    /// True while waits spin before blocking.
    pub fn spinning(&self) -> bool {
        self.spin.spinning()
    }

    /// True (and the wake-ups consumed) when a [`Waker`] has fired.
    fn woken(&self) -> bool {
        let Some(rx) = &self.wake_rx else { return false };
        let mut byte = [0u8; 1];
        let mut any = false;
        while rx.recv(&mut byte).is_ok() {
            any = true;
        }
        any
    }

    /// Waits up to `timeout` for `try_once` (a non-blocking read of the socket `fd`) to
    /// produce something, polling first as `spin` says (no polling at all when spinning is
    /// disabled); `pending` is asked between polls whether another thread has queued work,
    /// which ends the wait early as [`Waited::Woken`], as the waker does while blocked.
    pub fn wait<T>(
        &mut self,
        fd: RawFd,
        timeout: Duration,
        spin: Spin,
        mut pending: impl FnMut() -> bool,
        mut try_once: impl FnMut() -> io::Result<Option<T>>,
    ) -> io::Result<Waited<T>> {
        if let Some(v) = try_once()? {
            return Ok(Waited::Got(v));
        }
        let budget = match spin {
            Spin::Adaptive { peer_fast } => self.spin.wait_budget(peer_fast),
            Spin::Fixed(d) if self.spin.enabled => d,
            Spin::Fixed(_) => Duration::ZERO,
        }
        .min(timeout);
        let spun = self.spin.spin(budget, || {
            if pending() {
                return Some(Ok(Waited::Woken));
            }
            try_once().transpose().map(|r| r.map(Waited::Got))
        });
        if let Spun::Hit(r) = spun {
            return r;
        }
        let deadline = Instant::now() + timeout.saturating_sub(budget);
        loop {
            if pending() || self.woken() {
                return Ok(Waited::Woken);
            }
            let left = deadline.saturating_duration_since(Instant::now());
            wait_readable(fd, self.wake_rx.as_ref(), left)?;
            if let Some(v) = try_once()? {
                return Ok(Waited::Got(v));
            }
            if self.woken() {
                return Ok(Waited::Woken);
            }
            if left.is_zero() {
                return Ok(Waited::TimedOut);
            }
        }
    }
}

/// One end of a lockstep link: a non-blocking UDP socket that waits for the peer with a
/// [`Waiter`] and can be woken by another thread ([`Waker`]).
pub struct LockstepSocket {
    socket: UdpSocket,
    waiter: Waiter,
}

impl LockstepSocket {
    /// Binds `addr`; `spin` says whether waits may spin (adaptive spins still give up by
    /// themselves against a paced peer).
    pub fn bind(addr: SocketAddr, spin: SpinMode) -> io::Result<Self> {
        let socket = UdpSocket::bind(addr)?;
        socket.set_nonblocking(true)?;
        Ok(Self { socket, waiter: Waiter::new(spin) })
    }

    /// Accepts datagrams from `peer` only, and saves the route lookup of every send
    /// ([`Self::send`]). For an end that talks to one peer for good (the autopilot).
    pub fn connect(&self, peer: SocketAddr) -> io::Result<()> {
        self.socket.connect(peer)
    }

    /// A handle that makes a blocked or spinning [`Self::recv`] return [`Received::Woken`].
    pub fn waker(&mut self) -> io::Result<Waker> {
        self.waiter.waker()
    }

    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// True while waits spin before blocking.
    pub fn spinning(&self) -> bool {
        self.waiter.spinning()
    }

    /// Sends one datagram.
    pub fn send_to(&self, bytes: &[u8], to: SocketAddr) -> io::Result<usize> {
        self.socket.send_to(bytes, to)
    }

    /// Sends one datagram to the connected peer ([`Self::connect`]).
    pub fn send(&self, bytes: &[u8]) -> io::Result<usize> {
        self.socket.send(bytes)
    }

    /// Sends each slice of `datagrams` (at most [`MAX_BATCH`]) as its own datagram to `peer`,
    /// in order: one `sendmmsg(2)` on Linux, so the peer wakes once with all of them queued.
    pub fn send_batch(&self, datagrams: &[&[u8]], peer: SocketAddr) -> io::Result<()> {
        #[cfg(target_os = "linux")]
        {
            send_batch_fd(std::os::fd::AsRawFd::as_raw_fd(&self.socket), datagrams, peer)
        }
        #[cfg(not(target_os = "linux"))]
        {
            for d in datagrams {
                self.socket.send_to(d, peer)?;
            }
            Ok(())
        }
    }

    /// Receives one datagram if one is queued, without waiting.
    pub fn try_recv(&self, buf: &mut [u8]) -> io::Result<Option<(usize, SocketAddr)>> {
        recv_now(&self.socket, buf)
    }

    /// Waits up to `timeout` for a datagram ([`Waiter::wait`]).
    pub fn recv(
        &mut self,
        buf: &mut [u8],
        timeout: Duration,
        spin: Spin,
        pending: impl FnMut() -> bool,
    ) -> io::Result<Received> {
        let socket = &self.socket;
        let fd = socket.as_raw_fd();
        Ok(match self.waiter.wait(fd, timeout, spin, pending, || recv_now(socket, &mut *buf))? {
            Waited::Got((n, from)) => Received::Datagram(n, from),
            Waited::Woken => Received::Woken,
            Waited::TimedOut => Received::TimedOut,
        })
    }
}

/// One non-blocking `recv_from`: `None` when nothing is queued yet.
fn recv_now(socket: &UdpSocket, buf: &mut [u8]) -> io::Result<Option<(usize, SocketAddr)>> {
    match socket.recv_from(buf) {
        Ok(r) => Ok(Some(r)),
        Err(e) if nothing_yet(&e) => Ok(None),
        Err(e) => Err(e),
    }
}

/// Blocks until `fd` or `wake` is readable or `timeout` has passed (`poll(2)`).
pub(crate) fn wait_readable(fd: RawFd, wake: Option<&UnixDatagram>, timeout: Duration) -> io::Result<()> {
    wait_for(fd, libc::POLLIN, wake, timeout)
}

/// Blocks until `fd` has one of `events` or `wake` is readable, or `timeout` has passed.
pub(crate) fn wait_for(
    fd: RawFd,
    events: libc::c_short,
    wake: Option<&UnixDatagram>,
    timeout: Duration,
) -> io::Result<()> {
    let mut fds = [
        libc::pollfd { fd, events, revents: 0 },
        libc::pollfd { fd: wake.map_or(-1, |w| w.as_raw_fd()), events: libc::POLLIN, revents: 0 },
    ];
    let n = if wake.is_some() { 2 } else { 1 };
    // Round up, so that a short wait does not become a busy loop of zero-timeout polls.
    let ms = timeout.as_micros().div_ceil(1000).min(i32::MAX as u128) as libc::c_int;
    // SAFETY: `fds[..n]` is a valid, exclusively borrowed array of pollfd for the call.
    let r = unsafe { libc::poll(fds.as_mut_ptr(), n as libc::nfds_t, ms) };
    if r < 0 {
        let e = io::Error::last_os_error();
        if e.kind() != io::ErrorKind::Interrupted {
            return Err(e);
        }
    }
    Ok(())
}

/// Most datagrams sent by one [`LockstepSocket::send_batch`] call.
pub const MAX_BATCH: usize = 8;

/// `sendmmsg(2)`: each slice of `datagrams` (at most [`MAX_BATCH`]) as its own datagram to
/// `peer`, in order, in one system call.
#[cfg(target_os = "linux")]
fn send_batch_fd(fd: std::os::fd::RawFd, datagrams: &[&[u8]], peer: SocketAddr) -> io::Result<()> {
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
        let r = unsafe { libc::sendmmsg(fd, hdrs[sent..].as_mut_ptr(), (datagrams.len() - sent) as libc::c_uint, 0) };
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

/// Pins the calling thread, and the threads and processes it starts afterwards, to CPU `cpu`
/// (Linux; an error elsewhere).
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

/// The CPUs this thread may run on (Linux; elsewhere every CPU the OS reports).
#[cfg(target_os = "linux")]
pub fn allowed_cpus() -> Vec<usize> {
    // SAFETY: a zeroed cpu_set_t is the empty set; sched_getaffinity fills it; CPU_ISSET reads
    // within its bounds.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return Vec::new();
        }
        (0..libc::CPU_SETSIZE as usize).filter(|&c| libc::CPU_ISSET(c, &set)).collect()
    }
}

#[cfg(not(target_os = "linux"))]
pub fn allowed_cpus() -> Vec<usize> {
    (0..std::thread::available_parallelism().map_or(1, |n| n.get())).collect()
}

/// Two different CPUs of [`allowed_cpus`] for the two ends of lockstep `instance` (instances
/// take pairs in turn), or `None` on a single CPU.
pub fn split_cpus(instance: u16) -> Option<(usize, usize)> {
    let cpus = allowed_cpus();
    if cpus.len() < 2 {
        return None;
    }
    let first = 2 * usize::from(instance) % cpus.len();
    Some((cpus[first], cpus[(first + 1) % cpus.len()]))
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
            let tx = LockstepSocket::bind(bind.parse().unwrap(), SpinMode::Never).unwrap();
            let parts: [&[u8]; 4] = [b"one", b"two!", b"", b"four"];
            tx.send_batch(&parts, rx.local_addr().unwrap()).unwrap();
            let mut buf = [0u8; 16];
            for p in parts {
                let (n, from) = rx.recv_from(&mut buf).unwrap();
                assert_eq!(&buf[..n], p);
                assert_eq!(from, tx.local_addr().unwrap());
            }
        }
    }

    #[test]
    fn spinning_stops_for_a_paced_peer_and_probes_only_for_a_fast_one() {
        let mut w = SpinWait::new(true);
        assert_eq!(w.wait_budget(false), SPIN_BUDGET);
        assert_eq!(w.spin(Duration::from_micros(1), || None::<()>), Spun::Miss);
        // A peer that answers in time only every other wait (paced at real time) stops it.
        for _ in 0..8 {
            w.record(true);
            w.record(false);
        }
        assert!(!w.spinning());
        // A slow peer is never probed again; a fast one once every PROBE_EVERY waits.
        assert!((0..10 * PROBE_EVERY).all(|_| w.wait_budget(false).is_zero()));
        let probes = (0..PROBE_EVERY).filter(|_| !w.wait_budget(true).is_zero()).count();
        assert_eq!(probes, 1);
        // A hit resumes spinning at once, and an occasional miss does not stop it.
        assert_eq!(w.spin(SPIN_BUDGET, || Some(7)), Spun::Hit(7));
        assert!(w.spinning());
        for _ in 0..100 {
            for _ in 0..9 {
                w.record(true);
            }
            w.record(false);
        }
        assert!(w.spinning());
        w.set_enabled(false);
        assert!(!w.spinning() && w.wait_budget(true).is_zero());
        assert!(SpinWait::new(false).wait_budget(true).is_zero());
    }

    #[test]
    fn a_spin_sees_a_datagram_sent_by_another_thread() {
        let rx = UdpSocket::bind("127.0.0.1:0").unwrap();
        rx.set_nonblocking(true).unwrap();
        let to = rx.local_addr().unwrap();
        let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
        let t = std::thread::spawn(move || tx.send_to(b"step", to).unwrap());
        let mut w = SpinWait::new(true);
        let mut buf = [0u8; 8];
        let got = w.spin(Duration::from_secs(5), || rx.recv(&mut buf).ok());
        assert_eq!(got, Spun::Hit(4));
        t.join().unwrap();
    }

    #[test]
    fn a_lockstep_socket_receives_times_out_and_is_woken() {
        let mut a = LockstepSocket::bind("127.0.0.1:0".parse().unwrap(), SpinMode::Always).unwrap();
        let b = UdpSocket::bind("127.0.0.1:0").unwrap();
        let mut buf = [0u8; 16];
        let adaptive = Spin::Adaptive { peer_fast: false };
        let r = a.recv(&mut buf, Duration::from_millis(20), adaptive, || false).unwrap();
        assert_eq!(r, Received::TimedOut);
        b.send_to(b"abc", a.local_addr().unwrap()).unwrap();
        let r = a.recv(&mut buf, Duration::from_secs(5), Spin::Fixed(Duration::from_millis(1)), || false).unwrap();
        assert_eq!(r, Received::Datagram(3, b.local_addr().unwrap()));
        let waker = a.waker().unwrap();
        let t = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(30));
            waker.wake().unwrap();
        });
        let start = Instant::now();
        let r = a.recv(&mut buf, Duration::from_secs(5), adaptive, || false).unwrap();
        assert_eq!(r, Received::Woken);
        assert!(start.elapsed() < Duration::from_secs(4));
        t.join().unwrap();
        assert_eq!(a.recv(&mut buf, Duration::from_secs(5), adaptive, || true).unwrap(), Received::Woken);
    }

    #[test]
    fn two_ends_get_two_different_cpus_and_instances_take_pairs_in_turn() {
        let cpus = allowed_cpus();
        assert!(!cpus.is_empty());
        match split_cpus(0) {
            Some((a, b)) => {
                assert!(a != b && cpus.contains(&a) && cpus.contains(&b));
                let (c, d) = split_cpus(1).unwrap();
                assert!(c != d);
                if cpus.len() >= 4 {
                    assert!(![a, b].contains(&c) && ![a, b].contains(&d));
                }
            }
            None => assert_eq!(cpus.len(), 1),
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
