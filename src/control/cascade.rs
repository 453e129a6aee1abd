//! The full cascade: position PD → thrust and attitude → body-rate command → rate law.

use super::attitude::{filter_sample, rate_command, RateCommand};
use super::config::ControlConfig;
use super::frames::Attitude;
use super::position::virtual_control;
use super::rate::{RateController, RateInput, RateLaw, RateState, Saturation};
use super::thrust::{thrust_and_attitude, DragVelocity, Heading, ThrustLimits};
use super::trajectory::Reference;
use super::V3;

/// The full state measurement the paper's controllers assume (paper frame: NWU / FLU).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Measurement {
    /// η1, m.
    pub position: V3,
    /// η̇1, m/s.
    pub velocity: V3,
    /// η2 = (φ, θ, ψ), rad.
    pub euler: V3,
    /// ν2 = (p, q, r), rad/s.
    pub rates: V3,
}

/// The controller's dynamic state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CascadeState {
    pub rate: RateState,
    /// ξ of the attitude dirty derivative (φ, θ; z unused).
    pub attitude_filter: V3,
}

impl CascadeState {
    #[inline]
    pub fn axpy(&self, h: f64, d: &Self) -> Self {
        Self { rate: self.rate.axpy(h, &d.rate), attitude_filter: self.attitude_filter + d.attitude_filter * h }
    }
}

/// Everything the cascade computed at one evaluation (for logging and the plant).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CascadeOutput {
    /// U of eq (7), m/s².
    pub virtual_control: V3,
    /// u, N.
    pub thrust: f64,
    /// η2d = (φd, θd, ψd), rad.
    pub attitude_command: V3,
    /// ν2d, rad/s.
    pub rate_command: V3,
    /// τ, N·m.
    pub torque: V3,
}

/// The outer loop's result before the rate law runs (held between outer-loop samples when the
/// position loop runs slower than the rate loop).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outer {
    pub virtual_control: V3,
    pub thrust: f64,
    pub attitude_command: V3,
    pub yaw_rate: f64,
}

/// The cascade with its configuration and selected rate law.
#[derive(Clone, Debug, PartialEq)]
pub struct Cascade {
    pub config: ControlConfig,
    pub rate: RateController,
}

impl Cascade {
    pub fn new(config: ControlConfig) -> Self {
        let rate = config.rate_controller();
        Self { config, rate }
    }

    #[inline]
    fn outer(&self, reference: &Reference, heading: &Heading, m: &Measurement, att: &Attitude) -> Outer {
        let c = &self.config;
        let u = virtual_control(&c.position, reference, &m.position, &m.velocity);
        let drag_v = match c.drag_velocity {
            DragVelocity::Actual => m.velocity,
            DragVelocity::Desired => reference.velocity,
        };
        let limits = ThrustLimits { min_thrust: c.min_thrust, max_tilt: c.max_tilt };
        let ta = thrust_and_attitude(&c.model, c.thrust, &u, &drag_v, heading, att, &limits);
        Outer {
            virtual_control: u,
            thrust: ta.thrust,
            attitude_command: V3::new(ta.roll, ta.pitch, reference.yaw),
            yaw_rate: reference.yaw_rate,
        }
    }

    /// ν2d for the outer-loop result `o` with the filter at `xi`: the attitude → rate
    /// conversion with the yaw-rate feed-forward and ν2d within [`ControlConfig::rate_limit`].
    #[inline]
    fn rate_command(&self, o: &Outer, m: &Measurement, att: &Attitude, xi: &V3) -> RateCommand {
        let Some(limit) = &self.config.rate_limit else {
            return rate_command(&self.config.attitude, &o.attitude_command, o.yaw_rate, &m.euler, att, xi);
        };
        let yaw_rate = clamp_finite(o.yaw_rate, limit.z);
        let mut cmd = rate_command(&self.config.attitude, &o.attitude_command, yaw_rate, &m.euler, att, xi);
        cmd.rates = V3::from_fn(|i, _| clamp_finite(cmd.rates[i], limit[i]));
        cmd
    }

    /// The state at t = 0: filter at η2d(0), rate law initialized from ν2(0) and ν2d(0).
    pub fn initial_state(&self, reference: &Reference, m: &Measurement) -> CascadeState {
        let att = Attitude::new(&m.euler);
        let o = self.outer(reference, &Heading::new(reference.yaw), m, &att);
        let xi = V3::new(o.attitude_command.x, o.attitude_command.y, 0.0);
        let cmd = self.rate_command(&o, m, &att, &xi);
        let input = RateInput { rates: m.rates, command: cmd.rates };
        CascadeState { rate: self.rate.initial_state(&input), attitude_filter: xi }
    }

    /// Continuous time: the outputs and dx/dt of the controller state.
    #[inline]
    pub fn evaluate(&self, reference: &Reference, m: &Measurement, s: &CascadeState) -> (CascadeOutput, CascadeState) {
        self.evaluate_with_trig(reference, &Heading::new(reference.yaw), m, &Attitude::new(&m.euler), s)
    }

    /// [`Self::evaluate`] with the trigonometry of ψd (`heading`, of `reference.yaw`) and of
    /// `m.euler` (`att`) supplied by the caller.
    #[inline]
    pub fn evaluate_with_trig(
        &self,
        reference: &Reference,
        heading: &Heading,
        m: &Measurement,
        att: &Attitude,
        s: &CascadeState,
    ) -> (CascadeOutput, CascadeState) {
        let mut d = CascadeState::default();
        let out = self.evaluate_into(reference, heading, m, att, s, &mut d);
        (out, d)
    }

    /// [`Self::evaluate_with_trig`] writing dx/dt of the controller state into `d` (no copy of
    /// the state out of the call: the in-process harness evaluates it in every RK4 stage).
    #[inline]
    pub fn evaluate_into(
        &self,
        reference: &Reference,
        heading: &Heading,
        m: &Measurement,
        att: &Attitude,
        s: &CascadeState,
        d: &mut CascadeState,
    ) -> CascadeOutput {
        let o = self.outer(reference, heading, m, att);
        let cmd = self.rate_command(&o, m, att, &s.attitude_filter);
        let input = RateInput { rates: m.rates, command: cmd.rates };
        let torque;
        (torque, d.rate) = self.rate.evaluate(&s.rate, &input);
        d.attitude_filter = cmd.filter_rate;
        CascadeOutput {
            virtual_control: o.virtual_control,
            thrust: o.thrust,
            attitude_command: o.attitude_command,
            rate_command: cmd.rates,
            torque,
        }
    }

    /// Sampled data: the outputs for this sample, holding for `ts`; advances the state.
    pub fn sample(&self, reference: &Reference, m: &Measurement, s: &mut CascadeState, ts: f64) -> CascadeOutput {
        let o = self.outer_sample(reference, m);
        self.inner_sample(&o, m, s, ts)
    }

    /// The position loop alone: U, u and η2d for this reference and measurement.
    pub fn outer_sample(&self, reference: &Reference, m: &Measurement) -> Outer {
        self.outer(reference, &Heading::new(reference.yaw), m, &Attitude::new(&m.euler))
    }

    /// The attitude and rate loops for a (possibly held) outer-loop result.
    pub fn inner_sample(&self, o: &Outer, m: &Measurement, s: &mut CascadeState, ts: f64) -> CascadeOutput {
        self.inner_sample_limited(o, m, s, ts, &Saturation::NONE)
    }

    /// [`Self::inner_sample`] with the actuators' saturation of the last sample, on whose axes
    /// the adaptive laws hold their estimates ([`RateLaw::sample_limited`]).
    pub fn inner_sample_limited(
        &self,
        o: &Outer,
        m: &Measurement,
        s: &mut CascadeState,
        ts: f64,
        saturation: &Saturation,
    ) -> CascadeOutput {
        let att = Attitude::new(&m.euler);
        let o = *o;
        let cmd = self.rate_command(&o, m, &att, &s.attitude_filter);
        let input = RateInput { rates: m.rates, command: cmd.rates };
        let torque = self.rate.sample_limited(&mut s.rate, &input, ts, saturation);
        s.attitude_filter = filter_sample(&self.config.attitude, &o.attitude_command, &s.attitude_filter, ts);
        CascadeOutput {
            virtual_control: o.virtual_control,
            thrust: o.thrust,
            attitude_command: o.attitude_command,
            rate_command: cmd.rates,
            torque,
        }
    }

    /// The rate law's effective estimates at this state (for logs and plots).
    pub fn estimates(&self, s: &CascadeState, rates: &V3, command: &V3) -> super::rate::Estimates {
        self.rate.estimates(&s.rate, &RateInput { rates: *rates, command: *command })
    }
}

/// `x` within [−limit, limit]; a non-finite `x` (NaN) gives 0, ±∞ the limit.
#[inline]
fn clamp_finite(x: f64, limit: f64) -> f64 {
    if x.is_nan() {
        0.0
    } else {
        x.clamp(-limit, limit)
    }
}
