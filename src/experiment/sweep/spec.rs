//! The sweep specification, `SPEC.toml`: how the samples are drawn and the values of each
//! dimension.
//!
//! ```toml
//! name = "example"            # free text, shown in aggregate.md
//! sampling = "random"         # or "cartesian" (every combination of the lists)
//! seed = 7                    # random only: the PRNG seed
//! samples = 16                # random only: conditions drawn (each flown by every controller)
//!
//! [axes]                      # every axis is optional; left out: the paper's value
//! scenario = [1, 2]                          # gains (45)/(46) or (48)/(49), w2 × 1 or × 1.5
//! controller = ["ecaa", "new"]               # ecaa, new, new-exact, asmc, pid
//! mode = [{ dt = 1e-5 }, { ts = 1e-4, substeps = 10 }]  # continuous RK4 step or sampled
//! yaw = ["zero", "sine"]                     # ψd ≡ 0 or 0.2 sin 0.5t
//! duration = [7.0]                           # s; fitness window [0.1, duration]
//! initial_rates = { min = [-0.1, -1.0, -0.01], max = [0.1, 1.0, 0.01] }   # ν2(0), rad/s
//! inertia_scale = { min = 1.0, max = 2.0 }   # I_M factor from the switch on (paper 1.5)
//! inertia_switch_time = [4.0]                # s
//! disturbance_scale = [1.0, 1.5]             # w2 factor (default: the scenario's)
//! disturbance_frequency = { min = 0.5, max = 2.0 }   # ω of w2, rad/s (paper 1)
//! k1_scale = [1.0]                           # × K1 (and the baselines' K1-derived gains)
//! k2_scale = [1.0]                           # × K2
//! adaptation_scale = [1.0]                   # × Γ1..3 (ECAA) and Λ1..3 (new scheme)
//! ```
//!
//! Discrete axes (`scenario`, `controller`, `mode`, `yaw`) are lists. Numeric axes are a list,
//! a single number (a list of one), or, with `sampling = "random"` only, a uniform range
//! `{ min, max }` (`initial_rates`: per component). Random sampling draws every axis except
//! `controller` and flies each draw with every listed controller, so the laws are compared on
//! the same conditions. Unknown fields are refused by name; every value is range-checked
//! ([`Spec::validate`]).

use super::sample::Yaw;
use crate::experiment::setup::{Mode, Variant, INITIAL_CONDITIONS};
use anyhow::{bail, ensure, Context, Result};
use serde::de::{self, Deserializer, IntoDeserializer, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::marker::PhantomData;
use std::path::Path;

/// How the samples are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Sampling {
    /// Every combination of the axes' lists.
    Cartesian,
    /// `samples` seeded draws of the axes (lists: uniform choice; ranges: uniform value).
    Random,
}

/// A numeric dimension: a list of values, or (random sampling) a uniform range.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Axis<T> {
    List(Vec<T>),
    Range { min: T, max: T },
}

/// A controller period: continuous with RK4 step `dt`, or sampled at `ts` with `substeps` plant
/// RK4 steps per sample (default [`DEFAULT_SUBSTEPS`]). Exactly one of `dt` and `ts`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModeSpec {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ts: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub substeps: Option<u32>,
}

impl ModeSpec {
    /// The simulation's mode (valid after [`Spec::validate`]).
    pub fn mode(&self) -> Mode {
        match (self.dt, self.ts) {
            (Some(dt), _) => Mode::Continuous { dt },
            (None, ts) => {
                Mode::Sampled { ts: ts.unwrap_or(DEFAULT_TS), substeps: self.substeps.unwrap_or(DEFAULT_SUBSTEPS) }
            }
        }
    }

    /// The same mode with the default substeps written out (how a sample records it).
    pub fn resolved(&self) -> Self {
        match self.mode() {
            Mode::Continuous { dt } => Self { dt: Some(dt), ts: None, substeps: None },
            Mode::Sampled { ts, substeps } => Self { dt: None, ts: Some(ts), substeps: Some(substeps) },
        }
    }
}

/// The dimensions; `None`: the paper's value ([`Dimensions`] fills them in).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Axes {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scenario: Option<Vec<u8>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub controller: Option<Vec<String>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mode: Option<Vec<ModeSpec>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub yaw: Option<Vec<Yaw>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub duration: Option<Axis<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub initial_rates: Option<Axis<[f64; 3]>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inertia_scale: Option<Axis<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inertia_switch_time: Option<Axis<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub disturbance_scale: Option<Axis<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub disturbance_frequency: Option<Axis<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub k1_scale: Option<Axis<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub k2_scale: Option<Axis<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub adaptation_scale: Option<Axis<f64>>,
}

/// A whole `SPEC.toml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    #[serde(default)]
    pub name: String,
    pub sampling: Sampling,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub samples: Option<usize>,
    #[serde(default)]
    pub axes: Axes,
}

/// Sampled-mode controller period when `ts` is left out, s (as `autopilot repro`).
pub const DEFAULT_TS: f64 = 1e-4;
/// Plant RK4 substeps per sample when left out (as `autopilot repro`).
pub const DEFAULT_SUBSTEPS: u32 = 10;
/// Continuous-mode RK4 step when no mode is given, s (the reference of `autopilot repro`).
pub const DEFAULT_DT: f64 = 1e-5;
/// Simulated time when left out, s (§IV: 7 s).
pub const DEFAULT_DURATION: f64 = 7.0;
/// The inertia factor from the switch on (§IV: I_M × 1.5 from 4 s).
pub const DEFAULT_INERTIA_SCALE: f64 = 1.5;
pub const DEFAULT_INERTIA_SWITCH_TIME: f64 = 4.0;
/// ω of w2(t), rad/s (§IV: sin t, cos t).
pub const DEFAULT_DISTURBANCE_FREQUENCY: f64 = 1.0;
/// Most runs one sweep may have.
pub const MAX_RUNS: usize = 10_000_000;

/// Closed bounds of each numeric axis: wide enough for any study of the paper's vehicle,
/// narrow enough to catch a typo (a negative time, a gain × 10⁶).
pub mod limits {
    /// Every period (at most 0.1 s) is shorter than any duration (at least 0.2 s).
    pub const DT: (f64, f64) = (1e-7, 1e-2);
    pub const TS: (f64, f64) = (1e-6, 1e-1);
    pub const SUBSTEPS: (u32, u32) = (1, 1000);
    /// The fitness window starts at 0.1 s (eq 47), so a run must be longer.
    pub const DURATION: (f64, f64) = (0.2, 1000.0);
    /// |ν2(0)| per axis, rad/s (a run stops as diverged at 1e3).
    pub const INITIAL_RATE: (f64, f64) = (-100.0, 100.0);
    pub const INERTIA_SCALE: (f64, f64) = (0.1, 10.0);
    pub const INERTIA_SWITCH_TIME: (f64, f64) = (0.0, 1000.0);
    pub const DISTURBANCE_SCALE: (f64, f64) = (0.0, 100.0);
    pub const DISTURBANCE_FREQUENCY: (f64, f64) = (0.0, 1000.0);
    /// K1 must stay positive (the error dynamics' damping).
    pub const K1_SCALE: (f64, f64) = (1e-3, 1e3);
    pub const K2_SCALE: (f64, f64) = (0.0, 1e3);
    /// 0 switches adaptation off.
    pub const ADAPTATION_SCALE: (f64, f64) = (0.0, 1e3);
}

/// Every axis with its values: the spec's, or the paper's where the spec leaves one out.
#[derive(Clone, Debug, PartialEq)]
pub struct Dimensions {
    pub scenario: Vec<u8>,
    pub controller: Vec<Variant>,
    pub mode: Vec<ModeSpec>,
    pub yaw: Vec<Yaw>,
    pub duration: Axis<f64>,
    pub initial_rates: Axis<[f64; 3]>,
    pub inertia_scale: Axis<f64>,
    pub inertia_switch_time: Axis<f64>,
    /// `None`: the scenario's (1 in scenario 1, 1.5 in scenario 2).
    pub disturbance_scale: Option<Axis<f64>>,
    pub disturbance_frequency: Axis<f64>,
    pub k1_scale: Axis<f64>,
    pub k2_scale: Axis<f64>,
    pub adaptation_scale: Axis<f64>,
}

impl Spec {
    /// Parses and validates TOML text; `origin` names the source in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self> {
        let spec: Spec = toml::from_str(text).with_context(|| format!("sweep spec {origin}"))?;
        spec.validate().with_context(|| format!("sweep spec {origin}"))?;
        Ok(spec)
    }

    /// Reads, parses and validates a spec file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// Checks the sampling fields and every value of every axis; errors name the field.
    pub fn validate(&self) -> Result<()> {
        let random = self.sampling == Sampling::Random;
        match (random, self.seed, self.samples) {
            (true, None, _) => bail!("`seed` is required with sampling = \"random\""),
            (true, _, None) => bail!("`samples` is required with sampling = \"random\""),
            (true, _, Some(n)) => ensure!((1..=MAX_RUNS).contains(&n), "`samples` = {n}: must be in 1..={MAX_RUNS}"),
            (false, Some(_), _) => bail!("`seed` is only for sampling = \"random\""),
            (false, _, Some(_)) => bail!("`samples` is only for sampling = \"random\""),
            (false, None, None) => {}
        }
        let a = &self.axes;
        if let Some(s) = &a.scenario {
            non_empty("axes.scenario", s)?;
            if let Some(x) = s.iter().find(|x| **x != 1 && **x != 2) {
                bail!("axes.scenario: {x}: the paper has scenarios 1 and 2");
            }
        }
        if let Some(c) = &a.controller {
            non_empty("axes.controller", c)?;
            for name in c {
                variant(name)?;
            }
        }
        if let Some(y) = &a.yaw {
            non_empty("axes.yaw", y)?;
        }
        if let Some(m) = &a.mode {
            non_empty("axes.mode", m)?;
            for (i, m) in m.iter().enumerate() {
                check_mode(&format!("axes.mode[{i}]"), m)?;
            }
        }
        use limits::{
            ADAPTATION_SCALE, DISTURBANCE_FREQUENCY, DISTURBANCE_SCALE, DURATION, INERTIA_SCALE, INERTIA_SWITCH_TIME,
            INITIAL_RATE, K1_SCALE, K2_SCALE,
        };
        for (name, axis, bounds) in [
            ("duration", &a.duration, DURATION),
            ("inertia_scale", &a.inertia_scale, INERTIA_SCALE),
            ("inertia_switch_time", &a.inertia_switch_time, INERTIA_SWITCH_TIME),
            ("disturbance_scale", &a.disturbance_scale, DISTURBANCE_SCALE),
            ("disturbance_frequency", &a.disturbance_frequency, DISTURBANCE_FREQUENCY),
            ("k1_scale", &a.k1_scale, K1_SCALE),
            ("k2_scale", &a.k2_scale, K2_SCALE),
            ("adaptation_scale", &a.adaptation_scale, ADAPTATION_SCALE),
        ] {
            if let Some(axis) = axis {
                check_axis(&format!("axes.{name}"), axis, random, |field, v| in_bounds(field, *v, bounds))?;
            }
        }
        if let Some(axis) = &a.initial_rates {
            check_axis("axes.initial_rates", axis, random, |field, v| {
                (0..3).try_for_each(|i| in_bounds(&format!("{field}[{i}]"), v[i], INITIAL_RATE))
            })?;
        }
        let runs = self.run_count();
        ensure!(runs <= MAX_RUNS, "the sweep has {runs} runs, more than {MAX_RUNS}");
        Ok(())
    }

    /// The axes with the paper's values filled in.
    pub fn dimensions(&self) -> Result<Dimensions> {
        let a = self.axes.clone();
        let list = |v: f64| Axis::List(vec![v]);
        Ok(Dimensions {
            scenario: a.scenario.unwrap_or_else(|| vec![1]),
            controller: match &a.controller {
                None => Variant::ALL.to_vec(),
                Some(names) => names.iter().map(|n| variant(n)).collect::<Result<_>>()?,
            },
            mode: a.mode.unwrap_or_else(|| vec![ModeSpec { dt: Some(DEFAULT_DT), ts: None, substeps: None }]),
            yaw: a.yaw.unwrap_or_else(|| vec![Yaw::Zero]),
            duration: a.duration.unwrap_or_else(|| list(DEFAULT_DURATION)),
            initial_rates: a.initial_rates.unwrap_or_else(|| Axis::List(vec![INITIAL_CONDITIONS[0]])),
            inertia_scale: a.inertia_scale.unwrap_or_else(|| list(DEFAULT_INERTIA_SCALE)),
            inertia_switch_time: a.inertia_switch_time.unwrap_or_else(|| list(DEFAULT_INERTIA_SWITCH_TIME)),
            disturbance_scale: a.disturbance_scale,
            disturbance_frequency: a.disturbance_frequency.unwrap_or_else(|| list(DEFAULT_DISTURBANCE_FREQUENCY)),
            k1_scale: a.k1_scale.unwrap_or_else(|| list(1.0)),
            k2_scale: a.k2_scale.unwrap_or_else(|| list(1.0)),
            adaptation_scale: a.adaptation_scale.unwrap_or_else(|| list(1.0)),
        })
    }

    /// How many runs the sweep has: the product of the list lengths (cartesian) or samples ×
    /// controllers (random).
    pub fn run_count(&self) -> usize {
        let Ok(d) = self.dimensions() else { return 0 };
        if self.sampling == Sampling::Random {
            return self.samples.unwrap_or(0).saturating_mul(d.controller.len());
        }
        let len = |a: &Axis<f64>| match a {
            Axis::List(v) => v.len(),
            Axis::Range { .. } => 1,
        };
        let ic = match &d.initial_rates {
            Axis::List(v) => v.len(),
            Axis::Range { .. } => 1,
        };
        [
            d.scenario.len(),
            d.controller.len(),
            d.mode.len(),
            d.yaw.len(),
            len(&d.duration),
            ic,
            len(&d.inertia_scale),
            len(&d.inertia_switch_time),
            d.disturbance_scale.as_ref().map_or(1, len),
            len(&d.disturbance_frequency),
            len(&d.k1_scale),
            len(&d.k2_scale),
            len(&d.adaptation_scale),
        ]
        .into_iter()
        .fold(1usize, usize::saturating_mul)
    }

    /// The spec in canonical form (what the hash covers): JSON of the parsed spec, so that
    /// comments, layout and key order of the TOML file do not matter.
    pub fn canonical_json(&self) -> String {
        serde_json::to_string(self).expect("a spec serializes")
    }

    /// 64-bit FNV-1a of [`Self::canonical_json`], 16 hex digits: tells whether shards come
    /// from the same spec (a consistency check, not a cryptographic one).
    pub fn hash(&self) -> String {
        format!("{:016x}", fnv1a64(self.canonical_json().as_bytes()))
    }
}

/// FNV-1a, 64 bits.
pub(super) fn fnv1a64(bytes: &[u8]) -> u64 {
    const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    bytes.iter().fold(OFFSET, |h, &b| (h ^ u64::from(b)).wrapping_mul(PRIME))
}

fn variant(name: &str) -> Result<Variant> {
    Variant::from_name(name).with_context(|| {
        let all: Vec<_> = Variant::ALL.iter().map(|v| v.name()).collect();
        format!("axes.controller: unknown controller `{name}` ({})", all.join(", "))
    })
}

fn non_empty<T>(field: &str, v: &[T]) -> Result<()> {
    ensure!(!v.is_empty(), "{field}: the list is empty");
    Ok(())
}

fn in_bounds<T: PartialOrd + fmt::Display>(field: &str, v: T, (lo, hi): (T, T)) -> Result<()> {
    // Written so that NaN fails too.
    ensure!(v >= lo && v <= hi, "{field} = {v}: must be in [{lo}, {hi}]");
    Ok(())
}

fn check_mode(field: &str, m: &ModeSpec) -> Result<()> {
    match (m.dt, m.ts) {
        (Some(dt), None) => {
            ensure!(m.substeps.is_none(), "{field}.substeps: only for a sampled mode (`ts`)");
            in_bounds(&format!("{field}.dt"), dt, limits::DT)
        }
        (None, Some(ts)) => {
            in_bounds(&format!("{field}.ts"), ts, limits::TS)?;
            in_bounds(&format!("{field}.substeps"), m.substeps.unwrap_or(DEFAULT_SUBSTEPS), limits::SUBSTEPS)
        }
        _ => bail!("{field}: give exactly one of `dt` (continuous) and `ts` (sampled)"),
    }
}

/// Checks each value of `axis` with `value`; a range needs random sampling and min ≤ max.
fn check_axis<T>(field: &str, axis: &Axis<T>, random: bool, value: impl Fn(&str, &T) -> Result<()>) -> Result<()>
where
    T: PartialOrd + fmt::Debug,
{
    match axis {
        Axis::List(v) => {
            non_empty(field, v)?;
            v.iter().enumerate().try_for_each(|(i, x)| value(&format!("{field}[{i}]"), x))
        }
        Axis::Range { min, max } => {
            ensure!(random, "{field}: a range {{ min, max }} needs sampling = \"random\" (cartesian takes lists)");
            value(&format!("{field}.min"), min)?;
            value(&format!("{field}.max"), max)?;
            ensure!(min <= max, "{field}: min {min:?} is above max {max:?}");
            Ok(())
        }
    }
}

/// A list `[a, b]`, a single value `a` (a list of one), or a table `{ min, max }`.
impl<'de, T: Deserialize<'de>> Deserialize<'de> for Axis<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct AxisVisitor<T>(PhantomData<T>);

        impl<T> AxisVisitor<T> {
            fn one<'de, E: de::Error>(v: impl IntoDeserializer<'de, E>) -> Result<Axis<T>, E>
            where
                T: Deserialize<'de>,
            {
                T::deserialize(v.into_deserializer()).map(|x| Axis::List(vec![x]))
            }
        }

        impl<'de, T: Deserialize<'de>> Visitor<'de> for AxisVisitor<T> {
            type Value = Axis<T>;

            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a list of values, a single value, or a range { min = .., max = .. }")
            }

            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Self::Value, E> {
                Self::one(v)
            }

            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
                Self::one(v)
            }

            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Self::Value, E> {
                Self::one(v)
            }

            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
                let mut values = Vec::new();
                while let Some(x) = seq.next_element()? {
                    values.push(x);
                }
                Ok(Axis::List(values))
            }

            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let (mut min, mut max) = (None, None);
                while let Some(key) = map.next_key::<String>()? {
                    match key.as_str() {
                        "min" => min = Some(map.next_value()?),
                        "max" => max = Some(map.next_value()?),
                        other => return Err(de::Error::unknown_field(other, &["min", "max"])),
                    }
                }
                Ok(Axis::Range {
                    min: min.ok_or_else(|| de::Error::missing_field("min"))?,
                    max: max.ok_or_else(|| de::Error::missing_field("max"))?,
                })
            }
        }

        d.deserialize_any(AxisVisitor(PhantomData))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Spec> {
        Spec::from_toml_str(text, "test")
    }

    fn error(text: &str) -> String {
        format!("{:#}", parse(text).expect_err("the spec is refused"))
    }

    #[test]
    fn an_unknown_field_is_named() {
        let e = error("sampling = \"cartesian\"\n[axes]\nk3_scale = [1.0]\n");
        assert!(e.contains("unknown field `k3_scale`"), "{e}");
        let e = error("sampling = \"cartesian\"\nsamplez = 3\n");
        assert!(e.contains("unknown field `samplez`"), "{e}");
        let e = error("sampling = \"random\"\nseed = 1\nsamples = 2\n[axes]\nk1_scale = { min = 1, mux = 2 }\n");
        assert!(e.contains("unknown field `mux`"), "{e}");
        let e = error("sampling = \"cartesian\"\n[axes]\nmode = [{ dt = 1e-4, tz = 1 }]\n");
        assert!(e.contains("unknown field `tz`"), "{e}");
    }

    #[test]
    fn values_out_of_range_are_named() {
        let e = error("sampling = \"cartesian\"\n[axes]\nk1_scale = [1.0, -2.0]\n");
        assert!(e.contains("axes.k1_scale[1] = -2"), "{e}");
        let e = error("sampling = \"cartesian\"\n[axes]\nscenario = [3]\n");
        assert!(e.contains("axes.scenario"), "{e}");
        let e = error("sampling = \"cartesian\"\n[axes]\ncontroller = [\"lqr\"]\n");
        assert!(e.contains("unknown controller `lqr`"), "{e}");
        let e = error("sampling = \"cartesian\"\n[axes]\nmode = [{ dt = 1e-4, ts = 1e-4 }]\n");
        assert!(e.contains("axes.mode[0]"), "{e}");
        let e = error("sampling = \"cartesian\"\n[axes]\ninertia_scale = { min = 1.0, max = 2.0 }\n");
        assert!(e.contains("needs sampling = \"random\""), "{e}");
        let e = error(
            "sampling = \"random\"\nseed = 1\nsamples = 2\n[axes]\ndisturbance_frequency = { min = 2, max = 1 }\n",
        );
        assert!(e.contains("axes.disturbance_frequency: min"), "{e}");
        let e = error("sampling = \"random\"\nsamples = 2\n");
        assert!(e.contains("`seed`"), "{e}");
        let e = error("sampling = \"cartesian\"\n[axes]\ninitial_rates = [[0.0, 0.0, 1e3]]\n");
        assert!(e.contains("axes.initial_rates[0][2]"), "{e}");
        let e = error("sampling = \"cartesian\"\n[axes]\nmode = [{ ts = 0.5 }]\n");
        assert!(e.contains("axes.mode[0].ts = 0.5"), "{e}");
    }

    #[test]
    fn defaults_are_the_papers_and_a_number_is_a_list_of_one() {
        let s = parse("sampling = \"cartesian\"\n[axes]\nduration = 3\n").unwrap();
        let d = s.dimensions().unwrap();
        assert_eq!(d.duration, Axis::List(vec![3.0]));
        assert_eq!(d.scenario, vec![1]);
        assert_eq!(d.controller, Variant::ALL.to_vec());
        assert_eq!(d.initial_rates, Axis::List(vec![INITIAL_CONDITIONS[0]]));
        assert_eq!(d.inertia_scale, Axis::List(vec![1.5]));
        assert_eq!(s.run_count(), 5);
    }

    #[test]
    fn the_hash_ignores_layout_and_sees_values() {
        let a = parse("sampling = \"cartesian\"\n[axes]\nk1_scale = [1.0, 2.0]\n").unwrap();
        let b = parse("# a comment\nsampling   =   \"cartesian\"\n\n[axes]\nk1_scale = [1, 2]\n").unwrap();
        let c = parse("sampling = \"cartesian\"\n[axes]\nk1_scale = [1.0, 2.5]\n").unwrap();
        assert_eq!(a.hash(), b.hash());
        assert_ne!(a.hash(), c.hash());
        assert_eq!(a.hash().len(), 16);
    }
}
