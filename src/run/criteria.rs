//! Pass criteria: an experiment's `[criteria]` judged against what a run measured.

use crate::experiment::Criteria;
use crate::run::metrics::{EstimationMetrics, RunMetrics};
use crate::vehicle::state::{Group, StateLayout};
use serde::Serialize;

/// One pass criterion, in the unit it is written in (degrees for angles).
#[derive(Clone, Debug, Serialize)]
pub struct CriterionResult {
    /// The criterion's key, e.g. `max_attitude_error_deg`.
    pub name: String,
    /// The bound, in `unit`.
    pub limit: f64,
    /// What the run measured, in `unit`.
    pub value: f64,
    /// m, deg or s.
    pub unit: String,
    /// Whether the value is within the bound (at most a maximum, at least a minimum).
    pub passed: bool,
}

/// The smallest clearances over a run (m; infinite without collision shapes) and the time
/// its joints spent at their hard stops (s).
#[derive(Clone, Copy, Debug)]
pub struct Clearances {
    /// m: smallest arm-to-base clearance.
    pub arm: f64,
    /// m: smallest ground clearance.
    pub ground: f64,
    /// s: total time the joints spent at their hard stops.
    pub joint_limit_time: f64,
}

/// Judges every criterion the experiment sets, in a fixed order: the control errors in the
/// window, saturation, the estimation RMSE (with an estimator), the clearances, and last the
/// time at the joints' stops (always judged).
pub fn judge(
    c: &Criteria,
    layout: &StateLayout,
    metrics: &RunMetrics,
    estimation: Option<&EstimationMetrics>,
    clearances: Clearances,
) -> Vec<CriterionResult> {
    let mut out = Vec::new();
    let deg = 1f64.to_degrees();
    let mut at_most = |name: &str, limit: Option<f64>, value: f64, unit: &str, scale: f64| {
        if let Some(limit) = limit {
            out.push(CriterionResult {
                name: name.into(),
                limit: limit * scale,
                value: value * scale,
                unit: unit.into(),
                passed: value <= limit,
            });
        }
    };
    at_most(
        "max_position_error",
        c.max_position_error,
        metrics.max_position_error_in_window,
        "m",
        1.0,
    );
    at_most(
        "max_attitude_error_deg",
        c.max_attitude_error,
        metrics.max_attitude_error_in_window,
        "deg",
        deg,
    );
    at_most(
        "max_joint_error_deg",
        c.max_joint_error,
        metrics.max_joint_error_in_window,
        "deg",
        deg,
    );
    at_most(
        "max_position_rms",
        c.max_position_rms,
        metrics.rms_position_error_in_window,
        "m",
        1.0,
    );
    at_most(
        "max_attitude_rms_deg",
        c.max_attitude_rms,
        metrics.rms_attitude_error_in_window,
        "deg",
        deg,
    );
    at_most(
        "max_joint_rms_deg",
        c.max_joint_rms,
        metrics.rms_joint_error_in_window,
        "deg",
        deg,
    );
    at_most(
        "max_saturation_time",
        c.max_saturation_time,
        metrics.saturation_time,
        "s",
        1.0,
    );
    if let Some(em) = estimation {
        let worst = |g: Group| em.worst_rmse(layout, g);
        at_most(
            "max_position_rmse",
            c.max_position_rmse,
            worst(Group::Position),
            "m",
            1.0,
        );
        at_most(
            "max_attitude_rmse_deg",
            c.max_attitude_rmse,
            worst(Group::Attitude),
            "deg",
            deg,
        );
        at_most(
            "max_joint_rmse_deg",
            c.max_joint_rmse,
            worst(Group::Joints),
            "deg",
            deg,
        );
    }
    for (name, limit, value) in [
        ("min_arm_clearance", c.min_arm_clearance, clearances.arm),
        (
            "min_ground_clearance",
            c.min_ground_clearance,
            clearances.ground,
        ),
    ] {
        if let Some(limit) = limit {
            out.push(CriterionResult {
                name: name.into(),
                limit,
                value,
                unit: "m".into(),
                passed: value >= limit,
            });
        }
    }
    out.push(CriterionResult {
        name: "max_joint_limit_time".into(),
        limit: c.max_joint_limit_time,
        value: clearances.joint_limit_time,
        unit: "s".into(),
        passed: clearances.joint_limit_time <= c.max_joint_limit_time,
    });
    out
}
