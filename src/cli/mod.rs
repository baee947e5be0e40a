//! The command line: raw arguments are validated into typed commands before anything runs.
//!
//! Exit codes: 0 every check passed, 1 a validation failed, 2 bad input or usage.

use crate::output::summary::VehicleSummary;
use crate::vehicle::{load_urdf, Vehicle, STANDARD_GRAVITY};
use clap::{Parser, Subcommand};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Exit code: every check passed.
pub const EXIT_OK: u8 = 0;
/// Exit code: a validation failed.
pub const EXIT_VALIDATION_FAILED: u8 = 1;
/// Exit code: bad input or usage.
pub const EXIT_BAD_INPUT: u8 = 2;

#[derive(Parser, Debug)]
#[command(
    name = "muav-validate",
    version,
    about = "Validation harness for manipulating UAVs: a URDF vehicle flown on a rapier ground-truth plant",
    long_about = "Loads the vehicle from URDF, prints its summary, and flies it on the rapier multibody \
                  engine, writing rerun recordings.\n\nExit codes: 0 passed, 1 a validation failed, 2 bad input or usage."
)]
struct Cli {
    /// Vehicle URDF file, the single source of the vehicle's physics (required without a subcommand).
    #[arg(long, value_name = "PATH")]
    urdf: Option<PathBuf>,
    /// Directory the recordings are written to (created if missing; default: recordings).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Print the report as one JSON document on stdout instead of text.
    #[arg(long)]
    json: bool,
    /// Experiment file to run (repeatable); default: every experiments/*.toml.
    #[arg(long, value_name = "FILE")]
    experiment: Vec<PathBuf>,
    /// Also write one CSV per experiment into this directory.
    #[arg(long, value_name = "DIR")]
    csv: Option<PathBuf>,
    /// Recording rate (Hz) of the experiment recordings (default: 100).
    #[arg(long, value_name = "HZ")]
    record_rate: Option<f64>,
    #[command(subcommand)]
    command: Option<Command>,
}

impl Cli {
    /// The first option of the main command given beside a subcommand (which has options of
    /// its own: a `--out` or `--json` before `sweep` would otherwise be silently ignored).
    fn main_command_option(&self) -> Option<&'static str> {
        [
            (self.urdf.is_some(), "--urdf"),
            (self.out.is_some(), "--out"),
            (self.json, "--json"),
            (!self.experiment.is_empty(), "--experiment"),
            (self.csv.is_some(), "--csv"),
            (self.record_rate.is_some(), "--record-rate"),
        ]
        .into_iter()
        .find_map(|(given, flag)| given.then_some(flag))
    }
}

mod agree;
mod campaign_cmd;
mod diagnose_cmd;
mod margins_cmd;
mod model_cmd;
mod run_cmd;
mod validate_cmd;

#[derive(Subcommand, Debug)]
enum Command {
    /// Check the analytic model against the engine: per-term (mass matrix, accelerations) and
    /// trajectories flown at a ladder of engine steps. Exit 0 on agree, 1 on mismatch.
    Agree {
        /// Vehicle URDF file.
        #[arg(long, value_name = "PATH")]
        urdf: PathBuf,
        /// Print the report as JSON (top-level "verdict": "agree" or "mismatch").
        #[arg(long)]
        json: bool,
        /// Also write both trajectories and the discrepancy to this rerun recording.
        #[arg(long, value_name = "FILE.rrd")]
        save: Option<PathBuf>,
        /// Build the analytic model from this URDF instead (same arm topology), to see how a
        /// model with other parameters compares with the engine built from --urdf.
        #[arg(long, value_name = "PATH")]
        model_urdf: Option<PathBuf>,
    },
    /// Say what is wrong in a model URDF: fly identification profiles on the engine plant of
    /// --urdf, fit the model's inertial parameters and rotor coefficients, test structural
    /// hypotheses (flipped axes, swapped spins, misplaced joints and rotors), and name each
    /// defect with the model's and the identified value. Exit 0 when nothing is found, 1 when
    /// the model is wrong.
    Diagnose {
        /// The plant's URDF (the engine is built from it).
        #[arg(long, value_name = "PATH")]
        urdf: PathBuf,
        /// The model's URDF (same arm topology): what is diagnosed.
        #[arg(long, value_name = "PATH")]
        model_urdf: PathBuf,
        /// Print the diagnosis as JSON (top-level "verdict": "no_finding", "explained" or
        /// "unexplained").
        #[arg(long)]
        json: bool,
        /// Write the model URDF with every correction applied to this file.
        #[arg(long, value_name = "FIXED.urdf")]
        write_urdf: Option<PathBuf>,
        /// Add the pose sensor's noise (the paper's R on X, Y, Z, ψ and the joints), seeded,
        /// to the recorded states.
        #[arg(long, value_name = "SEED")]
        pose_noise: Option<u64>,
    },
    /// Fly an experiment on the engine plant (and its shadow on the analytic model); exit 0 if
    /// its pass criteria hold, 1 otherwise.
    Run {
        /// Experiment file (TOML).
        #[arg(long, value_name = "FILE")]
        experiment: PathBuf,
        /// What the controller is fed; overrides the experiment's `simulation.feedback`.
        #[arg(long, value_enum)]
        feedback: Option<FeedbackArg>,
        /// Print the report as JSON (top-level boolean "passed").
        #[arg(long)]
        json: bool,
    },
    /// Print the trim, linearization, gains, closed-loop eigenvalues and controllability of an
    /// experiment's first reference.
    Linearize {
        /// Experiment file (TOML).
        #[arg(long, value_name = "FILE")]
        experiment: PathBuf,
        /// Print as JSON (x_star, f_star, continuous.A/B, discrete.A/B/dt, K, …).
        #[arg(long)]
        json: bool,
    },
    /// Fly an experiment with each estimator (UKF Cholesky / SVD, spherical-simplex UKF,
    /// square-root UKF, EKF) over several seeds, estimate feedback, and tabulate RMSE,
    /// NEES/NIS, closed-loop errors and time per step.
    CompareEstimators {
        /// Experiment file with an [estimator] section.
        #[arg(long, value_name = "FILE")]
        experiment: PathBuf,
        /// Number of seeds (1..=N).
        #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..=1000))]
        seeds: u64,
        /// Print as JSON (an array of rows).
        #[arg(long)]
        json: bool,
    },
    /// Run an experiment's [campaign]: Monte Carlo trials over initial offsets, plant
    /// mismatches, reference perturbations, noise seeds, controllers and feedbacks, on every
    /// core; report the outcomes and the region of attraction. Exit 0 when the campaign ran
    /// (its failures are results), 2 on bad input.
    Sweep {
        /// Experiment file with a [campaign] section.
        #[arg(long, value_name = "FILE")]
        experiment: PathBuf,
        /// Directory for the results (created if missing).
        #[arg(long, value_name = "DIR", default_value = "recordings")]
        out: PathBuf,
        /// Worker threads (default: one per core). Results do not depend on it.
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1024))]
        threads: Option<u32>,
        /// Run only slice K of N (trials i with i mod N = K − 1) and write a shard file for
        /// `merge`.
        #[arg(long, value_name = "K/N", value_parser = parse_shard)]
        shard: Option<crate::campaign::Shard>,
        /// Go on from the journal a killed run left (`<name>.journal`, or
        /// `<name>.shard-K-of-N.journal`, in --out): run only the trials missing from it. The
        /// files are identical to an uninterrupted run's.
        #[arg(long)]
        resume: bool,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Find, by bisection on the engine plant with the experiment's own criteria, the largest
    /// rotor time constant, actuator delay, wind speed, turbulence intensity, drag scale and
    /// joint friction the configuration still passes, beside the linearized loop's delay and
    /// lag margins and each input's crossover and phase margin. Exit 0 when it ran (the
    /// margins are results), 2 on bad input.
    Margins {
        /// Experiment file (TOML).
        #[arg(long, value_name = "FILE")]
        experiment: PathBuf,
        /// What the controller is fed; overrides the experiment's `simulation.feedback`.
        #[arg(long, value_enum)]
        feedback: Option<FeedbackArg>,
        /// The estimator, written as in a campaign: `kind[+disturbance][+offset_free][+imu]`
        /// (e.g. `ukf`, `ukf+disturbance`); implies estimate feedback.
        #[arg(long, value_name = "VARIANT")]
        estimator: Option<crate::campaign::EstimatorVariant>,
        /// Only these effects (repeatable; default all): rotor_time_constant, actuator_delay,
        /// wind_speed, turbulence_intensity, drag_scale, joint_viscous_friction,
        /// joint_coulomb_friction.
        #[arg(long, value_name = "EFFECT")]
        effect: Vec<crate::analysis::margins::Effect>,
        /// Worker threads (default: one per core). Results do not depend on it.
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1024))]
        threads: Option<u32>,
        /// Judge stability only, not the experiment's criteria: every flight starts at rest
        /// at the first reference (nudged by 1 cm and 0.5°), holds it for 60 s with a settled
        /// covariance, and passes when it stays bounded, its estimator works and its error
        /// envelope does not grow.
        #[arg(long)]
        stability: bool,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Merge the shard files of one campaign into the report a single run gives.
    Merge {
        /// The experiment file the shards were run from.
        #[arg(long, value_name = "FILE")]
        experiment: PathBuf,
        /// Directory for the results (created if missing).
        #[arg(long, value_name = "DIR", default_value = "recordings")]
        out: PathBuf,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
        /// Shard files written by `sweep --shard`.
        #[arg(required = true, value_name = "SHARD.json")]
        shards: Vec<PathBuf>,
    },
    /// Print the model terms B, C ξ̇, g, u and ξ̈ at one state.
    Model {
        /// Vehicle URDF file.
        #[arg(long, value_name = "PATH")]
        urdf: PathBuf,
        /// State x = [p, Φ, q, ṗ, Φ̇, q̇] as comma-separated numbers (SI units, radians; 12 + 2n).
        #[arg(long, value_name = "x1,x2,…", allow_hyphen_values = true)]
        state: String,
        /// Inputs F = [T1..Tnr, τ1..τn] (N, N·m); zero if omitted.
        #[arg(long, value_name = "F1,F2,…", allow_hyphen_values = true)]
        input: Option<String>,
        /// Print as JSON (fields B, C_xi_dot, g, u, xi_ddot).
        #[arg(long)]
        json: bool,
    },
    /// Print the vehicle summary: masses, inertias, total mass, hover thrust, joints, rotor layout.
    Inspect {
        /// Vehicle URDF file.
        #[arg(long, value_name = "PATH")]
        urdf: PathBuf,
        /// Print the summary as JSON (fields documented in docs/json.md).
        #[arg(long)]
        json: bool,
    },
}

fn parse_shard(text: &str) -> Result<crate::campaign::Shard, String> {
    crate::campaign::Shard::parse(text)
}

/// `--feedback` values.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum FeedbackArg {
    /// The engine's true state.
    Truth,
    /// The estimator's estimate (the experiment needs an [estimator] section).
    Estimate,
}

impl From<FeedbackArg> for crate::experiment::Feedback {
    fn from(f: FeedbackArg) -> Self {
        match f {
            FeedbackArg::Truth => crate::experiment::Feedback::Truth,
            FeedbackArg::Estimate => crate::experiment::Feedback::Estimate,
        }
    }
}

/// A failure, classified by exit code.
#[derive(Debug)]
enum Failure {
    BadInput(String),
    Validation(String),
}

/// Parses `std::env::args` and runs; returns the process exit code.
pub fn main() -> ExitCode {
    run(std::env::args_os())
}

/// Runs with explicit arguments (the first is the program name).
pub fn run<I, T>(args: I) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() {
                EXIT_BAD_INPUT
            } else {
                EXIT_OK
            });
        }
    };
    let misplaced = cli.command.as_ref().and(cli.main_command_option());
    let result = match cli.command {
        Some(_) if misplaced.is_some() => Err(Failure::BadInput(format!(
            "{} is an option of the main command (no subcommand) and would be ignored here; \
             give the subcommand's own options after its name (see `muav-validate <COMMAND> \
             --help`)",
            misplaced.unwrap_or_default()
        ))),
        Some(Command::Inspect { urdf, json }) => inspect(&urdf, json),
        Some(Command::Agree {
            urdf,
            json,
            save,
            model_urdf,
        }) => agree::agree(&urdf, model_urdf.as_deref(), json, save.as_deref()),
        Some(Command::Diagnose {
            urdf,
            model_urdf,
            json,
            write_urdf,
            pose_noise,
        }) => diagnose_cmd::diagnose_cmd(&diagnose_cmd::DiagnoseOptions {
            urdf: &urdf,
            model_urdf: &model_urdf,
            json,
            write_urdf: write_urdf.as_deref(),
            pose_noise,
        }),
        Some(Command::Model {
            urdf,
            state,
            input,
            json,
        }) => model_cmd::model_terms(&urdf, &state, input.as_deref(), json),
        Some(Command::Run {
            experiment,
            feedback,
            json,
        }) => run_cmd::run(&experiment, feedback.map(Into::into), json),
        Some(Command::Linearize { experiment, json }) => run_cmd::linearize(&experiment, json),
        Some(Command::CompareEstimators {
            experiment,
            seeds,
            json,
        }) => run_cmd::compare(&experiment, seeds, json),
        Some(Command::Sweep {
            experiment,
            out,
            threads,
            shard,
            resume,
            json,
            quiet,
        }) => campaign_cmd::sweep(&campaign_cmd::SweepOptions {
            experiment,
            out,
            threads: threads.map(|n| n as usize),
            shard,
            resume,
            json,
            quiet,
        }),
        Some(Command::Margins {
            experiment,
            feedback,
            estimator,
            effect,
            threads,
            stability,
            json,
        }) => margins_cmd::run(&margins_cmd::Options {
            experiment,
            feedback: feedback.map(Into::into),
            estimator,
            effects: effect,
            threads: threads.map(|n| n as usize),
            stability,
            json,
        }),
        Some(Command::Merge {
            experiment,
            out,
            json,
            shards,
        }) => campaign_cmd::merge(&experiment, &shards, &out, json),
        None => match cli.urdf {
            Some(urdf) => {
                let mut opts = crate::validate::ValidateOptions::new(urdf);
                if let Some(out) = cli.out {
                    opts.out = out;
                }
                opts.experiments = cli.experiment;
                opts.csv = cli.csv;
                if let Some(rate) = cli.record_rate {
                    opts.record_rate = rate;
                }
                validate_cmd::validate(&opts, cli.json)
            }
            None => Err(Failure::BadInput(
                "--urdf PATH is required (or give a subcommand; see --help)".into(),
            )),
        },
    };
    match result {
        Ok(()) => ExitCode::from(EXIT_OK),
        Err(Failure::BadInput(msg)) => {
            eprintln!("error: {msg}");
            ExitCode::from(EXIT_BAD_INPUT)
        }
        Err(Failure::Validation(msg)) => {
            eprintln!("validation failed: {msg}");
            ExitCode::from(EXIT_VALIDATION_FAILED)
        }
    }
}

fn load(urdf: &Path) -> Result<(Vehicle, VehicleSummary), Failure> {
    let vehicle = load_urdf(urdf).map_err(|e| Failure::BadInput(e.to_string()))?;
    let summary = VehicleSummary::new(&vehicle, STANDARD_GRAVITY)
        .map_err(|e| Failure::BadInput(format!("{}: {e}", urdf.display())))?;
    Ok((vehicle, summary))
}

/// Fails early (exit 2) if `path`'s directory does not exist or is not writable.
fn check_writable_file(path: &Path) -> Result<(), Failure> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    crate::output::probe::probe_writable(&dir).map_err(|e| {
        Failure::BadInput(format!(
            "{}: cannot write into {}: {e}",
            path.display(),
            dir.display()
        ))
    })
}

fn print_json<T: Serialize>(value: &T) -> Result<(), Failure> {
    let text = serde_json::to_string_pretty(value).map_err(|e| Failure::BadInput(e.to_string()))?;
    println!("{text}");
    Ok(())
}

fn inspect(urdf: &Path, json: bool) -> Result<(), Failure> {
    let (_, summary) = load(urdf)?;
    if json {
        print_json(&summary)
    } else {
        print!("{}", summary.to_text());
        Ok(())
    }
}
