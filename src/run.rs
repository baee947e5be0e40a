//! Running an experiment: the closed loop on the engine plant, its shadow on the analytic
//! model with the same controller, metrics and pass criteria.

use crate::control::controller::ControllerError;
use crate::estimate::sensors::Sensor;
use crate::estimate::{build_estimator, Estimate, EstimateError};
use crate::experiment::{Experiment, Feedback};
use crate::metrics::{max_difference, run_metrics, RunMetrics};
use crate::model::Model;
use crate::plant::{EnginePlant, PlantError};
use crate::sim::closed_loop::{
    fly, fly_estimated, DisturbedPlant, Divergence, EstimatedTrace, EstimationSetup, LoopError,
    LoopTrace, ModelPlant,
};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("{0}")]
    Controller(#[from] ControllerError),
    #[error("engine plant: {0}")]
    Plant(#[from] PlantError),
    #[error("{0}")]
    Loop(#[from] LoopError),
    #[error("estimator: {0}")]
    Estimator(#[from] EstimateError),
    #[error("feedback \"estimate\" needs an [estimator] section in the experiment")]
    NoEstimator,
}

/// Estimation quality of a run.
#[derive(Clone, Debug, Serialize)]
pub struct EstimationMetrics {
    pub estimator: String,
    /// s: RMSE window start
    pub from_time: f64,
    /// RMS of x̂ − x per state channel over the window (SI, rad)
    pub rmse: Vec<(String, f64)>,
    /// Mean NEES over the window and its degrees of freedom (nx)
    pub mean_nees: f64,
    pub nees_dof: usize,
    /// Mean NIS over the window, mean channels per update, and the 95 % band of the mean of
    /// that many chi-square samples (Wilson–Hilferty)
    pub mean_nis: f64,
    pub nis_dof: f64,
    pub nis_band_95: (f64, f64),
    pub nis_in_band: bool,
    /// Smallest eigenvalue of P and largest |P − Pᵀ| over the run
    pub min_covariance_eigenvalue: f64,
    pub max_covariance_asymmetry: f64,
    /// µs per predict + update (wall time, informative only)
    pub step_micros: f64,
    pub failure: Option<String>,
}

/// Wilson–Hilferty approximation of the chi-square quantile with k degrees of freedom at the
/// standard-normal quantile z: k (1 − 2/(9k) + z √(2/(9k)))³ (relative error < 1e-3 for k ≥ 10).
pub fn chi_square_quantile(k: f64, z: f64) -> f64 {
    let a = 2.0 / (9.0 * k);
    k * (1.0 - a + z * a.sqrt()).powi(3)
}

/// Estimation metrics from an estimated run, window from `from_time`.
pub fn estimation_metrics(
    layout: &crate::state::StateLayout,
    tr: &EstimatedTrace,
    from_time: f64,
) -> EstimationMetrics {
    let lt = &tr.loop_trace;
    let n = tr.estimate.len().min(lt.time.len());
    let window: Vec<usize> = (0..n)
        .filter(|&k| lt.time[k] >= from_time - 1e-12)
        .collect();
    let count = window.len().max(1) as f64;
    let rmse = (0..layout.nx())
        .map(|i| {
            let ss: f64 = window
                .iter()
                .map(|&k| (tr.estimate[k][i] - lt.truth[k][i]).powi(2))
                .sum();
            (layout.channel_name(i), (ss / count).sqrt())
        })
        .collect();
    // NaN when the run did not record consistency figures.
    let mean_nees = if tr.nees.len() == tr.loop_trace.time.len() {
        window.iter().map(|&k| tr.nees[k]).sum::<f64>() / count
    } else {
        f64::NAN
    };
    let nis: Vec<(f64, usize)> = window
        .iter()
        .filter_map(|&k| tr.nis.get(k).copied())
        .filter(|(_, c)| *c > 0)
        .collect();
    let samples = nis.len().max(1) as f64;
    let mean_nis = nis.iter().map(|(v, _)| v).sum::<f64>() / samples;
    let total_dof: f64 = nis.iter().map(|(_, c)| *c as f64).sum();
    let nis_dof = total_dof / samples;
    let band = if total_dof > 0.0 {
        (
            chi_square_quantile(total_dof, -1.959_964) / samples,
            chi_square_quantile(total_dof, 1.959_964) / samples,
        )
    } else {
        (0.0, 0.0)
    };
    EstimationMetrics {
        estimator: tr.estimator.to_string(),
        from_time,
        rmse,
        mean_nees,
        nees_dof: layout.nx(),
        mean_nis,
        nis_dof,
        nis_band_95: band,
        nis_in_band: mean_nis >= band.0 && mean_nis <= band.1,
        min_covariance_eigenvalue: tr.min_eigenvalue,
        max_covariance_asymmetry: tr.max_asymmetry,
        step_micros: tr.step_micros,
        failure: tr.estimator_failure.clone(),
    }
}

/// One pass criterion.
#[derive(Clone, Debug, Serialize)]
pub struct CriterionResult {
    pub name: String,
    pub limit: f64,
    pub value: f64,
    pub unit: String,
    pub passed: bool,
}

/// Engine-versus-model difference of the two closed loops.
#[derive(Clone, Debug, Serialize)]
pub struct ChannelDifference {
    pub channel: String,
    pub max_difference: f64,
}

/// Everything a run produces.
#[derive(Clone, Debug)]
pub struct RunOutcome {
    pub engine: LoopTrace,
    pub shadow: Option<LoopTrace>,
    pub metrics: RunMetrics,
    pub engine_vs_model: Vec<ChannelDifference>,
    pub criteria: Vec<CriterionResult>,
    pub diverged: Option<Divergence>,
    pub passed: bool,
    /// The estimator's run, when the experiment has one.
    pub estimation: Option<(EstimatedTrace, EstimationMetrics)>,
    /// Clearances along the engine run (aligned with `engine.time`), empty without
    /// collision shapes.
    pub clearance: Vec<crate::clearance::Clearance>,
    /// m: smallest arm-to-base and ground clearance over the run.
    pub min_arm_clearance: f64,
    pub min_ground_clearance: f64,
}

/// What a run computes besides the engine flight.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RunOptions {
    /// Also fly the analytic model (the engine-versus-model comparison).
    pub shadow: bool,
    /// Compute the clearances at every sample even when no criterion asks for them.
    pub clearance: bool,
    /// Record the estimator's consistency figures (NEES, covariance eigenvalues).
    pub consistency: bool,
}

/// Flies `exp` on the engine (and, if `shadow`, on the model) with the given feedback.
pub fn run_experiment(
    exp: &Experiment,
    feedback: Feedback,
    shadow: bool,
) -> Result<RunOutcome, RunError> {
    run_experiment_with(
        exp,
        feedback,
        RunOptions {
            shadow,
            clearance: true,
            consistency: true,
        },
    )
}

/// [`run_experiment`] with explicit options (campaign trials skip what they do not judge).
pub fn run_experiment_with(
    exp: &Experiment,
    feedback: Feedback,
    options: RunOptions,
) -> Result<RunOutcome, RunError> {
    let shadow = options.shadow;
    let model = Model::new(&exp.model_vehicle, exp.plant.gravity);
    let layout = model.layout();
    let make_controller = || exp.controller(&model);
    let mut controller = make_controller()?;
    let mut engine_plant = EnginePlant::new(&exp.plant_vehicle, exp.plant)?;
    engine_plant.set_state(&exp.initial_state)?;
    let actuator_limits = crate::control::trim::InputLimits::from_vehicle(&exp.plant_vehicle);
    let mut plant = DisturbedPlant {
        plant: &mut engine_plant,
        disturbances: &exp.disturbances,
        actuator_limits: &actuator_limits,
        clipped: Vec::with_capacity(actuator_limits.lower.len()),
    };
    let (engine, estimation, sample_dt) = match (&exp.estimator, feedback) {
        (None, Feedback::Estimate) => return Err(RunError::NoEstimator),
        (None, Feedback::Truth) => (
            fly(&mut plant, &mut controller, layout, exp.duration)?,
            None,
            exp.controller.control_dt,
        ),
        (Some(spec), _) => {
            let estimator = build_estimator(&model, &spec.config)?;
            let measured = crate::control::lqr::measured_channels(&layout);
            let sensor = Sensor::new(measured, &spec.sensor_noise, spec.dropout, spec.seed);
            let x0: Vec<f64> = exp
                .initial_state
                .iter()
                .zip(&spec.initial_error)
                .map(|(x, e)| x + e)
                .collect();
            let initial = Estimate {
                x: DVector::from_vec(x0),
                p: DMatrix::from_diagonal(&DVector::from_vec(spec.initial_variance.clone())),
            };
            let setup = EstimationSetup {
                estimator,
                sensor,
                initial,
                dt: spec.config.dt,
                feedback_estimate: feedback == Feedback::Estimate,
                consistency: options.consistency,
            };
            let tr = fly_estimated(&mut plant, &mut controller, setup, layout, exp.duration)?;
            let metrics = estimation_metrics(&layout, &tr, spec.rmse_from_time);
            (tr.loop_trace.clone(), Some((tr, metrics)), spec.config.dt)
        }
    };
    let shadow_trace = if shadow {
        let mut c = make_controller()?;
        let mut m = ModelPlant::new(&model, &exp.initial_state, exp.plant.dt);
        Some(fly(&mut m, &mut c, layout, exp.duration)?)
    } else {
        None
    };
    let metrics = run_metrics(&layout, &engine, exp.criteria.from_time, sample_dt);
    let engine_vs_model = shadow_trace
        .as_ref()
        .map(|s| {
            max_difference(&layout, &engine, s)
                .into_iter()
                .map(|(channel, max_difference)| ChannelDifference {
                    channel,
                    max_difference,
                })
                .collect()
        })
        .unwrap_or_default();
    let mut criteria = Vec::new();
    let c = &exp.criteria;
    let mut add = |name: &str, limit: Option<f64>, value: f64, unit: &str, scale: f64| {
        if let Some(limit) = limit {
            criteria.push(CriterionResult {
                name: name.into(),
                limit: limit * scale,
                value: value * scale,
                unit: unit.into(),
                passed: value <= limit,
            });
        }
    };
    let deg = 1f64.to_degrees();
    add(
        "max_position_error",
        c.max_position_error,
        metrics.max_position_error_in_window,
        "m",
        1.0,
    );
    add(
        "max_attitude_error_deg",
        c.max_attitude_error,
        metrics.max_attitude_error_in_window,
        "deg",
        deg,
    );
    add(
        "max_joint_error_deg",
        c.max_joint_error,
        metrics.max_joint_error_in_window,
        "deg",
        deg,
    );
    add(
        "max_saturation_time",
        c.max_saturation_time,
        metrics.saturation_time,
        "s",
        1.0,
    );
    if let Some((_, em)) = &estimation {
        let worst = |idx: &[usize]| idx.iter().map(|&i| em.rmse[i].1).fold(0.0f64, f64::max);
        let joints: Vec<usize> = layout.joints().collect();
        add(
            "max_position_rmse",
            c.max_position_rmse,
            worst(&[0, 1, 2]),
            "m",
            1.0,
        );
        add(
            "max_attitude_rmse_deg",
            c.max_attitude_rmse,
            worst(&[3, 4, 5]),
            "deg",
            deg,
        );
        add(
            "max_joint_rmse_deg",
            c.max_joint_rmse,
            worst(&joints),
            "deg",
            deg,
        );
    }
    let wanted =
        options.clearance || c.min_arm_clearance.is_some() || c.min_ground_clearance.is_some();
    let clearance: Vec<crate::clearance::Clearance> = if wanted {
        let clearance_model = crate::clearance::ClearanceModel::new(&exp.plant_vehicle);
        if clearance_model.has_arm_and_base_shapes() {
            engine.truth.iter().map(|x| clearance_model.at(x)).collect()
        } else {
            Vec::new()
        }
    } else {
        Vec::new()
    };
    let min_arm_clearance = clearance
        .iter()
        .map(|c| c.arm_to_base)
        .fold(f64::INFINITY, f64::min);
    let min_ground_clearance = clearance
        .iter()
        .map(|c| c.ground)
        .fold(f64::INFINITY, f64::min);
    for (name, limit, value) in [
        ("min_arm_clearance", c.min_arm_clearance, min_arm_clearance),
        (
            "min_ground_clearance",
            c.min_ground_clearance,
            min_ground_clearance,
        ),
    ] {
        if let Some(limit) = limit {
            criteria.push(CriterionResult {
                name: name.into(),
                limit,
                value,
                unit: "m".into(),
                passed: value >= limit,
            });
        }
    }
    let diverged = engine.diverged.clone();
    let estimator_ok = estimation.as_ref().is_none_or(|(_, m)| m.failure.is_none());
    let passed = diverged.is_none() && estimator_ok && criteria.iter().all(|c| c.passed);
    Ok(RunOutcome {
        engine,
        shadow: shadow_trace,
        metrics,
        engine_vs_model,
        criteria,
        diverged,
        passed,
        estimation,
        clearance,
        min_arm_clearance,
        min_ground_clearance,
    })
}
