//! One campaign trial: its plan (drawn from the campaign's unit-cube samples) and its flight.
//!
//! Trial `i` is fully determined by the campaign and `i`: the study, sample and configuration
//! are `i = (study · samples + sample) · configurations + configuration`, and the sample's
//! unit-cube point comes from the campaign seed mixed with the study index. Every
//! configuration flies the same samples (common random numbers), so configurations are
//! compared on identical initial conditions, mismatches and noise.

use super::sampling::normal_quantile;
use super::spec::{sample_dimensions, CampaignSpec, Configuration, Study};
use crate::control::controller::wrap_angle;
use crate::control::lqr::ControllerKind;
use crate::experiment::{Experiment, Feedback};
use crate::run::metrics::tracking_error;
use crate::run::{run_experiment_with, Components, RunError, RunOptions};
use crate::sim::trace::Trace;
use crate::vehicle::state::StateLayout;
use serde::{Deserialize, Serialize};

/// Plant parameter factors of one trial (1 = nominal).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MismatchFactors {
    /// Factor on the base's mass.
    pub base_mass: f64,
    /// Factor on every link's mass.
    pub link_mass: f64,
    /// Factor on every body's inertia tensor.
    pub inertia: f64,
    /// Factor on every rotor's yaw-moment coefficient.
    pub yaw_coefficient: f64,
    /// Factor on every rotor's maximum thrust.
    pub thrust_limit: f64,
}

/// What trial `index` flies.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialPlan {
    /// The trial's index in the campaign.
    pub index: usize,
    /// Index of the study among the flown studies.
    pub study: usize,
    /// Index of the sample within the study.
    pub sample: usize,
    /// Index of the configuration.
    pub configuration: usize,
    /// Offset size: s ∈ [0, 1] of the study's range (the radius in ‖Δx ⊘ range‖₂ for the
    /// combined study).
    pub offset_size: f64,
    /// Δx(0) from the reference hover, SI and radians (12 + 2n values).
    pub offset: Vec<f64>,
    /// Plant parameter factors.
    pub mismatch: MismatchFactors,
    /// Reference perturbation: position (m), yaw (rad), joints (rad).
    pub reference_position: [f64; 3],
    /// rad: reference yaw perturbation.
    pub reference_yaw: f64,
    /// rad: reference joint perturbations, one per joint.
    pub reference_joints: Vec<f64>,
    /// Seed of the sensor noise.
    pub noise_seed: u64,
    /// The plant-side effects of this trial (none without `[campaign.effects]`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub effects: Vec<(crate::experiment::Effect, f64)>,
}

/// How a trial ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Met every criterion of the experiment.
    Converged,
    /// Left the divergence bounds (tilt beyond 80°, 1 km, non-finite) or the filter failed;
    /// the trial stopped there.
    Diverged,
    /// Stayed bounded but missed a criterion, with the inputs at their limits for part of it.
    Saturated,
    /// Stayed bounded, never saturated, and missed a criterion.
    Failed,
}

/// The result of one trial: its plan and what happened.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialResult {
    /// What the trial flies.
    pub plan: TrialPlan,
    /// How it ended.
    pub outcome: Outcome,
    /// s: when the trial left its bounds, and the first channel that did.
    pub diverged_time: Option<f64>,
    /// The first channel that left its bounds.
    pub diverged_channel: Option<String>,
    /// Why the trial stopped, as text.
    pub diverged_reason: Option<String>,
    /// s simulated (the whole duration unless diverged).
    pub simulated: f64,
    /// At the last sample: |p − p*| (m), max attitude error (rad), max joint error (rad).
    pub final_position_error: f64,
    /// rad: max attitude error at the last sample (yaw wrapped).
    pub final_attitude_error: f64,
    /// rad: max joint error at the last sample.
    pub final_joint_error: f64,
    /// Over the whole run.
    pub peak_position_error: f64,
    /// rad: peak attitude error over the whole run (yaw wrapped).
    pub peak_attitude_error: f64,
    /// rad: peak joint error over the whole run.
    pub peak_joint_error: f64,
    /// s: first time after which the pose errors stay within the criteria's bounds to the end;
    /// None if they never do (or the experiment has no such bounds).
    pub settling_time: Option<f64>,
    /// s with an input clipped by the controller.
    pub saturation_time: f64,
    /// Names of the criteria that failed.
    pub failed_criteria: Vec<String>,
}

pub use crate::math::seed::mix_seed;

/// The unit-cube samples of every study (one block of `samples × dims` per study).
pub fn study_points(spec: &CampaignSpec, layout: &StateLayout) -> Vec<Vec<f64>> {
    let dims = sample_dimensions(layout, spec.effects.len());
    (0..spec.flown_studies().len())
        .map(|s| {
            spec.sampling
                .unit_points(spec.samples, dims, mix_seed(spec.seed, s as u64 + 1))
        })
        .collect()
}

/// The plan of trial `index` from the studies' unit-cube points.
pub fn plan(
    spec: &CampaignSpec,
    layout: &StateLayout,
    points: &[Vec<f64>],
    index: usize,
) -> TrialPlan {
    let nc = spec.configurations.len();
    let configuration = index % nc;
    let sample = (index / nc) % spec.samples;
    let study = index / nc / spec.samples;
    let dims = sample_dimensions(layout, spec.effects.len());
    let u = &points[study][sample * dims..(sample + 1) * dims];
    let nx = layout.nx();
    let n = layout.joints().len();
    let study_kind = &spec.flown_studies()[study];
    let s = if *study_kind == Study::Nominal {
        0.0
    } else {
        u[0]
    };
    let mut offset = vec![0.0; nx];
    match study_kind {
        Study::Channel { index: i, .. } => {
            let sign = if u[1] < 0.5 { -1.0 } else { 1.0 };
            offset[*i] = sign * s * spec.offset_range[*i];
        }
        Study::Combined => {
            let active: Vec<usize> = (0..nx).filter(|&i| spec.offset_range[i] > 0.0).collect();
            let d: Vec<f64> = active.iter().map(|&i| normal_quantile(u[2 + i])).collect();
            let norm = d.iter().map(|v| v * v).sum::<f64>().sqrt();
            if norm > 0.0 {
                for (&i, di) in active.iter().zip(&d) {
                    offset[i] = s * spec.offset_range[i] * di / norm;
                }
            }
        }
        Study::Nominal => {}
    }
    let m = spec.mismatch.as_array();
    let f = |k: usize| 1.0 + m[k] * (2.0 * u[2 + nx + k] - 1.0);
    let r = 2 + nx + 5;
    let sym = |a: f64, v: f64| a * (2.0 * v - 1.0);
    TrialPlan {
        index,
        study,
        sample,
        configuration,
        offset_size: s,
        offset,
        mismatch: MismatchFactors {
            base_mass: f(0),
            link_mass: f(1),
            inertia: f(2),
            yaw_coefficient: f(3),
            thrust_limit: f(4),
        },
        reference_position: std::array::from_fn(|k| sym(spec.reference_position[k], u[r + k])),
        reference_yaw: sym(spec.reference_yaw, u[r + 3]),
        reference_joints: (0..n)
            .map(|j| sym(spec.reference_joints[j], u[r + 4 + j]))
            .collect(),
        noise_seed: mix_seed(
            spec.seed,
            0x5EED_0000 + (study * spec.samples + sample) as u64,
        ),
        effects: spec
            .effects
            .iter()
            .enumerate()
            .map(|(k, &(effect, lo, hi))| (effect, lo + (hi - lo) * u[r + 4 + n + k]))
            .collect(),
    }
}

/// The experiment trial `plan` flies with `configuration`.
pub fn trial_experiment(
    base: &Experiment,
    spec: &CampaignSpec,
    configuration: &Configuration,
    plan: &TrialPlan,
) -> Experiment {
    let mut e = base.clone();
    e.duration = spec.duration;
    e.campaign = None;
    // LQR flies the experiment's weights without the integral ones; LQR-I from an LQR
    // experiment adds the default integral weights.
    let layout = e.model_vehicle.layout();
    let integral = &mut e.controller.weights.integral;
    match (base.controller.kind, configuration.controller) {
        (ControllerKind::LqrI, ControllerKind::Lqr) => integral.clear(),
        (ControllerKind::Lqr, ControllerKind::LqrI) => {
            use crate::experiment::default_weights as dw;
            integral.extend([dw::INTEGRAL_POSITION[0]; 3]);
            integral.push(dw::INTEGRAL_YAW[0]);
            integral.extend(vec![dw::INTEGRAL_JOINTS[0]; e.model_vehicle.n_joints()]);
        }
        _ => {}
    }
    e.controller.kind = configuration.controller;
    if let Some(path) = &mut e.reference.path {
        for k in 0..3 {
            path.center[k] += plan.reference_position[k];
        }
    }
    for w in &mut e.reference.waypoints {
        for k in 0..3 {
            w.pose.position[k] += plan.reference_position[k];
        }
        w.pose.yaw += plan.reference_yaw;
        for (q, d) in w.pose.joints.iter_mut().zip(&plan.reference_joints) {
            *q += d;
        }
    }
    if e.reference.splines.is_some() {
        // The same times, new values: the splines again (on failure, built at each call).
        if let Ok(rebuilt) = e.reference.clone().with_splines() {
            e.reference = rebuilt;
        }
    }
    // Initial state: the hover at the first reference pose (level, at rest) plus the offset.
    let pose = &e.reference.waypoints[0].pose;
    let mut x0 = vec![0.0; layout.nx()];
    x0[layout.position()].copy_from_slice(&pose.position);
    x0[layout.yaw()] = pose.yaw;
    for (i, q) in layout.joints().zip(&pose.joints) {
        x0[i] = *q;
    }
    for (x, d) in x0.iter_mut().zip(&plan.offset) {
        *x += d;
    }
    e.initial_state = x0;
    // The plant's parameters (the model and the controller keep the nominal ones).
    let m = &plan.mismatch;
    let v = &mut e.plant_vehicle;
    for (b, body) in v.bodies.iter_mut().enumerate() {
        body.inertial.mass *= if b == 0 { m.base_mass } else { m.link_mass };
        body.inertial.inertia *= m.inertia;
    }
    for r in &mut v.rotors {
        r.yaw_moment_coefficient *= m.yaw_coefficient;
        r.thrust_max *= m.thrust_limit;
    }
    for &(effect, value) in &plan.effects {
        e = effect.apply(&e, value);
    }
    match configuration.feedback {
        Feedback::Truth => e.estimator = None,
        Feedback::Estimate => {
            if let (Some(est), Some(variant)) = (e.estimator.as_mut(), configuration.estimator) {
                est.seed = plan.noise_seed;
                variant.apply(est, &mut e.imu, &mut e.controller);
            }
        }
    }
    e.feedback = configuration.feedback;
    e
}

pub use crate::experiment::variant::DEFAULT_IMU_RATE;

/// Pose errors at sample `k`: |p − p*|, max |Φ − Φ*| (yaw wrapped), max |q − q*|.
fn pose_errors(layout: &StateLayout, trace: &Trace, k: usize) -> (f64, f64, f64) {
    let p = layout
        .position()
        .map(|i| tracking_error(layout, trace, k, i).powi(2))
        .sum::<f64>()
        .sqrt();
    let a = layout
        .attitude()
        .map(|i| wrap_angle(tracking_error(layout, trace, k, i)).abs())
        .fold(0.0, f64::max);
    let q = layout
        .joints()
        .map(|i| tracking_error(layout, trace, k, i).abs())
        .fold(0.0, f64::max);
    (p, a, q)
}

/// Flies trial `index` with the components `components` builds.
pub fn run_trial(
    base: &Experiment,
    spec: &CampaignSpec,
    points: &[Vec<f64>],
    index: usize,
    components: &dyn Components,
) -> Result<TrialResult, RunError> {
    let layout = base.model_vehicle.layout();
    let plan = plan(spec, &layout, points, index);
    let configuration = spec.configurations[plan.configuration];
    let exp = trial_experiment(base, spec, &configuration, &plan);
    let out = run_experiment_with(
        &exp,
        components,
        RunOptions {
            feedback: configuration.feedback,
            shadow: false,
            clearance: false,
            consistency: false,
        },
    )?;
    let trace = &out.engine;
    let n = trace.time.len();
    let errors: Vec<(f64, f64, f64)> = (0..n).map(|k| pose_errors(&layout, trace, k)).collect();
    let last = errors
        .last()
        .copied()
        .unwrap_or((f64::NAN, f64::NAN, f64::NAN));
    let peak = errors.iter().fold((0.0f64, 0.0f64, 0.0f64), |m, e| {
        (m.0.max(e.0), m.1.max(e.1), m.2.max(e.2))
    });
    let c = &exp.criteria;
    let bounds = [
        c.max_position_error,
        c.max_attitude_error,
        c.max_joint_error,
    ];
    let settling_time = if bounds.iter().all(Option::is_none) || out.diverged.is_some() {
        None
    } else {
        let outside = |e: &(f64, f64, f64)| {
            [e.0, e.1, e.2]
                .iter()
                .zip(&bounds)
                .any(|(v, b)| b.is_some_and(|b| *v > b))
        };
        match errors.iter().rposition(outside) {
            None => Some(0.0),
            Some(k) if k + 1 < n => Some(trace.time[k + 1]),
            Some(_) => None,
        }
    };
    // A component that handed the loop bad numbers did not diverge: the trial failed.
    let fault = out
        .diverged
        .as_ref()
        .is_some_and(|d| matches!(d.reason, crate::sim::trace::DivergenceReason::Fault(_)));
    let outcome = if fault {
        Outcome::Failed
    } else if out.diverged.is_some() {
        Outcome::Diverged
    } else if out.passed {
        Outcome::Converged
    } else if out.metrics.saturation_time > 0.0 {
        Outcome::Saturated
    } else {
        Outcome::Failed
    };
    Ok(TrialResult {
        outcome,
        diverged_time: out.diverged.as_ref().map(|d| d.time),
        diverged_channel: out.diverged.as_ref().and_then(|d| d.channel.clone()),
        diverged_reason: out.diverged.as_ref().map(|d| d.reason.to_string()),
        simulated: trace.time.last().copied().unwrap_or(0.0),
        final_position_error: last.0,
        final_attitude_error: last.1,
        final_joint_error: last.2,
        peak_position_error: peak.0,
        peak_attitude_error: peak.1,
        peak_joint_error: peak.2,
        settling_time,
        saturation_time: out.metrics.saturation_time,
        failed_criteria: out
            .criteria
            .iter()
            .filter(|c| !c.passed)
            .map(|c| c.name.clone())
            .collect(),
        plan,
    })
}

/// The initial position of `plan` (m): the first reference position, perturbed, plus the
/// offset.
pub fn initial_position(base: &Experiment, plan: &TrialPlan) -> [f64; 3] {
    let p = base.reference.waypoints[0].pose.position;
    let offset = &plan.offset[base.model_vehicle.layout().position()];
    std::array::from_fn(|k| p[k] + plan.reference_position[k] + offset[k])
}
