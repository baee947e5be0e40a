//! `muav-validate run` and `muav-validate linearize`.

use super::{print_json, Failure};
use crate::control::lqr::LqrDesign;
use crate::experiment::{load_experiment, Experiment, Feedback};
use crate::model::Model;
use crate::run::report::RunReport;
use crate::run::run_experiment;
use serde::Serialize;
use std::fmt::Write;
use std::path::Path;

pub(super) fn run(path: &Path, feedback: Option<Feedback>, json: bool) -> Result<(), Failure> {
    let exp = load_experiment(path).map_err(|e| Failure::BadInput(e.to_string()))?;
    let feedback = feedback.unwrap_or(exp.feedback);
    let outcome = run_experiment(&exp, feedback, true).map_err(|e| {
        let msg = format!("{}: {e}", path.display());
        if e.is_input_error() {
            Failure::BadInput(msg)
        } else {
            Failure::Validation(msg)
        }
    })?;
    let report = RunReport::new(&exp, feedback, &outcome);
    if json {
        print_json(&report)?;
    } else {
        print!("{}", report.to_text());
    }
    if report.passed {
        Ok(())
    } else {
        let failed: Vec<String> = report
            .criteria
            .iter()
            .filter(|c| !c.passed)
            .map(|c| c.name.clone())
            .collect();
        Err(Failure::Validation(match &report.diverged {
            Some(d) => format!(
                "{}: the run diverged at t = {:.3} s ({} {})",
                exp.name,
                d.time,
                d.channel.as_deref().unwrap_or("-"),
                d.reason
            ),
            None => format!("{}: criteria not met: {}", exp.name, failed.join(", ")),
        }))
    }
}

/// The documented JSON of `linearize --json`.
#[derive(Debug, Serialize)]
pub struct LinearizeReport {
    pub experiment: String,
    pub x_star: Vec<f64>,
    pub f_star: Vec<f64>,
    pub trim_residual: f64,
    pub continuous: ContinuousPart,
    pub discrete: DiscretePart,
    /// Rows of the gain on [x − x*; ∫(y − y*)], integral states in the order X, Y, Z, ψ,
    /// q1 … qn, for u = F* − K [x − x*; ∫(y − y*)].
    #[serde(rename = "K")]
    pub k: Vec<Vec<f64>>,
    pub controller_kind: crate::control::lqr::ControllerKind,
    pub design: crate::control::lqr::DesignDomain,
    pub riccati_relative_residual: f64,
    /// (re, im) of the continuous closed loop (continuous designs)
    pub closed_loop_eigenvalues_continuous: Vec<(f64, f64)>,
    /// (re, im) of the sampled closed loop at the control step
    pub closed_loop_eigenvalues_discrete: Vec<(f64, f64)>,
    pub controllability: Controllability,
    /// The filter's disturbance components kept and left out by the observability test
    /// (with an estimator that has disturbance states).
    pub disturbance_observability: Option<crate::estimate::observability::DisturbanceObservability>,
    /// The LQG prediction of the steady-state RMS control and estimation errors (with an
    /// estimator).
    pub noise_floor: Option<crate::analysis::prediction::NoiseFloorReport>,
}

#[derive(Debug, Serialize)]
pub struct ContinuousPart {
    #[serde(rename = "A")]
    pub a: Vec<Vec<f64>>,
    #[serde(rename = "B")]
    pub b: Vec<Vec<f64>>,
}

#[derive(Debug, Serialize)]
pub struct DiscretePart {
    #[serde(rename = "A")]
    pub a: Vec<Vec<f64>>,
    #[serde(rename = "B")]
    pub b: Vec<Vec<f64>>,
    pub dt: f64,
}

#[derive(Debug, Serialize)]
pub struct Controllability {
    pub plain_rank: usize,
    pub plain_states: usize,
    pub augmented_rank: usize,
    pub augmented_states: usize,
}

fn rows(m: &nalgebra::DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| m.row(i).iter().copied().collect())
        .collect()
}

pub fn linearize_report(exp: &Experiment, d: &LqrDesign, trim_residual: f64) -> LinearizeReport {
    LinearizeReport {
        experiment: exp.name.clone(),
        x_star: d.continuous.x_star.clone(),
        f_star: d.continuous.f_star.clone(),
        trim_residual,
        continuous: ContinuousPart {
            a: rows(&d.continuous.a),
            b: rows(&d.continuous.b),
        },
        discrete: DiscretePart {
            a: rows(&d.discrete.a),
            b: rows(&d.discrete.b),
            dt: d.discrete.dt,
        },
        k: rows(&d.k),
        controller_kind: d.kind,
        design: d.domain,
        riccati_relative_residual: d.riccati_residual,
        closed_loop_eigenvalues_continuous: d.closed_loop_continuous.clone(),
        closed_loop_eigenvalues_discrete: d.closed_loop_discrete.clone(),
        controllability: Controllability {
            plain_rank: d.controllability_plain.rank,
            plain_states: d.controllability_plain.states,
            augmented_rank: d.controllability_augmented.rank,
            augmented_states: d.controllability_augmented.states,
        },
        disturbance_observability: None,
        noise_floor: None,
    }
}

/// The estimator's part of `linearize`: observability of the disturbance and the noise
/// floor.
fn estimation_analysis(
    exp: &Experiment,
    model: &Model,
    report: &mut LinearizeReport,
) -> Result<(), Failure> {
    if exp.estimator.is_none() {
        return Ok(());
    }
    let bad = |e: crate::run::RunError| Failure::BadInput(format!("{}: {e}", exp.source.display()));
    let mut sensors = crate::run::file_sensors(exp, model).map_err(bad)?;
    let (_, observability) =
        crate::run::file_augmentation(exp, model, &mut sensors).map_err(bad)?;
    report.disturbance_observability = observability;
    report.noise_floor = Some(crate::analysis::prediction::noise_floor(exp).map_err(bad)?);
    Ok(())
}

pub(super) fn linearize(path: &Path, json: bool) -> Result<(), Failure> {
    let exp = load_experiment(path).map_err(|e| Failure::BadInput(e.to_string()))?;
    let model = Model::new(&exp.model_vehicle, exp.plant.gravity);
    let controller = exp
        .controller(&model)
        .map_err(|e| Failure::BadInput(format!("{}: {e}", path.display())))?;
    let mut report = linearize_report(
        &exp,
        &controller.designs()[0],
        controller.trims()[0].residual,
    );
    estimation_analysis(&exp, &model, &mut report)?;
    if json {
        print_json(&report)
    } else {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "experiment {}: linearization at the first reference",
            exp.name
        );
        let _ = writeln!(s, "  x* = {:?}", report.x_star);
        let _ = writeln!(
            s,
            "  F* = {:?}  (trim residual {:.2e})",
            report.f_star, report.trim_residual
        );
        let c = &report.controllability;
        let _ = writeln!(
            s,
            "  controllability rank: plain {}/{}, integral-augmented {}/{}",
            c.plain_rank, c.plain_states, c.augmented_rank, c.augmented_states
        );
        let _ = writeln!(
            s,
            "  {:?} design ({:?}), Riccati relative residual {:.2e}",
            report.design, report.controller_kind, report.riccati_relative_residual
        );
        let rho = report
            .closed_loop_eigenvalues_discrete
            .iter()
            .map(|(a, b)| a.hypot(*b))
            .fold(0.0, f64::max);
        let _ = writeln!(
            s,
            "  sampled closed loop at dt = {} s: spectral radius {:.6}",
            report.discrete.dt, rho
        );
        let _ = writeln!(
            s,
            "  K is {} × {} (use --json for the matrices)",
            report.k.len(),
            report.k.first().map_or(0, Vec::len)
        );
        if let Some(o) = &report.disturbance_observability {
            let _ = writeln!(
                s,
                "  disturbance states: {} (observable with these sensors); left out: {}",
                if o.observable_names.is_empty() {
                    "none".to_string()
                } else {
                    o.observable_names.join(", ")
                },
                if o.left_out_names.is_empty() {
                    "none".to_string()
                } else {
                    o.left_out_names.join(", ")
                }
            );
        }
        if let Some(f) = &report.noise_floor {
            let _ = writeln!(
                s,
                "  LQG noise floor (steady state of the linearized loop at {} s, sensors {}; filter states beyond x: {}):",
                f.estimator_period,
                f.sensors.join(", "),
                if f.filter_states.is_empty() { "none".to_string() } else { f.filter_states.join(", ") }
            );
            if let Some(tau) = f.unestimated_bias_time {
                let _ = writeln!(
                    s,
                    "    (sensor biases the filter does not estimate: their mean spread over the criteria window, correlation time {tau} s)"
                );
            }
            let _ = writeln!(
                s,
                "    {:<7} {:>14} {:>17}",
                "channel", "control RMS", "estimation RMS"
            );
            for c in &f.channels {
                let (scale, unit) = match c.unit.as_str() {
                    "rad" => (1f64.to_degrees(), "deg"),
                    "rad/s" => (1f64.to_degrees(), "deg/s"),
                    u => (1.0, u),
                };
                let _ = writeln!(
                    s,
                    "    {:<7} {:>9.3e} {:<5} {:>10.3e} {:<5}",
                    c.channel,
                    c.control_rms * scale,
                    unit,
                    c.estimation_rms * scale,
                    unit
                );
            }
        }
        print!("{s}");
        Ok(())
    }
}

pub(super) fn compare(path: &Path, seeds: u64, json: bool) -> Result<(), Failure> {
    let exp = load_experiment(path).map_err(|e| Failure::BadInput(e.to_string()))?;
    if exp.estimator.is_none() {
        return Err(Failure::BadInput(format!(
            "{}: compare-estimators needs an [estimator] section",
            path.display()
        )));
    }
    let tty = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let rows = crate::run::compare::compare_estimators(&exp, seeds, |name, seed| {
        if tty {
            eprint!("\r{name:<13} seed {seed}/{seeds}   ");
        }
    })
    .map_err(|e| Failure::BadInput(format!("{}: {e}", path.display())))?;
    if tty {
        eprintln!();
    }
    if json {
        print_json(&rows)
    } else {
        println!("experiment {}: {} seeds per estimator, estimate feedback; RMSE from the estimator window, control errors from the criteria window", exp.name, seeds);
        print!("{}", crate::run::compare::table(&rows));
        Ok(())
    }
}
