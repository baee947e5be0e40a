//! The main job as a library call: everything `muav-validate --urdf PATH` does, returned as a
//! [`ValidationReport`] instead of printed.
//!
//! The vehicle is loaded and checked, flown in a trimmed hover on the engine, its analytic
//! model checked against the engine ([`crate::analysis::agreement`]), every experiment flown
//! (recorded, optionally exported to CSV), and the paper's claims measured beside the
//! experiments that carry them.
//!
//! Errors are split by whose fault they are. A [`ValidateError`] is returned, before anything
//! is flown where it can be, when the input cannot be used: the vehicle file, an experiment
//! file, the options, or an output that cannot be written. Anything that goes wrong *during*
//! a check — the engine failing in the hover, an agreement profile that cannot be completed,
//! a run that diverges or whose filter fails — is that check failing: a [`CheckLine`] with
//! `passed: false` and the reason, while the remaining checks still run.
//!
//! ```no_run
//! use muav_validate::validate::{validate, ValidateOptions};
//!
//! let report = validate(&ValidateOptions::new("urdf/muav.urdf"))?;
//! for line in &report.checks {
//!     println!("{} {}: {}", if line.passed { "PASS" } else { "FAIL" }, line.name, line.summary);
//! }
//! assert!(report.passed);
//! # Ok::<(), muav_validate::validate::ValidateError>(())
//! ```

mod report;

pub use report::{CheckLine, ExperimentResult, SkippedExperiment, ValidationReport};

use crate::analysis::agreement::{check_agreement, AgreementCheck, LadderConfig, Verdict};
use crate::analysis::hover::{hover_check, record_hover, HoverCheck, HoverError};
use crate::experiment::{load_experiment_for, Experiment, ExperimentError};
use crate::model::Model;
use crate::output::summary::VehicleSummary;
use crate::run::report::RunReport;
use crate::run::{run_experiment, RunError};
use crate::vehicle::error::VehicleError;
use crate::vehicle::{load_urdf, Vehicle, STANDARD_GRAVITY};
use std::path::{Path, PathBuf};

/// What to validate and where to write the outputs.
#[derive(Clone, Debug, PartialEq)]
pub struct ValidateOptions {
    /// The vehicle's URDF.
    pub urdf: PathBuf,
    /// Directory the recordings go to (created if missing).
    pub out: PathBuf,
    /// Experiment files to fly, each of which must fit the vehicle. Empty: every `*.toml` in
    /// `experiments_dir` that fits it (the others skipped, with the reason), plus the default
    /// set generated for the vehicle when any does not fit its geometry.
    pub experiments: Vec<PathBuf>,
    /// Where the shipped experiments are looked for when `experiments` is empty.
    pub experiments_dir: PathBuf,
    /// Also write one CSV per experiment into this directory.
    pub csv: Option<PathBuf>,
    /// Hz: rate of the experiment recordings.
    pub record_rate: f64,
}

impl ValidateOptions {
    /// The main command's defaults for `urdf`: recordings to `recordings/`, the shipped
    /// experiments from `experiments/`, no CSV, 100 Hz recordings.
    pub fn new(urdf: impl Into<PathBuf>) -> Self {
        Self {
            urdf: urdf.into(),
            out: PathBuf::from("recordings"),
            experiments: Vec::new(),
            experiments_dir: PathBuf::from("experiments"),
            csv: None,
            record_rate: 100.0,
        }
    }
}

/// Input the validation cannot use (the command line's exit 2).
#[derive(Debug, thiserror::Error)]
pub enum ValidateError {
    /// The vehicle file.
    #[error(transparent)]
    Vehicle(#[from] VehicleError),
    /// The vehicle loads but cannot be trimmed in hover (its summary needs the trim).
    #[error("{}: {reason}", path.display())]
    VehicleTrim {
        /// The vehicle file.
        path: PathBuf,
        /// Why it cannot be trimmed or flown.
        reason: String,
    },
    /// An experiment file, or the set generated for the vehicle.
    #[error(transparent)]
    Experiment(#[from] ExperimentError),
    /// The default set generated for the vehicle cannot be designed (the reason).
    #[error("the experiments generated for the vehicle: {0}")]
    Generated(String),
    /// An option out of its range.
    #[error("{option} {value}: {problem}")]
    Option {
        /// The option, as the command line spells it.
        option: &'static str,
        /// Its value as given.
        value: String,
        /// What is wrong with it.
        problem: String,
    },
    /// An output that cannot be written (a directory that cannot be created, a file that
    /// cannot be written).
    #[error("{}: {reason}", path.display())]
    Output {
        /// The directory or file.
        path: PathBuf,
        /// The operating system's reason.
        reason: String,
    },
    /// An experiment that cannot start as written (no estimator for estimate feedback, an
    /// initial pose the plant cannot be trimmed at).
    #[error("{}: {source}", path.display())]
    Run {
        /// The experiment file.
        path: PathBuf,
        /// The run's error ([`RunError::is_input_error`]).
        source: RunError,
    },
}

/// Where the validation is: `done` of `total` steps, and the one being worked on.
#[derive(Clone, Copy, Debug)]
pub struct Progress<'a> {
    /// Steps finished: the hover, the agreement, then one per experiment.
    pub done: u64,
    /// Steps in all.
    pub total: u64,
    /// The step now under way ("engine hover", "model agreement", an experiment's name, or
    /// "paper claims").
    pub stage: &'a str,
}

/// Runs the whole validation (see the module documentation).
pub fn validate(opts: &ValidateOptions) -> Result<ValidationReport, ValidateError> {
    validate_with_progress(opts, &mut |_| {})
}

/// [`validate`], telling `progress` before each stage (the command line draws a bar).
pub fn validate_with_progress(
    opts: &ValidateOptions,
    progress: &mut dyn FnMut(Progress<'_>),
) -> Result<ValidationReport, ValidateError> {
    if !(opts.record_rate.is_finite() && opts.record_rate > 0.0) {
        return Err(ValidateError::Option {
            option: "--record-rate",
            value: opts.record_rate.to_string(),
            problem: "must be a positive number of Hz".into(),
        });
    }
    let vehicle = load_urdf(&opts.urdf)?;
    let summary = VehicleSummary::new(&vehicle, STANDARD_GRAVITY).map_err(|e| {
        ValidateError::VehicleTrim {
            path: opts.urdf.clone(),
            reason: e.to_string(),
        }
    })?;
    // Every experiment is loaded and every output checked before anything flies.
    let (experiments, skipped, generated_set) = experiments_for(opts, &vehicle)?;
    prepare_output_dir(&opts.out, "recordings")?;
    if let Some(dir) = &opts.csv {
        prepare_output_dir(dir, "CSV files")?;
    }
    let total = 2 + experiments.len() as u64;
    let mut checks = vec![vehicle_line(&summary)];
    progress(Progress {
        done: 0,
        total,
        stage: "engine hover",
    });
    checks.push(hover_line(opts, &vehicle)?);
    progress(Progress {
        done: 1,
        total,
        stage: "model agreement",
    });
    let model = Model::new(&vehicle, STANDARD_GRAVITY);
    let agreement = check_agreement(&vehicle, &model, &LadderConfig::default());
    checks.push(agreement_line(&agreement));
    let mut results = Vec::new();
    let mut flown = Vec::new();
    for (k, exp) in experiments.iter().enumerate() {
        progress(Progress {
            done: 2 + k as u64,
            total,
            stage: &exp.name,
        });
        let (line, result) = fly(opts, exp)?;
        checks.push(line);
        if let Some(r) = result {
            results.push(r);
            flown.push(exp);
        }
    }
    progress(Progress {
        done: total,
        total,
        stage: "paper claims",
    });
    let claims = match crate::analysis::claims::measure(&flown) {
        Ok(rows) => rows,
        Err(e) => {
            checks.push(CheckLine::failed(
                "paper claims",
                format!("could not be measured: {e}"),
            ));
            Vec::new()
        }
    };
    let passed = checks.iter().all(|c| c.passed);
    Ok(ValidationReport {
        vehicle: summary,
        checks,
        agreement_verdict: agreement
            .as_ref()
            .map_or(Verdict::Inconclusive, |a| a.verdict),
        experiments: results,
        skipped,
        generated_set,
        claims,
        passed,
    })
}

fn vehicle_line(summary: &VehicleSummary) -> CheckLine {
    CheckLine {
        name: "vehicle".into(),
        passed: true,
        summary: format!(
            "'{}' loaded and validated: {:.3} kg, {} arm joints, hover {:.3} N per rotor",
            summary.name, summary.total_mass, summary.n_joints, summary.hover_thrust_per_rotor
        ),
    }
}

/// The engine hover: its setup failing is bad input (the vehicle cannot be trimmed or built
/// on the engine); the engine failing in flight is the check failing.
fn hover_line(opts: &ValidateOptions, vehicle: &Vehicle) -> Result<CheckLine, ValidateError> {
    let hover: HoverCheck = match hover_check(vehicle, vehicle) {
        Ok(h) => h,
        Err(e @ HoverError::Flight(_)) => {
            return Ok(CheckLine::failed("engine hover", e.to_string()))
        }
        Err(e) => {
            return Err(ValidateError::VehicleTrim {
                path: opts.urdf.clone(),
                reason: e.to_string(),
            })
        }
    };
    let path = opts.out.join("hover.rrd");
    let recording = record_hover(&path, vehicle, &hover).map_err(|e| ValidateError::Output {
        path: path.clone(),
        reason: e.to_string(),
    })?;
    Ok(CheckLine {
        name: "engine hover".into(),
        passed: hover.passed,
        summary: format!(
            "trimmed hover held for {} s: {:.2e} m, {:.2e} rad (tolerance {:.0e}); {}",
            hover.duration,
            hover.max_position_error,
            hover.max_angle_error,
            hover.tolerance,
            recording.display()
        ),
    })
}

fn agreement_line(
    agreement: &Result<AgreementCheck, crate::analysis::agreement::CheckError>,
) -> CheckLine {
    let a = match agreement {
        Ok(a) => a,
        Err(e) => {
            return CheckLine::failed("model agreement", format!("could not be completed: {e}"))
        }
    };
    let mismatched = &a.trajectories.mismatched_channels;
    CheckLine {
        name: "model agreement".into(),
        passed: a.verdict == Verdict::Agree,
        summary: format!(
            "{:?}: B to {:.1e}, ξ̈ to {:.1e}; {} profiles, worst |D(dt→0)| + E at {:.2e}× its tolerance{}{}",
            a.verdict,
            a.per_term.mass_matrix_max_relative,
            a.per_term.acceleration_max_relative,
            a.trajectories.profiles.len(),
            a.trajectories.largest_bound_ratio(),
            if mismatched.is_empty() {
                String::new()
            } else {
                format!("; mismatched: {}", mismatched.join(", "))
            },
            if a.verdict == Verdict::Inconclusive {
                format!("; {}", crate::analysis::agreement::inconclusive_summary(a))
            } else {
                String::new()
            }
        ),
    }
}

/// Flies one experiment, records it (and writes its CSV). A run that cannot start as written
/// is bad input; one that fails in flight is a failed check line with the reason.
fn fly(
    opts: &ValidateOptions,
    exp: &Experiment,
) -> Result<(CheckLine, Option<ExperimentResult>), ValidateError> {
    let name = format!("experiment {}", exp.name);
    let outcome = match run_experiment(exp, exp.feedback, true) {
        Ok(o) => o,
        Err(e) if e.is_input_error() => {
            return Err(ValidateError::Run {
                path: exp.source.clone(),
                source: e,
            })
        }
        Err(e) => {
            let why = format!("could not be flown on {}: {e}", flown_vehicle(exp));
            return Ok((CheckLine::failed(&name, why), None));
        }
    };
    let report = RunReport::new(exp, exp.feedback, &outcome);
    let rrd = opts.out.join(format!("{}.rrd", exp.name));
    let every = recording_every(exp, opts.record_rate);
    let written =
        crate::output::run_recording::record_run(exp, &outcome, &rrd, every).map_err(|e| {
            ValidateError::Output {
                path: rrd.clone(),
                reason: e.to_string(),
            }
        })?;
    let csv = match &opts.csv {
        Some(dir) => {
            let path = dir.join(format!("{}.csv", exp.name));
            crate::output::export::write_csv(exp, &outcome, &path).map_err(|e| {
                ValidateError::Output {
                    path: path.clone(),
                    reason: e.to_string(),
                }
            })?;
            Some(path.display().to_string())
        }
        None => None,
    };
    let line = CheckLine {
        name,
        passed: report.passed,
        summary: run_summary(exp, &report, &written),
    };
    let result = ExperimentResult {
        report,
        vehicle: flown_vehicle(exp),
        recording: written.display().to_string(),
        csv,
    };
    Ok((line, Some(result)))
}

/// Control (or estimator) samples per recorded sample at `rate` Hz.
fn recording_every(exp: &Experiment, rate: f64) -> usize {
    let sample = exp
        .estimator
        .as_ref()
        .map(|e| e.config.dt)
        .unwrap_or(exp.controller.control_dt);
    ((1.0 / rate) / sample).round().max(1.0) as usize
}

fn run_summary(exp: &Experiment, report: &RunReport, written: &Path) -> String {
    let failed: Vec<String> = report
        .criteria
        .iter()
        .filter(|c| !c.passed)
        .map(|c| format!("{} = {:.3e} {} > {:.3e}", c.name, c.value, c.unit, c.limit))
        .collect();
    match (&report.diverged, failed.is_empty()) {
        (Some(d), _) => format!(
            "diverged at t = {:.3} s on {} ({}{})",
            d.time,
            flown_vehicle(exp),
            d.channel
                .as_deref()
                .map(|c| format!("{c}: "))
                .unwrap_or_default(),
            d.reason
        ),
        (None, true) => format!(
            "{} criteria met ({:?} feedback) on {}; {}",
            report.criteria.len(),
            exp.feedback,
            flown_vehicle(exp),
            written.display()
        ),
        (None, false) => format!("failed on {}: {}", flown_vehicle(exp), failed.join("; ")),
    }
}

/// The experiments to fly for `vehicle`: the given files (each must fit the vehicle), or the
/// shipped ones that fit it, plus the default set generated for the vehicle when any does not.
fn experiments_for(
    opts: &ValidateOptions,
    vehicle: &Vehicle,
) -> Result<(Vec<Experiment>, Vec<SkippedExperiment>, bool), ValidateError> {
    let explicit = !opts.experiments.is_empty();
    let mut flown = Vec::new();
    let mut skipped = Vec::new();
    // A shipped experiment written for another geometry calls for the generated set; one
    // that needs a capability the vehicle lacks (full actuation) does not.
    let mut geometry_skipped = false;
    for path in experiment_files(opts) {
        match load_experiment_for(&path, Some(vehicle)) {
            Ok(e) => flown.push(e),
            Err(ExperimentError::DoesNotFit {
                path,
                reason,
                needs_capability,
                ..
            }) if !explicit => {
                geometry_skipped |= !needs_capability;
                skipped.push(SkippedExperiment {
                    source: path.display().to_string(),
                    reason,
                })
            }
            Err(e) => return Err(e.into()),
        }
    }
    let generate = geometry_skipped || (flown.is_empty() && !explicit);
    if generate {
        let set = crate::analysis::prediction::generated_set(vehicle)
            .map_err(|e| ValidateError::Generated(e.to_string()))?;
        flown.extend(set);
    }
    Ok((flown, skipped, generate))
}

fn experiment_files(opts: &ValidateOptions) -> Vec<PathBuf> {
    if !opts.experiments.is_empty() {
        return opts.experiments.clone();
    }
    let Ok(entries) = std::fs::read_dir(&opts.experiments_dir) else {
        return Vec::new();
    };
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
}

/// Creates `dir` and checks that a file can be written into it, before anything flies.
fn prepare_output_dir(dir: &Path, what: &str) -> Result<(), ValidateError> {
    let fail = |reason: String| ValidateError::Output {
        path: dir.to_path_buf(),
        reason,
    };
    std::fs::create_dir_all(dir).map_err(|e| {
        fail(format!(
            "cannot create the output directory for the {what}: {e}"
        ))
    })?;
    crate::output::probe::probe_writable(dir).map_err(|e| {
        fail(format!(
            "cannot write the {what} into the output directory: {e}"
        ))
    })?;
    Ok(())
}

/// "name (file)" of the vehicle an experiment flew; the plant's too when it differs.
fn flown_vehicle(exp: &Experiment) -> String {
    let (m, p) = (&exp.model_vehicle, &exp.plant_vehicle);
    if m.source == p.source {
        format!("'{}' ({})", m.name, m.source.display())
    } else {
        format!(
            "model '{}' ({}), plant '{}' ({})",
            m.name,
            m.source.display(),
            p.name,
            p.source.display()
        )
    }
}
