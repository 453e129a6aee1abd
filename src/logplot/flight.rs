//! What a flight log holds for the figures, whichever file it came from.

use crate::plotting::Marker;

/// `(t s, value)` samples.
pub type Series = Vec<(f64, f64)>;
/// One series per axis (x, y, z of the frame, or roll, pitch, yaw).
pub type Axes3 = [Series; 3];

/// The frames a source's vectors are in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Frames {
    /// "NED" (ULog, PX4's) or "NWU" (the step-log CSV, the paper's).
    pub inertial: &'static str,
    /// "FRD" or "FLU".
    pub body: &'static str,
}

/// PX4's frames, as the ULog topics use them.
pub const PX4_FRAMES: Frames = Frames { inertial: "NED", body: "FRD" };
/// The paper's frames, as the step-log CSV uses them.
pub const PAPER_FRAMES: Frames = Frames { inertial: "NWU", body: "FLU" };

/// The adaptive rate law's estimates (paper frame FLU).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Estimates {
    /// θ̂1, θ̂2, θ̂3 while an adaptive law (ECAA, new scheme) flew; unusable (NaN) elsewhere.
    pub theta: [Option<Axes3>; 3],
    /// ASMC's K̂ while the ASMC flew.
    pub k_hat: Option<Axes3>,
    /// ν̃2 = ν2 − ν2d, rad/s.
    pub nu2_error: Option<Axes3>,
    /// Names of the rate laws that flew, in order.
    pub laws: Vec<String>,
}

/// The plant's true values (paper frame FLU).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Truth {
    /// Diagonal inertia, kg·m².
    pub inertia: Option<Axes3>,
    /// w2(t).
    pub disturbance: Option<Axes3>,
}

/// Battery state.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Battery {
    pub voltage: Series,
    pub current: Series,
    /// 0..1.
    pub remaining: Series,
}

/// Everything the figures draw; `None` where the log lacks it.
#[derive(Clone, Debug, PartialEq)]
pub struct FlightData {
    /// The file's name, for captions.
    pub source: String,
    pub frames: Frames,
    /// Euler angles and their set points, rad.
    pub attitude: Option<Axes3>,
    pub attitude_sp: Option<Axes3>,
    /// Body rates and their set points, rad/s.
    pub rates: Option<Axes3>,
    pub rates_sp: Option<Axes3>,
    /// Torque command, N·m.
    pub torque: Option<Axes3>,
    /// Collective thrust command, N.
    pub thrust: Option<Series>,
    /// Per-rotor commands 0..1.
    pub motors: Option<Vec<Series>>,
    /// Position and its set point, m.
    pub position: Option<Axes3>,
    pub position_sp: Option<Axes3>,
    pub estimates: Option<Estimates>,
    pub truth: Truth,
    pub battery: Option<Battery>,
    /// Faults, mode changes, failsafes, arming, and every logged message.
    pub events: Vec<Marker>,
}

impl FlightData {
    /// An empty data set from `source` in `frames`.
    pub fn new(source: impl Into<String>, frames: Frames) -> Self {
        Self {
            source: source.into(),
            frames,
            attitude: None,
            attitude_sp: None,
            rates: None,
            rates_sp: None,
            torque: None,
            thrust: None,
            motors: None,
            position: None,
            position_sp: None,
            estimates: None,
            truth: Truth::default(),
            battery: None,
            events: Vec::new(),
        }
    }

    /// Every sample time of every series.
    pub fn times(&self) -> impl Iterator<Item = f64> + '_ {
        let triples = [&self.attitude, &self.rates, &self.torque, &self.position];
        let series = triples.into_iter().flatten().flat_map(|a| a.iter());
        let extra = self.thrust.iter().chain(self.motors.iter().flatten());
        series.chain(extra).flat_map(|s| s.iter().map(|p| p.0))
    }
}

/// Breaks an angle series where it wraps (a jump of more than π), so that no line crosses the
/// plot from +π to −π.
pub fn break_wraps(series: Series) -> Series {
    let mut out = Vec::with_capacity(series.len());
    let mut last: Option<f64> = None;
    for (t, v) in series {
        if let Some(prev) = last {
            if (v - prev).abs() > std::f64::consts::PI {
                out.push((t, f64::NAN));
            }
        }
        if v.is_finite() {
            last = Some(v);
        }
        out.push((t, v));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wraps_break_the_line() {
        let s = break_wraps(vec![(0.0, 3.0), (1.0, 3.1), (2.0, -3.1), (3.0, -3.0)]);
        assert_eq!(s.len(), 5);
        assert!(s[2].1.is_nan() && s[2].0 == 2.0);
    }
}
