//! The main job, `muav-validate --urdf PATH`: the whole validation in one command.
//! Vehicle checks, the engine hover, the model-agreement check, every experiment (recorded,
//! optionally exported to CSV), and the paper's claims beside the measured values.

use super::{load, print_json, Failure};
use crate::agreement::{check_agreement, LadderConfig, Verdict};
use crate::experiment::{load_experiment_for, Experiment, ExperimentError};
use crate::hover::{hover_check, record_hover, HoverError};
use crate::model::Model;
use crate::run::run_experiment;
use crate::summary::VehicleSummary;
use crate::vehicle::{Vehicle, STANDARD_GRAVITY};
use serde::Serialize;
use std::path::{Path, PathBuf};

pub(super) struct Options {
    pub urdf: PathBuf,
    pub out: PathBuf,
    pub json: bool,
    pub experiments: Vec<PathBuf>,
    pub csv: Option<PathBuf>,
    pub record_rate: f64,
}

/// One line of the report.
#[derive(Debug, Serialize)]
pub struct CheckLine {
    pub name: String,
    pub passed: bool,
    pub summary: String,
}

#[derive(Debug, Serialize)]
pub struct ExperimentResult {
    #[serde(flatten)]
    pub report: super::run_cmd::RunReport,
    /// The vehicle the experiment flew: its name and file (the plant's, when it differs from
    /// the model's).
    pub vehicle: String,
    pub recording: String,
    pub csv: Option<String>,
}

/// The documented JSON of the main command.
#[derive(Debug, Serialize)]
pub struct ValidationReport {
    pub vehicle: VehicleSummary,
    pub checks: Vec<CheckLine>,
    pub agreement_verdict: Verdict,
    pub experiments: Vec<ExperimentResult>,
    /// Shipped experiments that do not fit the vehicle (another joint count, or a plant that
    /// is a variant of another vehicle): not flown.
    pub skipped: Vec<SkippedExperiment>,
    /// Whether the default set generated for the vehicle was flown (because some shipped
    /// experiment did not fit it).
    pub generated_set: bool,
    pub claims: Vec<crate::claims::ClaimRow>,
    pub passed: bool,
}

/// An experiment the main command did not fly, and why.
#[derive(Debug, Serialize)]
pub struct SkippedExperiment {
    pub source: String,
    pub reason: String,
}

/// The experiments to fly for `vehicle`: the given files (each must fit the vehicle), or the
/// shipped ones that fit it, plus the default set generated for the vehicle when any does not.
fn experiments_for(
    opts: &Options,
    vehicle: &Vehicle,
) -> Result<(Vec<Experiment>, Vec<SkippedExperiment>, bool), Failure> {
    let explicit = !opts.experiments.is_empty();
    let mut flown = Vec::new();
    let mut skipped = Vec::new();
    for path in experiment_files(opts)? {
        match load_experiment_for(&path, Some(vehicle)) {
            Ok(e) => flown.push(e),
            Err(ExperimentError::DoesNotFit { path, reason, .. }) if !explicit => {
                skipped.push(SkippedExperiment {
                    source: path.display().to_string(),
                    reason,
                })
            }
            Err(e) => return Err(Failure::BadInput(e.to_string())),
        }
    }
    let generate = !skipped.is_empty() || (flown.is_empty() && !explicit);
    if generate {
        let set = crate::prediction::generated_set(vehicle).map_err(|e| {
            Failure::BadInput(format!("the experiments generated for the vehicle: {e}"))
        })?;
        flown.extend(set);
    }
    Ok((flown, skipped, generate))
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

fn experiment_files(opts: &Options) -> Result<Vec<PathBuf>, Failure> {
    if !opts.experiments.is_empty() {
        return Ok(opts.experiments.clone());
    }
    let dir = Path::new("experiments");
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(Vec::new());
    };
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    Ok(files)
}

fn progress(total: u64) -> Option<indicatif::ProgressBar> {
    std::io::IsTerminal::is_terminal(&std::io::stderr()).then(|| {
        let bar = indicatif::ProgressBar::new(total);
        bar.set_style(
            indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar
    })
}

pub(super) fn validate(opts: &Options) -> Result<(), Failure> {
    if !(opts.record_rate.is_finite() && opts.record_rate > 0.0) {
        return Err(Failure::BadInput(format!(
            "--record-rate {}: must be a positive number of Hz",
            opts.record_rate
        )));
    }
    let (vehicle, summary) = load(&opts.urdf)?;
    // Load every experiment before running anything: bad input fails fast, with exit 2.
    let (experiments, skipped, generated_set) = experiments_for(opts, &vehicle)?;
    std::fs::create_dir_all(&opts.out).map_err(|e| {
        Failure::BadInput(format!(
            "{}: cannot create the output directory: {e}",
            opts.out.display()
        ))
    })?;
    super::check_writable_file(&opts.out.join("probe.rrd"))?;
    if let Some(dir) = &opts.csv {
        std::fs::create_dir_all(dir).map_err(|e| {
            Failure::BadInput(format!(
                "{}: cannot create the CSV directory: {e}",
                dir.display()
            ))
        })?;
        super::check_writable_file(&dir.join("probe.csv"))?;
    }
    let bar = progress(2 + experiments.len() as u64);
    let mut checks = vec![CheckLine {
        name: "vehicle".into(),
        passed: true,
        summary: format!(
            "'{}' loaded and validated: {:.3} kg, {} arm joints, hover {:.3} N per rotor",
            summary.name, summary.total_mass, summary.n_joints, summary.hover_thrust_per_rotor
        ),
    }];
    if let Some(b) = &bar {
        b.set_message("engine hover");
    }
    let hover = hover_check(&vehicle, &vehicle).map_err(|e| match e {
        HoverError::Flight(_) => Failure::Validation(e.to_string()),
        _ => Failure::BadInput(e.to_string()),
    })?;
    let recording = record_hover(&opts.out.join("hover.rrd"), &vehicle, &hover)
        .map_err(|e| Failure::BadInput(e.to_string()))?;
    checks.push(CheckLine {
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
    });
    if let Some(b) = &bar {
        b.inc(1);
        b.set_message("model agreement");
    }
    let model = Model::new(&vehicle, STANDARD_GRAVITY);
    let agreement = check_agreement(&vehicle, &model, &LadderConfig::default())
        .map_err(|e| Failure::BadInput(format!("{}: {e}", opts.urdf.display())))?;
    let worst_bound = agreement.trajectories.largest_bound_ratio();
    checks.push(CheckLine {
        name: "model agreement".into(),
        passed: agreement.verdict == Verdict::Agree,
        summary: format!(
            "{:?}: B to {:.1e}, ξ̈ to {:.1e}; {} profiles, worst |D(dt→0)| + E at {:.2e}× its tolerance{}{}",
            agreement.verdict,
            agreement.per_term.mass_matrix_max_relative,
            agreement.per_term.acceleration_max_relative,
            agreement.trajectories.profiles.len(),
            worst_bound,
            if agreement.trajectories.mismatched_channels.is_empty() {
                String::new()
            } else {
                format!(
                    "; mismatched: {}",
                    agreement.trajectories.mismatched_channels.join(", ")
                )
            },
            if agreement.verdict == Verdict::Inconclusive {
                format!("; {}", super::agree::inconclusive_summary(&agreement))
            } else {
                String::new()
            }
        ),
    });
    if let Some(b) = &bar {
        b.inc(1);
    }
    let every = |exp: &Experiment| {
        let sample = exp
            .estimator
            .as_ref()
            .map(|e| e.config.dt)
            .unwrap_or(exp.controller.control_dt);
        ((1.0 / opts.record_rate) / sample).round().max(1.0) as usize
    };
    let mut results = Vec::new();
    let mut outcomes = Vec::new();
    for exp in &experiments {
        if let Some(b) = &bar {
            b.set_message(exp.name.clone());
        }
        let outcome = run_experiment(exp, exp.feedback, true)
            .map_err(|e| Failure::BadInput(format!("{}: {e}", exp.source.display())))?;
        let report = super::run_cmd::RunReport::new(exp, exp.feedback, &outcome);
        let rrd = opts.out.join(format!("{}.rrd", exp.name));
        let written = crate::run_recording::record_run(exp, &outcome, &rrd, every(exp))
            .map_err(|e| Failure::BadInput(e.to_string()))?;
        let csv = match &opts.csv {
            Some(dir) => {
                let path = dir.join(format!("{}.csv", exp.name));
                crate::export::write_csv(exp, &outcome, &path)
                    .map_err(|e| Failure::BadInput(format!("{}: {e}", path.display())))?;
                Some(path.display().to_string())
            }
            None => None,
        };
        let failed: Vec<String> = report
            .criteria
            .iter()
            .filter(|c| !c.passed)
            .map(|c| format!("{} = {:.3e} {} > {:.3e}", c.name, c.value, c.unit, c.limit))
            .collect();
        checks.push(CheckLine {
            name: format!("experiment {}", exp.name),
            passed: report.passed,
            summary: match (&report.diverged, failed.is_empty()) {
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
                (None, false) => {
                    format!("failed on {}: {}", flown_vehicle(exp), failed.join("; "))
                }
            },
        });
        results.push(ExperimentResult {
            report,
            vehicle: flown_vehicle(exp),
            recording: written.display().to_string(),
            csv,
        });
        outcomes.push((exp, outcome));
        if let Some(b) = &bar {
            b.inc(1);
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let loaded: Vec<&Experiment> = outcomes.iter().map(|(e, _)| *e).collect();
    let claims = crate::claims::measure(&loaded)
        .map_err(|e| Failure::BadInput(format!("paper claims: {e}")))?;
    let passed = checks.iter().all(|c| c.passed);
    let report = ValidationReport {
        vehicle: summary,
        checks,
        agreement_verdict: agreement.verdict,
        experiments: results,
        skipped,
        generated_set,
        claims,
        passed,
    };
    if opts.json {
        print_json(&report)?;
    } else {
        print!("{}", report.vehicle.to_text());
        println!();
        for c in &report.checks {
            println!(
                "[{}] {:<31} {}",
                if c.passed { "PASS" } else { "FAIL" },
                c.name,
                c.summary
            );
        }
        for s in &report.skipped {
            println!("[SKIP] {:<31} {}", s.source, s.reason);
        }
        if report.generated_set {
            println!(
                "       {:<31} flown instead: the default set generated for this vehicle (generated_*)",
                ""
            );
        }
        if !report.claims.is_empty() {
            print!("{}", claims_table(&report.claims));
        }
        println!(
            "\n{}",
            if report.passed {
                "all checks passed"
            } else {
                "SOME CHECKS FAILED"
            }
        );
    }
    if report.passed {
        Ok(())
    } else {
        let failed: Vec<&str> = report
            .checks
            .iter()
            .filter(|c| !c.passed)
            .map(|c| c.name.as_str())
            .collect();
        Err(Failure::Validation(format!(
            "failed: {}",
            failed.join(", ")
        )))
    }
}

/// The claims as a text table: one column per configuration, each row's cell under its own
/// configuration's column with "yes"/"NO" after the measured value ("-" where a claim has no
/// cell for it, as the integral-action claim, measured with true-state feedback only).
fn claims_table(rows: &[crate::claims::ClaimRow]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(s, "\nthe paper's claims beside the measured values (paper case, LQR-I on the engine plant, {} seeds;", crate::claims::SEEDS);
    let _ = writeln!(
        s,
        "findings, not checks: they do not change the exit code):"
    );
    let mut columns: Vec<&str> = Vec::new();
    for c in rows.iter().flat_map(|r| &r.cells) {
        if !columns.contains(&c.configuration.as_str()) {
            columns.push(&c.configuration);
        }
    }
    let mut line = format!("  {:<36} {:<30}", "claim", "paper");
    for c in &columns {
        let _ = write!(line, " {c:<36}");
    }
    let _ = writeln!(s, "{}", line.trim_end());
    for r in rows {
        let mut line = format!("  {:<36} {:<30}", r.claim, r.paper);
        for c in &columns {
            let text = r
                .cells
                .iter()
                .find(|cell| cell.configuration == *c)
                .map_or_else(
                    || "-".to_string(),
                    |cell| {
                        format!(
                            "{} {}",
                            cell.measured,
                            if cell.holds { "yes" } else { "NO" }
                        )
                    },
                );
            let _ = write!(line, " {text:<36}");
        }
        let _ = writeln!(s, "{}", line.trim_end());
    }
    s
}

#[cfg(test)]
mod tests {
    use super::claims_table;
    use crate::claims::{Cell, ClaimRow};

    fn cell(configuration: &str, measured: &str, holds: bool) -> Cell {
        Cell {
            configuration: configuration.into(),
            measured: measured.into(),
            holds,
        }
    }

    /// A row with cells for some configurations only puts each cell under its own column
    /// (the integral-action claim is measured with true-state feedback alone).
    #[test]
    fn a_claims_cell_sits_under_its_own_configuration() {
        let rows = [
            ClaimRow {
                claim: "attitude control".into(),
                paper: "better than 2°".into(),
                cells: vec![
                    cell("paper's UKF", "max ≤ 2.8°", false),
                    cell("truth", "max ≤ 0.8°", true),
                ],
            },
            ClaimRow {
                claim: "integral action".into(),
                paper: "removes the error".into(),
                cells: vec![cell("truth", "final 3.5e-6 m", true)],
            },
        ];
        let text = claims_table(&rows);
        let lines: Vec<&str> = text.lines().skip(3).collect();
        // In characters: "°" and "≤" are two and three bytes.
        let column = |line: &str, what: &str| line[..line.find(what).expect(what)].chars().count();
        let truth = column(lines[0], "truth");
        assert_eq!(column(lines[1], "max ≤ 0.8° yes"), truth, "{text}");
        assert_eq!(column(lines[2], "final 3.5e-6 m yes"), truth, "{text}");
        assert_eq!(
            column(lines[2], "-"),
            column(lines[0], "paper's UKF"),
            "{text}"
        );
        assert!(lines.iter().all(|l| !l.ends_with(' ')));
    }
}
