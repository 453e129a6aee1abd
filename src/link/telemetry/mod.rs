//! Telemetry: which messages stream at which interval of simulated time, and how each one is
//! built from the pilot's state ([`builders`]).
//!
//! Every stream has a default interval, so clients that never ask (pymavlink scripts) still
//! get everything. SET_MESSAGE_INTERVAL changes an interval (0 = the default, −1 = off) and
//! REQUEST_MESSAGE sends one message now. `time_boot_ms` is simulated time, so a client that
//! estimates the speed factor from it (MAVSDK's Info plugin does) sees the true one. The raw
//! sensor messages (HIGHRES_IMU, SCALED_PRESSURE, ALTITUDE) are off by default ([`OFF`]) and
//! stream only at the rate a client asks for.

// PROTOCOL_VERSION is deprecated in the dialect, but clients still ask for it (MAVSDK,
// QGroundControl, MAVProxy): it must be answered.
#![allow(deprecated)]

pub mod builders;

use mavlink::dialects::common::{
    ALTITUDE_DATA, ATTITUDE_DATA, ATTITUDE_QUATERNION_DATA, AUTOPILOT_VERSION_DATA, BATTERY_STATUS_DATA,
    DEBUG_VECT_DATA, EXTENDED_SYS_STATE_DATA, GLOBAL_POSITION_INT_DATA, GPS_GLOBAL_ORIGIN_DATA, GPS_RAW_INT_DATA,
    HEARTBEAT_DATA, HIGHRES_IMU_DATA, HOME_POSITION_DATA, LOCAL_POSITION_NED_DATA, MISSION_CURRENT_DATA,
    NAMED_VALUE_FLOAT_DATA, PROTOCOL_VERSION_DATA, SCALED_PRESSURE_DATA, SYSTEM_TIME_DATA, SYS_STATUS_DATA,
    VFR_HUD_DATA,
};
use mavlink::MessageData;

/// The interval of a stream that is off.
pub const OFF: i64 = -1;

/// Message ids and default intervals (µs of simulated time; [`OFF`]: off until asked for).
pub const DEFAULT_STREAMS: [(u32, i64); 19] = [
    // The mission's progress (built by the ground-station core, which holds the plans).
    (MISSION_CURRENT_DATA::ID, 1_000_000),
    (HEARTBEAT_DATA::ID, 1_000_000),
    (SYS_STATUS_DATA::ID, 1_000_000),
    (SYSTEM_TIME_DATA::ID, 1_000_000),
    (ATTITUDE_DATA::ID, 50_000),
    (ATTITUDE_QUATERNION_DATA::ID, 50_000),
    (LOCAL_POSITION_NED_DATA::ID, 100_000),
    (GLOBAL_POSITION_INT_DATA::ID, 100_000),
    (GPS_RAW_INT_DATA::ID, 200_000),
    (VFR_HUD_DATA::ID, 250_000),
    (EXTENDED_SYS_STATE_DATA::ID, 1_000_000),
    (HOME_POSITION_DATA::ID, 2_000_000),
    // The origin of the local frame never moves: rarely.
    (GPS_GLOBAL_ORIGIN_DATA::ID, 10_000_000),
    (BATTERY_STATUS_DATA::ID, 1_000_000),
    // The controller's own view: ν2d (DEBUG_VECT "RATE_SP") and an adaptive estimate
    // (NAMED_VALUE_FLOAT "EST_IYY").
    (DEBUG_VECT_DATA::ID, 100_000),
    (NAMED_VALUE_FLOAT_DATA::ID, 100_000),
    // The raw sensors, on request.
    (HIGHRES_IMU_DATA::ID, OFF),
    (SCALED_PRESSURE_DATA::ID, OFF),
    (ALTITUDE_DATA::ID, OFF),
];

/// The shortest interval a client may ask for (1 kHz of simulated time).
pub const MIN_INTERVAL_US: i64 = 1_000;

/// True for the messages this autopilot can send on request.
pub fn can_send(id: u32) -> bool {
    DEFAULT_STREAMS.iter().any(|(m, _)| *m == id) || id == AUTOPILOT_VERSION_DATA::ID || id == PROTOCOL_VERSION_DATA::ID
}

fn default_interval(id: u32) -> Option<i64> {
    DEFAULT_STREAMS.iter().find(|(m, _)| *m == id).map(|(_, i)| *i)
}

#[derive(Clone, Copy, Debug)]
struct Stream {
    id: u32,
    /// µs; ≤ 0 is off.
    interval: i64,
    next: Option<u64>,
}

/// Stream intervals and when each is due next.
#[derive(Clone, Debug)]
pub struct Telemetry {
    /// Sorted by message id (the order messages of one instant go out in).
    streams: Vec<Stream>,
    /// No stream is due before this time (while time runs forward).
    earliest: u64,
    last_t: u64,
}

impl Default for Telemetry {
    fn default() -> Self {
        let mut streams: Vec<Stream> =
            DEFAULT_STREAMS.iter().map(|&(id, interval)| Stream { id, interval, next: None }).collect();
        streams.sort_by_key(|s| s.id);
        Self { streams, earliest: 0, last_t: 0 }
    }
}

impl Telemetry {
    /// SET_MESSAGE_INTERVAL: `interval_us` 0 = default (off for the streams off by default),
    /// −1 (any negative) = off, > 0 = that interval (at least [`MIN_INTERVAL_US`]). False for a
    /// message that does not stream.
    pub fn set_interval(&mut self, id: u32, interval_us: i64) -> bool {
        let Some(default) = default_interval(id) else { return false };
        let Some(s) = self.streams.iter_mut().find(|s| s.id == id) else { return false };
        s.interval = match interval_us {
            0 => default,
            i if i < 0 => OFF,
            i => i.max(MIN_INTERVAL_US),
        };
        s.next = None;
        self.earliest = 0;
        true
    }

    /// The interval in force, µs (−1 = off, or not a stream).
    pub fn interval(&self, id: u32) -> i64 {
        self.streams.iter().find(|s| s.id == id).map_or(-1, |s| s.interval)
    }

    /// Appends to `out` the streams due at `t_us` (in message-id order) and advances their
    /// schedule. Cheap when nothing is due.
    pub fn due(&mut self, t_us: u64, out: &mut Vec<u32>) {
        if t_us < self.earliest && t_us >= self.last_t {
            self.last_t = t_us;
            return;
        }
        self.last_t = t_us;
        let mut earliest = u64::MAX;
        for s in self.streams.iter_mut().filter(|s| s.interval > 0) {
            let interval = s.interval as u64;
            let next = *s.next.get_or_insert(t_us);
            if t_us >= next || t_us + interval < next {
                s.next = Some(t_us + interval);
                out.push(s.id);
            }
            earliest = earliest.min(s.next.unwrap_or(0));
        }
        self.earliest = earliest;
    }

    /// The simulator restarted: reschedule everything from the new clock.
    pub fn rebase(&mut self) {
        for s in &mut self.streams {
            s.next = None;
        }
        self.earliest = 0;
        self.last_t = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn due(t: &mut Telemetry, at: u64) -> Vec<u32> {
        let mut v = Vec::new();
        t.due(at, &mut v);
        v
    }

    /// The streams that are on by default.
    fn on_by_default() -> usize {
        DEFAULT_STREAMS.iter().filter(|(_, i)| *i > 0).count()
    }

    #[test]
    fn streams_run_at_their_intervals_of_simulated_time() {
        let mut t = Telemetry::default();
        assert_eq!(due(&mut t, 0).len(), on_by_default());
        let mut attitude = 0;
        let mut heartbeat = 0;
        for k in 1..=2000u64 {
            let ids = due(&mut t, k * 1000);
            attitude += ids.iter().filter(|&&i| i == ATTITUDE_DATA::ID).count();
            heartbeat += ids.iter().filter(|&&i| i == HEARTBEAT_DATA::ID).count();
        }
        // Two seconds: 20 Hz and 1 Hz.
        assert_eq!((attitude, heartbeat), (40, 2));
    }

    #[test]
    fn intervals_can_be_changed_switched_off_and_reset() {
        let mut t = Telemetry::default();
        assert!(t.set_interval(ATTITUDE_DATA::ID, 10));
        assert_eq!(t.interval(ATTITUDE_DATA::ID), MIN_INTERVAL_US);
        assert!(t.set_interval(ATTITUDE_DATA::ID, -1));
        assert!(!due(&mut t, 0).contains(&ATTITUDE_DATA::ID));
        assert!(t.set_interval(ATTITUDE_DATA::ID, 0));
        assert_eq!(t.interval(ATTITUDE_DATA::ID), 50_000);
        assert!(!t.set_interval(AUTOPILOT_VERSION_DATA::ID, 1000));
        assert!(!t.set_interval(9999, 1000));
        assert!(can_send(AUTOPILOT_VERSION_DATA::ID) && !can_send(9999));
        assert!(can_send(PROTOCOL_VERSION_DATA::ID) && can_send(HIGHRES_IMU_DATA::ID));
    }

    #[test]
    fn the_raw_sensor_streams_are_off_until_asked_for_at_any_rate() {
        let mut t = Telemetry::default();
        for id in [HIGHRES_IMU_DATA::ID, SCALED_PRESSURE_DATA::ID, ALTITUDE_DATA::ID] {
            assert_eq!(t.interval(id), OFF);
            assert!(can_send(id));
        }
        assert!(!due(&mut t, 0).contains(&HIGHRES_IMU_DATA::ID));
        // 50 Hz of simulated time: at 0, 20 ms, 40 ms; not at 10 ms.
        assert!(t.set_interval(HIGHRES_IMU_DATA::ID, 20_000));
        assert_eq!(t.interval(HIGHRES_IMU_DATA::ID), 20_000);
        let sent: Vec<u64> =
            (0..=40u64).map(|ms| ms * 1000).filter(|&at| due(&mut t, at).contains(&HIGHRES_IMU_DATA::ID)).collect();
        assert_eq!(sent, vec![0, 20_000, 40_000]);
        // 0 = the default, which is off.
        assert!(t.set_interval(HIGHRES_IMU_DATA::ID, 0));
        assert_eq!(t.interval(HIGHRES_IMU_DATA::ID), OFF);
        assert!((41..200u64).all(|ms| !due(&mut t, ms * 1000).contains(&HIGHRES_IMU_DATA::ID)));
    }

    #[test]
    fn system_time_streams_at_one_hertz_and_the_global_origin_every_ten_seconds() {
        let mut t = Telemetry::default();
        let (mut system_time, mut origin) = (0, 0);
        for ms in 0..20_000u64 {
            let ids = due(&mut t, ms * 1000);
            system_time += ids.iter().filter(|&&i| i == SYSTEM_TIME_DATA::ID).count();
            origin += ids.iter().filter(|&&i| i == GPS_GLOBAL_ORIGIN_DATA::ID).count();
        }
        assert_eq!((system_time, origin), (20, 2));
    }

    #[test]
    fn a_restarted_clock_reschedules_every_stream() {
        let mut t = Telemetry::default();
        due(&mut t, 0);
        due(&mut t, 5_000_000);
        t.rebase();
        assert_eq!(due(&mut t, 0).len(), on_by_default());
    }
}
