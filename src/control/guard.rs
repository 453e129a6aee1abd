//! The guard on the adaptive rate laws (a safety layer for flying, not in the paper).
//!
//! The projection ([`super::rate::bounds`]) keeps ECAA's, the new scheme's and the ASMC's
//! estimates bounded, but a bounded estimate can still sit at a wrong face for good (one wild
//! measurement drives ŵ3 to its ceiling, and (27) brings it back only at the rate Γ3 ν̃ s of a
//! small error). The guard watches the flying law once per sample and trips on
//!
//! * a non-finite value: the law's state or its torque is NaN or infinite;
//! * an estimate at its bound (a face of its box) for [`GuardConfig::bound_time`] without a
//!   break;
//! * a rate-tracking error max|ν − ν2d| above [`GuardConfig::error_threshold`] for
//!   [`GuardConfig::error_time`] without a break. While the actuators cut the very torque that
//!   would correct the error (a full-stick yaw reversal takes seconds at the rotors' yaw
//!   authority, whatever the law), the timer holds: no law could do better, and the adaptive
//!   laws hold their estimates then ([`super::rate::Saturation`]).
//!
//! On a trip the pilot hands the rate loop to the PID law bumplessly
//! ([`super::rate::RateLaw::bumpless_state`]) and tells the ground stations which trigger fired.
//! The guard is pure: time is the sum of the sample periods it is given.

use super::rate::{AtBound, Pid, RateController, RateInput, RateKind, RateLaw, RateState, Saturation};
use super::V3;

/// What the guard sees of one sample.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Observation {
    /// The law's state after the sample.
    pub state: RateState,
    pub input: RateInput,
    /// The torque the law asked for, N·m.
    pub torque: V3,
    /// The axes the actuators cut at the last sample.
    pub saturation: Saturation,
}

/// A hand-over to the PID law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Handover {
    pub trip: Trip,
    /// The law that was flying.
    pub from: RateKind,
    /// The PID law's torque for this sample, N·m: the law's own when finite (bumpless).
    pub torque: V3,
}

/// When the guard trips.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuardConfig {
    /// Rate-tracking error above which the error timer runs, rad/s.
    pub error_threshold: f64,
    /// How long the error must stay above the threshold, s.
    pub error_time: f64,
    /// How long an estimate may stay at its bound, s.
    pub bound_time: f64,
}

impl Default for GuardConfig {
    /// The flying defaults (AC_GUARD_ERR, AC_GUARD_ERR_T, AC_GUARD_BND_T).
    fn default() -> Self {
        Self { error_threshold: 2.0, error_time: 2.0, bound_time: 1.0 }
    }
}

/// Which trigger fired.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Trip {
    /// The law's state or torque is NaN or infinite.
    NonFinite,
    /// An estimate stayed at its bound for `seconds`.
    AtBound { at: AtBound, seconds: f64 },
    /// The error on `axis` was above the threshold for `seconds`; `error` is its last value.
    TrackingError { axis: usize, error: f64, seconds: f64 },
}

/// The body-rate axis names p, q, r.
const AXES: [&str; 3] = ["p", "q", "r"];

impl Trip {
    /// The STATUSTEXT announcing the hand-over from `law` (ASCII, within STATUSTEXT's 50
    /// characters for errors below 10 rad/s and times below 100 s).
    pub fn notice(&self, law: RateKind) -> String {
        let name = match law {
            RateKind::Pid => "PID",
            RateKind::Ecaa => "ECAA",
            RateKind::NewScheme => "new scheme",
            RateKind::Asmc => "ASMC",
        };
        match *self {
            Trip::NonFinite => format!("Rate guard: {name} non-finite -> PID"),
            Trip::AtBound { at, seconds } => {
                format!("Rate guard: {name} {} {} at bound {seconds:.1}s -> PID", at.estimate.name(), AXES[at.axis])
            }
            Trip::TrackingError { axis, error, seconds } => {
                format!("Rate guard: {name} {} err {error:.2} for {seconds:.1}s -> PID", AXES[axis])
            }
        }
    }
}

/// The guard's timers, and the trip once it has fired.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Guard {
    /// Time the tracking error has been above the threshold, s.
    error_for: f64,
    /// Time an estimate has been at its bound, s.
    bound_for: f64,
    /// The trip that handed the rate loop to the PID law (latched until [`Self::reset`]).
    tripped: Option<Trip>,
    /// The last finite measured rates (per axis) and torque, for a hand-over from a sample
    /// that is not finite.
    last_rates: V3,
    last_torque: V3,
}

impl Guard {
    /// Checks one sample of `law` of period `ts`. Returns the trip when one fires now; nothing
    /// once tripped.
    pub fn check<L: RateLaw>(&mut self, config: &GuardConfig, law: &L, obs: &Observation, ts: f64) -> Option<Trip> {
        if self.tripped.is_some() {
            return None;
        }
        let trip = if !obs.state.is_finite() || !obs.torque.iter().all(|x| x.is_finite()) {
            Some(Trip::NonFinite)
        } else {
            self.tracking(config, obs, ts).or_else(|| self.bound(config, law, obs, ts))
        };
        self.tripped = trip;
        trip
    }

    /// The tracking-error trigger: the timer runs while an axis is above the threshold and not
    /// cut in the direction that would correct it, holds while every such axis is, and restarts
    /// once no axis is above.
    fn tracking(&mut self, config: &GuardConfig, obs: &Observation, ts: f64) -> Option<Trip> {
        let e = obs.input.rates - obs.input.command;
        // A NaN error counts as above the threshold.
        let over = |i: usize| e[i].is_nan() || e[i].abs() > config.error_threshold;
        let explained = |i: usize| obs.saturation.0[i] != 0 && f64::from(obs.saturation.0[i]) == -e[i].signum();
        if !(0..3).any(over) {
            self.error_for = 0.0;
            return None;
        }
        let axis = (0..3).filter(|&i| over(i) && !explained(i)).max_by(|&a, &b| e[a].abs().total_cmp(&e[b].abs()))?;
        self.error_for += ts;
        (self.error_for >= config.error_time).then_some(Trip::TrackingError {
            axis,
            error: e[axis].abs(),
            seconds: self.error_for,
        })
    }

    /// The at-bound trigger.
    fn bound<L: RateLaw>(&mut self, config: &GuardConfig, law: &L, obs: &Observation, ts: f64) -> Option<Trip> {
        let Some(at) = law.at_bound(&obs.state, &obs.input) else {
            self.bound_for = 0.0;
            return None;
        };
        self.bound_for += ts;
        (self.bound_for >= config.bound_time).then_some(Trip::AtBound { at, seconds: self.bound_for })
    }

    /// One sample of the guard's watch over `law` (a PID law is not watched): on a trip `law`
    /// becomes `pid`, started bumplessly ([`RateLaw::bumpless_state`]) in `state` from this
    /// sample's torque and rates, or, where those are not finite, from the last finite ones.
    pub fn supervise(
        &mut self,
        config: &GuardConfig,
        law: &mut RateController,
        pid: &Pid,
        state: &mut RateState,
        obs: &Observation,
        ts: f64,
    ) -> Option<Handover> {
        let finite = |v: &V3| v.iter().all(|x| x.is_finite());
        let handover = if finite(&obs.torque) { obs.torque } else { self.last_torque };
        let rates = obs.input.rates.zip_map(&self.last_rates, |r, last| if r.is_finite() { r } else { last });
        (self.last_rates, self.last_torque) = (rates, handover);
        if law.kind() == RateKind::Pid {
            self.pause();
            return None;
        }
        let trip = self.check(config, law, obs, ts)?;
        let command = obs.input.command.map(|x| if x.is_finite() { x } else { 0.0 });
        let input = RateInput { rates, command };
        *state = pid.bumpless_state(&input, &handover);
        let from = law.kind();
        *law = RateController::Pid(*pid);
        Some(Handover { trip, from, torque: law.evaluate(state, &input).0 })
    }

    /// The trip that handed over, if one has.
    pub fn tripped(&self) -> Option<Trip> {
        self.tripped
    }

    /// Timers to zero and the latch released (a new flight, or the operator chose a law).
    pub fn reset(&mut self) {
        *self = Self { last_rates: self.last_rates, last_torque: self.last_torque, ..Self::default() };
    }

    /// Timers to zero, the latch kept (a sample the guard does not watch).
    pub fn pause(&mut self) {
        self.error_for = 0.0;
        self.bound_for = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::rate::{Ecaa, Estimate, EstimateBounds, Interval};

    fn bounded_ecaa() -> Ecaa {
        Ecaa {
            bounds: Some(EstimateBounds {
                w1: Interval::symmetric(V3::repeat(2.0)),
                w2: Interval::symmetric(V3::repeat(1.0)),
                w3: Interval::within_factor(V3::new(0.16, 0.16, 0.32), 4.0),
                nu_hat: Interval::symmetric(V3::repeat(4.0)),
            }),
            ..Default::default()
        }
    }

    const TS: f64 = 1e-3;

    /// The steps (counted from 0) at which `g` fires over `n` samples of `obs`.
    fn fires(g: &mut Guard, config: &GuardConfig, law: &Ecaa, obs: &Observation, n: usize) -> Vec<usize> {
        (0..n).filter(|_| g.check(config, law, obs, TS).is_some()).collect()
    }

    #[test]
    fn each_trigger_fires_after_its_time_and_only_then() {
        let config = GuardConfig { error_threshold: 1.0, error_time: 0.5, bound_time: 0.2 };
        let law = bounded_ecaa();
        let input = RateInput { rates: V3::new(0.1, 0.0, 0.0), command: V3::zeros() };
        let calm = Observation { state: law.initial_state(&input), input, ..Default::default() };
        let mut g = Guard::default();
        assert!(fires(&mut g, &config, &law, &calm, 5000).is_empty());
        // Tracking error on r: fires at 0.5 s, not before, and once.
        let wild = Observation { input: RateInput { rates: V3::new(0.0, 0.0, -1.5), command: V3::zeros() }, ..calm };
        assert_eq!(fires(&mut g, &config, &law, &wild, 1000), vec![499]);
        let Some(Trip::TrackingError { axis: 2, error, .. }) = g.tripped() else { panic!("{:?}", g.tripped()) };
        assert_eq!(error, 1.5);
        // A break in the error restarts the timer.
        g.reset();
        for k in 0..2000 {
            let obs = if k % 400 == 399 { calm } else { wild };
            assert!(g.check(&config, &law, &obs, TS).is_none(), "{k}");
        }
        // At bound: ŵ3 on q at its floor.
        let mut low = calm;
        low.state.w3.y = 0.04;
        g.reset();
        assert_eq!(fires(&mut g, &config, &law, &low, 400), vec![199]);
        let Some(Trip::AtBound { at, .. }) = g.tripped() else { panic!() };
        assert_eq!((at.estimate, at.axis), (Estimate::W3, 1));
        // Non-finite: at once, torque or state.
        g.reset();
        let nan_torque = Observation { torque: V3::new(f64::NAN, 0.0, 0.0), ..calm };
        assert_eq!(g.check(&config, &law, &nan_torque, TS), Some(Trip::NonFinite));
        g.reset();
        let mut bad = calm;
        bad.state.nu_hat.z = f64::INFINITY;
        assert_eq!(g.check(&config, &law, &bad, TS), Some(Trip::NonFinite));
    }

    #[test]
    fn an_error_the_saturated_actuators_explain_holds_the_timer() {
        let config = GuardConfig { error_threshold: 1.0, error_time: 0.5, bound_time: 10.0 };
        let law = bounded_ecaa();
        // r = −1.5 below its set point: the correcting torque is positive, and it is cut.
        let input = RateInput { rates: V3::new(0.0, 0.0, -1.5), command: V3::zeros() };
        let cut = Observation {
            state: law.initial_state(&input),
            input,
            saturation: Saturation([0, 0, 1]),
            ..Default::default()
        };
        let free = Observation { saturation: Saturation::NONE, ..cut };
        let wrong_way = Observation { saturation: Saturation([0, 0, -1]), ..cut };
        let mut g = Guard::default();
        assert!(fires(&mut g, &config, &law, &cut, 5000).is_empty());
        // The timer held, not restarted: 0.3 s free, 1 s cut, 0.2 s free fires at the end.
        g.reset();
        assert!(fires(&mut g, &config, &law, &free, 300).is_empty());
        assert!(fires(&mut g, &config, &law, &cut, 1000).is_empty());
        assert_eq!(fires(&mut g, &config, &law, &free, 300), vec![199]);
        // Cut the other way (the law pushes the error up and is cut): counted.
        g.reset();
        assert_eq!(fires(&mut g, &config, &law, &wrong_way, 600), vec![499]);
    }

    #[test]
    fn notices_name_the_law_and_the_trigger_within_a_statustext() {
        let at = AtBound { estimate: Estimate::W3, axis: 2 };
        let texts = [
            Trip::NonFinite.notice(RateKind::NewScheme),
            Trip::AtBound { at, seconds: 1.0 }.notice(RateKind::Ecaa),
            Trip::TrackingError { axis: 0, error: 12.345, seconds: 2.0 }.notice(RateKind::Asmc),
            Trip::AtBound { at, seconds: 99.94 }.notice(RateKind::NewScheme),
            Trip::TrackingError { axis: 1, error: 9.994, seconds: 99.94 }.notice(RateKind::NewScheme),
        ];
        assert_eq!(texts[0], "Rate guard: new scheme non-finite -> PID");
        assert_eq!(texts[1], "Rate guard: ECAA w3 r at bound 1.0s -> PID");
        assert_eq!(texts[2], "Rate guard: ASMC p err 12.35 for 2.0s -> PID");
        assert!(texts.iter().all(|t| t.len() <= 50 && t.is_ascii()), "{texts:?}");
    }
}
