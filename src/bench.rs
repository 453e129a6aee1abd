//! Measurement clients for the benchmark scripts (`scripts/bench_*.sh`): the loopback UDP
//! round-trip floor, and a ground-station client that times the parameter download and
//! command round trips against a running autopilot.

use hil::datagram::{encode, parse_datagram};
use mavlink::dialects::common::{MavCmd, MavMessage, COMMAND_LONG_DATA, PARAM_REQUEST_LIST_DATA};
use mavlink::MavHeader;
use std::net::UdpSocket;
use std::time::{Duration, Instant};

/// p50 / p99 / mean of durations, µs.
pub fn percentiles(mut v: Vec<f64>) -> (f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    (at(0.5), at(0.99), v.iter().sum::<f64>() / v.len() as f64)
}

/// Bytes of one lockstep step from the plant (HIL_STATE_QUATERNION, ODOMETRY, HIL_SENSOR
/// frames) and of the autopilot's answer (HIL_ACTUATOR_CONTROLS).
pub const STEP_BYTES: usize = 395;
pub const ANSWER_BYTES: usize = 91;

/// The loopback UDP round-trip floor of a lockstep: two threads of this process ping-pong
/// datagrams of a step's sizes through [`hil::transport::LockstepSocket`] with the same idle
/// strategy and placement as `autopilot sim` (the "plant" thread spins for up to 2 ms like a
/// `--speed max` plant, the "autopilot" adaptively), and no work in between. `split`: the
/// two threads on these two CPUs, spinning (the default placement of `autopilot sim`);
/// `None`: wherever the OS puts them (one core when the process is pinned: then neither
/// spins and both block, as the SITL with `--pin` does). Returns round trips per second and
/// the p50 / p99 round-trip time in µs.
pub fn udp_floor(n: usize, split: Option<(usize, usize)>) -> std::io::Result<(f64, f64, f64)> {
    use hil::transport::{pin_to_cpu, LockstepSocket, Received, Spin, SpinMode};
    let localhost = std::net::SocketAddr::from(([127, 0, 0, 1], 0));
    let spin = if split.is_some() { SpinMode::Always } else { SpinMode::Auto };
    let mut plant = LockstepSocket::bind(localhost, spin)?;
    let mut autopilot = LockstepSocket::bind(localhost, spin)?;
    let (plant_addr, autopilot_addr) = (plant.local_addr()?, autopilot.local_addr()?);
    autopilot.connect(plant_addr)?;
    let warmup = 1000;
    let echo = std::thread::spawn(move || -> std::io::Result<()> {
        if let Some((cpu, _)) = split {
            pin_to_cpu(cpu)?;
        }
        let mut buf = [0u8; 2048];
        let answer = [0x55u8; ANSWER_BYTES];
        for _ in 0..n + warmup {
            if let Received::Datagram(..) =
                autopilot.recv(&mut buf, Duration::from_secs(5), Spin::Adaptive { peer_fast: true }, || false)?
            {
                autopilot.send(&answer)?;
            }
        }
        Ok(())
    });
    if let Some((_, cpu)) = split {
        pin_to_cpu(cpu)?;
    }
    let step = [0x55u8; STEP_BYTES];
    let mut buf = [0u8; 2048];
    let mut rtts = Vec::with_capacity(n);
    let mut start = Instant::now();
    for i in 0..n + warmup {
        if i == warmup {
            start = Instant::now();
        }
        let t = Instant::now();
        plant.send_to(&step, autopilot_addr)?;
        while !matches!(
            plant.recv(&mut buf, Duration::from_secs(5), Spin::Fixed(Duration::from_millis(2)), || false)?,
            Received::Datagram(..)
        ) {}
        if i >= warmup {
            rtts.push(t.elapsed().as_secs_f64() * 1e6);
        }
    }
    let total = start.elapsed().as_secs_f64();
    echo.join().map_err(|_| std::io::Error::other("the echo thread panicked"))??;
    let (p50, p99, _) = percentiles(rtts);
    Ok((n as f64 / total, p50, p99))
}

/// A minimal GCS: full parameter download time and COMMAND_LONG → COMMAND_ACK round trips.
pub struct GcsBench {
    socket: UdpSocket,
    vehicle: Option<std::net::SocketAddr>,
    seq: u8,
    /// Frames received but not looked at yet (a datagram may carry several).
    unread: std::collections::VecDeque<MavMessage>,
}

impl GcsBench {
    /// Listens on the API port of `instance` (127.0.0.1:14540 + instance) like MAVSDK.
    pub fn listen(instance: u16) -> std::io::Result<Self> {
        let socket = UdpSocket::bind(("127.0.0.1", 14540 + instance))?;
        socket.set_read_timeout(Some(Duration::from_secs(2)))?;
        Ok(Self { socket, vehicle: None, seq: 0, unread: Default::default() })
    }

    fn send(&mut self, msg: &MavMessage) -> std::io::Result<()> {
        let h = MavHeader { system_id: 255, component_id: 190, sequence: self.seq };
        self.seq = self.seq.wrapping_add(1);
        let to = self.vehicle.ok_or_else(|| std::io::Error::other("no vehicle heard yet"))?;
        self.socket.send_to(&encode(h, msg), to).map(|_| ())
    }

    /// Waits for a message matching `pick`.
    fn wait<T>(&mut self, limit: Duration, mut pick: impl FnMut(&MavMessage) -> Option<T>) -> std::io::Result<T> {
        let deadline = Instant::now() + limit;
        let mut buf = [0u8; 4096];
        loop {
            while let Some(m) = self.unread.pop_front() {
                if let Some(t) = pick(&m) {
                    return Ok(t);
                }
            }
            if Instant::now() >= deadline {
                return Err(std::io::Error::new(std::io::ErrorKind::TimedOut, "no answer"));
            }
            let Ok((n, from)) = self.socket.recv_from(&mut buf) else { continue };
            self.vehicle.get_or_insert(from);
            self.unread.extend(parse_datagram(&buf[..n]).frames.into_iter().map(|(_, m)| m));
        }
    }

    pub fn wait_heartbeat(&mut self) -> std::io::Result<()> {
        self.wait(Duration::from_secs(20), |m| matches!(m, MavMessage::HEARTBEAT(_)).then_some(()))
    }

    /// Seconds from PARAM_REQUEST_LIST to the last of `param_count` distinct PARAM_VALUEs.
    pub fn param_download(&mut self) -> std::io::Result<(f64, usize)> {
        let start = Instant::now();
        self.send(&MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA { target_system: 1, target_component: 1 }))?;
        let mut seen = std::collections::BTreeSet::new();
        let mut count = usize::MAX;
        while seen.len() < count {
            let (i, c) = self.wait(Duration::from_secs(5), |m| match m {
                MavMessage::PARAM_VALUE(p) => Some((p.param_index, p.param_count as usize)),
                _ => None,
            })?;
            seen.insert(i);
            count = c;
        }
        Ok((start.elapsed().as_secs_f64(), count))
    }

    /// Round-trip times (µs) of `n` COMMAND_LONGs (SET_MESSAGE_INTERVAL of HEARTBEAT to its default).
    pub fn command_rtts(&mut self, n: usize) -> std::io::Result<Vec<f64>> {
        let mut out = Vec::with_capacity(n);
        for _ in 0..n {
            let cmd = COMMAND_LONG_DATA {
                command: MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
                param1: 0.0,
                param2: 0.0,
                target_system: 1,
                target_component: 1,
                ..Default::default()
            };
            let t = Instant::now();
            self.send(&MavMessage::COMMAND_LONG(cmd))?;
            self.wait(Duration::from_secs(2), |m| match m {
                MavMessage::COMMAND_ACK(a) if a.command == MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL => Some(()),
                _ => None,
            })?;
            out.push(t.elapsed().as_secs_f64() * 1e6);
        }
        Ok(out)
    }
}

/// The lockstep thread's cost of the ULog flight log, in process (no plant, no sockets): a
/// pilot armed and hovering at 5 m runs `steps` steps without and then with
/// [`crate::ulog::FlightLog::step`] (the default SDLOG_* rates, files under `log_dir`), five
/// times alternately. Returns the median ns per step without and with the log, and the bytes
/// logged per step.
pub fn ulog_step_cost(steps: u64, log_dir: &std::path::Path) -> (f64, f64, f64) {
    use crate::control::{Measurement, V3};
    use crate::flight::{plan::Plan, Action};
    use crate::params::ParamStore;
    use crate::pilot::Pilot;
    use crate::ulog::{FlightLog, LogConfig};
    let measurement = |k: u64| {
        let s = (k as f64 * 1e-3).sin();
        Measurement {
            position: V3::new(0.0, 0.0, 5.0),
            rates: V3::new(0.01 * s, -0.02 * s, 0.005),
            ..Default::default()
        }
    };
    let mut pilot = Pilot::new(ParamStore::default(), Plan::default());
    pilot.step(0, &measurement(0));
    let armed = pilot.apply(&Action::Arm).and_then(|()| pilot.apply(&Action::Takeoff { altitude: 5.0 }));
    assert!(armed.is_ok(), "the bench pilot must arm: {armed:?}");
    let mut log = FlightLog::new(LogConfig { log_dir: log_dir.to_path_buf(), ..Default::default() });
    let (mut without, mut with) = (Vec::new(), Vec::new());
    let mut k = 1;
    for _ in 0..5 {
        let t0 = Instant::now();
        for _ in 0..steps {
            std::hint::black_box(pilot.step(k * 1000, &measurement(k)));
            k += 1;
        }
        without.push(t0.elapsed().as_nanos() as f64 / steps as f64);
        let t0 = Instant::now();
        for _ in 0..steps {
            let cmd = pilot.step(k * 1000, &measurement(k));
            log.step(k * 1000, &pilot, &cmd);
            k += 1;
        }
        with.push(t0.elapsed().as_nanos() as f64 / steps as f64);
    }
    log.finish();
    let bytes: u64 = crate::ulog::files::date_dirs(&log_dir.join(crate::ulog::files::LOG_SUBDIR))
        .iter()
        .flat_map(|d| std::fs::read_dir(d).into_iter().flatten().flatten())
        .filter_map(|f| f.metadata().ok().map(|m| m.len()))
        .sum();
    (percentiles(without).0, percentiles(with).0, bytes as f64 / (5 * steps) as f64)
}
