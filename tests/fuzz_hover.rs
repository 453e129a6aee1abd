//! A bounded process-level fuzz run: during a hover, random bytes and random *valid* MAVLink
//! frames (every message of the dialect, random fields) arrive on both ground-station ports
//! from a system that may not command (SYSID_ENFORCE = 1), mixed with read requests of the
//! listed ground station. Nothing of it may change the flight: the plant's truth log is
//! bit-identical to a clean hover, the autopilot answers to the end and exits cleanly.
//! (tests/garbage.rs sends garbage to the plant link too; scripts/fuzz_gcs.py is the long
//! campaign against a running SITL.)

// PING is superseded but clients still send it.
#![allow(deprecated)]

mod common;

use autopilot::params::DEFINITIONS;
use common::*;
use hil::datagram::encode;
use mavlink::dialects::common::{
    MavCmd, MavMessage, MavModeFlag, MavParamType, COMMAND_LONG_DATA, PARAM_REQUEST_LIST_DATA, PARAM_REQUEST_READ_DATA,
    PARAM_SET_DATA, PING_DATA, SET_MODE_DATA,
};
use mavlink::{MavHeader, MavlinkVersion, Message};
use num_traits::FromPrimitive;
use std::io::{BufRead, BufReader};
use std::net::{SocketAddr, UdpSocket};
use std::time::Duration;

const INSTANCE: &str = "16";
/// Datagrams of the fuzzed run.
const DATAGRAMS: usize = 20_000;
/// The system that may not command.
const STRANGER: u32 = 77;

/// splitmix64: a small deterministic generator.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn bytes(&mut self, n: usize) -> Vec<u8> {
        (0..n).map(|_| self.next() as u8).collect()
    }
}

/// Every message id of the dialect.
fn message_ids() -> Vec<u32> {
    (0..u16::MAX as u32).filter(|&id| MavMessage::default_message_from_id(id).is_some()).collect()
}

/// One datagram: random bytes, a random valid frame from the stranger (mostly addressed to
/// this vehicle), or a read request from the ground station.
fn datagram(rng: &mut Rng, ids: &[u32], i: usize) -> Vec<u8> {
    let stranger = MavHeader { system_id: STRANGER, component_id: 190, sequence: i as u8 };
    match i % 5 {
        0 => {
            let n = 1 + rng.next() as usize % 280;
            rng.bytes(n)
        }
        1 | 2 => loop {
            let id = ids[rng.next() as usize % ids.len()];
            let len = 1 + rng.next() as usize % 255;
            let payload = rng.bytes(len);
            if let Ok(mut m) = MavMessage::parse(MavlinkVersion::V2, id, &payload) {
                if !rng.next().is_multiple_of(4) {
                    // Most of them addressed to this vehicle (system 1, component 1 or all).
                    let component = u8::from(rng.next().is_multiple_of(2));
                    if let Some(s) = m.target_system_id_mut() {
                        *s = 1;
                    }
                    if let Some(c) = m.target_component_id_mut() {
                        *c = component;
                    }
                }
                break encode(stranger, &m);
            }
        },
        3 => encode(stranger, &dangerous(rng)),
        _ => {
            let gcs = MavHeader { system_id: 255, component_id: 190, sequence: i as u8 };
            let m = match rng.next() % 3 {
                0 => MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA { target_system: 1, target_component: 1 }),
                1 => MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
                    param_index: (rng.next() % 150) as i16,
                    target_system: 1,
                    target_component: 1,
                    param_id: "".into(),
                }),
                _ => MavMessage::PING(PING_DATA {
                    time_usec: i as u64,
                    seq: i as u32,
                    target_system: 0,
                    target_component: 0,
                }),
            };
            encode(gcs, &m)
        }
    }
}

/// The commands the core implements (arm/disarm, take-off, land, return, modes, reposition,
/// speed, mission, storage, intervals), a PX4 mode change or a parameter set, with random
/// parameters: each would change the flight if the sender were allowed to command.
fn dangerous(rng: &mut Rng) -> MavMessage {
    const COMMANDS: [u16; 12] = [400, 22, 21, 20, 17, 176, 192, 178, 300, 193, 245, 511];
    const MODES: [u32; 5] = [393_216, 196_608, 84_148_224, 100_925_440, 67_371_008];
    let mut float = || match rng.next() % 4 {
        0 => f32::from_bits(rng.next() as u32),
        1 => 0.0,
        2 => 1.0,
        _ => (rng.next() % 2000) as f32 / 10.0 - 100.0,
    };
    let p: [f32; 7] = std::array::from_fn(|_| float());
    match rng.next() % 3 {
        0 => MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: p[0],
            param2: if rng.next().is_multiple_of(3) { 21196.0 } else { p[1] },
            param3: p[2],
            param4: p[3],
            param5: p[4],
            param6: p[5],
            param7: p[6],
            command: MavCmd::from_u16(COMMANDS[rng.next() as usize % COMMANDS.len()]).unwrap(),
            target_system: 1,
            target_component: 1,
            confirmation: 0,
        }),
        1 => MavMessage::SET_MODE(SET_MODE_DATA {
            custom_mode: MODES[rng.next() as usize % MODES.len()],
            target_system: 1,
            base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
        }),
        _ => MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: p[0],
            target_system: 1,
            target_component: 1,
            param_id: DEFINITIONS[rng.next() as usize % DEFINITIONS.len()].name.into(),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        }),
    }
}

/// Hovers at 3 m for 8 s of simulated time; with `fuzz`, the datagrams arrive meanwhile.
/// Returns the plant's truth log and the autopilot's stderr.
fn hover(dir: &std::path::Path, name: &str, fuzz: bool) -> (Vec<u8>, String) {
    let params = dir.join("enforce.params");
    std::fs::write(&params, "1\t1\tSYSID_ENFORCE\t1\t6\n").unwrap();
    let log = dir.join(format!("{name}.csv"));
    let saved = dir.join("saved.params");
    let args = [
        "run",
        "--instance",
        INSTANCE,
        "--takeoff",
        "3",
        "--max-time",
        "8",
        "--params",
        params.to_str().unwrap(),
        "--params-save",
        saved.to_str().unwrap(),
    ];
    let mut ap = spawn(&autopilot_bin(), &args);
    let mut line = String::new();
    BufReader::new(ap.stdout.take().unwrap()).read_line(&mut line).unwrap();
    assert!(line.contains("GCS links"), "{line}");
    let plant = spawn(
        &sitl_bin(),
        &["--instance", INSTANCE, "--speed", "3", "--max-time", "8", "--log", log.to_str().unwrap()],
    );
    let sender = fuzz.then(|| {
        std::thread::spawn(move || {
            let s = UdpSocket::bind("127.0.0.1:0").unwrap();
            let targets: [SocketAddr; 2] = ["127.0.0.1:18586".parse().unwrap(), "127.0.0.1:14596".parse().unwrap()];
            let ids = message_ids();
            let mut rng = Rng(2026);
            std::thread::sleep(Duration::from_millis(200));
            for i in 0..DATAGRAMS {
                #[allow(clippy::let_underscore_must_use)]
                let _ = s.send_to(&datagram(&mut rng, &ids, i), targets[i % 2]);
                if i % 100 == 0 {
                    std::thread::sleep(Duration::from_millis(5));
                }
            }
            // The autopilot still answers: a PING from the ground station gets its reply.
            s.set_read_timeout(Some(Duration::from_millis(100))).unwrap();
            let gcs = MavHeader { system_id: 255, component_id: 190, sequence: 0 };
            let ping = MavMessage::PING(PING_DATA { time_usec: 42, seq: 4242, target_system: 0, target_component: 0 });
            let mut buf = [0u8; 65_536];
            for _ in 0..50 {
                s.send_to(&encode(gcs, &ping), targets[1]).unwrap();
                while let Ok(n) = s.recv(&mut buf) {
                    if buf[..n].windows(4).any(|w| w == 4242u32.to_le_bytes()) {
                        return true;
                    }
                }
            }
            false
        })
    });
    let plant_out = plant.wait_with_output().unwrap();
    assert!(plant_out.status.success(), "plant: {}", String::from_utf8_lossy(&plant_out.stderr));
    let answered = sender.map(|s| s.join().unwrap());
    terminate(&ap);
    let ap_out = ap.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&ap_out.stderr).to_string();
    assert!(ap_out.status.success(), "autopilot: {stderr}");
    assert_ne!(answered, Some(false), "the autopilot stopped answering PING after the fuzz");
    (std::fs::read(&log).unwrap(), stderr)
}

#[test]
fn random_frames_from_a_system_that_may_not_command_change_nothing_in_a_hover() {
    let dir = scratch("fuzz-hover");
    let (clean, _) = hover(&dir, "clean", false);
    let (fuzzed, stderr) = hover(&dir, "fuzzed", true);
    assert!(clean.len() > 10_000, "the hover was logged");
    assert!(
        clean == fuzzed,
        "the truth logs differ:\n{}",
        stderr.lines().rev().take(20).collect::<Vec<_>>().join("\n")
    );
    assert!(!dir.join("saved.params").exists(), "nothing was saved");
}
