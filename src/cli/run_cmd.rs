//! `muav-validate run` and `muav-validate linearize`.

use super::{print_json, Failure};
use crate::control::lqr::LqrDesign;
use crate::criteria::CriterionResult;
use crate::experiment::{load_experiment, Experiment, Feedback};
use crate::metrics::RunMetrics;
use crate::model::Model;
use crate::run::{run_experiment, ChannelDifference, RunOutcome};
use crate::sim::trace::Divergence;
use serde::Serialize;
use std::fmt::Write;
use std::path::Path;

/// The documented JSON of `run --json`.
#[derive(Debug, Serialize)]
pub struct RunReport {
    pub experiment: String,
    pub source: String,
    pub feedback: Feedback,
    pub passed: bool,
    pub criteria: Vec<CriterionResult>,
    pub diverged: Option<Divergence>,
    pub metrics: RunMetrics,
    /// max_t |x_engine − x_model| of the two closed loops, per state channel
    pub engine_vs_model: Vec<ChannelDifference>,
    /// Estimation quality, when the experiment has an estimator
    pub estimation: Option<crate::metrics::EstimationMetrics>,
    /// m: smallest arm-to-base (rotor disks included) and ground clearance over the run
    pub min_arm_clearance: f64,
    pub min_ground_clearance: f64,
    /// Every contact of a joint with its hard stop on the engine (the plant vehicle's limits)
    pub joint_limit_contacts: Vec<crate::plant::LimitContact>,
}

impl RunReport {
    pub fn new(exp: &Experiment, feedback: Feedback, outcome: &RunOutcome) -> Self {
        Self {
            experiment: exp.name.clone(),
            source: exp.source.display().to_string(),
            feedback,
            passed: outcome.passed,
            criteria: outcome.criteria.clone(),
            diverged: outcome.diverged.clone(),
            metrics: outcome.metrics.clone(),
            engine_vs_model: outcome.engine_vs_model.clone(),
            estimation: outcome.estimation.clone(),
            min_arm_clearance: outcome.min_arm_clearance,
            min_ground_clearance: outcome.min_ground_clearance,
            joint_limit_contacts: outcome.engine.limit_contacts.clone(),
        }
    }

    pub fn to_text(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "experiment {} ({}), feedback: {:?}",
            self.experiment, self.source, self.feedback
        );
        let _ = writeln!(
            s,
            "  {:<7} {:<5} {:>12} {:>14} {:>12} {:>11}",
            "channel", "unit", "final error", "max err (win)", "settling (s)", "overshoot"
        );
        for c in &self.metrics.channels {
            let angular = c.unit == "rad";
            let (scale, unit) = if angular {
                (1f64.to_degrees(), "deg")
            } else {
                (1.0, c.unit.as_str())
            };
            let settle = c
                .settling_time
                .map(|t| format!("{t:.2}"))
                .unwrap_or_else(|| "never".into());
            let over = c
                .overshoot_percent
                .map(|o| format!("{o:.1} %"))
                .unwrap_or_else(|| "-".into());
            let _ = writeln!(
                s,
                "  {:<7} {:<5} {:>12.3e} {:>14.3e} {:>12} {:>11}",
                c.channel,
                unit,
                c.final_error * scale,
                c.max_error_in_window * scale,
                settle,
                over
            );
        }
        let m = &self.metrics;
        if self.min_arm_clearance.is_finite() {
            let _ = writeln!(
                s,
                "  clearance: arm to base and rotor disks ≥ {:.4} m, vehicle above ground ≥ {:.4} m",
                self.min_arm_clearance, self.min_ground_clearance
            );
        }
        let _ = writeln!(
            s,
            "  rotor thrust range [{:.3}, {:.3}] N, saturated for {:.2} s",
            m.min_rotor_thrust, m.peak_rotor_thrust, m.saturation_time
        );
        for c in &self.joint_limit_contacts {
            let _ = writeln!(
                s,
                "  JOINT AT ITS STOP: {} at its {} limit {:.2}° from {:.3} s to {:.3} s ({:.3} s at it), {:.3}° past it at most, hit at {:.3} rad/s",
                c.name,
                c.side,
                c.limit.to_degrees(),
                c.start,
                c.end,
                c.duration,
                c.overshoot.to_degrees(),
                c.impact_speed
            );
        }
        if !self.engine_vs_model.is_empty() {
            let worst = |names: &[&str]| {
                self.engine_vs_model
                    .iter()
                    .filter(|d| names.contains(&d.channel.as_str()))
                    .map(|d| d.max_difference)
                    .fold(0.0f64, f64::max)
            };
            let joints: Vec<String> = self
                .engine_vs_model
                .iter()
                .map(|d| d.channel.clone())
                .filter(|c| c.starts_with('q'))
                .collect();
            let joints: Vec<&str> = joints.iter().map(String::as_str).collect();
            let _ = writeln!(
                s,
                "  closed-loop engine vs model: max |Δp| {:.3e} m, |ΔΦ| {:.3e} deg, |Δq| {:.3e} deg",
                worst(&["X", "Y", "Z"]),
                worst(&["phi", "theta", "psi"]).to_degrees(),
                worst(&joints).to_degrees()
            );
        }
        if let Some(e) = &self.estimation {
            let rms = |names: &[&str]| {
                e.rmse
                    .iter()
                    .filter(|(c, _)| names.contains(&c.as_str()))
                    .map(|(_, v)| *v)
                    .fold(0.0f64, f64::max)
            };
            let _ = writeln!(
                s,
                "  estimator {}: RMSE from {} s: position {:.3e} m, attitude {:.3} deg, joints {:.3} deg; mean NEES {:.2} (dof {}), mean NIS {:.3} (95 % band [{:.3}, {:.3}]{}); {:.0} µs per step",
                e.estimator,
                e.from_time,
                rms(&["X", "Y", "Z"]),
                rms(&["phi", "theta", "psi"]).to_degrees(),
                rms(&["q1", "q2", "q3", "q4", "q5", "q6"]).to_degrees(),
                e.mean_nees,
                e.nees_dof,
                e.mean_nis,
                e.nis_band_95.0,
                e.nis_band_95.1,
                if e.nis_in_band { ", inside" } else { ", OUTSIDE" },
                e.step_micros
            );
            if !e.extra_states.is_empty() {
                let states: Vec<String> = e
                    .extra_states
                    .iter()
                    .map(|x| {
                        format!(
                            "{} {:+.3e} ± {:.2e} {}",
                            x.name, x.window_mean, x.window_std, x.unit
                        )
                    })
                    .collect();
                let _ = writeln!(
                    s,
                    "  extra states, mean ± std from {} s: {}",
                    e.from_time,
                    states.join(", ")
                );
            }
            if let Some(f) = &e.failure {
                let _ = writeln!(s, "  ESTIMATOR FAILED: {f}");
            }
        }
        if let Some(d) = &self.diverged {
            let _ = writeln!(
                s,
                "  DIVERGED at t = {:.3} s: {} = {:.4} ({})",
                d.time,
                d.channel.as_deref().unwrap_or("-"),
                d.value.unwrap_or(f64::NAN),
                d.reason
            );
        }
        for c in &self.criteria {
            let _ = writeln!(
                s,
                "  [{}] {} = {:.4e} {} (limit {:.4e})",
                if c.passed { "PASS" } else { "FAIL" },
                c.name,
                c.value,
                c.unit,
                c.limit
            );
        }
        let _ = writeln!(s, "{}", if self.passed { "passed" } else { "FAILED" });
        s
    }
}

pub(super) fn run(path: &Path, feedback: Option<Feedback>, json: bool) -> Result<(), Failure> {
    let exp = load_experiment(path).map_err(|e| Failure::BadInput(e.to_string()))?;
    let feedback = feedback.unwrap_or(exp.feedback);
    let outcome = run_experiment(&exp, feedback, true)
        .map_err(|e| Failure::BadInput(format!("{}: {e}", path.display())))?;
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
    pub noise_floor: Option<crate::prediction::NoiseFloorReport>,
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
    report.noise_floor = Some(crate::prediction::noise_floor(exp).map_err(bad)?);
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
    let rows = crate::compare::compare_estimators(&exp, seeds, |name, seed| {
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
        print!("{}", crate::compare::table(&rows));
        Ok(())
    }
}
