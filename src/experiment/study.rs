//! `autopilot repro`: the paper's whole simulation study, in process.

use super::claims::{check_claims, write_claims};
use super::closed_loop::simulate;
use super::report::{summary_json, write_all_runs_table, write_paper_tables, Settings, StudyRun};
use super::setup::{paper_run, Mode, Variant};
use crate::control::trajectory::{Trajectory, YawProfile};
use crate::fsutil::write_bytes_atomically;
use anyhow::Context;
use rayon::iter::{IntoParallelRefIterator, ParallelIterator};
use std::path::{Path, PathBuf};

/// What to run.
#[derive(Clone, Debug)]
pub struct StudyOptions {
    pub out: PathBuf,
    /// Continuous-mode RK4 step (reference 1e-5 s).
    pub dt: f64,
    /// Sampled-mode controller period and plant substeps (default 1e-4 s and 10: with K1 ≈ 10³
    /// rad/s sampled ECAA diverges already at Ts = 2e-4 s).
    pub ts: f64,
    pub substeps: u32,
    pub scenarios: Vec<u8>,
    pub variants: Vec<Variant>,
    /// ψd(t): the paper's implicit 0, or 0.2 sin 0.5t.
    pub yaw_sine: bool,
    pub plots: bool,
    pub csv: bool,
}

impl Default for StudyOptions {
    fn default() -> Self {
        Self {
            out: PathBuf::from("repro"),
            dt: 1e-5,
            ts: 1e-4,
            substeps: 10,
            scenarios: vec![1, 2],
            variants: Variant::ALL.to_vec(),
            yaw_sine: false,
            plots: true,
            csv: true,
        }
    }
}

/// Everything the study produced.
pub struct StudyOutput {
    pub runs: Vec<StudyRun>,
    pub report: String,
    pub files: Vec<PathBuf>,
}

/// Runs the study and writes report, summary, CSV and plots under `opts.out`.
pub fn run_study(opts: &StudyOptions) -> anyhow::Result<StudyOutput> {
    let modes = [Mode::Continuous { dt: opts.dt }, Mode::Sampled { ts: opts.ts, substeps: opts.substeps }];
    let mut jobs = Vec::new();
    for &sc in &opts.scenarios {
        for ic in 0..3 {
            for &v in &opts.variants {
                for mode in modes {
                    let mut spec = paper_run(sc, ic, v, mode);
                    if opts.yaw_sine {
                        if let Trajectory::Helix { yaw, .. } = &mut spec.trajectory {
                            *yaw = YawProfile::Sine { amplitude: 0.2, omega: 0.5 };
                        }
                    }
                    jobs.push((sc, ic + 1, v, mode, spec));
                }
            }
        }
    }
    let runs: Vec<StudyRun> = jobs
        .par_iter()
        .map(|(sc, ic, v, mode, spec)| StudyRun {
            scenario: *sc,
            initial_condition: *ic,
            controller: v.name(),
            mode: mode.name(),
            period: mode.period(),
            result: simulate(spec),
        })
        .collect();
    for r in &runs {
        if let Some(d) = &r.result.divergence {
            eprintln!("warning: {}", d.message);
        }
    }

    std::fs::create_dir_all(&opts.out).with_context(|| format!("creating {}", opts.out.display()))?;
    let mut files = Vec::new();
    let dt_text = format!("continuous, RK4 dt = {:e} s", opts.dt);
    let ts_text = format!("sampled, Ts = {:e} s, {} plant substeps", opts.ts, opts.substeps);
    let mut claims = check_claims(&runs, "continuous", !opts.yaw_sine);
    claims.extend(check_claims(&runs, "sampled", !opts.yaw_sine));
    let mut report = String::from("# Reproduction of the paper's simulation study\n\n");
    report += "Plant: Table 1, inertia ×1.5 from t = 4 s, w2 of §IV (×1.5 in scenario 2), ideal wrench. \
               Trajectory: helix R = 1 m, ω = 0.5 rad/s, z0 = 1 m, climb 0.2 m/s (the paper never \
               states η1d; Figure 8 shows a 3-D path), start on the trajectory at trim with ν2(0) from \
               eq (50). Gains (45)/(46) and (48)/(49) mapped to the schemes as the paper's sentences say \
               (its Λ and Γ symbols are swapped). Effort: ∫τ² dt over [0, 7] s (the paper does not define it; \
               the other candidates are in summary.json). Fitness: eq (47) on [0.1, 7] s.\n\n";
    report += "**The ASMC is a stand-in.** The paper's reference for its adaptive sliding-mode baseline \
               is not available, so ours is the standard adaptive-switching-gain SMC (Plestan et al. \
               2010 by default) on the same rate-tracking problem. Its linear gain c is the scenario's \
               K1 (scenario 1: 900, 1200, 1500; scenario 2: 675, 900, 1125), i.e. the same linear \
               bandwidth as the adaptive laws in each scenario, not a fixed (900, 1200, 1500): the \
               comparison is then between the ways each law handles the uncertainty, at equal \
               bandwidth. Its numbers depend on dt (the switching term chatters at the integration \
               or sampling rate), so its effort is not comparable across step sizes.\n\n";
    if !opts.yaw_sine {
        report += "With ψd ≡ 0 the desired yaw rate r_d is tiny and the r fitness of eq (47) is \
                   ill-conditioned (it can be negative); run with `--yaw-sine` for ψd = 0.2 sin 0.5t.\n\n";
    }
    report += &format!("## {dt_text}\n\n");
    write_paper_tables(&mut report, &runs, "continuous", &dt_text)?;
    report += &format!("## {ts_text}\n\n");
    write_paper_tables(&mut report, &runs, "sampled", &ts_text)?;
    report += "## Claims\n\n";
    write_claims(&mut report, &claims)?;
    write_all_runs_table(&mut report, &runs)?;
    let report_path = opts.out.join("report.md");
    write_bytes_atomically(&report_path, report.as_bytes())?;
    files.push(report_path);

    let settings = Settings {
        dt: opts.dt,
        ts: opts.ts,
        substeps: opts.substeps,
        duration: 7.0,
        fitness_window: [0.1, 7.0],
        trajectory: if opts.yaw_sine { "helix, yaw 0.2 sin 0.5t" } else { "helix, yaw 0" }.into(),
    };
    let summary = summary_json(&settings, &runs, &claims);
    let summary_path = opts.out.join("summary.json");
    write_bytes_atomically(&summary_path, serde_json::to_string_pretty(&summary)?.as_bytes())?;
    files.push(summary_path);

    if opts.csv {
        let dir = opts.out.join("csv");
        std::fs::create_dir_all(&dir)?;
        for r in &runs {
            let p = dir.join(format!("{}.csv", r.result.label));
            r.result.series.save_csv(&p).with_context(|| format!("writing {}", p.display()))?;
            files.push(p);
        }
    }
    if opts.plots {
        files.extend(write_plots(&opts.out.join("plots"), opts, &runs)?);
    }
    Ok(StudyOutput { runs, report, files })
}

/// Figures 3-11 for IC1 of every scenario and mode, Figure 12 for every scenario, controller
/// and mode.
fn write_plots(dir: &Path, opts: &StudyOptions, runs: &[StudyRun]) -> anyhow::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut groups = Vec::new();
    for &sc in &opts.scenarios {
        for mode in ["continuous", "sampled"] {
            groups.push((sc, mode));
        }
    }
    let written: Vec<anyhow::Result<Vec<PathBuf>>> = groups
        .par_iter()
        .map(|&(sc, mode)| {
            let mut files = Vec::new();
            let mut ic1: Vec<_> = runs
                .iter()
                .filter(|r| r.scenario == sc && r.mode == mode && r.initial_condition == 1)
                .map(|r| (r, relabel(r, r.controller)))
                .collect();
            ic1.sort_by(|a, b| a.1.label.cmp(&b.1.label));
            let plotted: Vec<_> = ic1.iter().map(|(r, s)| plot_run(r, s)).collect();
            let title = format!("scenario {sc}, IC1, {mode}");
            files.extend(super::plots::plot_scenario(dir, &format!("s{sc}-ic1-{mode}"), &title, &plotted)?);
            for &v in &opts.variants {
                let ics: Vec<_> = runs
                    .iter()
                    .filter(|r| r.scenario == sc && r.mode == mode && r.controller == v.name())
                    .map(|r| (r, relabel(r, &format!("IC{}", r.initial_condition))))
                    .collect();
                let plotted: Vec<_> = ics.iter().map(|(r, s)| plot_run(r, s)).collect();
                let title = format!("{}, scenario {sc}, {mode}: initial conditions of eq (50)", v.name());
                files.extend(super::plots::plot_initial_conditions(
                    dir,
                    &format!("s{sc}-{}-{mode}", v.name()),
                    &title,
                    &plotted,
                )?);
            }
            Ok(files)
        })
        .collect();
    let mut files = Vec::new();
    for w in written {
        files.extend(w?);
    }
    Ok(files)
}

/// `series` (the relabelled series of `r`) as drawn: with `r`'s divergence time, and in the
/// estimates figures only if its law estimates the paper's parameters.
fn plot_run<'a>(r: &StudyRun, series: &'a super::series::TimeSeries) -> super::plots::PlotRun<'a> {
    super::plots::PlotRun {
        series,
        diverged_at: r.result.divergence.as_ref().map(|d| d.time),
        estimates_parameters: Variant::from_name(r.controller).is_some_and(Variant::estimates_parameters),
    }
}

fn relabel(r: &StudyRun, label: &str) -> super::series::TimeSeries {
    let mut s = r.result.series.clone();
    s.label = label.to_string();
    s
}
