//! 10,000 garbage and truncated datagrams sent to both processes during a flight change nothing
//! but counters: the plant's truth log is bit-identical to a clean flight.

mod common;

use common::*;
use hil::datagram::encode;
use mavlink::dialects::common::*;
use mavlink::MavHeader;
use std::io::{BufRead, BufReader};
use std::net::{SocketAddr, UdpSocket};
use std::time::Duration;

/// A small deterministic generator (no extra dependency).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        self.0 >> 33
    }
}

/// Garbage of every kind: random bytes, truncated real frames, bad CRC, stray 0xFD headers.
fn junk(rng: &mut Lcg, i: usize) -> Vec<u8> {
    let h = MavHeader { system_id: 1, component_id: 51, sequence: 0 };
    let real = match i % 2 {
        0 => encode(h, &MavMessage::HIL_SENSOR(HIL_SENSOR_DATA { time_usec: 123_000, ..Default::default() })),
        _ => encode(
            h,
            &MavMessage::HIL_ACTUATOR_CONTROLS(HIL_ACTUATOR_CONTROLS_DATA { time_usec: 123_000, ..Default::default() }),
        ),
    };
    match i % 5 {
        0 => (0..(1 + rng.next() % 300)).map(|_| rng.next() as u8).collect(),
        1 => real[..(1 + rng.next() as usize % (real.len() - 1))].to_vec(),
        2 => {
            let mut r = real.clone();
            let n = r.len();
            r[n - 1] ^= 0x5A; // bad CRC
            r
        }
        3 => vec![0xFD, 0xFF, 0, 0, 0, 1, 1, 0, 0, 0],
        _ => {
            let mut v = vec![0xFE, 0x09];
            v.extend((0..20).map(|_| rng.next() as u8));
            v
        }
    }
}

fn fly(dir: &std::path::Path, name: &str, garbage: bool) -> (Vec<u8>, String, String) {
    let instance = "7";
    let log = dir.join(format!("{name}.csv"));
    let mut ap = spawn(&autopilot_bin(), &["run", "--instance", instance, "--takeoff", "3", "--max-time", "8"]);
    // "autopilot: simulator 127.0.0.1:4567 (from 127.0.0.1:PORT), ..."
    let mut line = String::new();
    BufReader::new(ap.stdout.take().unwrap()).read_line(&mut line).unwrap();
    let from = line.split("(from ").nth(1).and_then(|s| s.split(')').next()).expect("autopilot prints its sim port");
    let ap_sim: SocketAddr = from.parse().unwrap();
    let plant = spawn(
        &sitl_bin(),
        &["--instance", instance, "--speed", "4", "--max-time", "8", "--log", log.to_str().unwrap()],
    );
    let sender = garbage.then(|| {
        std::thread::spawn(move || {
            let s = UdpSocket::bind("127.0.0.1:0").unwrap();
            let targets: [SocketAddr; 4] = [
                "127.0.0.1:4567".parse().unwrap(),
                ap_sim,
                "127.0.0.1:18577".parse().unwrap(),
                "127.0.0.1:14587".parse().unwrap(),
            ];
            let mut rng = Lcg(42);
            std::thread::sleep(Duration::from_millis(300));
            for i in 0..10_000 {
                // A refused send (no one listening yet) is garbage not delivered: fine.
                #[allow(clippy::let_underscore_must_use)]
                let _ = s.send_to(&junk(&mut rng, i), targets[i % 4]);
                if i % 50 == 0 {
                    std::thread::sleep(Duration::from_millis(5));
                }
            }
        })
    });
    let plant_out = plant.wait_with_output().unwrap();
    assert!(plant_out.status.success());
    if let Some(s) = sender {
        s.join().unwrap();
    }
    terminate(&ap);
    let ap_out = ap.wait_with_output().unwrap();
    assert!(ap_out.status.success(), "autopilot: {}", String::from_utf8_lossy(&ap_out.stderr));
    (
        std::fs::read(&log).unwrap(),
        String::from_utf8_lossy(&plant_out.stderr).into(),
        String::from_utf8_lossy(&ap_out.stderr).into(),
    )
}

fn counter(text: &str, name: &str) -> u64 {
    let rest = text.rsplit(name).next().unwrap_or("");
    rest.trim_start_matches(['=', ' '])
        .chars()
        .take_while(|c| c.is_ascii_digit())
        .collect::<String>()
        .parse()
        .unwrap_or(0)
}

#[test]
fn garbage_datagrams_change_nothing_but_counters() {
    let dir = scratch("garbage");
    let (clean, clean_plant, _) = fly(&dir, "clean", false);
    let (dirty, dirty_plant, dirty_ap) = fly(&dir, "dirty", true);
    println!("plant: {}\nautopilot: {}", dirty_plant.trim(), dirty_ap.lines().last().unwrap_or(""));
    assert!(clean.len() > 10_000, "the flight was logged");
    assert!(clean == dirty, "the truth logs differ");
    assert_eq!(counter(&clean_plant, "garbage"), 0);
    assert_eq!(counter(&dirty_plant, "garbage"), 2500, "every datagram sent to the plant is counted as garbage");
    // The autopilot's sim socket is connected to the plant: the kernel drops datagrams from
    // anyone else before they reach the lockstep thread.
    assert_eq!(counter(&dirty_ap, "foreign"), 0, "datagrams from another address never reach the sim link");
    assert_eq!(counter(&dirty_ap, "malformed GCS datagrams"), 5000, "every datagram to the GCS ports is counted");
}
