//! The report of one run: what `run --json` prints and each experiment of the main job
//! carries, and its text form.

use super::criteria::CriterionResult;
use super::metrics::RunMetrics;
use super::{ChannelDifference, RunOutcome};
use crate::experiment::{Experiment, Feedback};
use crate::sim::trace::Divergence;
use serde::Serialize;
use std::fmt::Write;

/// The documented JSON of `run --json`.
#[derive(Debug, Serialize)]
pub struct RunReport {
    /// Name of the experiment.
    pub experiment: String,
    /// The experiment file's path, as displayed.
    pub source: String,
    /// What the controller was fed: the true state or the estimate.
    pub feedback: Feedback,
    /// Whether the run passed: not diverged, no estimator failure, every criterion met.
    pub passed: bool,
    /// Every criterion the experiment sets, judged.
    pub criteria: Vec<CriterionResult>,
    /// Where and why the engine run left its bounds, if it did.
    pub diverged: Option<Divergence>,
    /// Tracking, thrust and saturation metrics of the engine run.
    pub metrics: RunMetrics,
    /// max_t |x_engine − x_model| of the two closed loops, per state channel
    pub engine_vs_model: Vec<ChannelDifference>,
    /// Estimation quality, when the experiment has an estimator
    pub estimation: Option<super::metrics::EstimationMetrics>,
    /// m: smallest arm-to-base (rotor disks included) and ground clearance over the run
    pub min_arm_clearance: f64,
    /// m: smallest ground clearance over the run.
    pub min_ground_clearance: f64,
    /// Every contact of a joint with its hard stop on the engine (the plant vehicle's limits)
    pub joint_limit_contacts: Vec<crate::plant::LimitContact>,
}

impl RunReport {
    /// The report of `outcome`, a run of `exp` with `feedback`.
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

    /// The report as `run` prints it.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        self.write_channels(&mut s);
        self.write_plant(&mut s);
        self.write_engine_vs_model(&mut s);
        self.write_estimation(&mut s);
        self.write_verdicts(&mut s);
        let _ = writeln!(s, "{}", if self.passed { "passed" } else { "FAILED" });
        s
    }

    /// The header and the per-channel error table (angles in degrees).
    fn write_channels(&self, s: &mut String) {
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
    }

    /// Clearances, the rotors' thrust range and saturation, and every joint stop reached.
    fn write_plant(&self, s: &mut String) {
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
    }

    /// The largest closed-loop differences between the engine and the model's shadow.
    fn write_engine_vs_model(&self, s: &mut String) {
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
    }

    /// The estimator's RMSE, consistency and extra states, and its failure if any.
    fn write_estimation(&self, s: &mut String) {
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
    }

    /// The divergence, if any, and every criterion's verdict.
    fn write_verdicts(&self, s: &mut String) {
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
    }
}
