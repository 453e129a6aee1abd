//! Wall-clock pacing of the lockstep loop.
//!
//! Step k is sent no earlier than `anchor_wall + (t_k − anchor_sim) / speed` on the monotonic
//! clock, except that the pacer only sleeps once it is at least [`MIN_SLEEP`] ahead: steps
//! run in short bursts (a 1 kHz loop at real time sleeps every 2 ms, not every step), which
//! halves the plant's CPU at `--speed 1` on a VM where every wake-up is costly. Simulated time
//! thus leads the wall clock by less than `MIN_SLEEP · speed`. Behind schedule the loop does
//! not sleep; more than [`MAX_LAG`] behind (a stalled
//! autopilot, a resend), or when the peer changes, the anchor moves to now so the loop never
//! races to catch up. `--speed max` never sleeps.

use std::str::FromStr;
use std::time::{Duration, Instant};

/// Lag behind the schedule after which the pacer re-anchors instead of catching up.
pub const MAX_LAG: Duration = Duration::from_millis(100);
/// The pacer sleeps only when at least this far ahead of the schedule.
pub const MIN_SLEEP: Duration = Duration::from_millis(2);

/// How fast simulated time runs against wall time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Speed {
    /// `speed` simulated seconds per wall second.
    Factor(f64),
    /// As fast as the autopilot answers.
    Max,
}

impl FromStr for Speed {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        if s.eq_ignore_ascii_case("max") {
            return Ok(Speed::Max);
        }
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() && v > 0.0 => Ok(Speed::Factor(v)),
            _ => Err(format!("speed must be a positive number or `max`, got `{s}`")),
        }
    }
}

/// The pacing state: a (wall, sim) anchor pair.
#[derive(Clone, Debug)]
pub struct Pacer {
    speed: Speed,
    anchor_wall: Instant,
    anchor_sim: f64,
    behind: bool,
}

impl Pacer {
    pub fn new(speed: Speed) -> Self {
        Self { speed, anchor_wall: Instant::now(), anchor_sim: 0.0, behind: false }
    }

    /// Makes sim time `t` correspond to now.
    pub fn reanchor(&mut self, t: f64) {
        self.reanchor_at(t, Instant::now());
    }

    fn reanchor_at(&mut self, t: f64, now: Instant) {
        self.anchor_wall = now;
        self.anchor_sim = t;
    }

    /// The wall deadline for sim time `t`, or `None` with `Speed::Max`.
    pub fn deadline(&self, t: f64) -> Option<Instant> {
        match self.speed {
            Speed::Max => None,
            Speed::Factor(f) => Some(self.anchor_wall + Duration::from_secs_f64(((t - self.anchor_sim) / f).max(0.0))),
        }
    }

    /// Sleeps until sim time `t` is due if that is at least [`MIN_SLEEP`] away; re-anchors
    /// when more than [`MAX_LAG`] late.
    pub fn wait_for(&mut self, t: f64) {
        if let Some(pause) = self.plan(t, Instant::now()) {
            std::thread::sleep(pause);
        }
    }

    /// The decision of [`Self::wait_for`] at wall time `now`, without the sleep: how long to
    /// sleep, if at all. Sets [`Self::behind`] and re-anchors when more than [`MAX_LAG`] late.
    fn plan(&mut self, t: f64, now: Instant) -> Option<Duration> {
        let Some(deadline) = self.deadline(t) else {
            self.behind = true;
            return None;
        };
        // Waking from a sleep always overshoots a little: late by a whole MIN_SLEEP is behind.
        self.behind = now > deadline + MIN_SLEEP;
        if deadline >= now + MIN_SLEEP {
            return Some(deadline - now);
        }
        if now > deadline + MAX_LAG {
            self.reanchor_at(t, now);
        }
        None
    }

    /// True when the last [`Self::wait_for`] found its deadline past by more than
    /// [`MIN_SLEEP`]: the loop cannot keep the pace and runs flat out (always with
    /// `Speed::Max`), so waiting for the peer should not cost wake-ups.
    pub fn behind(&self) -> bool {
        self.behind
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_factors_and_max() {
        assert_eq!("max".parse::<Speed>(), Ok(Speed::Max));
        assert_eq!("2.5".parse::<Speed>(), Ok(Speed::Factor(2.5)));
        assert!("0".parse::<Speed>().is_err());
        assert!("-1".parse::<Speed>().is_err());
        assert!("inf".parse::<Speed>().is_err());
    }

    /// A pacer anchored at wall time `start`, sim time 0.
    fn at(speed: Speed, start: Instant) -> Pacer {
        Pacer { speed, anchor_wall: start, anchor_sim: 0.0, behind: false }
    }

    fn ms(n: f64) -> Duration {
        Duration::from_secs_f64(n * 1e-3)
    }

    #[test]
    fn it_sleeps_until_the_deadline_only_when_min_sleep_ahead() {
        let start = Instant::now();
        let mut p = at(Speed::Factor(2.0), start);
        // t = 10 ms at speed 2 is due 5 ms after the anchor.
        assert_eq!(p.plan(0.010, start), Some(ms(5.0)));
        assert_eq!(p.plan(0.010, start + ms(3.0)), Some(ms(2.0)), "exactly MIN_SLEEP ahead sleeps");
        assert_eq!(p.plan(0.010, start + ms(3.5)), None, "less than MIN_SLEEP ahead runs on");
        assert!(!p.behind());
    }

    #[test]
    fn it_is_behind_only_when_late_by_more_than_min_sleep() {
        let start = Instant::now();
        let mut p = at(Speed::Factor(1.0), start);
        assert_eq!(p.plan(0.010, start + ms(12.0)), None);
        assert!(!p.behind(), "waking from the sleep is not being behind");
        assert_eq!(p.plan(0.010, start + ms(12.5)), None);
        assert!(p.behind());
        assert_eq!(p.plan(0.020, start + ms(12.5)), Some(ms(7.5)));
        assert!(!p.behind(), "back on schedule");
        let mut m = Pacer::new(Speed::Max);
        assert_eq!(m.plan(1.0, Instant::now()), None);
        assert!(m.behind());
        assert_eq!(m.deadline(5.0), None);
    }

    #[test]
    fn a_long_stall_reanchors_instead_of_catching_up() {
        let start = Instant::now();
        let mut p = at(Speed::Factor(1.0), start);
        // 50 ms late: catch up, the anchor stays.
        assert_eq!(p.plan(0.001, start + ms(51.0)), None);
        assert_eq!(p.deadline(0.011), Some(start + ms(11.0)));
        // 149 ms late: re-anchor at t = 0.001, so t = 0.011 is due 10 ms later.
        let now = start + ms(150.0);
        assert_eq!(p.plan(0.001, now), None);
        assert!(p.behind());
        assert_eq!(p.deadline(0.011), Some(now + ms(10.0)));
    }

    #[test]
    fn real_time_pacing_takes_the_simulated_time() {
        let mut p = Pacer::new(Speed::Factor(1.0));
        let start = Instant::now();
        for k in 0..=30 {
            p.wait_for(k as f64 * 1e-3);
        }
        let wall = start.elapsed();
        // The last sleep may be skipped when less than MIN_SLEEP remains.
        assert!(wall >= Duration::from_millis(30) - MIN_SLEEP, "{wall:?}");
        // Generous: a loaded machine may wake the thread late; a pacer that overslept by a
        // whole step each time would take over 60 ms, so the stricter checks are above.
        assert!(wall < Duration::from_secs(1), "{wall:?}");
    }
}
