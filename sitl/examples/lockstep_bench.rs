//! A minimal, fast fake autopilot for measuring the lockstep server's throughput.
//!
//! ```text
//! cargo run --release -p sitl -- --speed max &
//! cargo run --release -p sitl --example lockstep_bench -- 127.0.0.1:4560 100000
//! ```
//!
//! Sends a HEARTBEAT, then answers every HIL_SENSOR with hover motor commands (0.5) and prints
//! the steps per wall second and the real-time factor at the observed step period.

use mavlink::dialects::common::{
    HilActuatorControlsFlags, MavMessage, MavModeFlag, HEARTBEAT_DATA, HIL_ACTUATOR_CONTROLS_DATA,
};
use mavlink::{MavHeader, MavlinkReader};
use std::net::UdpSocket;
use std::time::{Duration, Instant};

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let server = args.next().unwrap_or_else(|| "127.0.0.1:4560".to_string());
    let steps: u64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(100_000);
    let sock = UdpSocket::bind("127.0.0.1:0")?;
    sock.connect(&server)?;
    sock.set_read_timeout(Some(Duration::from_secs(2)))?;
    let header = MavHeader { system_id: 1, component_id: 1, sequence: 0 };
    let mut out = Vec::with_capacity(300);
    mavlink::write_v2_msg(&mut out, header, &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()))?;
    sock.send(&out)?;
    let mut buf = [0u8; 512];
    let mut controls = HIL_ACTUATOR_CONTROLS_DATA {
        flags: HilActuatorControlsFlags::HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP,
        mode: MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED,
        ..Default::default()
    };
    controls.controls[..4].fill(0.5);
    let (mut answered, mut first_usec, mut last_usec) = (0u64, None, 0u64);
    let mut start = Instant::now();
    while answered < steps {
        let n = sock.recv(&mut buf)?;
        let Ok((_, MavMessage::HIL_SENSOR(s))) =
            MavlinkReader::with_capacity(0, &buf[..n]).read_any_message::<MavMessage>()
        else {
            continue;
        };
        if first_usec.is_none() {
            first_usec = Some(s.time_usec);
            start = Instant::now();
        }
        last_usec = s.time_usec;
        controls.time_usec = s.time_usec;
        out.clear();
        mavlink::write_v2_msg(&mut out, header, &MavMessage::HIL_ACTUATOR_CONTROLS(controls.clone()))?;
        sock.send(&out)?;
        answered += 1;
    }
    let wall = start.elapsed().as_secs_f64();
    let sim = (last_usec - first_usec.unwrap_or(0)) as f64 * 1e-6;
    println!(
        "{answered} steps in {wall:.3} s wall: {:.0} steps/s, {sim:.3} s simulated, {:.1}x real time",
        answered as f64 / wall,
        sim / wall
    );
    Ok(())
}
