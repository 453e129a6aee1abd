//! The samples of a sweep, in index order, and the closed-loop run of each.
//!
//! * Cartesian: every combination of the lists; the index is mixed-radix over the axes in the
//!   order scenario, mode, yaw, duration, initial_rates, inertia_scale, inertia_switch_time,
//!   disturbance_scale, disturbance_frequency, k1_scale, k2_scale, adaptation_scale,
//!   controller, the last varying fastest.
//! * Random: one ChaCha8 stream seeded with `seed`; each draw takes the axes in the same order
//!   (one 64-bit value per axis, three for an `initial_rates` range) and is flown by every
//!   controller, so draw d has the indices d·C .. d·C + C − 1 (C controllers). The stream does
//!   not depend on `samples`: a sweep with more samples begins with the same ones. A list is
//!   a uniform choice, a range `{ min, max }` a uniform value in [min, max].

use super::spec::{Axis, ModeSpec, Sampling, Spec, DEFAULT_DT};
use crate::control::trajectory::{Trajectory, YawProfile};
use crate::control::V3;
use crate::experiment::setup::{paper_run, Mode, RunSpec, Variant, INITIAL_CONDITIONS};
use anyhow::Result;
use plant::scenario::InertiaSwitch;
use rand_chacha::rand_core::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize, Serializer};

/// The desired yaw ψd(t).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Yaw {
    /// ψd ≡ 0, the paper's implicit choice.
    Zero,
    /// ψd = [`YAW_SINE_AMPLITUDE`] sin([`YAW_SINE_OMEGA`] t), as `autopilot repro --yaw-sine`.
    Sine,
}

/// Amplitude of the sine yaw, rad.
pub const YAW_SINE_AMPLITUDE: f64 = 0.2;
/// Angular frequency of the sine yaw, rad/s.
pub const YAW_SINE_OMEGA: f64 = 0.5;
/// Start of the fitness window of eq (47), s (§IV: [0.1, 7]); it ends at the duration.
pub const FITNESS_START: f64 = 0.1;

/// One run of the sweep: every dimension's value.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Sample {
    pub scenario: u8,
    #[serde(serialize_with = "variant_name")]
    pub controller: Variant,
    pub mode: ModeSpec,
    pub yaw: Yaw,
    pub duration: f64,
    /// ν2(0), rad/s.
    pub initial_rates: [f64; 3],
    /// I_M factor from `inertia_switch_time` on.
    pub inertia_scale: f64,
    pub inertia_switch_time: f64,
    /// Factor on w2(t) (the scenario's when the spec leaves it out).
    pub disturbance_scale: f64,
    /// ω of w2(t), rad/s.
    pub disturbance_frequency: f64,
    pub k1_scale: f64,
    pub k2_scale: f64,
    pub adaptation_scale: f64,
}

fn variant_name<S: Serializer>(v: &Variant, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(v.name())
}

/// The w2 factor of the paper's scenario (§IV: scenario 2 is w2 × 1.5).
pub fn scenario_disturbance_scale(scenario: u8) -> f64 {
    paper_run(scenario, 0, Variant::Ecaa, Mode::Continuous { dt: DEFAULT_DT }).scenario.disturbance.scale
}

impl Sample {
    /// Which initial condition of eq (50) ν2(0) is (1..=3), 0 for any other.
    pub fn initial_condition(&self) -> usize {
        INITIAL_CONDITIONS.iter().position(|ic| *ic == self.initial_rates).map_or(0, |i| i + 1)
    }

    /// The run: the paper's scenario and gains ([`paper_run`]) with this sample's values.
    /// K1 scales the adaptive laws' K1 and the baselines' gains tied to it (ASMC c, PID K_p and
    /// K_i: same linear bandwidth); K2 both adaptive laws' K2; the adaptation scale ECAA's
    /// Γ1..3 (27) and the new scheme's Λ1..3 (35). Only the end points of the time series are
    /// recorded: a sweep keeps metrics, not signals.
    pub fn run_spec(&self, index: usize) -> RunSpec {
        let mode = self.mode.mode();
        let mut spec = paper_run(self.scenario, 0, self.controller, mode);
        spec.label = format!("sweep{index}-s{}-{}-{}", self.scenario, self.controller.name(), mode.name());
        spec.initial_rates = V3::from(self.initial_rates);
        spec.duration = self.duration;
        spec.fitness_window = (FITNESS_START, self.duration);
        spec.record_interval = self.duration;
        spec.scenario.inertia_schedule =
            vec![InertiaSwitch { time: self.inertia_switch_time, scale: Some(self.inertia_scale), inertia: None }];
        spec.scenario.disturbance.scale = self.disturbance_scale;
        spec.scenario.disturbance.frequency = self.disturbance_frequency;
        if let (Yaw::Sine, Trajectory::Helix { yaw, .. }) = (self.yaw, &mut spec.trajectory) {
            *yaw = YawProfile::Sine { amplitude: YAW_SINE_AMPLITUDE, omega: YAW_SINE_OMEGA };
        }
        let c = &mut spec.control;
        let (k1, k2, g) = (self.k1_scale, self.k2_scale, self.adaptation_scale);
        c.ecaa.k1 *= k1;
        c.new_scheme.k1 *= k1;
        c.asmc.c *= k1;
        c.pid.kp *= k1;
        c.pid.ki *= k1;
        c.ecaa.k2 *= k2;
        c.new_scheme.k2 *= k2;
        for gamma in [&mut c.ecaa.gamma1, &mut c.ecaa.gamma2, &mut c.ecaa.gamma3] {
            *gamma *= g;
        }
        for lambda in [&mut c.new_scheme.lambda1, &mut c.new_scheme.lambda2, &mut c.new_scheme.lambda3] {
            *lambda *= g;
        }
        spec
    }
}

/// A sample without its controller.
#[derive(Clone, Debug)]
struct Condition {
    scenario: u8,
    mode: ModeSpec,
    yaw: Yaw,
    duration: f64,
    initial_rates: [f64; 3],
    inertia_scale: f64,
    inertia_switch_time: f64,
    disturbance_scale: Option<f64>,
    disturbance_frequency: f64,
    k1_scale: f64,
    k2_scale: f64,
    adaptation_scale: f64,
}

impl Condition {
    fn with(&self, controller: Variant) -> Sample {
        Sample {
            scenario: self.scenario,
            controller,
            mode: self.mode.resolved(),
            yaw: self.yaw,
            duration: self.duration,
            initial_rates: self.initial_rates,
            inertia_scale: self.inertia_scale,
            inertia_switch_time: self.inertia_switch_time,
            disturbance_scale: self.disturbance_scale.unwrap_or_else(|| scenario_disturbance_scale(self.scenario)),
            disturbance_frequency: self.disturbance_frequency,
            k1_scale: self.k1_scale,
            k2_scale: self.k2_scale,
            adaptation_scale: self.adaptation_scale,
        }
    }
}

/// Every sample of a (validated) spec, in index order.
pub fn samples(spec: &Spec) -> Result<Vec<Sample>> {
    let d = spec.dimensions()?;
    let mut out = Vec::with_capacity(spec.run_count());
    match spec.sampling {
        Sampling::Cartesian => {
            let list = |a: &Axis<f64>| match a {
                Axis::List(v) => v.clone(),
                Axis::Range { min, .. } => vec![*min],
            };
            let ic = match &d.initial_rates {
                Axis::List(v) => v.clone(),
                Axis::Range { min, .. } => vec![*min],
            };
            let ds: Vec<Option<f64>> =
                d.disturbance_scale.as_ref().map_or(vec![None], |a| list(a).into_iter().map(Some).collect());
            let (dur, isc, ist, dfr) = (
                list(&d.duration),
                list(&d.inertia_scale),
                list(&d.inertia_switch_time),
                list(&d.disturbance_frequency),
            );
            let (k1, k2, ad) = (list(&d.k1_scale), list(&d.k2_scale), list(&d.adaptation_scale));
            let sizes = [
                d.scenario.len(),
                d.mode.len(),
                d.yaw.len(),
                dur.len(),
                ic.len(),
                isc.len(),
                ist.len(),
                ds.len(),
                dfr.len(),
                k1.len(),
                k2.len(),
                ad.len(),
            ];
            let conditions: usize = sizes.iter().product();
            for n in 0..conditions {
                let digit = mixed_radix(n, &sizes);
                let condition = Condition {
                    scenario: d.scenario[digit[0]],
                    mode: d.mode[digit[1]],
                    yaw: d.yaw[digit[2]],
                    duration: dur[digit[3]],
                    initial_rates: ic[digit[4]],
                    inertia_scale: isc[digit[5]],
                    inertia_switch_time: ist[digit[6]],
                    disturbance_scale: ds[digit[7]],
                    disturbance_frequency: dfr[digit[8]],
                    k1_scale: k1[digit[9]],
                    k2_scale: k2[digit[10]],
                    adaptation_scale: ad[digit[11]],
                };
                out.extend(d.controller.iter().map(|&v| condition.with(v)));
            }
        }
        Sampling::Random => {
            let mut rng = ChaCha8Rng::seed_from_u64(spec.seed.unwrap_or_default());
            for _ in 0..spec.samples.unwrap_or_default() {
                let condition = Condition {
                    scenario: pick(&mut rng, &d.scenario),
                    mode: pick(&mut rng, &d.mode),
                    yaw: pick(&mut rng, &d.yaw),
                    duration: draw(&mut rng, &d.duration),
                    initial_rates: draw3(&mut rng, &d.initial_rates),
                    inertia_scale: draw(&mut rng, &d.inertia_scale),
                    inertia_switch_time: draw(&mut rng, &d.inertia_switch_time),
                    disturbance_scale: match &d.disturbance_scale {
                        Some(a) => Some(draw(&mut rng, a)),
                        None => {
                            // The axis's draw is taken anyway: the stream stays aligned.
                            rng.next_u64();
                            None
                        }
                    },
                    disturbance_frequency: draw(&mut rng, &d.disturbance_frequency),
                    k1_scale: draw(&mut rng, &d.k1_scale),
                    k2_scale: draw(&mut rng, &d.k2_scale),
                    adaptation_scale: draw(&mut rng, &d.adaptation_scale),
                };
                out.extend(d.controller.iter().map(|&v| condition.with(v)));
            }
        }
    }
    Ok(out)
}

/// The digits of `n` in the mixed radix `sizes`, the last digit varying fastest.
fn mixed_radix<const N: usize>(mut n: usize, sizes: &[usize; N]) -> [usize; N] {
    let mut digit = [0; N];
    for i in (0..N).rev() {
        digit[i] = n % sizes[i];
        n /= sizes[i];
    }
    digit
}

/// A uniform choice from a non-empty list (Lemire's multiply: one draw, bias < len / 2⁶⁴).
fn pick<T: Clone>(rng: &mut ChaCha8Rng, list: &[T]) -> T {
    let i = ((u128::from(rng.next_u64()) * list.len() as u128) >> 64) as usize;
    list[i].clone()
}

/// A uniform value in [min, max] from one draw (53 random bits).
fn uniform(rng: &mut ChaCha8Rng, min: f64, max: f64) -> f64 {
    const UNIT: f64 = 1.0 / (1u64 << 53) as f64;
    let u = (rng.next_u64() >> 11) as f64 * UNIT;
    (min + (max - min) * u).clamp(min, max)
}

fn draw(rng: &mut ChaCha8Rng, axis: &Axis<f64>) -> f64 {
    match axis {
        Axis::List(v) => pick(rng, v),
        Axis::Range { min, max } => uniform(rng, *min, *max),
    }
}

fn draw3(rng: &mut ChaCha8Rng, axis: &Axis<[f64; 3]>) -> [f64; 3] {
    match axis {
        Axis::List(v) => pick(rng, v),
        Axis::Range { min, max } => std::array::from_fn(|i| uniform(rng, min[i], max[i])),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(text: &str) -> Spec {
        Spec::from_toml_str(text, "test").unwrap()
    }

    #[test]
    fn cartesian_count_is_the_product_and_every_combination_appears_once() {
        let s = spec(
            "sampling = \"cartesian\"\n[axes]\nscenario = [1, 2]\ncontroller = [\"ecaa\", \"new\", \"pid\"]\n\
             mode = [{ dt = 1e-4 }, { ts = 1e-4 }]\nk1_scale = [0.5, 1.0, 2.0]\ndisturbance_frequency = [1.0, 2.0]\n",
        );
        let all = samples(&s).unwrap();
        assert_eq!(all.len(), 2 * 3 * 2 * 3 * 2);
        assert_eq!(s.run_count(), all.len());
        let mut keys: Vec<String> = all.iter().map(|x| serde_json::to_string(x).unwrap()).collect();
        keys.sort();
        keys.dedup();
        assert_eq!(keys.len(), all.len(), "a combination repeats");
        // The controller varies fastest, the scenario slowest.
        assert_eq!(all[0].controller, Variant::Ecaa);
        assert_eq!(all[1].controller, Variant::New);
        assert_eq!(all[2].controller, Variant::Pid);
        assert!(all[..all.len() / 2].iter().all(|x| x.scenario == 1));
        // A sampled mode records its default substeps; scenario 2's w2 is × 1.5.
        assert!(all.iter().any(|x| x.mode.substeps == Some(10)));
        assert!(all.iter().all(|x| x.disturbance_scale == if x.scenario == 2 { 1.5 } else { 1.0 }));
    }

    const RANDOM: &str = "sampling = \"random\"\nseed = 42\nsamples = 200\n[axes]\ncontroller = [\"ecaa\", \"new\"]\n\
         scenario = [1, 2]\ninertia_scale = { min = 1.0, max = 2.0 }\ndisturbance_frequency = { min = 0.5, max = 3.0 }\n\
         initial_rates = { min = [-0.1, -1.0, -0.01], max = [0.1, 1.0, 0.01] }\nk2_scale = [0.5, 1.0]\n";

    #[test]
    fn random_sampling_is_seeded_reproducible_and_in_range() {
        let s = spec(RANDOM);
        let (a, b) = (samples(&s).unwrap(), samples(&s).unwrap());
        assert_eq!(a, b);
        assert_eq!(a.len(), 400);
        for x in &a {
            assert!((1.0..=2.0).contains(&x.inertia_scale), "{x:?}");
            assert!((0.5..=3.0).contains(&x.disturbance_frequency), "{x:?}");
            assert!((-0.1..=0.1).contains(&x.initial_rates[0]) && (-1.0..=1.0).contains(&x.initial_rates[1]));
            assert!((-0.01..=0.01).contains(&x.initial_rates[2]));
            assert!(x.k2_scale == 0.5 || x.k2_scale == 1.0);
        }
        // Each draw is flown by both controllers under identical conditions.
        for pair in a.chunks(2) {
            assert_eq!((pair[0].controller, pair[1].controller), (Variant::Ecaa, Variant::New));
            assert_eq!(pair[0].inertia_scale, pair[1].inertia_scale);
        }
        // The values spread over the range, and both list entries occur.
        let lo = a.iter().filter(|x| x.inertia_scale < 1.5).count();
        assert!((120..280).contains(&lo), "{lo} of 400 below the middle");
        assert!(a.iter().any(|x| x.scenario == 1) && a.iter().any(|x| x.scenario == 2));
        // Another seed, other samples; fewer samples, the same first ones.
        let other = spec(&RANDOM.replace("seed = 42", "seed = 43"));
        assert_ne!(samples(&other).unwrap()[0], a[0]);
        let fewer = spec(&RANDOM.replace("samples = 200", "samples = 10"));
        assert_eq!(samples(&fewer).unwrap()[..], a[..20]);
    }

    #[test]
    fn the_default_sample_is_the_papers_run() {
        let s = spec("sampling = \"cartesian\"\n[axes]\ncontroller = [\"new\"]\nmode = [{ ts = 1e-4 }]\n");
        let sample = &samples(&s).unwrap()[0];
        assert_eq!(sample.initial_condition(), 1);
        let mut ours = sample.run_spec(0);
        let paper = paper_run(1, 0, Variant::New, Mode::Sampled { ts: 1e-4, substeps: 10 });
        (ours.label, ours.record_interval) = (paper.label.clone(), paper.record_interval);
        assert_eq!(ours, paper);
    }

    #[test]
    fn gain_scales_reach_the_laws() {
        let s = spec(
            "sampling = \"cartesian\"\n[axes]\ncontroller = [\"ecaa\"]\nk1_scale = [2.0]\nk2_scale = [3.0]\n\
             adaptation_scale = [0.5]\ninertia_scale = [1.2]\ninertia_switch_time = [2.0]\ndisturbance_scale = [0.0]\n",
        );
        let run = samples(&s).unwrap()[0].run_spec(0);
        let paper = paper_run(1, 0, Variant::Ecaa, Mode::Continuous { dt: 1e-5 });
        assert_eq!(run.control.ecaa.k1, paper.control.ecaa.k1 * 2.0);
        assert_eq!(run.control.new_scheme.k2, paper.control.new_scheme.k2 * 3.0);
        assert_eq!(run.control.ecaa.gamma3, paper.control.ecaa.gamma3 * 0.5);
        assert_eq!(run.control.new_scheme.lambda1, paper.control.new_scheme.lambda1 * 0.5);
        assert_eq!(run.control.pid.ki, paper.control.pid.ki * 2.0);
        assert_eq!(run.scenario.inertia_schedule[0], InertiaSwitch { time: 2.0, scale: Some(1.2), inertia: None });
        assert_eq!(run.scenario.disturbance.scale, 0.0);
    }
}
