//! `autopilot`: the command line.

use anyhow::bail;
use autopilot::experiment::study::{run_study, StudyOptions};
use autopilot::experiment::Variant;
use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "autopilot",
    version,
    about = "Adaptive quadrotor autopilot (ECAA, new scheme, ASMC, PID) and its SITL"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Reproduce the paper's simulation study in process (Tables 2-5, Figures 3-12).
    Repro {
        /// Output directory (report.md, summary.json, csv/, plots/).
        #[arg(long, default_value = "repro")]
        out: PathBuf,
        /// Continuous-mode RK4 step, s (reference 1e-5).
        #[arg(long, default_value_t = 1e-5)]
        dt: f64,
        /// Sampled-mode controller period, s.
        #[arg(long, default_value_t = 1e-4)]
        ts: f64,
        /// Plant RK4 substeps per sample in sampled mode.
        #[arg(long, default_value_t = 10)]
        substeps: u32,
        /// Scenarios to run (1, 2).
        #[arg(long, value_delimiter = ',', default_values_t = [1u8, 2])]
        scenario: Vec<u8>,
        /// Controllers: ecaa, new, new-exact, asmc, pid.
        #[arg(long, value_delimiter = ',', default_value = "ecaa,new,new-exact,asmc,pid")]
        controllers: Vec<String>,
        /// Desired yaw 0.2 sin(0.5 t) instead of the paper's implicit 0 (meaningful r fitness).
        #[arg(long)]
        yaw_sine: bool,
        /// Skip the PNG/SVG figures.
        #[arg(long)]
        no_plots: bool,
        /// Skip the CSV time series.
        #[arg(long)]
        no_csv: bool,
    },
}

fn main() -> anyhow::Result<()> {
    match Cli::parse().command {
        Command::Repro { out, dt, ts, substeps, scenario, controllers, yaw_sine, no_plots, no_csv } => {
            if !(dt.is_finite() && dt > 0.0 && ts.is_finite() && ts > 0.0) || substeps == 0 {
                bail!("--dt, --ts and --substeps must be positive");
            }
            if let Some(s) = scenario.iter().find(|s| **s != 1 && **s != 2) {
                bail!("--scenario {s}: the paper has scenarios 1 and 2");
            }
            let variants = controllers
                .iter()
                .map(|c| {
                    Variant::from_name(c).ok_or_else(|| {
                        anyhow::anyhow!("--controllers: unknown controller `{c}` (ecaa, new, new-exact, asmc, pid)")
                    })
                })
                .collect::<anyhow::Result<Vec<_>>>()?;
            let opts = StudyOptions {
                out,
                dt,
                ts,
                substeps,
                scenarios: scenario,
                variants,
                yaw_sine,
                plots: !no_plots,
                csv: !no_csv,
            };
            let started = std::time::Instant::now();
            let study = run_study(&opts)?;
            println!("{}", study.report);
            println!(
                "wrote {} files under {} in {:.1} s",
                study.files.len(),
                opts.out.display(),
                started.elapsed().as_secs_f64()
            );
        }
    }
    Ok(())
}
