//! A whole log through the writer thread, read back message by message.

use super::*;
use crate::control::Measurement;
use crate::flight::plan::Plan;
use crate::flight::Action;
use crate::link::ground::outbox::status_text;
use mavlink::dialects::common::MavSeverity;
use std::collections::HashMap;

/// One message of a file: (type, payload).
fn messages(bytes: &[u8]) -> (u64, Vec<(u8, &[u8])>) {
    assert_eq!(&bytes[..7], &encoder::MAGIC);
    assert_eq!(bytes[7], encoder::VERSION);
    let ts = u64::from_le_bytes(bytes[8..16].try_into().unwrap());
    let mut out = Vec::new();
    let mut i = 16;
    while i < bytes.len() {
        let size = usize::from(u16::from_le_bytes([bytes[i], bytes[i + 1]]));
        out.push((bytes[i + 2], &bytes[i + 3..i + 3 + size]));
        i += 3 + size;
    }
    assert_eq!(i, bytes.len(), "a message runs past the end");
    (ts, out)
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ulog-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    d
}

/// The .ulg files under `dir`, sorted.
fn logs(dir: &std::path::Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for d in files::date_dirs(&dir.join(files::LOG_SUBDIR)) {
        for f in std::fs::read_dir(d).unwrap().flatten() {
            out.push(f.path());
        }
    }
    out.sort();
    out
}

/// Still at 5 m: a take-off to 5 m holds there.
fn hover() -> Measurement {
    Measurement { position: crate::control::V3::new(0.0, 0.0, 5.0), ..Default::default() }
}

/// A pilot armed and taking off at time 0.
fn flying_pilot(params: ParamStore) -> Pilot {
    let mut pilot = Pilot::new(params, Plan::default());
    pilot.step(0, &hover());
    pilot.apply(&Action::Arm).unwrap();
    pilot.apply(&Action::Takeoff { altitude: 5.0 }).unwrap();
    pilot
}

/// Steps the pilot and the log from `from` to `to` ms.
fn fly(log: &mut FlightLog, pilot: &mut Pilot, from: u64, to: u64) {
    for k in from..to {
        let t = k * 1000;
        let cmd = pilot.step(t, &hover());
        log.step(t, pilot, &cmd);
    }
}

#[test]
fn an_armed_flight_is_one_well_formed_log_with_params_strings_and_changes() {
    let dir = temp_dir("flight");
    let mut log = FlightLog::new(LogConfig {
        log_dir: dir.clone(),
        home: Home::default(),
        sim_args: "--seed 3".into(),
        info: Vec::new(),
    });
    let mut pilot = Pilot::new(ParamStore::default(), Plan::default());
    fly(&mut log, &mut pilot, 0, 100);
    assert!(!log.logging(), "SDLOG_MODE 0 waits for arming");
    let mut out = Outbox::default();
    out.broadcast(status_text(MavSeverity::MAV_SEVERITY_INFO, "Armed by the test"));
    pilot.apply(&Action::Arm).unwrap();
    pilot.apply(&Action::Takeoff { altitude: 5.0 }).unwrap();
    log.outbox(&out);
    fly(&mut log, &mut pilot, 100, 3000);
    assert!(log.logging());
    pilot.set_param(Param::AC_K1_P, 30.0).unwrap();
    fly(&mut log, &mut pilot, 3000, 3100);
    pilot.apply(&Action::Disarm).unwrap();
    fly(&mut log, &mut pilot, 3100, 3101);
    let mut out = Outbox::default();
    out.broadcast(status_text(MavSeverity::MAV_SEVERITY_WARNING, "Disarmed"));
    log.outbox(&out);
    fly(&mut log, &mut pilot, 3101, 3200);
    assert!(!log.logging());
    log.finish();
    let files = logs(&dir);
    assert_eq!(files.len(), 1, "{files:?}");
    let bytes = std::fs::read(&files[0]).unwrap();
    let (ts, msgs) = messages(&bytes);
    assert_eq!(ts, 100_000, "the header has the simulated time of the start");
    assert_eq!(msgs[0].0, b'B');
    let first_data = msgs.iter().position(|m| !b"BFIP".contains(&m.0)).unwrap();
    let (defs, data) = msgs.split_at(first_data);
    // Definitions: formats of every topic, the infos, every parameter.
    let formats: Vec<String> =
        defs.iter().filter(|m| m.0 == b'F').map(|m| String::from_utf8(m.1.to_vec()).unwrap()).collect();
    assert_eq!(formats.len(), TOPICS.len());
    assert!(formats.contains(&"vehicle_attitude:uint64_t timestamp;uint64_t timestamp_sample;float[4] q;".to_string()));
    let key = |p: &[u8]| String::from_utf8(p[1..1 + usize::from(p[0])].to_vec()).unwrap();
    let infos: HashMap<String, String> = defs
        .iter()
        .filter(|m| m.0 == b'I')
        .map(|m| (key(m.1), String::from_utf8(m.1[1 + usize::from(m.1[0])..].to_vec()).unwrap()))
        .collect();
    assert_eq!(infos["char[9] sys_name"], "autopilot");
    assert_eq!(infos["char[8] sim_args"], "--seed 3");
    let params: Vec<String> = defs.iter().filter(|m| m.0 == b'P').map(|m| key(m.1)).collect();
    assert_eq!(params.len(), Param::ALL.len());
    assert!(params.contains(&"int32_t RATE_CTRL".to_string()) && params.contains(&"float AC_K1_P".to_string()));
    // Data: every sample after its subscription, with its format's size, timestamps rising.
    let mut subscribed: HashMap<u16, usize> = HashMap::new();
    let mut last: HashMap<u16, u64> = HashMap::new();
    let layouts = topics::layouts();
    let (mut strings, mut changes, mut syncs) = (Vec::new(), Vec::new(), 0);
    for (kind, p) in data {
        match *kind {
            b'A' => {
                let id = u16::from_le_bytes([p[1], p[2]]);
                assert_eq!(std::str::from_utf8(&p[3..]).unwrap(), TOPICS[usize::from(id)].name);
                subscribed.insert(id, 0);
            }
            b'D' => {
                let id = u16::from_le_bytes([p[0], p[1]]);
                *subscribed.get_mut(&id).expect("data before its subscription") += 1;
                assert_eq!(p.len() - 2, layouts[usize::from(id)].size);
                let t = u64::from_le_bytes(p[2..10].try_into().unwrap());
                assert!(
                    last.insert(id, t).is_none_or(|before| t > before),
                    "{} timestamps",
                    TOPICS[usize::from(id)].name
                );
            }
            b'L' => strings.push((p[0], String::from_utf8(p[9..].to_vec()).unwrap())),
            b'P' => changes.push(key(p)),
            b'S' => syncs += 1,
            other => panic!("unexpected message {}", other as char),
        }
    }
    assert_eq!(strings, [(b'6', "Armed by the test".to_string()), (b'4', "Disarmed".to_string())]);
    assert_eq!(changes, ["float AC_K1_P"]);
    assert!(syncs >= 3, "a sync per simulated second");
    // Inner topics every step (3001 steps from 100 ms to 3100 ms), outer at 250 Hz.
    assert_eq!(subscribed[&TopicId::VehicleAttitude.msg_id()], 3001);
    assert_eq!(subscribed[&TopicId::VehicleLocalPosition.msg_id()], 751);
    assert!(subscribed[&TopicId::AdaptiveRateControl.msg_id()] > 2900);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sdlog_mode_off_writes_nothing_and_boot_modes_start_at_the_first_step() {
    let dir = temp_dir("modes");
    for (mode, files) in [(-1.0, 0), (2.0, 1), (1.0, 2)] {
        std::fs::remove_dir_all(&dir).ok();
        let mut params = ParamStore::default();
        params.set(Param::SDLOG_MODE, mode).unwrap();
        let mut log = FlightLog::new(LogConfig { log_dir: dir.clone(), ..Default::default() });
        let mut pilot = Pilot::new(params, Plan::default());
        fly(&mut log, &mut pilot, 0, 10);
        assert_eq!(log.logging(), mode >= 0.0, "mode {mode}");
        for round in 0..2 {
            pilot.apply(&Action::Arm).unwrap();
            fly(&mut log, &mut pilot, 10 + 40 * round, 30 + 40 * round);
            pilot.apply(&Action::Disarm).unwrap();
            fly(&mut log, &mut pilot, 30 + 40 * round, 50 + 40 * round);
        }
        log.finish();
        // 1: boot until the first disarm, then arming to disarm: two logs (the second round).
        assert_eq!(logs(&dir).len(), files, "mode {mode}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_full_queue_drops_buffers_and_marks_the_gap_with_a_dropout() {
    let dir = temp_dir("dropout");
    let mut params = ParamStore::default();
    params.set(Param::SDLOG_MODE, 2.0).unwrap();
    let mut log = FlightLog::new(LogConfig { log_dir: dir.clone(), ..Default::default() });
    let mut pilot = flying_pilot(params);
    fly(&mut log, &mut pilot, 0, 1000);
    log.writer.as_ref().unwrap().saturate(true);
    fly(&mut log, &mut pilot, 1000, 3000);
    log.writer.as_ref().unwrap().saturate(false);
    fly(&mut log, &mut pilot, 3000, 4000);
    log.finish();
    assert!(log.counters.dropped_chunks >= 2, "{:?}", log.counters);
    let bytes = std::fs::read(&logs(&dir)[0]).unwrap();
    let (_, msgs) = messages(&bytes);
    let dropouts: Vec<_> = msgs.iter().filter(|m| m.0 == b'O').collect();
    assert_eq!(dropouts.len(), 1, "one gap, one dropout: {dropouts:?} {:?}", log.counters);
    let at = msgs.iter().position(|m| m.0 == b'O').unwrap();
    let ms = u16::from_le_bytes([msgs[at].1[0], msgs[at].1[1]]);
    // The buffers dropped held the samples from about 1 s to about 3 s.
    assert!((1800..=2300).contains(&ms), "dropout of {ms} ms");
    // The topics are subscribed again after the gap.
    assert!(msgs[at..].iter().any(|m| m.0 == b'A'));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn every_topic_of_a_flying_pilot_matches_its_format() {
    // The debug assertion in Sink::write checks each sample's size; sticks and motors too.
    let dir = temp_dir("sizes");
    let mut log = FlightLog::new(LogConfig { log_dir: dir.clone(), ..Default::default() });
    let mut pilot = flying_pilot(ParamStore::default());
    pilot.apply(&Action::Sticks(crate::flight::sticks::Sticks { forward: 0.5, ..Default::default() })).unwrap();
    fly(&mut log, &mut pilot, 0, 200);
    // The topics fed from outside the pilot: the plant's truth report, the estimator's error
    // and the replay journal (one record of two chunks).
    let truth = crate::link::sim::SimTruth { time_usec: 200_000, inertia: [0.16, 0.16, 0.32], disturbance: [0.1; 3] };
    log.truth(200_000, &truth);
    let m = crate::control::Measurement::default();
    log.estimator_error(200_000, &m, &m, 0, true);
    assert!(log.journal(&[crate::replay::Record { steps: 200, time_usec: 200_000, bytes: vec![7; 300] }]));
    log.finish();
    let bytes = std::fs::read(&logs(&dir)[0]).unwrap();
    let (_, msgs) = messages(&bytes);
    let ids: std::collections::HashSet<u16> =
        msgs.iter().filter(|m| m.0 == b'D').map(|m| u16::from_le_bytes([m.1[0], m.1[1]])).collect();
    assert_eq!(ids.len(), TOPICS.len(), "every topic has samples");
    // The journal comes back whole through the reader.
    let read = crate::ulog::reader::ULog::parse(&bytes).unwrap();
    let journal = crate::replay::recording::records(&read).unwrap();
    assert_eq!(journal.len(), 1);
    assert_eq!((journal[0].steps, journal[0].time_usec, journal[0].bytes.clone()), (200, 200_000, vec![7; 300]));
    std::fs::remove_dir_all(&dir).unwrap();
}
