//! The estimator comparison the paper left open: UKF with a Cholesky or an SVD square root,
//! the spherical-simplex UKF, the square-root UKF and the EKF, each flying the same experiment
//! (estimate feedback) over the same seeds.

use crate::estimate::{EstimatorKind, SqrtMethod};
use crate::experiment::{Experiment, Feedback};
use crate::run::{run_experiment, RunError};
use crate::vehicle::state::Group;
use serde::Serialize;

/// One estimator's results, averaged over the seeds.
#[derive(Clone, Debug, Serialize)]
pub struct EstimatorRow {
    /// The estimator's name.
    pub estimator: String,
    /// Seeds flown.
    pub seeds: usize,
    /// Runs that diverged or whose filter failed.
    pub failures: usize,
    /// RMS over seeds of the per-seed RMSE, worst channel of each group (m, rad, m/s, rad/s).
    pub rmse_position: f64,
    /// rad: attitude RMSE.
    pub rmse_attitude: f64,
    /// rad: joint RMSE.
    pub rmse_joints: f64,
    /// m/s: velocity RMSE.
    pub rmse_velocity: f64,
    /// rad/s: RMSE of the attitude and joint rates (the worse of the two groups).
    pub rmse_rates: f64,
    /// Mean NEES, averaged over the seeds that did not fail.
    pub mean_nees: f64,
    /// Degrees of freedom of the NEES (nx).
    pub nees_dof: usize,
    /// Mean NIS, averaged over the seeds that did not fail.
    pub mean_nis: f64,
    /// Degrees of freedom of the NIS: mean measurement channels per update, from the last seed that
    /// did not fail.
    pub nis_dof: f64,
    /// Seeds whose mean NIS lies inside its 95 % band.
    pub nis_in_band: usize,
    /// Worst over seeds of the closed-loop errors in the criteria window (m, rad, rad).
    pub control_position: f64,
    /// rad: worst attitude error.
    pub control_attitude: f64,
    /// rad: worst joint error.
    pub control_joints: f64,
    /// µs per predict + update (wall time, mean over seeds).
    pub step_micros: f64,
}

/// The five variants compared.
pub fn variants() -> [(EstimatorKind, SqrtMethod); 5] {
    [
        (EstimatorKind::Ukf, SqrtMethod::Cholesky),
        (EstimatorKind::Ukf, SqrtMethod::Svd),
        (EstimatorKind::UkfSimplex, SqrtMethod::Cholesky),
        (EstimatorKind::SrUkf, SqrtMethod::Cholesky),
        (EstimatorKind::Ekf, SqrtMethod::Cholesky),
    ]
}

/// Runs every variant over seeds `1..=seeds` of `exp` (which must have an estimator).
pub fn compare_estimators(
    exp: &Experiment,
    seeds: u64,
    mut progress: impl FnMut(&str, u64),
) -> Result<Vec<EstimatorRow>, RunError> {
    let base = exp.estimator.clone().ok_or(RunError::NoEstimator)?;
    let layout = exp.model_vehicle.layout();
    let mut rows = Vec::new();
    for (kind, sqrt) in variants() {
        let mut e = exp.clone();
        let mut spec = base.clone();
        spec.config.kind = kind;
        spec.config.sqrt = sqrt;
        let mut acc = Acc::default();
        let mut name = String::new();
        for seed in 1..=seeds {
            spec.seed = seed;
            e.estimator = Some(spec.clone());
            let out = run_experiment(&e, Feedback::Estimate, false)?;
            let Some(m) = &out.estimation else {
                continue;
            };
            name = m.estimator.clone();
            progress(&name, seed);
            if out.diverged.is_some() || m.failure.is_some() {
                acc.failures += 1;
                continue;
            }
            let worst = |g: Group| m.worst_rmse(&layout, g);
            let rates = worst(Group::AttitudeRate).max(worst(Group::JointRates));
            acc.sq[0] += worst(Group::Position).powi(2);
            acc.sq[1] += worst(Group::Attitude).powi(2);
            acc.sq[2] += worst(Group::Joints).powi(2);
            acc.sq[3] += worst(Group::Velocity).powi(2);
            acc.sq[4] += rates.powi(2);
            acc.nees += m.mean_nees;
            acc.nis += m.mean_nis;
            acc.nis_dof = m.nis_dof;
            acc.in_band += usize::from(m.nis_in_band);
            acc.control[0] = acc.control[0].max(out.metrics.max_position_error_in_window);
            acc.control[1] = acc.control[1].max(out.metrics.max_attitude_error_in_window);
            acc.control[2] = acc.control[2].max(out.metrics.max_joint_error_in_window);
            acc.micros += m.step_micros;
            acc.ok += 1;
        }
        let ok = acc.ok.max(1) as f64;
        rows.push(EstimatorRow {
            estimator: name,
            seeds: seeds as usize,
            failures: acc.failures,
            rmse_position: (acc.sq[0] / ok).sqrt(),
            rmse_attitude: (acc.sq[1] / ok).sqrt(),
            rmse_joints: (acc.sq[2] / ok).sqrt(),
            rmse_velocity: (acc.sq[3] / ok).sqrt(),
            rmse_rates: (acc.sq[4] / ok).sqrt(),
            mean_nees: acc.nees / ok,
            nees_dof: layout.nx(),
            mean_nis: acc.nis / ok,
            nis_dof: acc.nis_dof,
            nis_in_band: acc.in_band,
            control_position: acc.control[0],
            control_attitude: acc.control[1],
            control_joints: acc.control[2],
            step_micros: acc.micros / ok,
        });
    }
    Ok(rows)
}

#[derive(Default)]
struct Acc {
    sq: [f64; 5],
    nees: f64,
    nis: f64,
    nis_dof: f64,
    in_band: usize,
    control: [f64; 3],
    micros: f64,
    ok: usize,
    failures: usize,
}

/// The comparison as a text table (angles in degrees).
pub fn table(rows: &[EstimatorRow]) -> String {
    use std::fmt::Write;
    let d = 1f64.to_degrees();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<13} {:>5} {:>10} {:>9} {:>9} {:>10} {:>10} {:>8} {:>8} {:>7} {:>10} {:>9} {:>9} {:>8}",
        "estimator",
        "fail",
        "pos m",
        "att deg",
        "joint deg",
        "vel m/s",
        "rate deg/s",
        "NEES",
        "NIS",
        "in band",
        "ctl pos m",
        "ctl att°",
        "ctl jnt°",
        "µs/step"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{:<13} {:>5} {:>10.3e} {:>9.4} {:>9.4} {:>10.3e} {:>10.4} {:>8.2} {:>8.3} {:>4}/{:<2} {:>10.3e} {:>9.3} {:>9.3} {:>8.0}",
            r.estimator,
            r.failures,
            r.rmse_position,
            r.rmse_attitude * d,
            r.rmse_joints * d,
            r.rmse_velocity,
            r.rmse_rates * d,
            r.mean_nees,
            r.mean_nis,
            r.nis_in_band,
            r.seeds,
            r.control_position,
            r.control_attitude * d,
            r.control_joints * d,
            r.step_micros
        );
    }
    s
}
