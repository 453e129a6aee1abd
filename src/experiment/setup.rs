//! What one closed-loop run is: scenario, controller, trajectory, start, mode.

use crate::control::paper_gains::{paper_config, GainAssignment, GainSet};
use crate::control::rate::{Drho3, RateKind};
use crate::control::trajectory::{Trajectory, YawProfile};
use crate::control::{ControlConfig, V3};
use plant::Scenario;

/// How the controller meets the plant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mode {
    /// Controller evaluated inside every RK4 stage of the joint state (the paper's
    /// continuous-time analysis); reference dt = 1e-5 s.
    Continuous { dt: f64 },
    /// Controller at period `ts` with zero-order hold on u and τ; the plant takes `substeps`
    /// RK4 steps per sample (the real autopilot is sampled; the plant is integrated at Ts/10 by
    /// default).
    Sampled { ts: f64, substeps: u32 },
}

impl Mode {
    pub fn name(&self) -> &'static str {
        match self {
            Mode::Continuous { .. } => "continuous",
            Mode::Sampled { .. } => "sampled",
        }
    }

    /// The controller period (continuous mode: the integration step).
    pub fn period(&self) -> f64 {
        match *self {
            Mode::Continuous { dt } => dt,
            Mode::Sampled { ts, .. } => ts,
        }
    }
}

/// Where the vehicle starts. The paper gives only ν2(0) (eq 50). Starting on the trajectory keeps
/// the commands small; from the origin at rest the first commands are θd ≈ 24° and ν2d(0) ≈
/// (−4.1, 8.4, 0) rad/s, and continuous ECAA then needs dt ≤ 1e-5 s.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Start {
    /// On the trajectory with matching velocity at the trim attitude (default).
    #[default]
    OnTrajectory,
    /// At the origin at rest, level (1 m and 0.5 m/s off the helix: very stiff).
    Origin,
}

/// The three initial body rates of eq (50).
pub const INITIAL_CONDITIONS: [[f64; 3]; 3] = [[0.12, -1.0, 0.003], [0.06, -0.5, 0.0015], [-0.05, 1.0, -0.004]];

/// A rate-loop variant compared in the study.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Variant {
    Ecaa,
    /// The new scheme with the paper's ∂ρ3/∂ν2.
    New,
    /// The new scheme with the exact own-axis ∂ρ3/∂ν2.
    NewExact,
    Asmc,
    Pid,
}

impl Variant {
    pub const ALL: [Variant; 5] = [Variant::Ecaa, Variant::New, Variant::NewExact, Variant::Asmc, Variant::Pid];

    pub fn name(self) -> &'static str {
        match self {
            Variant::Ecaa => "ecaa",
            Variant::New => "new",
            Variant::NewExact => "new-exact",
            Variant::Asmc => "asmc",
            Variant::Pid => "pid",
        }
    }

    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|v| v.name() == s)
    }

    /// Whether the law estimates the paper's parameters w1, w2(t), I_M (ECAA, Theorem 3.1, and
    /// the new scheme, Theorem 3.2). The ASMC adapts only a switching gain; the PID adapts nothing.
    pub fn estimates_parameters(self) -> bool {
        matches!(self, Variant::Ecaa | Variant::New | Variant::NewExact)
    }

    /// Applies this variant to a configuration.
    pub fn configure(self, c: &mut ControlConfig) {
        c.rate_kind = match self {
            Variant::Ecaa => RateKind::Ecaa,
            Variant::New | Variant::NewExact => RateKind::NewScheme,
            Variant::Asmc => RateKind::Asmc,
            Variant::Pid => RateKind::Pid,
        };
        c.new_scheme.drho3 = if self == Variant::NewExact { Drho3::ExactOwnAxis } else { Drho3::Paper };
    }
}

/// One closed-loop run.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSpec {
    /// Free text identifying the run in logs.
    pub label: String,
    pub scenario: Scenario,
    pub control: ControlConfig,
    pub trajectory: Trajectory,
    pub start: Start,
    /// ν2(0).
    pub initial_rates: V3,
    pub mode: Mode,
    /// Simulated time, s.
    pub duration: f64,
    /// Interval of the recorded time series, s.
    pub record_interval: f64,
    /// The fitness window of eq (47), s (paper: [0.1, 7]).
    pub fitness_window: (f64, f64),
}

/// The paper's scenario 1 or 2 (§IV): Table 1 plant, inertia ×1.5 from 4 s, w2 × 1 or × 1.5,
/// gains (45)/(46) or (48)/(49).
pub fn paper_run(scenario: u8, ic: usize, variant: Variant, mode: Mode) -> RunSpec {
    let set = if scenario == 2 { GainSet::Scenario2 } else { GainSet::Scenario1 };
    let mut control = paper_config(set, GainAssignment::SentenceAttribution);
    variant.configure(&mut control);
    let mut plant = Scenario { name: format!("paper scenario {scenario}"), ..Default::default() };
    if scenario == 2 {
        plant.disturbance.scale = 1.5;
    }
    RunSpec {
        label: format!("s{scenario}-ic{}-{}-{}", ic + 1, variant.name(), mode.name()),
        scenario: plant,
        control,
        trajectory: Trajectory::Helix {
            radius: 1.0,
            omega: 0.5,
            z0: 1.0,
            climb_rate: 0.2,
            yaw: YawProfile::Constant(0.0),
        },
        start: Start::OnTrajectory,
        initial_rates: V3::from(INITIAL_CONDITIONS[ic]),
        mode,
        duration: 7.0,
        record_interval: 1e-3,
        fitness_window: (0.1, 7.0),
    }
}
