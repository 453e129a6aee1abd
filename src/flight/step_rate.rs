//! The plant's step rate against `RATE_LOOP_HZ`.
//!
//! The loops take their sample times from the plant's timestamps, so a plant stepping at
//! another rate than configured still flies with the right time constants. A mismatch is
//! still worth a warning: gains tuned for one rate may not suit another, and a 250 Hz plant
//! under a 1 kHz configuration is usually a forgotten parameter. [`StepRate`] watches the
//! intervals and reports once per session when [`STEADY_STEPS`] intervals in a row agree with
//! each other and differ from the configured period by more than [`TOLERANCE`]; isolated
//! gaps (a plant that moved on without our answer) do not count.

/// Relative difference of the step interval from the configured period that is a mismatch.
pub const TOLERANCE: f64 = 0.05;
/// Consecutive equal intervals that make a rate.
pub const STEADY_STEPS: u32 = 50;

/// Watches the plant's step intervals.
#[derive(Clone, Debug, Default)]
pub struct StepRate {
    interval_us: u64,
    same: u32,
    warned: bool,
}

impl StepRate {
    /// One step `interval_us` after the previous; `configured_hz` is RATE_LOOP_HZ. Returns the
    /// warning text the first time a steady rate differs from it.
    pub fn observe(&mut self, interval_us: u64, configured_hz: f64) -> Option<String> {
        if interval_us == 0 || self.warned {
            return None;
        }
        if interval_us == self.interval_us {
            self.same = self.same.saturating_add(1);
        } else {
            (self.interval_us, self.same) = (interval_us, 1);
        }
        let plant_hz = 1e6 / interval_us as f64;
        if self.same < STEADY_STEPS || (plant_hz / configured_hz - 1.0).abs() <= TOLERANCE {
            return None;
        }
        self.warned = true;
        Some(format!(
            "Plant steps at {plant_hz:.0} Hz, RATE_LOOP_HZ is {configured_hz:.0}: loops follow the plant's time"
        ))
    }

    /// A new session (the plant restarted): warn again if the rate still differs.
    pub fn reset(&mut self) {
        *self = Self::default();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_steady_other_rate_warns_once_and_gaps_or_the_configured_rate_never() {
        let mut r = StepRate::default();
        // The configured rate, with an occasional missed step, never warns.
        for k in 0..500 {
            assert_eq!(r.observe(if k % 7 == 0 { 2000 } else { 1000 }, 1000.0), None);
        }
        // 250 Hz steps: a warning after STEADY_STEPS of them, naming both rates, then silence.
        let warnings: Vec<_> = (0..200).filter_map(|_| r.observe(4000, 1000.0)).collect();
        assert_eq!(warnings.len(), 1);
        assert!(warnings[0].contains("250 Hz") && warnings[0].contains("1000"), "{}", warnings[0]);
        r.reset();
        let again = (0..STEADY_STEPS).filter_map(|_| r.observe(4000, 1000.0)).count();
        assert_eq!(again, 1, "after a restart it warns again");
        // Within tolerance (1 kHz configured, 1.04 kHz plant): no warning.
        let mut near = StepRate::default();
        assert!((0..200).all(|_| near.observe(962, 1000.0).is_none()));
    }
}
