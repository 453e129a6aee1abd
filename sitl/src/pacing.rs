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
        self.anchor_wall = Instant::now();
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
        let Some(deadline) = self.deadline(t) else {
            self.behind = true;
            return;
        };
        let now = Instant::now();
        // Waking from a sleep always overshoots a little: late by a whole MIN_SLEEP is behind.
        self.behind = now > deadline + MIN_SLEEP;
        if deadline >= now + MIN_SLEEP {
            std::thread::sleep(deadline - now);
        } else if now > deadline + MAX_LAG {
            self.reanchor(t);
        }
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
        assert!(wall < Duration::from_millis(300), "{wall:?}");
    }

    #[test]
    fn a_long_stall_reanchors_instead_of_catching_up() {
        let mut p = Pacer::new(Speed::Factor(1.0));
        std::thread::sleep(Duration::from_millis(150));
        p.wait_for(0.001); // 149 ms late: re-anchor at t = 0.001
        let d = p.deadline(0.011).unwrap();
        let ahead = d.saturating_duration_since(Instant::now());
        assert!(ahead > Duration::from_millis(5), "{ahead:?}");
        assert_eq!(Pacer::new(Speed::Max).deadline(5.0), None);
    }

    #[test]
    fn a_paced_loop_on_schedule_is_not_behind_and_max_always_is() {
        let mut p = Pacer::new(Speed::Factor(1.0));
        p.wait_for(0.010);
        assert!(!p.behind());
        p.wait_for(0.0105);
        assert!(!p.behind(), "waking from the sleep is not being behind");
        std::thread::sleep(Duration::from_millis(20));
        p.wait_for(0.011);
        assert!(p.behind());
        let mut m = Pacer::new(Speed::Max);
        m.wait_for(1.0);
        assert!(m.behind());
    }
}
