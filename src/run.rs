//! Running an experiment: the closed loop on the engine plant, its shadow on the analytic
//! model with the same controller, metrics and pass criteria.

use crate::control::controller::{ControllerError, LqrController};
use crate::control::trim::InputLimits;
use crate::experiment::{Experiment, Feedback};
use crate::metrics::{max_difference, run_metrics, RunMetrics};
use crate::model::Model;
use crate::plant::{EnginePlant, PlantError};
use crate::sim::closed_loop::{fly, Divergence, LoopError, LoopTrace, ModelPlant};
use serde::Serialize;

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("{0}")]
    Controller(#[from] ControllerError),
    #[error("engine plant: {0}")]
    Plant(#[from] PlantError),
    #[error("{0}")]
    Loop(#[from] LoopError),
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
}

/// Flies `exp` on the engine (and, if `shadow`, on the model) with the given feedback.
pub fn run_experiment(
    exp: &Experiment,
    feedback: Feedback,
    shadow: bool,
) -> Result<RunOutcome, RunError> {
    let model = Model::new(&exp.model_vehicle, exp.plant.gravity);
    let layout = model.layout();
    let limits = InputLimits::from_vehicle(&exp.plant_vehicle);
    let make_controller = || {
        LqrController::new(
            &model,
            limits.clone(),
            exp.reference.clone(),
            &exp.controller.weights,
            exp.controller.kind,
            exp.controller.domain,
            exp.controller.control_dt,
        )
    };
    let mut controller = make_controller()?;
    let mut plant = EnginePlant::new(&exp.plant_vehicle, exp.plant)?;
    plant.set_state(&exp.initial_state)?;
    let engine = match feedback {
        Feedback::Truth => fly(&mut plant, &mut controller, layout, exp.duration)?,
    };
    let shadow_trace = if shadow {
        let mut c = make_controller()?;
        let mut m = ModelPlant::new(&model, &exp.initial_state, exp.plant.dt);
        Some(fly(&mut m, &mut c, layout, exp.duration)?)
    } else {
        None
    };
    let metrics = run_metrics(
        &layout,
        &engine,
        exp.criteria.from_time,
        exp.controller.control_dt,
    );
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
    let diverged = engine.diverged.clone();
    let passed = diverged.is_none() && criteria.iter().all(|c| c.passed);
    Ok(RunOutcome {
        engine,
        shadow: shadow_trace,
        metrics,
        engine_vs_model,
        criteria,
        diverged,
        passed,
    })
}
