//! The main job's report: the documented JSON of `muav-validate --urdf PATH --json`.

use crate::analysis::agreement::Verdict;
use crate::analysis::claims::ClaimRow;
use crate::output::summary::VehicleSummary;
use crate::run::report::RunReport;
use serde::Serialize;

/// One line of the report: a check, whether it passed, and what was measured or went wrong.
#[derive(Debug, Serialize)]
pub struct CheckLine {
    /// "vehicle", "engine hover", "model agreement", "experiment NAME" or "paper claims".
    pub name: String,
    /// Whether the check passed.
    pub passed: bool,
    /// What was measured, or why it failed.
    pub summary: String,
}

impl CheckLine {
    /// A check that failed for `why`.
    pub(crate) fn failed(name: &str, why: String) -> Self {
        Self {
            name: name.to_string(),
            passed: false,
            summary: why,
        }
    }
}

/// One experiment flown: its run report and where its outputs went.
#[derive(Debug, Serialize)]
pub struct ExperimentResult {
    /// The run's report, as `run --json` prints it.
    #[serde(flatten)]
    pub report: RunReport,
    /// The vehicle the experiment flew: its name and file (the plant's, when it differs from
    /// the model's).
    pub vehicle: String,
    /// The recording written.
    pub recording: String,
    /// The CSV file written, when asked for.
    pub csv: Option<String>,
}

/// An experiment the main job did not fly, and why.
#[derive(Debug, Serialize)]
pub struct SkippedExperiment {
    /// The experiment file.
    pub source: String,
    /// Why it does not fit the vehicle.
    pub reason: String,
}

/// Everything the main job found.
#[derive(Debug, Serialize)]
pub struct ValidationReport {
    /// The vehicle's summary, as `inspect` prints it.
    pub vehicle: VehicleSummary,
    /// The vehicle, the engine hover, the model agreement and every experiment, in that order
    /// (and the paper's claims, when they could not be measured).
    pub checks: Vec<CheckLine>,
    /// The agreement's verdict (inconclusive when the check could not be completed).
    pub agreement_verdict: Verdict,
    /// The experiments flown to the end (one that could not be flown has only its check line).
    pub experiments: Vec<ExperimentResult>,
    /// Shipped experiments that do not fit the vehicle (another joint count, a pose outside
    /// its limits or its geometry): not flown.
    pub skipped: Vec<SkippedExperiment>,
    /// Whether the default set generated for the vehicle was flown (because some shipped
    /// experiment did not fit it).
    pub generated_set: bool,
    /// The paper's claims beside the measured values: findings, not checks.
    pub claims: Vec<ClaimRow>,
    /// Every check passed.
    pub passed: bool,
}
