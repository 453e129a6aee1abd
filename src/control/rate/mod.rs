//! The attitude-rate loop: ν2d → τ, behind one trait.
//!
//! Every law is written twice from the same formulas: [`RateLaw::evaluate`] gives τ and the
//! time derivative of the law's state for a continuous-time simulation (RK4 on the joint
//! plant + controller state), and [`RateLaw::sample`] advances the state by one sample of a
//! sampled-data controller, as the autopilot runs it: τ is held between samples, the reference
//! model is discretized exactly and the adaptive laws use forward Euler.

pub mod asmc;
pub mod bounds;
pub mod ecaa;
pub mod new_scheme;
pub mod pid;

use super::V3;
pub use asmc::{Asmc, AsmcBounds, AsmcLaw};
pub use bounds::{AtBound, Estimate, EstimateBounds, Interval};
pub use ecaa::Ecaa;
pub use new_scheme::{Drho3, NewScheme};
pub use pid::Pid;

/// What the rate loop sees each evaluation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RateInput {
    /// ν2 = (p, q, r), measured, rad/s.
    pub rates: V3,
    /// ν2d, rad/s.
    pub command: V3,
}

/// The internal state of any rate law. Each law uses the fields it needs; the rest stay zero.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RateState {
    /// ν̂2, the reference model of eq (23) (ECAA and the new scheme).
    pub nu_hat: V3,
    /// ŵ1 (ECAA: estimate of w1; new scheme: integrator part of θ̂1 = ŵ1 − ρ1).
    pub w1: V3,
    /// ŵ2 (estimate of l; new scheme: integrator part of θ̂2 = ŵ2 − ρ2).
    pub w2: V3,
    /// ŵ3 (estimate of w3⁻¹ = I_M; new scheme: integrator part of θ̂3 = ŵ3 − ρ3).
    pub w3: V3,
    /// K̂, the ASMC switching gain, rad/s².
    pub gain: V3,
    /// ∫e dt of the PID baseline.
    pub integral: V3,
    /// Low-pass state of the PID derivative.
    pub filter: V3,
}

impl RateState {
    /// self + h·d, for integrators.
    #[inline]
    pub fn axpy(&self, h: f64, d: &Self) -> Self {
        Self {
            nu_hat: self.nu_hat + d.nu_hat * h,
            w1: self.w1 + d.w1 * h,
            w2: self.w2 + d.w2 * h,
            w3: self.w3 + d.w3 * h,
            gain: self.gain + d.gain * h,
            integral: self.integral + d.integral * h,
            filter: self.filter + d.filter * h,
        }
    }

    pub fn is_finite(&self) -> bool {
        [self.nu_hat, self.w1, self.w2, self.w3, self.gain, self.integral, self.filter]
            .iter()
            .all(|v| v.iter().all(|x| x.is_finite()))
    }
}

/// Which way the actuators cut each axis' torque at the last sample: +1 the applied torque fell
/// short of a positive request, −1 of a negative one, 0 delivered (the mixer reports it, one
/// sample late, as PX4's control allocator does for its rate controller).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Saturation(pub [i8; 3]);

impl Saturation {
    /// Every axis delivered.
    pub const NONE: Saturation = Saturation([0; 3]);

    /// True when `axis` was cut.
    #[inline]
    pub fn on(&self, axis: usize) -> bool {
        self.0[axis] != 0
    }

    /// True when some axis was cut.
    #[inline]
    pub fn any(&self) -> bool {
        self.0 != [0; 3]
    }
}

/// Adaptation frozen on the saturated axes: `after`'s estimates (ŵ1, ŵ2, ŵ3, K̂) put back to
/// `before`'s there. While an axis is cut the torque applied is not the law's τ, which the
/// Lyapunov arguments of (28) and (36) assume, so the error ν̃ is not the estimates' doing and
/// adapting on it only winds them up (a saturated yaw spin drove ŵ3 to its bound).
#[inline]
pub(crate) fn hold_saturated(before: &RateState, after: &mut RateState, saturation: &Saturation) {
    if !saturation.any() {
        return;
    }
    for i in (0..3).filter(|&i| saturation.on(i)) {
        after.w1[i] = before.w1[i];
        after.w2[i] = before.w2[i];
        after.w3[i] = before.w3[i];
        after.gain[i] = before.gain[i];
    }
}

/// The effective parameter estimates of a law, for logging and plots (Figures 9-11).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Estimates {
    /// θ̂1 → w1.
    pub w1: V3,
    /// θ̂2 → l (in practice it follows w2(t)).
    pub w2: V3,
    /// θ̂3 → w3⁻¹ = I_M.
    pub w3: V3,
}

/// The robust term χ(ν̃2): sgn with sgn(0) = 0, or a saturation sat(ν̃/ε). With the paper's tiny
/// K2 (≤ 4e-4 rad/s²) the boundary layer changes nothing; it matters for the ASMC, whose switching
/// gain is about 1 rad/s².
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Chi {
    #[default]
    Sign,
    /// Boundary layer ε, rad/s.
    Sat(f64),
}

impl Chi {
    #[inline]
    pub fn apply(&self, v: &V3) -> V3 {
        match *self {
            Chi::Sign => v.map(signum0),
            Chi::Sat(eps) => v.map(|x| (x / eps).clamp(-1.0, 1.0)),
        }
    }
}

/// f(ν2) = (qr, pr, pq) of eq (4).
#[inline]
pub fn gyroscopic(rates: &V3) -> V3 {
    V3::new(rates.y * rates.z, rates.x * rates.z, rates.x * rates.y)
}

/// sgn with sgn(0) = 0.
#[inline]
pub fn signum0(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// A rate-control law.
pub trait RateLaw {
    /// The state at t = 0 for the first input (reference model at ν2(0), estimates at their
    /// initial guesses).
    fn initial_state(&self, input: &RateInput) -> RateState;

    /// τ and dx/dt of the law's state at `state` (continuous time).
    fn evaluate(&self, state: &RateState, input: &RateInput) -> (V3, RateState);

    /// τ for this sample; advances `state` by one sample period `ts`.
    fn sample(&self, state: &mut RateState, input: &RateInput, ts: f64) -> V3;

    /// [`Self::sample`] knowing which axes the actuators cut at the last sample: the adaptive
    /// laws hold their estimates there ([`Saturation`]). With [`Saturation::NONE`] it is
    /// [`Self::sample`]; the default ignores the saturation (PID: its integrator is limited).
    fn sample_limited(&self, state: &mut RateState, input: &RateInput, ts: f64, saturation: &Saturation) -> V3 {
        let _ = saturation;
        self.sample(state, input, ts)
    }

    /// Effective estimates (zero for laws without adaptation).
    fn estimates(&self, state: &RateState, input: &RateInput) -> Estimates;

    /// A state from which this law continues with torque `torque` at `input`: a bumpless
    /// hand-over when the rate controller is switched in flight. The default restarts the law.
    fn bumpless_state(&self, input: &RateInput, torque: &V3) -> RateState {
        let _ = torque;
        self.initial_state(input)
    }

    /// The first estimate at its projection bound ([`bounds`]), if the law has bounds and one
    /// is there. The default: a law without bounds is never at one.
    fn at_bound(&self, state: &RateState, input: &RateInput) -> Option<AtBound> {
        let _ = (state, input);
        None
    }
}

/// Exact discretization of ν̂̇ = −K1 (ν̂ − ν2d) with ν2d held:
/// `ν̂[k+1] = ν2d + e^{−K1 Ts}(ν̂[k] − ν2d)`.
#[inline]
pub(crate) fn reference_model_sample(k1: &V3, nu_hat: &V3, command: &V3, ts: f64) -> V3 {
    command + (nu_hat - command).component_mul(&k1.map(|k| (-k * ts).exp()))
}

/// Which law runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum RateKind {
    /// Plain PID, the conventional baseline.
    Pid,
    /// Extended classical adaptive approach, Theorem 3.1.
    #[default]
    Ecaa,
    /// The paper's new scheme, Theorem 3.2.
    NewScheme,
    /// Adaptive sliding-mode baseline: the paper's reference \[10\] is not in the text, so this is
    /// the standard adaptive-switching-gain SMC on the same rate-tracking problem.
    Asmc,
}

impl RateKind {
    pub const ALL: [RateKind; 4] = [RateKind::Ecaa, RateKind::NewScheme, RateKind::Asmc, RateKind::Pid];

    /// Short name used on the command line, in files and in reports.
    pub fn name(self) -> &'static str {
        match self {
            RateKind::Pid => "pid",
            RateKind::Ecaa => "ecaa",
            RateKind::NewScheme => "new",
            RateKind::Asmc => "asmc",
        }
    }

    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == s)
    }

    /// Index used by the `RATE_CTRL` parameter.
    pub fn index(self) -> i32 {
        match self {
            RateKind::Pid => 0,
            RateKind::Ecaa => 1,
            RateKind::NewScheme => 2,
            RateKind::Asmc => 3,
        }
    }

    pub fn from_index(i: i32) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.index() == i)
    }
}

/// One rate law selected at run time.
#[derive(Clone, Debug, PartialEq)]
pub enum RateController {
    Pid(Pid),
    Ecaa(Ecaa),
    NewScheme(NewScheme),
    Asmc(Asmc),
}

impl RateController {
    pub fn kind(&self) -> RateKind {
        match self {
            RateController::Pid(_) => RateKind::Pid,
            RateController::Ecaa(_) => RateKind::Ecaa,
            RateController::NewScheme(_) => RateKind::NewScheme,
            RateController::Asmc(_) => RateKind::Asmc,
        }
    }
}

macro_rules! dispatch {
    ($self:ident, $law:ident => $body:expr) => {
        match $self {
            RateController::Pid($law) => $body,
            RateController::Ecaa($law) => $body,
            RateController::NewScheme($law) => $body,
            RateController::Asmc($law) => $body,
        }
    };
}

impl RateLaw for RateController {
    #[inline]
    fn initial_state(&self, input: &RateInput) -> RateState {
        dispatch!(self, l => l.initial_state(input))
    }
    #[inline]
    fn evaluate(&self, state: &RateState, input: &RateInput) -> (V3, RateState) {
        dispatch!(self, l => l.evaluate(state, input))
    }
    #[inline]
    fn sample(&self, state: &mut RateState, input: &RateInput, ts: f64) -> V3 {
        dispatch!(self, l => l.sample(state, input, ts))
    }
    #[inline]
    fn sample_limited(&self, state: &mut RateState, input: &RateInput, ts: f64, saturation: &Saturation) -> V3 {
        dispatch!(self, l => l.sample_limited(state, input, ts, saturation))
    }
    #[inline]
    fn estimates(&self, state: &RateState, input: &RateInput) -> Estimates {
        dispatch!(self, l => l.estimates(state, input))
    }
    fn bumpless_state(&self, input: &RateInput, torque: &V3) -> RateState {
        dispatch!(self, l => l.bumpless_state(input, torque))
    }
    fn at_bound(&self, state: &RateState, input: &RateInput) -> Option<AtBound> {
        dispatch!(self, l => l.at_bound(state, input))
    }
}

#[cfg(test)]
mod tests {
    //! The contract of [`RateLaw`] that every law keeps, whatever its equations.
    use super::*;

    fn bounds() -> EstimateBounds {
        EstimateBounds {
            w1: Interval::symmetric(V3::repeat(1.0)),
            w2: Interval::symmetric(V3::repeat(50.0)),
            w3: Interval::within_factor(V3::new(0.16, 0.16, 0.32), 4.0),
            nu_hat: Interval::symmetric(V3::repeat(4.0)),
        }
    }

    fn laws() -> [RateController; 4] {
        [
            RateController::Pid(Pid::default()),
            RateController::Ecaa(Ecaa::default()),
            RateController::NewScheme(NewScheme::default()),
            RateController::Asmc(Asmc::default()),
        ]
    }

    /// A tumbling vehicle with its reference model off the plant, so that every term is non-zero.
    const INPUT: RateInput = RateInput { rates: V3::new(0.12, -1.0, 0.3), command: V3::new(0.0, -0.5, 0.1) };

    #[test]
    fn sample_is_sample_limited_without_saturation() {
        for law in laws() {
            let mut a = law.initial_state(&INPUT);
            a.nu_hat += V3::new(0.05, -0.05, 0.02);
            let mut b = a;
            for k in 0..10 {
                let ta = law.sample(&mut a, &INPUT, 1e-3);
                let tb = law.sample_limited(&mut b, &INPUT, 1e-3, &Saturation::NONE);
                assert!(ta.norm() > 1e-3, "{:?}: a torque at sample {k}", law.kind());
                assert_eq!(ta, tb, "{:?}: the same torque at sample {k}", law.kind());
                assert_eq!(a, b, "{:?}: the same state at sample {k}", law.kind());
            }
        }
    }

    #[test]
    fn the_bumpless_state_gives_the_handed_over_torque() {
        let torque = V3::new(0.4, -0.3, 0.05);
        // The ASMC keeps the trait's default, a restart (its switching term has no state to
        // absorb a torque).
        for law in laws().into_iter().filter(|l| l.kind() != RateKind::Asmc) {
            let state = law.bumpless_state(&INPUT, &torque);
            let (tau, _) = law.evaluate(&state, &INPUT);
            assert!((tau - torque).norm() < 1e-9, "{:?}: τ {tau:?}, handed over {torque:?}", law.kind());
        }
    }

    #[test]
    fn the_continuous_projection_holds_every_estimate_pushing_out_of_its_box() {
        let b = bounds();
        let pairs = [
            (RateController::Ecaa(Ecaa::default()), RateController::Ecaa(Ecaa { bounds: Some(b), ..Ecaa::default() })),
            (
                RateController::NewScheme(NewScheme::default()),
                RateController::NewScheme(NewScheme { bounds: Some(b), ..NewScheme::default() }),
            ),
        ];
        // Just beyond the face the free law pushes toward ("at and beyond a face" projects).
        let face = |bx: &Interval, rate: &V3| {
            V3::from_fn(|i, _| {
                let margin = 1e-9 * (bx.hi[i] - bx.lo[i]);
                if rate[i] > 0.0 {
                    bx.hi[i] + margin
                } else {
                    bx.lo[i] - margin
                }
            })
        };
        for (free, bounded) in pairs {
            let mut st = free.initial_state(&INPUT);
            st.nu_hat += V3::new(0.05, -0.05, 0.02);
            // Move the effective estimates θ̂ (ŵ − ρ for the new scheme, ŵ for ECAA) onto the
            // faces; ρ3 depends on ŵ1, ŵ2, so settle in a few rounds.
            for _ in 0..4 {
                let (_, d) = free.evaluate(&st, &INPUT);
                let est = free.estimates(&st, &INPUT);
                st.w1 += face(&b.w1, &d.w1) - est.w1;
                st.w2 += face(&b.w2, &d.w2) - est.w2;
                st.w3 += face(&b.w3, &d.w3) - est.w3;
            }
            let (_, d_free) = free.evaluate(&st, &INPUT);
            let est = free.estimates(&st, &INPUT);
            for (name, x, rate, bx) in
                [("θ̂1", est.w1, d_free.w1, b.w1), ("θ̂2", est.w2, d_free.w2, b.w2), ("θ̂3", est.w3, d_free.w3, b.w3)]
            {
                for i in 0..3 {
                    let outward = (x[i] >= bx.hi[i] && rate[i] > 0.0) || (x[i] <= bx.lo[i] && rate[i] < 0.0);
                    assert!(outward, "{:?}: {name}[{i}] = {} at a face, pushed out by {}", free.kind(), x[i], rate[i]);
                }
            }
            let (_, d) = bounded.evaluate(&st, &INPUT);
            assert_eq!((d.w1, d.w2, d.w3), (V3::zeros(), V3::zeros(), V3::zeros()), "{:?}", free.kind());
            // ν̂ keeps its reference model (23): ν2d is inside its box.
            assert_eq!(d.nu_hat, d_free.nu_hat, "{:?}", free.kind());
        }
    }

    #[test]
    fn a_bounded_law_reports_an_estimate_at_its_bound() {
        let b = bounds();
        let adaptive = [
            RateController::Ecaa(Ecaa { bounds: Some(b), ..Ecaa::default() }),
            RateController::NewScheme(NewScheme { bounds: Some(b), ..NewScheme::default() }),
        ];
        for law in adaptive {
            let inside = law.initial_state(&INPUT);
            assert_eq!(law.at_bound(&inside, &INPUT), None, "{:?}: the initial estimates are inside", law.kind());
            let mut at_face = inside;
            at_face.w3.y = b.w3.lo.y + inside.w3.y - law.estimates(&inside, &INPUT).w3.y;
            let hit = law.at_bound(&at_face, &INPUT);
            assert_eq!(hit, Some(AtBound { estimate: Estimate::W3, axis: 1 }), "{:?}", law.kind());
        }
    }
}
